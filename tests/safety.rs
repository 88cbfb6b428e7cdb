//! Issue 10, items 6–9 on real DEMs: clearance and the AGL limit against the
//! DEM itself, the surface's deviation and d as achieved to the DEM, a deep
//! valley between the last photo and home (safe by default, refused with
//! advice without insertion, flown terrain-following by the exported mission,
//! also after a `--plan` reload), and the reconstruction estimate.

use std::path::{Path, PathBuf};
use std::process::Command;

use terracover::analysis::clearance::{self, SegmentKind};
use terracover::analysis::{self, AnalysisOptions};
use terracover::geo::{area_file, Polygon};
use terracover::plan::{self, terrain::planning_crs, Plan, PlanParams, Terrain};
use terracover::surface::{SurfaceMode, SurfaceOptions};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");
const BT: &str = "srtm_bigtujunga30m_utm11.tif";

fn shared(name: &str) -> PathBuf {
    Path::new(SHARED).join(name)
}

/// A 360 m square on Big Tujunga (UTM 11N) with ≥ 127 m of relief along each
/// edge and diagonal: the level return leg from the last photo to home (under
/// the first) crosses a valley 146 m below it at d = 30 m.
const VALLEY: [[f64; 2]; 4] = [
    [385403.0, 3794777.0],
    [385763.0, 3794777.0],
    [385763.0, 3795137.0],
    [385403.0, 3795137.0],
];

fn valley() -> (Terrain, Plan) {
    let dem = terracover::dem::load(&shared(BT)).unwrap();
    let t = Terrain::build(
        &dem,
        Polygon::new(VALLEY.to_vec()).unwrap(),
        SurfaceOptions::default(),
    )
    .unwrap();
    let params = PlanParams {
        distance_m: 30.0,
        ..PlanParams::default()
    };
    let p = plan::run(&t, &params).unwrap();
    (t, p)
}

fn bundled(mode: SurfaceMode) -> (Terrain, Plan) {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let opts = SurfaceOptions {
        mode,
        ..SurfaceOptions::default()
    };
    let t = Terrain::build(&dem, area, opts).unwrap();
    let p = plan::run(&t, &PlanParams::default()).unwrap();
    (t, p)
}

/// The path as flown: home, photos and vias in flight order, back home.
fn flown(plan: &Plan, home: [f64; 3], top: f64, back: f64) -> Vec<[f64; 3]> {
    let mut pts = vec![[home[0], home[1], top]];
    pts.extend(
        plan.via
            .iter()
            .filter(|v| v.after_index.is_none())
            .map(|v| v.position),
    );
    for (k, w) in plan.waypoints.iter().enumerate() {
        pts.push(w.air);
        pts.extend(
            plan.via
                .iter()
                .filter(|v| v.after_index == Some(k))
                .map(|v| v.position),
        );
    }
    pts.push([home[0], home[1], back]);
    pts
}

/// (min clearance, max AGL) of a polyline against the DEM's own bilinear
/// heights, sampled every `step` metres: an independent measure.
fn against_dem(t: &Terrain, pts: &[[f64; 3]], step: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let p = [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i]));
            if let Some(z) = t.dem_height_at(p[0], p[1]) {
                lo = lo.min(p[2] - z);
                hi = hi.max(p[2] - z);
            }
        }
    }
    (lo, hi)
}

#[test]
fn clearance_and_agl_are_measured_against_the_dem_not_only_the_surface() {
    let (t, mut p) = bundled(SurfaceMode::ControlNet);
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    let r = &a.report;
    let c = &r.clearance;
    // Air points are d = 15 m above the surface; the DEM rises above the
    // smoothed surface, so the true clearance is less than 15 m.
    let air_over_dem = p
        .waypoints
        .iter()
        .map(|w| w.air[2] - t.dem_height_at(w.air[0], w.air[1]).unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(
        air_over_dem < 14.9,
        "air points over the DEM {air_over_dem}"
    );
    assert!(
        r.min_clearance_m <= air_over_dem + 1e-9,
        "reported {} but an air point is {air_over_dem} m above the DEM",
        r.min_clearance_m
    );
    // Independently: no sample of the flown path is lower over the DEM (or
    // higher) than the report says, at the report's own sample step.
    let pts = flown(&p, c.home, c.takeoff_altitude_m, c.return_altitude_m);
    let (lo, hi) = against_dem(&t, &pts, c.sample_step_m);
    assert!(
        lo >= r.min_clearance_m - 1e-6,
        "DEM clearance {lo} < reported {}",
        r.min_clearance_m
    );
    assert!(
        hi <= r.max_agl_m + 1e-6,
        "DEM AGL {hi} > reported {}",
        r.max_agl_m
    );
    assert!(r.safe() && lo >= c.min_clearance_limit_m && hi <= c.max_agl_limit_m);
}

#[test]
fn surface_deviation_and_distance_to_the_dem_are_reported_and_warned() {
    let (t, mut p) = bundled(SurfaceMode::ControlNet);
    let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
        .unwrap()
        .report;
    let dv = r.surface_vs_dem;
    // The control-net surface lies below the DEM in places and above it in
    // others (issue 10: −0.79 … +2.4 m at the aimed points).
    assert!(dv.min_m < -0.5 && dv.max_m > 2.0, "{dv:?}");
    assert!(dv.median_abs_m > 0.0 && dv.median_abs_m < dv.max_abs_m);
    assert_eq!(dv.cells, r.cells);
    // d to the DEM along the axis: recomputed here by marching each axis.
    let dd = r.distance_to_dem_m;
    assert_eq!(dd.missed, 0);
    let mut ds: Vec<f64> = p
        .waypoints
        .iter()
        .map(|w| {
            let mut s = 0.0;
            while s < 60.0 {
                let q = [0, 1, 2].map(|i| w.air[i] + s * w.optical_axis[i]);
                if q[2] <= t.dem_height_at(q[0], q[1]).unwrap() {
                    return s;
                }
                s += 0.01;
            }
            f64::NAN
        })
        .collect();
    ds.sort_by(f64::total_cmp);
    assert!((ds[0] - dd.min).abs() < 0.02, "{} vs {}", ds[0], dd.min);
    assert!((ds[ds.len() - 1] - dd.max).abs() < 0.02);
    assert!(dd.min < 15.0 && dd.max > 15.0, "{dd:?}");
    // Over 10 % of d: the warning names the mode.
    assert!(dv.max_abs_m > 0.1 * 15.0);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("--surface-mode interpolate")),
        "{:?}",
        r.warnings
    );
    assert!(r.summary().contains("d to the DEM along the axis"));
}

#[test]
fn deep_valley_return_leg_follows_the_terrain_by_default() {
    let (t, mut p) = valley();
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    let r = &a.report;
    assert!(r.safe(), "{}", r.summary());
    let c = &r.clearance;
    let ret: Vec<_> = c
        .inserted
        .iter()
        .filter(|v| v.after_index == Some(p.waypoints.len() - 1))
        .collect();
    assert!(ret.len() >= 3, "return vias {}", ret.len());
    // The level return leg would be far over the AGL limit ...
    let g = |x: f64, y: f64| t.ground_range(x, y);
    let last = p.waypoints.last().unwrap().air;
    let level = clearance::sample(
        &g,
        [last[0], last[1], c.return_altitude_m],
        [c.home[0], c.home[1], c.return_altitude_m],
        c.sample_step_m,
    );
    assert!(level.max_agl > 140.0, "level leg {}", level.max_agl);
    // ... the path flown through the vias keeps both limits over the DEM.
    let back = ret.last().unwrap().position[2];
    let pts = flown(&p, c.home, c.takeoff_altitude_m, back);
    let (lo, hi) = against_dem(&t, &pts, c.sample_step_m);
    assert!(lo >= 5.0 && hi <= 120.0, "over the DEM {lo}–{hi} m");
    assert!(c
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Return)
        .all(|s| s.ok));
}

#[test]
fn deep_valley_without_insertion_is_refused_with_the_fix() {
    let (t, mut p) = valley();
    let mut o = AnalysisOptions::default();
    o.clearance.insert = false;
    let r = analysis::analyze(&t, &mut p, &o).unwrap().report;
    assert!(!r.safe());
    let c = &r.clearance;
    assert!(c
        .too_high
        .iter()
        .any(|&i| c.segments[i].kind == SegmentKind::Return));
    let advice = c.advice().join("\n");
    assert!(advice.contains("without --no-insert-waypoints"), "{advice}");
    assert!(!advice.contains("split the area"), "{advice}");
}

#[test]
fn reconstruction_estimate_is_the_three_view_share_and_the_suggestion_raises_it() {
    let (t, mut p) = bundled(SurfaceMode::ControlNet);
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    let r = a.report;
    assert_eq!(r.reconstruction_estimate, r.seen_by_at_least["3"]);
    // Views per point, recomputed from the grid.
    let counts: Vec<f64> = (0..a.grid.geom.len())
        .filter(|&k| a.grid.inside[k])
        .map(|k| a.grid.count[k] as f64)
        .collect();
    let mean = counts.iter().sum::<f64>() / counts.len() as f64;
    assert!((r.views_per_point.mean - mean).abs() < 1e-9);
    assert_eq!(
        r.views_per_point.min as f64,
        counts.iter().copied().fold(f64::INFINITY, f64::min)
    );
    assert!(r.reconstruction_estimate < 0.9);
    let s = r.suggested_overlaps.expect("a suggestion under 90 %");
    assert!(r.warnings.iter().any(|w| w.contains(&format!(
        "--front-overlap {:.2} --side-overlap {:.2}",
        s.front, s.side
    ))));
    // The plan with the suggested overlaps reaches the 90 % it was made for.
    let params = PlanParams {
        overlap: plan::Overlap {
            front: s.front,
            side: s.side,
        },
        ..PlanParams::default()
    };
    let mut p2 = plan::run(&t, &params).unwrap();
    let r2 = analysis::analyze(&t, &mut p2, &AnalysisOptions::default())
        .unwrap()
        .report;
    assert!(
        r2.reconstruction_estimate >= 0.9,
        "{} at {}/{}",
        r2.reconstruction_estimate,
        s.front,
        s.side
    );
    assert!(r2.suggested_overlaps.is_none());
    assert!(!r2.warnings.iter().any(|w| w.contains("reconstruction")));
}

#[test]
fn geographic_dem_is_checked_against_its_reprojected_grid() {
    // The pysheds DEM is in degrees: Terrain keeps it reprojected to UTM, and
    // the clearance is measured on that grid.
    let dem = terracover::dem::load(&shared("pysheds_dem.tif")).unwrap();
    let crs = planning_crs(&dem);
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("area.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[-97.335,32.668],[-97.331,32.668],[-97.330,32.671],[-97.334,32.6715],[-97.335,32.668]]]}"#,
    )
    .unwrap();
    let area = area_file::read_area(&gj, &crs).unwrap();
    check_real(&dem, area, 15.0, AnalysisOptions::default());
}

#[test]
fn dem_without_crs_and_non_convex_area_are_checked_against_the_dem() {
    // landlab's gully: 3 m grid, no CRS; an L of two convex cells.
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
    let mut o = AnalysisOptions::default();
    o.clearance.min_m = 2.0;
    check_real(&dem, l, 5.0, o);
}

fn check_real(dem: &terracover::dem::Dem, area: Polygon, d: f64, o: AnalysisOptions) {
    let t = Terrain::build(dem, area, SurfaceOptions::default()).unwrap();
    let params = PlanParams {
        distance_m: d,
        ..PlanParams::default()
    };
    let mut p = plan::run(&t, &params).unwrap();
    let r = analysis::analyze(&t, &mut p, &o).unwrap().report;
    let c = &r.clearance;
    let pts = flown(&p, c.home, c.takeoff_altitude_m, c.return_altitude_m);
    let (lo, hi) = against_dem(&t, &pts, c.sample_step_m);
    assert!(
        lo >= r.min_clearance_m - 1e-6 && hi <= r.max_agl_m + 1e-6,
        "over the DEM {lo}–{hi}, reported {}–{}",
        r.min_clearance_m,
        r.max_agl_m
    );
    assert!(r.safe(), "{}", r.summary());
    assert!(r.surface_vs_dem.cells > 0 && r.distance_to_dem_m.missed == 0);
    assert!(r.distance_to_dem_m.min <= d + r.surface_vs_dem.max_abs_m + 1e-6);
}

// ---- the binary: plan, export --plan with the DEM reloaded or gone ----

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terracover"))
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("run terracover");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn valley_csv(dir: &Path) -> PathBuf {
    let p = dir.join("valley.csv");
    let mut s = String::from("easting;northing\n");
    for v in VALLEY {
        s.push_str(&format!("{};{}\n", v[0], v[1]));
    }
    std::fs::write(&p, s).unwrap();
    p
}

#[test]
fn cli_plan_is_safe_by_default_and_refuses_without_insertion() {
    let dir = tempfile::tempdir().unwrap();
    let area = valley_csv(dir.path());
    let dem = shared(BT);
    let base = [
        "plan",
        "--dem",
        dem.to_str().unwrap(),
        "--area",
        area.to_str().unwrap(),
        "--distance",
        "30",
    ];
    let (code, out, err) = run(&base);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("via point(s) inserted") && out.contains(", OK"),
        "{out}"
    );
    // The old flag is still accepted (a no-op).
    let mut old = base.to_vec();
    old.push("--insert-waypoints");
    assert_eq!(run(&old).0, 0);
    let mut no = base.to_vec();
    no.push("--no-insert-waypoints");
    let (code, _, err) = run(&no);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("return segment") && err.contains("above ground > 120.0 m"),
        "{err}"
    );
    assert!(err.contains("rerun without --no-insert-waypoints"), "{err}");
    assert!(!err.contains("split the area"), "{err}");
}

/// (lat, lon, alt) of the positional items of a QGC WPL file.
fn wpl_positions(path: &Path) -> Vec<(u16, f64, f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            let frame: u8 = f[2].parse().ok()?;
            (frame != 2).then(|| {
                (
                    f[3].parse().unwrap(),
                    f[8].parse().unwrap(),
                    f[9].parse().unwrap(),
                    f[10].parse().unwrap(),
                )
            })
        })
        .collect()
}

#[test]
fn cli_export_plan_reloads_the_dem_follows_the_valley_and_warns_when_it_is_gone() {
    let dir = tempfile::tempdir().unwrap();
    let area = valley_csv(dir.path());
    let dem = shared(BT);
    let plan_json = dir.path().join("plan.json");
    let (code, out, err) = run(&[
        "plan",
        "--dem",
        dem.to_str().unwrap(),
        "--area",
        area.to_str().unwrap(),
        "--distance",
        "30",
        "-o",
        plan_json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let wpl = dir.path().join("m.waypoints");
    let args = |plan: &Path, out: &Path| {
        vec![
            "export".to_string(),
            "--plan".into(),
            plan.display().to_string(),
            "--format".into(),
            "waypoints".into(),
            "--max-items".into(),
            "5000".into(),
            "-o".into(),
            out.display().to_string(),
        ]
    };
    let (code, out, err) = run(&args(&plan_json, &wpl)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert_eq!(code, 0, "{out}{err}");
    assert!(!out.contains("NOT checked"), "{out}");
    assert!(
        out.contains("the return leg") && out.contains("follows the terrain"),
        "{out}"
    );
    // The mission's return, from the last photo to home, over the DEM.
    let text = std::fs::read_to_string(&plan_json).unwrap();
    let p = Plan::from_json(&text, "plan.json").unwrap();
    let dem_t = {
        let d = terracover::dem::load(&dem).unwrap();
        Terrain::build(
            &d,
            Polygon::new(p.area.clone()).unwrap(),
            SurfaceOptions::default(),
        )
        .unwrap()
    };
    let pos = wpl_positions(&wpl);
    let last = p.waypoints.last().unwrap();
    let k = pos
        .iter()
        .rposition(|q| {
            (q.1 - last.lat.unwrap()).abs() < 1e-7 && (q.2 - last.lon.unwrap()).abs() < 1e-7
        })
        .expect("the last photo in the mission");
    let mut pts: Vec<[f64; 3]> = pos[k..]
        .iter()
        .map(|q| {
            let xy = terracover::geo::crs::from_lonlat(&p.crs, q.2, q.1).unwrap();
            [xy[0], xy[1], q.3]
        })
        .collect();
    assert!(pts.len() >= 4, "return waypoints {}", pts.len() - 1);
    let end = *pts.last().unwrap();
    let home = wpl_positions(&wpl)[0];
    let hxy = terracover::geo::crs::from_lonlat(&p.crs, home.2, home.1).unwrap();
    assert!(
        (end[0] - hxy[0]).hypot(end[1] - hxy[1]) < 0.5,
        "the return ends above home"
    );
    pts.dedup();
    let (lo, hi) = against_dem(&dem_t, &pts, 2.5);
    assert!(
        lo >= 5.0 && hi <= 120.0,
        "mission return over the DEM {lo}–{hi} m"
    );

    // The plan's DEM gone: exported with a loud warning, not silently.
    let gone = dir.path().join("gone.json");
    std::fs::write(
        &gone,
        text.replace(dem.to_str().unwrap(), "/nonexistent/dem.tif"),
    )
    .unwrap();
    let (code, out, err) = run(&args(&gone, &dir.path().join("g.waypoints"))
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("/nonexistent/dem.tif could not be reloaded"),
        "{out}"
    );
    assert!(out.contains("NOT checked against the terrain"), "{out}");
}

// ---- synthetic valleys, ridges and bowls: the same invariants ----

/// The path exactly as the check samples it: home's climb to the first via
/// (or the level takeoff to above photo 0), photos and vias, and the return
/// through its vias (or level at the return altitude) to above home.
fn flown_exact(plan: &Plan, c: &analysis::ClearanceReport) -> Vec<[f64; 3]> {
    let n = plan.waypoints.len() - 1;
    let (first, last) = (plan.waypoints[0].air, plan.waypoints[n].air);
    let take: Vec<[f64; 3]> = plan
        .via
        .iter()
        .filter(|v| v.after_index.is_none())
        .map(|v| v.position)
        .collect();
    let mut pts = match take.first() {
        Some(v) => vec![[c.home[0], c.home[1], v[2]]],
        None => vec![
            [c.home[0], c.home[1], c.takeoff_altitude_m],
            [first[0], first[1], c.takeoff_altitude_m],
        ],
    };
    pts.extend(take);
    for (k, w) in plan.waypoints.iter().enumerate() {
        pts.push(w.air);
        if k < n {
            pts.extend(
                plan.via
                    .iter()
                    .filter(|v| v.after_index == Some(k))
                    .map(|v| v.position),
            );
        }
    }
    let ret: Vec<[f64; 3]> = plan
        .via
        .iter()
        .filter(|v| v.after_index == Some(n))
        .map(|v| v.position)
        .collect();
    match ret.last() {
        Some(v) => {
            let z = v[2];
            pts.extend(ret.iter().copied());
            pts.push([c.home[0], c.home[1], z]);
        }
        None => {
            // The vertical climb above the last photo is not sampled.
            pts.push([last[0], last[1], c.return_altitude_m]);
            pts.push([c.home[0], c.home[1], c.return_altitude_m]);
        }
    }
    pts
}

/// (min clearance above the higher ground, max height above the lower) of a
/// polyline, skipping vertical steps (not sampled by the check either).
fn against_ground(t: &Terrain, pts: &[[f64; 3]], step: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9 {
            continue;
        }
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let p = [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i]));
            if let Some([g_lo, g_hi]) = t.ground_range(p[0], p[1]) {
                lo = lo.min(p[2] - g_hi);
                hi = hi.max(p[2] - g_lo);
            }
        }
    }
    (lo, hi)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 8, .. Default::default() })]

    /// A valley (or a ridge, or a bowl) between the survey and a home on the
    /// far side: by default every sample of the flown path keeps 5 m above
    /// the higher ground and 120 m above the lower.
    #[test]
    fn far_home_over_synthetic_terrain_is_safe_by_default(
        depth in -150.0f64..250.0, width in 60.0f64..200.0, bowl in proptest::bool::ANY,
        hx in 650.0f64..900.0, hy in 150.0f64..850.0,
    ) {
        let dem = terracover::dem::Dem::from_fn(100, 100, 10.0, |x, y| {
            let r2 = if bowl { (x - 500.0).powi(2) + (y - 500.0).powi(2) } else { (x - 500.0).powi(2) };
            600.0 - depth * (-r2 / (2.0 * width * width)).exp()
        })
        .unwrap();
        let area = Polygon::new(vec![[120.0, 420.0], [270.0, 420.0], [270.0, 570.0], [120.0, 570.0]]).unwrap();
        let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
        let params = PlanParams { distance_m: 30.0, ..PlanParams::default() };
        let mut p = plan::run(&t, &params).unwrap();
        let mut o = AnalysisOptions::default();
        o.clearance.home = Some([hx, hy]);
        let r = analysis::analyze(&t, &mut p, &o).unwrap().report;
        proptest::prop_assert!(r.safe(), "{}", r.summary());
        let c = &r.clearance;
        let (lo, hi) = against_ground(&t, &flown_exact(&p, c), c.sample_step_m);
        proptest::prop_assert!(lo >= 5.0 - 1e-6 && hi <= 120.0 + 1e-6, "flown {lo}–{hi} m");
        proptest::prop_assert!(lo >= r.min_clearance_m - 1e-6, "report {} above the flown {lo}", r.min_clearance_m);
        // A valley 200 m deep between them: a level leg would break the limit.
        if !bowl && depth > 200.0 {
            proptest::prop_assert!(!c.inserted.is_empty());
        }
    }
}
