//! Reusable invariant checkers for plans, shared by the integration tests.
#![allow(dead_code)]

use glam::DVec3;
use terracover::dem::Dem;
use terracover::geo::Polygon;
use terracover::plan::gimbal::angle_deg;
use terracover::plan::pinhole as projection;
use terracover::plan::{Plan, Terrain};

/// The shared real-DEM folder (../shared/data/dem) joined with `name`.
pub fn shared_data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/dem")
        .join(name)
}

/// The non-convex real-DEM case of several tests: landlab's West Bijou gully
/// (a 3 m ESRI ASCII grid with no CRS, nodata around the gully) under an
/// L-shaped area, which decomposes into at least two convex cells.
pub fn gully_l() -> Terrain {
    let dem = terracover::dem::load(&shared_data("landlab_west_bijou_gully.asc"))
        .expect("the gully DEM in ../shared/data");
    let l = Polygon::new(vec![
        [559757.0, 4380345.0],
        [559781.0, 4380345.0],
        [559781.0, 4380370.0],
        [559769.0, 4380370.0],
        [559769.0, 4380410.0],
        [559757.0, 4380410.0],
    ])
    .expect("a valid L");
    let t = Terrain::build(&dem, l, terracover::surface::SurfaceOptions::default())
        .expect("the gully terrain");
    assert!(t.cells.len() >= 2, "an L needs at least two convex cells");
    t
}

/// A synthetic DEM in a local frame: `f(x, y)` sampled on a `cols × rows` grid
/// of `cell` metres with its south-west node at the origin.
pub fn synthetic_dem(cols: usize, rows: usize, cell: f64, f: impl Fn(f64, f64) -> f64) -> Dem {
    Dem::from_fn(cols, rows, cell, f).expect("a valid synthetic DEM")
}

pub fn poly(p: &[[f64; 2]]) -> Polygon {
    Polygon::new(p.to_vec()).unwrap()
}

/// Every air point is d from its centre.
pub fn check_distance(plan: &Plan, tol: f64) {
    let d = plan.params.distance_m;
    for w in &plan.waypoints {
        let got = DVec3::from(w.air).distance(w.footprint.into());
        assert!(
            (got - d).abs() <= tol,
            "waypoint {}: |air − C| = {got}, want {d}",
            w.index
        );
    }
}

/// The optical axis equals minus the normal, within `tol_deg`.
pub fn check_axis(plan: &Plan, tol_deg: f64) {
    for w in &plan.waypoints {
        let minus_n = -DVec3::from(w.normal);
        let a = angle_deg(w.optical_axis.into(), minus_n);
        assert!(a <= tol_deg, "waypoint {}: axis off −n by {a}°", w.index);
        let rebuilt = terracover::plan::gimbal::camera_frame(
            w.heading_deg,
            w.gimbal_pitch_deg,
            w.gimbal_roll_deg,
        )
        .axis;
        assert!(
            angle_deg(rebuilt, minus_n) <= tol_deg,
            "waypoint {}: angles do not rebuild the axis",
            w.index
        );
    }
}

/// Footprint centres lie on the surface; normals are the surface's.
pub fn check_on_surface(plan: &Plan, terrain: &Terrain, tol: f64) {
    for w in &plan.waypoints {
        let sp = terrain
            .surface
            .at_xy(w.footprint[0], w.footprint[1])
            .expect("centre inside the surface");
        assert!(
            (sp.p[2] - w.footprint[2]).abs() <= tol,
            "waypoint {}: z {} vs surface {}",
            w.index,
            w.footprint[2],
            sp.p[2]
        );
        assert!(
            angle_deg(sp.normal(), w.normal.into()) < 1e-6,
            "waypoint {}: normal differs",
            w.index
        );
    }
}

/// Consecutive lines of a cell are flown in opposite directions, the course is
/// constant within a line, and the heading is the course or its reverse.
pub fn check_alternation(plan: &Plan) {
    let mut prev: Option<(usize, usize, f64)> = None; // (cell, line, course)
    for w in &plan.waypoints {
        let turn = (w.heading_deg - w.course_deg).rem_euclid(360.0);
        assert!(
            turn.abs() < 1e-9 || (turn - 180.0).abs() < 1e-9,
            "waypoint {}: heading {} vs course {}",
            w.index,
            w.heading_deg,
            w.course_deg
        );
        if let Some((c, l, h)) = prev {
            if l == w.line {
                assert_eq!(h, w.course_deg, "course changes within line {l}");
            } else if c == w.cell {
                let diff = (w.course_deg - h).rem_euclid(360.0);
                assert!(
                    (diff - 180.0).abs() < 1e-6,
                    "lines {l} and {} not opposite: {h} then {}",
                    w.line,
                    w.course_deg
                );
            }
        }
        prev = Some((w.cell, w.line, w.course_deg));
    }
}

/// Every gimbal angle is within the plan's gimbal range.
pub fn check_gimbal_range(plan: &Plan) {
    let r = &plan.params.gimbal;
    for w in &plan.waypoints {
        let p = w.gimbal_pitch_deg;
        assert!(
            p >= r.pitch_min_deg - 1e-9 && p <= r.pitch_max_deg + 1e-9,
            "waypoint {}: pitch {p}",
            w.index
        );
        assert!(
            w.gimbal_roll_deg.abs() <= r.roll_max_deg + 1e-9,
            "waypoint {}: roll {}",
            w.index,
            w.gimbal_roll_deg
        );
    }
}

/// Samples the area on a grid of `step` metres and returns the fraction of
/// sample points (lifted to the surface) that at least one photo sees.
pub fn coverage_fraction(plan: &Plan, terrain: &Terrain, step: f64) -> (f64, Vec<[f64; 2]>) {
    let b = terrain.area.bbox();
    let cam = &plan.params.camera;
    let (mut seen, mut total) = (0usize, 0usize);
    let mut missed = Vec::new();
    let mut y = b[1] + step / 2.0;
    while y < b[3] {
        let mut x = b[0] + step / 2.0;
        while x < b[2] {
            if terrain.area.contains([x, y]) {
                let z = terrain.surface.height_at(x, y).expect("inside surface");
                total += 1;
                let p = DVec3::new(x, y, z);
                if plan.waypoints.iter().any(|w| projection::sees(cam, w, p)) {
                    seen += 1;
                } else {
                    missed.push([x, y]);
                }
            }
            x += step;
        }
        y += step;
    }
    (seen as f64 / total.max(1) as f64, missed)
}

/// All of the above with tight tolerances.
pub fn check_all(plan: &Plan, terrain: &Terrain) {
    check_distance(plan, 1e-9);
    check_axis(plan, 0.01);
    check_on_surface(plan, terrain, 1e-6);
    check_alternation(plan);
    for (k, w) in plan.waypoints.iter().enumerate() {
        assert_eq!(w.index, k);
        assert!(w.air[2] > w.footprint[2], "air point below its centre");
    }
}

/// The property tests' configuration: a fixed sample (`cases` cases from a
/// fixed seed) so that CI is reproducible, unless `PROPTEST_CASES` or
/// `PROPTEST_RNG_SEED` (a u64) is set, as for a random exploration:
/// `PROPTEST_RNG_SEED=$RANDOM PROPTEST_CASES=200 cargo test --test plan_views`.
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    use proptest::test_runner::{Config, RngSeed};
    // Config::default() has read the environment already.
    let mut c = Config::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = cases;
    }
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = RngSeed::Fixed(20261216);
    }
    c
}

/// Polls the viewer state `s` until nothing is loading, fitting or planning
/// (60 s at most).
pub fn settle(s: &mut terracover::app::ViewerState) {
    use std::time::{Duration, Instant};
    let t0 = Instant::now();
    while (s.loading().is_some() || s.fitting().is_some() || s.busy())
        && t0.elapsed() < Duration::from_secs(60)
    {
        s.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        s.loading().is_none() && s.fitting().is_none(),
        "still loading after 60 s"
    );
}
