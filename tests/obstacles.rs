//! `--obstacles DSM` (issue 17, item 4) on the bundled Big Tujunga DEM: a DSM
//! written by rasterio in another CRS (EPSG:4326) and resolution (~1 m against
//! the DEM's 30 m), the DEM plus a 25 m block of trees under one photo line.
//! Without the DSM the plan flies through the block; with it, via points climb
//! over it, and an independent check (rasterio, bilinear, every 0.25 m along
//! the exported .waypoints) finds the configured clearance over the DSM.

mod peers;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

const BUNDLED_DEM: &str = "assets/bigtujunga_crop.tif";
const MIN_CLEARANCE: f64 = 5.0;
const TREES_M: f64 = 25.0;
/// The camera distance: below the trees' height plus the minimum clearance,
/// so the photo lines would hit the block.
const DISTANCE: &str = "25";

struct Case {
    dir: PathBuf,
    py: PathBuf,
    /// The plan without obstacles, its JSON.
    base: Value,
    /// The DSM with the block, and one covering only the area's west part.
    dsm: PathBuf,
    part_dsm: PathBuf,
    /// The block's centre and half-side, planning CRS.
    block: [f64; 3],
}

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .display()
        .to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

/// The base plan and the DSMs, made once for all tests (None: no Python).
fn case() -> Option<&'static Case> {
    static CASE: OnceLock<Option<Case>> = OnceLock::new();
    CASE.get_or_init(|| {
        let py = peers::python()?;
        // Cargo's scratch folder for integration tests: reused, not left in /tmp.
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("obstacles");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let base_json = dir.join("base.json");
        let (code, _, err) = peers::run(&["plan", "--distance", DISTANCE, "-o", s(&base_json)]);
        assert_eq!(code, 0, "base plan: {err}");
        let base: Value =
            serde_json::from_str(&std::fs::read_to_string(&base_json).unwrap()).unwrap();
        let air = |w: &Value| [w["air"][0].as_f64().unwrap(), w["air"][1].as_f64().unwrap()];
        let wps = base["waypoints"].as_array().unwrap();
        // The block: midway between two photos of one line, a third into the
        // flight, clear of every photo waypoint by a metre and a half.
        let k = (wps.len() / 3..wps.len() - 1)
            .find(|&k| wps[k]["line"] == wps[k + 1]["line"])
            .expect("two photos on one line");
        let (a, b) = (air(&wps[k]), air(&wps[k + 1]));
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let nearest = wps
            .iter()
            .map(|w| {
                let p = air(w);
                (p[0] - m[0]).hypot(p[1] - m[1])
            })
            .fold(f64::INFINITY, f64::min);
        let half = (nearest / std::f64::consts::SQRT_2 - 1.5).min(6.0);
        assert!(half > 2.0, "photos too close for a block: {nearest} m");
        // The DSM's window: the area's box and 250 m around (the flight stays
        // within half a footprint of the area; home is below photo 0).
        let area = base["area"].as_array().unwrap();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in area {
            let p = [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()];
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        let make = |out: &Path, xmax: f64| {
            let args: Vec<String> = [
                repo(BUNDLED_DEM),
                s(out).to_string(),
                format!("{}", lo[0] - 250.0),
                format!("{}", lo[1] - 250.0),
                format!("{xmax}"),
                format!("{}", hi[1] + 250.0),
                format!("{}", m[0]),
                format!("{}", m[1]),
                format!("{half}"),
                format!("{TREES_M}"),
            ]
            .into();
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            peers::run_json(&py, &peers::script("make_dsm.py"), &args)
        };
        let dsm = dir.join("dsm.tif");
        let v = make(&dsm, hi[0] + 250.0);
        assert!(v["block_cells"].as_u64().unwrap() > 10, "{v}");
        let part_dsm = dir.join("part_dsm.tif");
        make(&part_dsm, 0.5 * (lo[0] + hi[0]));
        Some(Case {
            dir,
            py,
            base,
            dsm,
            part_dsm,
            block: [m[0], m[1], half],
        })
    })
    .as_ref()
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The smallest height above the DSM along the exported mission of `plan`,
/// measured by the rasterio peer.
fn dsm_clearance_of(c: &Case, plan: &Path, name: &str) -> f64 {
    let wpl = c.dir.join(format!("{name}.waypoints"));
    let (code, _, err) = peers::run(&[
        "export",
        "--plan",
        s(plan),
        "--format",
        "waypoints",
        "-o",
        s(&wpl),
    ]);
    assert_eq!(code, 0, "export {name}: {err}");
    let v = peers::run_json(
        &c.py,
        &peers::script("check_dsm_clearance.py"),
        &[s(&c.dsm), s(&wpl), "0.25"],
    );
    assert_eq!(v["outside"], 0, "{v}");
    v["min_clearance_m"].as_f64().unwrap()
}

#[test]
fn vias_climb_over_a_tree_block_that_the_bare_terrain_plan_flies_through() {
    let Some(c) = case() else { return };
    // Without the DSM the plan is "safe" over the bare terrain…
    let base_clear = &c.base["coverage"]["clearance"];
    assert!(base_clear["min_clearance_m"].as_f64().unwrap() >= MIN_CLEARANCE);
    assert!(base_clear.get("obstacles").is_none(), "no DSM, no field");
    // …and flies into the trees.
    let base_json = c.dir.join("base.json");
    let blind = dsm_clearance_of(c, &base_json, "base");
    assert!(
        blind < MIN_CLEARANCE,
        "the block should sit under the bare-terrain path: {blind:.2} m above the DSM"
    );

    let obs_json = c.dir.join("obs.json");
    let (code, out, err) = peers::run(&[
        "plan",
        "--distance",
        DISTANCE,
        "--obstacles",
        s(&c.dsm),
        "-o",
        s(&obs_json),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("obstacles ")
            && out.contains("d and the normal from the DEM's B-spline surface"),
        "the summary names the surfaces: {out}"
    );
    let obs = read_json(&obs_json);
    let clear = &obs["coverage"]["clearance"];
    let o = &clear["obstacles"];
    assert_eq!(o["dsm"]["crs"], "EPSG:4326", "{o}");
    assert_eq!(o["dsm"]["resampled"], true);
    assert!(
        o["agl_from"].as_str().unwrap().contains("bare terrain"),
        "the AGL limit counts from the ground: {o}"
    );
    let cell = o["dsm"]["cell_m"][0].as_f64().unwrap();
    assert!(
        cell > 0.5 && cell < 1.2,
        "kept at about its own ~1 m: {cell}"
    );
    let top = o["max_above_terrain_m"].as_f64().unwrap();
    assert!(
        top > TREES_M - 2.0 && top < TREES_M + 2.0,
        "the block is seen whole, not smoothed into the 30 m DEM: {top:.2} m"
    );
    assert!(clear["min_clearance_m"].as_f64().unwrap() >= MIN_CLEARANCE);
    assert_eq!(clear["ok"], true);
    // The camera keeps d from the DEM: the photos are the same.
    let (a, b) = (
        c.base["waypoints"].as_array().unwrap(),
        obs["waypoints"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(b) {
        assert_eq!(p["air"], q["air"]);
        assert_eq!(p["optical_axis"], q["optical_axis"]);
    }
    // Vias over the block, at least the clearance above the trees' top.
    let vias = obs["via"].as_array().unwrap();
    let over: Vec<&Value> = vias
        .iter()
        .filter(|v| {
            let p = &v["position"];
            (p[0].as_f64().unwrap() - c.block[0]).abs() <= c.block[2] + 2.0
                && (p[1].as_f64().unwrap() - c.block[1]).abs() <= c.block[2] + 2.0
        })
        .collect();
    assert!(!over.is_empty(), "no via over the block: {vias:?}");
    // Measured independently on the exported mission.
    let seen = dsm_clearance_of(c, &obs_json, "obs");
    eprintln!(
        "height above the DSM along the exported mission: {blind:.2} m without --obstacles, {seen:.2} m with ({} via(s), {} over the {:.1} m block; the analysis' min clearance {:.2} m)",
        vias.len(),
        over.len(),
        2.0 * c.block[2],
        clear["min_clearance_m"].as_f64().unwrap()
    );
    assert!(
        seen >= MIN_CLEARANCE,
        "{seen:.2} m above the DSM along the exported mission, under --min-clearance {MIN_CLEARANCE}"
    );
}

#[test]
fn analyze_catches_the_block_under_a_bare_terrain_plan_and_reloads_the_dsm() {
    let Some(c) = case() else { return };
    let base_json = c.dir.join("base.json");
    // No insertion: the segments through the trees fail the check (exit 1).
    let (code, out, err) = peers::run(&[
        "analyze",
        "--plan",
        s(&base_json),
        "--obstacles",
        s(&c.dsm),
        "--no-insert-waypoints",
    ]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(format!("{out}{err}").contains("clearance"), "{out}{err}");
    // A plan made with the DSM is re-analysed with it without the flag.
    let obs_json = c.dir.join("obs2.json");
    let (code, _, err) = peers::run(&[
        "plan",
        "--distance",
        DISTANCE,
        "--obstacles",
        s(&c.dsm),
        "-o",
        s(&obs_json),
    ]);
    assert_eq!(code, 0, "{err}");
    let report = c.dir.join("report.json");
    let (code, out, err) = peers::run(&["analyze", "--plan", s(&obs_json), "-o", s(&report)]);
    assert_eq!(code, 0, "{out}{err}");
    let r = read_json(&report);
    assert_eq!(
        r["clearance"]["obstacles"]["dsm"]["path"],
        s(&c.dsm),
        "the recorded DSM is reloaded"
    );
    assert!(r["clearance"]["min_clearance_m"].as_f64().unwrap() >= MIN_CLEARANCE);
}

#[test]
fn a_dsm_that_misses_part_of_the_flight_is_refused() {
    let Some(c) = case() else { return };
    let (code, out, err) = peers::run(&[
        "plan",
        "--distance",
        DISTANCE,
        "--obstacles",
        s(&c.part_dsm),
    ]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("does not cover the flown path") && err.contains(s(&c.part_dsm)),
        "{err}"
    );
}

#[test]
fn an_unreadable_or_misplaced_dsm_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.tif");
    std::fs::write(&bad, b"not a tiff").unwrap();
    let missing = dir.path().join("missing.tif");
    for p in [&bad, &missing] {
        let (code, _, err) = peers::run(&["plan", "--obstacles", s(p)]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("--obstacles") && err.contains(s(p)), "{err}");
    }
    // A DSM of somewhere else: the bundled DEM shifted 20 km east.
    let mut far = terracover::assets::dem().unwrap();
    far.x0 += 20_000.0;
    let geom = terracover::analysis::GridGeom {
        x_min: far.x0 - 0.5 * far.dx,
        y_max: far.y0 + 0.5 * far.dy,
        cell_m: far.dx,
        cols: far.cols,
        rows: far.rows,
    };
    let z: Vec<f32> = far.z.iter().map(|&v| v as f32).collect();
    let far_tif = dir.path().join("far.tif");
    terracover::analysis::raster::write_geotiff(&far_tif, &geom, &z, &far.crs).unwrap();
    let (code, _, err) = peers::run(&["plan", "--obstacles", s(&far_tif)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not meet the terrain"), "{err}");
}

#[test]
fn an_export_home_whose_legs_leave_the_dsm_is_refused() {
    let Some(c) = case() else { return };
    let obs_json = c.dir.join("obs3.json");
    let (code, _, err) = peers::run(&[
        "plan",
        "--distance",
        DISTANCE,
        "--obstacles",
        s(&c.dsm),
        "-o",
        s(&obs_json),
    ]);
    assert_eq!(code, 0, "{err}");
    let first = &c.base["waypoints"][0]["air"];
    let (x, y) = (first[0].as_f64().unwrap(), first[1].as_f64().unwrap());
    let utm = terracover::geo::Crs::Epsg(32611);
    let home = |dx: f64| {
        let [lon, lat] = terracover::geo::crs::to_lonlat(&utm, x + dx, y).unwrap();
        format!("{lat:.7},{lon:.7}")
    };
    let export = |h: &str| {
        let out = c.dir.join("home.waypoints");
        peers::run(&[
            "export",
            "--plan",
            s(&obs_json),
            "--format",
            "waypoints",
            "--home",
            h,
            "-o",
            s(&out),
        ])
    };
    // 20 m from photo 0: inside the DSM, exported.
    let (code, out, err) = export(&home(20.0));
    assert_eq!(code, 0, "{out}{err}");
    // 300 m west of the area: on the DEM, off the DSM (which reaches 250 m out).
    let far = c.base["area"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[0].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min)
        - 300.0;
    let (code, _, err) = export(&home(far - x));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--home") && err.contains("obstacle surface"),
        "{err}"
    );
}

#[test]
fn the_profile_measures_the_same_clearance_over_the_obstacles() {
    use terracover::analysis::{self, profile};
    let Some(c) = case() else { return };
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let dsm = terracover::dem::load(&c.dsm).unwrap();
    let t = terracover::plan::Terrain::build(&dem, area, Default::default())
        .unwrap()
        .with_obstacles(&dsm)
        .unwrap();
    let params = terracover::plan::PlanParams {
        distance_m: DISTANCE.parse().unwrap(),
        ..Default::default()
    };
    let mut p = terracover::plan::run(&t, &params).unwrap();
    let a = analysis::analyze(&t, &mut p, &Default::default()).unwrap();
    let cl = &a.report.clearance;
    assert!(cl.obstacles.is_some() && cl.ok);
    let pr = profile::profile(&t, &p, cl, &[0]);
    assert!(
        (pr.min_clearance_m - cl.min_clearance_m).abs() < 1e-9,
        "profile {} vs check {}",
        pr.min_clearance_m,
        cl.min_clearance_m
    );
    // The block shows in the profile's ground: 20+ m over the bare terrain.
    let over = pr
        .samples
        .iter()
        .filter_map(|s| {
            let bare = s.surface_m?.max(s.dem_m?);
            Some(s.ground_high_m()? - bare)
        })
        .fold(0.0, f64::max);
    assert!(over > TREES_M - 3.0, "{over:.2} m");
    let png = c.dir.join("profile.png");
    terracover::plot::profile::write_png(&png, &pr, "EGM96", 1200, 560).unwrap();
    eprintln!("profile drawn to {}", png.display());
}

#[test]
fn photos_inside_a_canopy_are_refused_and_the_canopy_can_be_the_dem() {
    let Some(c) = case() else { return };
    // A 25 m canopy over the whole window: at d = 25 m the photos sit in it.
    let area = c.base["area"].as_array().unwrap();
    let xs: Vec<f64> = area.iter().map(|p| p[0].as_f64().unwrap()).collect();
    let ys: Vec<f64> = area.iter().map(|p| p[1].as_f64().unwrap()).collect();
    let (x0, x1) = (
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = (
        ys.iter().cloned().fold(f64::INFINITY, f64::min),
        ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    );
    let canopy = c.dir.join("canopy.tif");
    let args: Vec<String> = vec![
        repo(BUNDLED_DEM),
        s(&canopy).to_string(),
        format!("{}", x0 - 250.0),
        format!("{}", y0 - 250.0),
        format!("{}", x1 + 250.0),
        format!("{}", y1 + 250.0),
        format!("{}", 0.5 * (x0 + x1)),
        format!("{}", 0.5 * (y0 + y1)),
        "2000".into(),
        format!("{TREES_M}"),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    peers::run_json(&c.py, &peers::script("make_dsm.py"), &args);
    let (code, out, err) = peers::run(&["plan", "--distance", DISTANCE, "--obstacles", s(&canopy)]);
    assert_eq!(code, 1, "{out}{err}");
    let text = format!("{out}{err}");
    assert!(
        text.contains("above the obstacle surface") && text.contains("pass the DSM as --dem"),
        "{text}"
    );
    // Surveying the canopy itself: the DSM as the DEM, d from the tree tops.
    let (code, out, err) = peers::run(&["plan", "--distance", DISTANCE, "--dem", s(&canopy)]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("EPSG:4326"), "{out}");
}
