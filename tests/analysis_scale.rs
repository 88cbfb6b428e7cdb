//! The analysis on large areas: the default cell is coarsened to keep the grid
//! bounded (and the summary says so); `--cell` is kept as given.

use terracover::analysis::{self, coverage, AnalysisOptions, CoverageOptions};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

#[test]
fn the_default_cell_coarsens_over_the_cap_and_an_explicit_cell_does_not() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    let grid = |cell_m, max_default_cells| {
        let o = CoverageOptions {
            cell_m,
            max_default_cells,
            ..Default::default()
        };
        coverage::compute(&t, &plan, &o).unwrap()
    };
    let full = grid(None, coverage::DEFAULT_MAX_GRID_CELLS);
    let c0 = coverage::default_cell(&plan);
    assert_eq!(
        full.geom.cell_m, c0,
        "the bundled area is far under the cap"
    );
    let cap = full.geom.len() / 5;
    let coarse = grid(None, cap);
    assert!(coarse.geom.len() <= cap, "{} > {cap}", coarse.geom.len());
    // Just coarse enough: sqrt(5) ≈ 2.24 times the default, give or take the snapping.
    let f = coarse.geom.cell_m / c0;
    assert!(f > 2.0 && f < 2.6, "coarsened by {f}");
    assert!(
        coarse.count.iter().any(|&c| c >= 2),
        "the coarse grid is still measured"
    );
    // An explicit cell is kept however many cells it makes.
    let kept = grid(Some(c0), cap);
    assert_eq!(kept.geom, full.geom);

    // The report says the cell was coarsened, and only then.
    let analyze = |max_default_cells| {
        let mut p = plan.clone();
        let o = AnalysisOptions {
            coverage: CoverageOptions {
                max_default_cells,
                ..Default::default()
            },
            ..Default::default()
        };
        analysis::analyze(&t, &mut p, &o).unwrap().report.warnings
    };
    let note = |w: &Vec<String>| w.iter().any(|s| s.contains("coarser than the default"));
    assert!(note(&analyze(cap)));
    assert!(!note(&analyze(coverage::DEFAULT_MAX_GRID_CELLS)));
}
