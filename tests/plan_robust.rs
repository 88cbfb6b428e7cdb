//! No panic on any input: random DEMs (with nodata and NaN), random polygons
//! (self-intersecting, degenerate, outside), random parameters. Every call
//! returns Ok or a clear error.

mod common;

use common::synthetic_dem;
use proptest::prelude::*;
use terracover::geo::Polygon;
use terracover::plan::{self, Plan, PlanParams, Terrain};
use terracover::surface::{SurfaceMode, SurfaceOptions};

thread_local! {
    // Per thread: proptest runs a property's cases on the calling thread, so
    // the check below counts its own cases, not the parallel run's.
    static PLANNED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    #[test]
    fn pipeline_never_panics(
        cols in 2usize..40, rows in 2usize..40, cell in 0.5f64..20.0,
        amp in 0.0f64..300.0, holes in prop::collection::vec((0usize..900, any::<bool>()), 0..3),
        pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), 0..9), outside in prop::option::weighted(0.15, (0usize..9, -1.0f64..2.0)),
        d in prop_oneof![4 => 10.0f64..80.0, 1 => prop::num::f64::ANY], h in -0.5f64..1.5, v in -0.5f64..1.5, deg in 1usize..6,
        interpolate in any::<bool>(), star in any::<bool>(),
    ) {
        let mut dem = synthetic_dem(cols, rows, cell, |x, y| amp * ((x * 0.01).sin() + (y * 0.013).cos()));
        for (k, nan) in holes {
            let n = dem.z.len();
            dem.z[k % n] = if nan { f64::NAN } else { 1e6 };
        }
        // Vertices as fractions of the DEM's extent, some of them outside it.
        let (ex, ey) = ((cols - 1) as f64 * cell, (rows - 1) as f64 * cell);
        let mut pts: Vec<[f64; 2]> = pts.into_iter().map(|(x, y)| [x * ex, y * ey]).collect();
        if let (Some((k, f)), false) = (outside, pts.is_empty()) {
            let k = k % pts.len();
            pts[k][0] = f * ex;
        }
        if star && !pts.is_empty() {
            // Sorted by angle about their mean the points make a simple (star-shaped)
            // polygon, so these cases reach the planner rather than validation.
            let n = pts.len() as f64;
            let (mx, my) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
            pts.sort_by(|a, b| (a[1] - my).atan2(a[0] - mx).total_cmp(&(b[1] - my).atan2(b[0] - mx)));
        }
        let Ok(area) = Polygon::new(pts) else { return Ok(()) };
        let opts = SurfaceOptions {
            degree: [deg, deg],
            mode: if interpolate { SurfaceMode::Interpolate } else { SurfaceMode::ControlNet },
        };
        let Ok(t) = Terrain::build(&dem, area, opts) else { return Ok(()) };
        let p = PlanParams {
            distance_m: if d.is_finite() { d.abs().clamp(0.0, 500.0) } else { d },
            overlap: terracover::plan::Overlap { front: h, side: v },
            ..PlanParams::default()
        };
        PLANNED.with(|n| n.set(n.get() + 1));
        if let Ok(plan) = plan::run(&t, &p) {
            prop_assert!(!plan.waypoints.is_empty());
            prop_assert!(plan.waypoints.iter().all(|w| w.air.iter().all(|c| c.is_finite())));
        }
    }
}

#[test]
fn robustness_cases_reach_the_planner() {
    // Run the property above again through its function and check that a fair
    // share of the random cases got past validation (else it tests little).
    // About a third do (26–40 % seen): of 2 × 96 cases, 35 is 4.5 standard
    // deviations below the mean of about 64.
    PLANNED.with(|n| n.set(0));
    pipeline_never_panics();
    pipeline_never_panics();
    let n = PLANNED.with(|n| n.get());
    assert!(n >= 35, "only {n} of 192 random cases reached plan::run");
}

#[test]
fn plan_json_round_trips() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    let text = serde_json::to_string(&plan).unwrap();
    let back = Plan::from_json(&text, "mem").unwrap();
    // Exact: floats are written shortest-round-trip and parsed back exactly.
    assert!(back == plan, "the plan changed through JSON");
    assert_eq!(back.params(), PlanParams::default());
    let wrong = text.replacen("terracover-plan", "something-else", 1);
    let e = Plan::from_json(&wrong, "x.json").unwrap_err().to_string();
    assert!(e.contains("x.json") && e.contains("terracover-plan"), "{e}");
}
