//! Lines across each cell, as measured by the analysis on real DEMs (issue 10,
//! items 3–5): side overlap ≥ v − 0.01 at every photo a neighbouring line
//! covers, overlap across the seams of a non-convex area, and every point of
//! the area seen by at least N photos.
//!
//! Cells: 0.5 m on footprints of 22.5 × 15 m (d = 15 m), so one cell is
//! 0.022 of w: the side-overlap tolerance of 0.01 is then about half a cell,
//! which is why the side overlap is measured here at 0.25 m where it is asserted
//! against v − 0.01 (0.011 of w per cell).

mod common;

use std::path::Path;

use common::*;
use terracover::analysis::{self, AnalysisOptions, CoverageOptions, CoverageReport};
use terracover::geo::{area_file, Polygon};
use terracover::plan::{self, terrain::planning_crs, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn shared(name: &str) -> std::path::PathBuf {
    Path::new(SHARED).join(name)
}

fn analyse(t: &Terrain, plan: &mut Plan, cell: f64) -> CoverageReport {
    let opts = AnalysisOptions {
        coverage: CoverageOptions {
            cell_m: Some(cell),
            ..Default::default()
        },
        ..Default::default()
    };
    let a = analysis::analyze(t, plan, &opts).unwrap();
    let g = &a.grid;
    let thin: Vec<([f64; 2], u16)> = (0..g.geom.len())
        .filter(|&k| g.inside[k] && g.count[k] < plan.params.min_views as u16)
        .take(5)
        .map(|k| (g.geom.centre(k % g.geom.cols, k / g.geom.cols), g.count[k]))
        .collect();
    if !thin.is_empty() {
        eprintln!("cells under {} views: {thin:?}", plan.params.min_views);
    }
    eprintln!(
        "{} photos, {} lines; side min {:.3} median {:.3} ({} counted, {} excepted); seams {:?}; seen by ≥ {:?}",
        plan.stats.photos,
        plan.stats.lines,
        a.report.side_overlap.min,
        a.report.side_overlap.median,
        a.report.side_overlap.pairs,
        a.report.side_overlap.excepted,
        a.report.seam_overlap,
        a.report.seen_by_at_least
    );
    a.report
}

/// The side overlap and view assertions of every case.
fn check(r: &CoverageReport, v: f64, n: u32) {
    assert!(
        r.side_overlap.min >= v - 0.01,
        "side overlap min {} < v − 0.01 = {} ({} photos counted)",
        r.side_overlap.min,
        v - 0.01,
        r.side_overlap.pairs
    );
    assert!(r.side_overlap.pairs > 0);
    let seen = r.seen_by_at_least[&n.to_string()];
    assert_eq!(seen, 1.0, "seen by ≥ {n}: {seen}; uncovered {:?}", r.uncovered);
}

#[test]
fn bundled_area_side_overlap_and_two_views() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
}

#[test]
fn bundled_area_three_views() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams {
        min_views: 3,
        ..PlanParams::default()
    };
    let mut plan = plan::run(&t, &p).unwrap();
    assert!(plan.cells.iter().all(|c| c.views_lines == 3));
    let r = analyse(&t, &mut plan, 0.5);
    let seen = r.seen_by_at_least["3"];
    assert_eq!(seen, 1.0, "seen by ≥ 3: {seen}; uncovered {:?}", r.uncovered);
}

#[test]
fn one_view_restores_the_old_layout_and_two_cost_photos() {
    // N = 1: the first band the edge margin inside the area, as before; the
    // boundary strip is then seen by one line only.
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let one = PlanParams {
        min_views: 1,
        ..PlanParams::default()
    };
    let mut p1 = plan::run(&t, &one).unwrap();
    let r1 = analyse(&t, &mut p1, 0.5);
    assert_eq!(r1.seen_by_at_least["1"], 1.0);
    assert!(r1.seen_by_at_least["2"] < 1.0);
    let p = PlanParams::default();
    let mut p2 = plan::run(&t, &p).unwrap();
    plan::rules::added_by_rules(&t, &p, &mut p2).unwrap();
    let added = p2.stats.added_by_rules.unwrap();
    assert_eq!(
        added.min_views.photos,
        p2.stats.photos as i64 - p1.stats.photos as i64
    );
    assert!(added.min_views.photos > 0 && added.min_views.flight_time_s > 0.0);
    assert_eq!(added.seams.photos, 0, "a convex area has no seams");
    eprintln!(
        "bundled: N=1 {} photos {:.1} min, N=2 {} photos {:.1} min",
        p1.stats.photos,
        p1.stats.flight_time_s / 60.0,
        p2.stats.photos,
        p2.stats.flight_time_s / 60.0
    );
}

/// An L of about 3·10⁴ m² over the steep middle of the Big Tujunga tile.
fn tujunga_l() -> Terrain {
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (x, y) = (0.5 * (b[0] + b[2]) - 100.0, 0.5 * (b[1] + b[3]) - 100.0);
    let l = Polygon::new(vec![
        [x, y],
        [x + 200.0, y],
        [x + 200.0, y + 80.0],
        [x + 80.0, y + 80.0],
        [x + 80.0, y + 200.0],
        [x, y + 200.0],
    ])
    .unwrap();
    let t = Terrain::build(&dem, l, SurfaceOptions::default()).unwrap();
    assert!(t.cells.len() >= 2);
    t
}

#[test]
fn non_convex_mountain_area_overlaps_across_its_seams() {
    let t = tujunga_l();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
    let s = &r.seam_overlap;
    assert!(s.seams >= 1 && s.samples > 0, "{s:?}");
    let min = s.min.unwrap();
    assert!(min >= p.overlap.side, "seam overlap {min} < v at {:?}", s.worst_at);
    // Without the seam rule the two cells' photos share a narrower strip.
    let off = PlanParams {
        seam_overlap: false,
        ..PlanParams::default()
    };
    let mut plain = plan::run(&t, &off).unwrap();
    let r0 = analyse(&t, &mut plain, 0.5);
    assert!(r0.seam_overlap.min.unwrap() < min, "{:?}", r0.seam_overlap);
}

#[test]
fn lines_that_end_on_a_seam_are_carried_across_it() {
    // North–south lines in both cells of the L: each cell's lines end on the
    // seam (y = y0 + 80), so without the rule the cells share only the
    // strip their end photos' margins reach.
    let t = tujunga_l();
    let bearing = PlanParams {
        direction: plan::Direction::Bearing(0.0),
        ..PlanParams::default()
    };
    let mut with = plan::run(&t, &bearing).unwrap();
    let r = analyse(&t, &mut with, 0.25);
    check(&r, bearing.overlap.side, 2);
    let min = r.seam_overlap.min.unwrap();
    assert!(min >= bearing.overlap.side, "seam overlap {min}");
    let off = PlanParams {
        seam_overlap: false,
        ..bearing.clone()
    };
    let mut plain = plan::run(&t, &off).unwrap();
    let r0 = analyse(&t, &mut plain, 0.25);
    let min0 = r0.seam_overlap.min.unwrap();
    assert!(min0 < bearing.overlap.side, "without the rule: {min0}");
    plan::rules::added_by_rules(&t, &bearing, &mut with).unwrap();
    let added = with.stats.added_by_rules.unwrap();
    assert_eq!(
        added.seams.photos,
        with.stats.photos as i64 - plain.stats.photos as i64
    );
    assert!(added.seams.photos > 0);
    let per_cell: i64 = with
        .cells
        .iter()
        .map(|c| c.added_photos.unwrap().seams)
        .sum();
    assert_eq!(per_cell, added.seams.photos);
}

#[test]
fn non_convex_gully_without_crs() {
    // landlab's West Bijou gully: 3 m grid, no CRS; the L of tests/plan_real.rs.
    let dem = terracover::dem::load(&shared("landlab_west_bijou_gully.asc")).unwrap();
    let l = Polygon::new(vec![
        [559757.0, 4380345.0],
        [559781.0, 4380345.0],
        [559781.0, 4380370.0],
        [559769.0, 4380370.0],
        [559769.0, 4380410.0],
        [559757.0, 4380410.0],
    ])
    .unwrap();
    let t = Terrain::build(&dem, l, SurfaceOptions::default()).unwrap();
    let p = PlanParams {
        distance_m: 5.0,
        ..PlanParams::default()
    };
    let mut plan = plan::run(&t, &p).unwrap();
    assert!(plan.waypoints.iter().all(|w| w.lat.is_none()));
    // w = 7.5 m: a 0.1 m cell is 0.013 of w.
    let r = analyse(&t, &mut plan, 0.1);
    check(&r, p.overlap.side, 2);
    let min = r.seam_overlap.min.unwrap();
    assert!(min >= p.overlap.side, "seam overlap {min}");
}

#[test]
fn geographic_dem_two_views() {
    let path = shared("pysheds_dem.tif");
    let dem = terracover::dem::load(&path).unwrap();
    assert!(dem.crs.is_geographic());
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("area.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[-97.3340,32.6690],[-97.3324,32.6690],[-97.3322,32.6703],[-97.3338,32.6705],[-97.3340,32.6690]]]}"#,
    )
    .unwrap();
    let area = area_file::read_area(&gj, &planning_crs(&dem)).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
}
