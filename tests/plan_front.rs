//! Photos along each line (issue 10, items 1–2), measured on the result:
//! spacing never under half the planned step, the analysis' front overlap at
//! least h − 0.01 on every pair of a line, and both ends of every line seen
//! by its end photos. Real DEMs (a geographic one, one without a CRS, a
//! non-convex area) and random synthetic terrain.
//!
//! Cells: the analysis counts grid cells, so an overlap is resolved to about
//! one cell row of the footprint's length l. The tests use cells of l/100 or
//! finer (0.15 m at d = 15 m, 0.05 m at d = 5 m), a resolution of about 0.01
//! per edge; where an edge runs along the grid both footprints' edges can be
//! off by a row, so 0.01 is the least honest tolerance.

mod common;

use std::path::Path;

use common::*;
use glam::DVec3;
use proptest::prelude::*;
use terracover::analysis::{self, AnalysisOptions, CoverageOptions};
use terracover::geo::area_file;
use terracover::plan::pinhole as projection;
use terracover::plan::{self, terrain::planning_crs, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn shared(name: &str) -> std::path::PathBuf {
    Path::new(SHARED).join(name)
}

/// What was measured, for the messages and the report (printed through Debug).
#[derive(Debug)]
#[allow(dead_code)]
struct Front {
    min_overlap: f64,
    median_overlap: f64,
    min_spacing_over_step: f64,
    photos: usize,
}

/// Checks the three invariants on `plan`, measuring the front overlap with
/// cells of `cell_m`. Returns the figures.
fn check_front(plan: &Plan, t: &Terrain, cell_m: f64) -> Front {
    let p = plan.params();
    let h = p.overlap.front;
    let step = p.footprint_length() * (1.0 - h);
    // 1. Spacing: the 3D chord between consecutive centres of a line is at
    // most their arc spacing, so a chord of half a step is enough.
    let mut min_ratio = f64::INFINITY;
    for pair in plan.waypoints.windows(2) {
        if pair[0].line == pair[1].line {
            let chord = DVec3::from(pair[1].footprint).distance(pair[0].footprint.into());
            min_ratio = min_ratio.min(chord / step);
        }
    }
    // Two photos on a line shorter than a step sit exactly half a step
    // apart in arc; their chord is shorter by the curvature (1e-6 of the
    // step seen on a bowl), hence the 1e-5 slack.
    assert!(
        min_ratio >= 0.5 - 1e-5,
        "a spacing of {:.6} of the step l(1−h) = {step:.3} m",
        min_ratio
    );
    // 2. Front overlap as the analysis measures it.
    let mut plan = plan.clone();
    let opts = AnalysisOptions {
        coverage: CoverageOptions {
            cell_m: Some(cell_m),
            ..CoverageOptions::default()
        },
        ..AnalysisOptions::default()
    };
    let a = analysis::analyze(t, &mut plan, &opts).unwrap();
    let fs = a.overlaps.front_stat();
    let worst = a
        .overlaps
        .front
        .iter()
        .enumerate()
        .filter_map(|(k, o)| o.map(|o| (k, o)))
        .min_by(|x, y| x.1.total_cmp(&y.1));
    assert!(
        fs.min >= h - 0.01,
        "front overlap min {:.4} < h − 0.01 = {:.4} (photo, overlap) {worst:?}; cell {cell_m} m",
        fs.min,
        h - 0.01
    );
    // 3. Both ends of every line are seen by the line's photo nearest to them.
    let cam = &p.camera;
    for cell in t.cells() {
        let dir = plan::direction::choose(cell, p.direction).unwrap();
        let lines = plan::lines::lay(cell, &dir, &p, &t.surface).unwrap();
        for line in &lines.lines {
            for end in [line.a, line.b] {
                let z = t.surface.height_at(end[0], end[1]).unwrap();
                let q = DVec3::new(end[0], end[1], z);
                let near = plan
                    .waypoints
                    .iter()
                    .min_by(|x, y| {
                        let dx = (x.footprint[0] - end[0]).hypot(x.footprint[1] - end[1]);
                        let dy = (y.footprint[0] - end[0]).hypot(y.footprint[1] - end[1]);
                        dx.total_cmp(&dy)
                    })
                    .unwrap();
                assert!(
                    projection::sees(cam, near, q),
                    "line end {end:?} not seen by the nearest photo {}",
                    near.index
                );
            }
        }
    }
    Front {
        min_overlap: fs.min,
        median_overlap: fs.median,
        min_spacing_over_step: min_ratio,
        photos: plan.waypoints.len(),
    }
}

fn tile_square(half: f64, dx: f64, dy: f64) -> (Terrain, PlanParams) {
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]) + dx, 0.5 * (b[1] + b[3]) + dy);
    let area = poly(&[
        [cx - half, cy - half],
        [cx + half, cy - 0.8 * half],
        [cx + half, cy + half],
        [cx - 0.9 * half, cy + half],
    ]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    (t, PlanParams::default())
}

#[test]
fn bundled_plan_front_overlap_and_spacing() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    let f = check_front(&plan, &t, 0.15);
    eprintln!("bundled: {f:?}");
}

#[test]
fn mountain_slopes_of_the_big_tujunga_tile() {
    // Two 120 m areas over the tile's steep slopes, d = 15 m.
    for (dx, dy) in [(0.0, 0.0), (-2500.0, 1500.0)] {
        let (t, p) = tile_square(60.0, dx, dy);
        let plan = plan::run(&t, &p).unwrap();
        let f = check_front(&plan, &t, 0.15);
        eprintln!("tile at ({dx}, {dy}): {f:?}");
    }
}

#[test]
fn geographic_dem() {
    let dem = terracover::dem::load(&shared("pysheds_dem.tif")).unwrap();
    let crs = planning_crs(&dem);
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("area.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[-97.335,32.668],[-97.3335,32.668],[-97.333,32.6695],[-97.3345,32.6697],[-97.335,32.668]]]}"#,
    )
    .unwrap();
    let area = area_file::read_area(&gj, &crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    let f = check_front(&plan, &t, 0.15);
    eprintln!("geographic: {f:?}");
}

#[test]
fn non_convex_area_on_a_dem_without_crs() {
    // landlab's West Bijou gully: 3 m ESRI ASCII grid, no CRS; an L of cells.
    let t = common::gully_l();
    let p = PlanParams {
        distance_m: 5.0,
        ..PlanParams::default()
    };
    let plan = plan::run(&t, &p).unwrap();
    let f = check_front(&plan, &t, 0.05);
    eprintln!("gully: {f:?}");
}

#[test]
fn fixture_dem_without_crs() {
    // tests/fixtures/dem: the Big Tujunga sample as an ESRI ASCII grid (30 m,
    // a nodata node in its north-west, kept out of the area), copied without
    // its .prj so that the DEM has no CRS.
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dem/bt_aaigrid.asc");
    let dir = tempfile::tempdir().unwrap();
    let asc = dir.path().join("bt.asc");
    std::fs::copy(&src, &asc).unwrap();
    let dem = terracover::dem::load(&asc).unwrap();
    let b = dem.bounds();
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    let area = poly(&[
        [b[0] + 0.6 * w, b[1] + 0.1 * h],
        [b[0] + 0.9 * w, b[1] + 0.1 * h],
        [b[0] + 0.9 * w, b[1] + 0.5 * h],
        [b[0] + 0.6 * w, b[1] + 0.5 * h],
    ]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    assert!(plan.waypoints.iter().all(|w| w.lat.is_none()));
    let f = check_front(&plan, &t, 0.15);
    eprintln!("fixture: {f:?}");
}

proptest! {
    // The analysis at fine cells is costly: few cases.
    // A fixed sample in CI (reproducible); the regressions file keeps what
    // random runs found.
    #![proptest_config(proptest_config(6))]

    #[test]
    fn front_invariants_on_slopes_ridges_and_bowls(
        kind in 0usize..3,
        a in 5.0f64..30.0, k in 40.0f64..120.0, tilt in -0.4f64..0.4,
        bearing in 0.0f64..180.0, h in 0.3f64..0.75,
    ) {
        let f = move |x: f64, y: f64| -> f64 {
            let (u, v) = (x - 150.0, y - 150.0);
            300.0 + tilt * x + match kind {
                0 => a * (x / k).sin() * (y / k).cos(),          // slopes
                1 => a * (-(u * 0.6 + v * 0.8).powi(2) / (k * k)).exp(), // a ridge
                _ => a * (u * u + v * v) / (k * k * 4.0),         // a bowl
            }
        };
        let dem = synthetic_dem(31, 31, 10.0, f);
        let area = poly(&[[110.0, 110.0], [190.0, 115.0], [185.0, 190.0], [115.0, 185.0]]);
        let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
        let mut p = PlanParams::default();
        p.overlap.front = h;
        p.direction = plan::Direction::Bearing(bearing);
        let plan = plan::run(&t, &p).unwrap();
        check_all(&plan, &t);
        check_front(&plan, &t, 0.15);
    }
}
