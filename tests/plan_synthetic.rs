//! The planner on synthetic terrain whose answers are known.

mod common;

use common::*;
use proptest::prelude::*;
use terracover::plan::{self, lines, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

fn params() -> PlanParams {
    PlanParams::default()
}

#[test]
fn flat_rectangle_matches_hand_counts() {
    let dem = synthetic_dem(40, 40, 10.0, |_, _| 100.0);
    let area = poly(&[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    // One view per point: the layout these hand counts are for (N = 2 puts
    // the outer lines on the edges, see tests/plan_views.rs).
    let p = PlanParams {
        min_views: 1,
        ..params()
    };
    let plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    let (w, l) = (p.footprint_width(), p.footprint_length());
    // 100 m wide across the lines (they run along the 200 m side).
    let b = 0.5 * w * (1.0 - p.spacing.edge_margin());
    let n_lines =
        lines::covering_count(100.0, b, w * 0.5).max(lines::paper_line_count(100.0, w, 0.5));
    assert_eq!(plan.stats.lines, n_lines);
    assert!((plan.cells[0].width_m - 100.0).abs() < 1e-9);
    assert!((plan.cells[0].line_bearing_deg - 90.0).abs() < 1e-9);
    // On flat ground arc length = planar length = 200 m per line.
    let edge = 0.5 * l * (1.0 - p.spacing.edge_margin());
    let per_line =
        terracover::plan::footprints::centre_positions(200.0, l, p.overlap.front, edge).len();
    assert_eq!(plan.stats.waypoints, n_lines * per_line);
    for w in &plan.waypoints {
        assert!((w.air[2] - 115.0).abs() < 1e-9);
        assert!((w.gimbal_pitch_deg + 90.0).abs() < 1e-9 && w.gimbal_roll_deg.abs() < 1e-9);
        assert!((w.agl_m - 15.0).abs() < 1e-9);
    }
    let (f, missed) = coverage_fraction(&plan, &t, 2.0);
    assert_eq!(
        f,
        1.0,
        "uncovered samples: {:?}",
        &missed[..missed.len().min(5)]
    );
}

#[test]
fn slope_keeps_arc_spacing_and_tilts_the_camera() {
    // z = 0.6 x: a 31° slope along x; lines run along x (the long side).
    let dem = synthetic_dem(50, 30, 10.0, |x, _| 500.0 + 0.6 * x);
    let area = poly(&[[60.0, 60.0], [400.0, 60.0], [400.0, 200.0], [60.0, 200.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = params();
    let plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    let step = p.footprint_length() * (1.0 - p.overlap.front);
    for pair in plan.waypoints.windows(2).filter(|w| w[0].line == w[1].line) {
        let d3 = glam::DVec3::from(pair[1].footprint).distance(pair[0].footprint.into());
        // Chord ≤ arc spacing; on a plane they are equal.
        assert!(d3 <= step + 1e-6, "spacing {d3} > {step}");
    }
    let w = &plan.waypoints[0];
    let slope_deg = 0.6f64.atan().to_degrees();
    // Flying along ±x on a slope along x: pitch off nadir by the slope, no roll.
    assert!(
        ((w.gimbal_pitch_deg + 90.0).abs() - slope_deg).abs() < 1e-6,
        "pitch {}",
        w.gimbal_pitch_deg
    );
    assert!(w.gimbal_roll_deg.abs() < 1e-6, "roll {}", w.gimbal_roll_deg);
    let (f, _) = coverage_fraction(&plan, &t, 3.0);
    assert_eq!(f, 1.0);
}

#[test]
fn triangle_corners_are_covered() {
    let dem = synthetic_dem(40, 40, 10.0, |x, y| {
        200.0 + 20.0 * (x / 60.0).sin() * (y / 80.0).cos()
    });
    let area = poly(&[[50.0, 50.0], [330.0, 80.0], [120.0, 300.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &params()).unwrap();
    check_all(&plan, &t);
    let (f, missed) = coverage_fraction(&plan, &t, 2.0);
    assert_eq!(f, 1.0, "missed {:?}", &missed[..missed.len().min(5)]);
}

#[test]
fn bad_parameters_name_their_parameter() {
    // The core names the parameter; the CLI maps it to its flag (tests/cli.rs).
    let mut p = params();
    p.overlap.front = 1.0;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .starts_with("overlap.front: "));
    let mut p = params();
    p.overlap.side = f64::NAN;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .starts_with("overlap.side: "));
    let mut p = params();
    p.distance_m = 0.0;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .starts_with("distance_m: "));
}

#[test]
fn area_outside_dem_is_refused() {
    let dem = synthetic_dem(20, 20, 10.0, |_, _| 0.0);
    let area = poly(&[[500.0, 500.0], [600.0, 500.0], [600.0, 600.0]]);
    let e = Terrain::build(&dem, area, SurfaceOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not inside the DEM"), "{e}");
    let area = poly(&[[50.0, 50.0], [250.0, 50.0], [150.0, 150.0]]);
    let e = Terrain::build(&dem, area, SurfaceOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside the DEM"), "{e}");
}

#[test]
fn nodata_under_the_area_names_cells_and_outside_is_allowed() {
    let mut dem = synthetic_dem(30, 30, 10.0, |x, _| x);
    // A hole far from the area is filled; one inside is refused.
    dem.z[0] = f64::NAN;
    let area = poly(&[
        [100.0, 100.0],
        [200.0, 100.0],
        [200.0, 200.0],
        [100.0, 200.0],
    ]);
    assert!(Terrain::build(&dem, area.clone(), SurfaceOptions::default()).is_ok());
    dem.z[15 * 30 + 15] = f64::NAN;
    let e = Terrain::build(&dem, area, SurfaceOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("(15, 15)") && e.contains("nodata"), "{e}");
}

/// A random convex polygon: points on a jittered circle, in angle order.
fn convex_polygon() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (
        3usize..9,
        prop::collection::vec((0.0f64..1.0, 0.6f64..1.0), 9),
        40.0f64..140.0,
        0.3f64..1.0,
    )
        .prop_map(|(n, jit, r, squash)| {
            let mut angles: Vec<f64> = (0..n)
                .map(|i| (i as f64 + 0.8 * jit[i].0) / n as f64 * std::f64::consts::TAU)
                .collect();
            angles.sort_by(f64::total_cmp);
            let pts: Vec<[f64; 2]> = angles
                .iter()
                .map(|a| [200.0 + r * a.cos(), 200.0 + r * squash * a.sin()])
                .collect();
            convex_hull(pts)
        })
}

fn convex_hull(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 1e-9 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn invariants_hold_on_random_terrain_and_polygons(
        pts in convex_polygon(),
        a in 0.0f64..25.0, kx in 60.0f64..150.0, ky in 60.0f64..150.0, tilt in -0.4f64..0.4,
        d in 8.0f64..30.0, h in 0.2f64..0.8, v in 0.2f64..0.8,
    ) {
        prop_assume!(pts.len() >= 3);
        let dem = synthetic_dem(45, 45, 10.0, |x, y| 300.0 + tilt * x + a * (x / kx).sin() * (y / ky).cos());
        let Ok(area) = terracover::geo::Polygon::new(pts) else { return Ok(()) };
        prop_assume!(area.area() > 500.0);
        let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
        let mut p = params();
        p.distance_m = d;
        p.overlap.front = h;
        p.overlap.side = v;
        let plan = plan::run(&t, &p).unwrap();
        check_all(&plan, &t);
        // The chosen width equals the minimum over a brute-force sweep of directions.
        let best = (0..3600).map(|k| {
            let th = (k as f64 / 10.0).to_radians();
            terracover::plan::direction::width_across(&t.area, [th.cos(), th.sin()])
        }).fold(f64::INFINITY, f64::min);
        // The sweep's 0.1° step can overshoot the true minimum by at most the
        // diameter times half a step (the width is Lipschitz in the angle).
        let b = t.area.bbox();
        let slack = (b[2] - b[0]).hypot(b[3] - b[1]) * 0.05f64.to_radians();
        prop_assert!(plan.cells[0].width_m <= best + 1e-9 && plan.cells[0].width_m >= best - slack, "width {} brute {} cells {}", plan.cells[0].width_m, best, plan.cells.len());
        let (f, missed) = coverage_fraction(&plan, &t, 4.0);
        prop_assert!(f == 1.0, "missed {:?}", &missed[..missed.len().min(5)]);
    }
}

#[test]
fn cross_slope_needs_terrain_corrected_spacing() {
    // A 35° slope across lines that run along x: the footprint's plan width
    // shrinks to w·cos 35°, so the paper's flat spacing misses the outer edges
    // while the corrected spacing covers everything.
    let dem = synthetic_dem(40, 40, 10.0, |_, y| 800.0 + 0.7 * y);
    let area = poly(&[[50.0, 100.0], [330.0, 100.0], [330.0, 180.0], [50.0, 180.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut p = params();
    p.spacing = terracover::plan::Spacing::Paper;
    let paper = plan::run(&t, &p).unwrap();
    let (f_paper, _) = coverage_fraction(&paper, &t, 2.0);
    let corrected = plan::run(&t, &params()).unwrap();
    let (f_corr, _) = coverage_fraction(&corrected, &t, 2.0);
    assert!(
        f_paper < 1.0,
        "paper spacing unexpectedly covered all: {f_paper}"
    );
    assert_eq!(f_corr, 1.0);
    let kappa = corrected.cells[0].cross_slope_factor;
    assert!(
        (kappa - 1.0 / (1.0f64 + 0.49).sqrt()).abs() < 1e-6,
        "κ = {kappa}"
    );
    assert!(corrected.stats.lines > paper.stats.lines);
}
