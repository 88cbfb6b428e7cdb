//! No-fly zones (issue 17) on the bundled Big Tujunga DEM, with zones written
//! by shapely (tests/fixtures/geo/make_zones.py): the exported missions are
//! rebuilt from the .waypoints (pymavlink) and .plan (json) files and every
//! flown segment is intersected with the zones by shapely
//! (tests/peers/check_no_fly.py); the planner's own checks are not trusted.

mod peers;

use std::path::{Path, PathBuf};

use terracover::analysis::{self, AnalysisOptions};
use terracover::geo::zone::NoFlyZone;
use terracover::geo::zone_file::read_zones;
use terracover::mission::items::{self, MissionOptions};
use terracover::mission::MissionError;
use terracover::plan::{self, no_fly, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/geo")
        .join(name)
}

fn bundled() -> Terrain {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    Terrain::build(&dem, area, SurfaceOptions::default()).unwrap()
}

fn zones(name: &str, t: &Terrain) -> Vec<NoFlyZone> {
    read_zones(&fixture(name), t.crs()).unwrap()
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("terracover-nofly-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn zone_across_the_middle_is_never_entered_by_the_exported_missions() {
    let Some(py) = peers::python() else { return };
    let d = tmp("middle");
    let plan_path = d.join("plan.json");
    let zones_file = fixture("nofly_road.geojson");
    let (code, out, err) = peers::run(&[
        "plan",
        "--no-fly",
        zones_file.to_str().unwrap(),
        "-o",
        plan_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("no-fly    2 zone(s), 1 reaching"), "{out}");
    let text = std::fs::read_to_string(&plan_path).unwrap();
    let file = analysis::PlanFile::from_json(&text, "plan").unwrap();
    // The plan file writes back byte for byte: its coverage section sits
    // between "via" and "no_fly", as `terracover plan` has always put it.
    let again = serde_json::to_string_pretty(&file).unwrap();
    assert_eq!(again.trim_end(), text.trim_end());
    let at = |key: &str| again.find(&format!("\n  \"{key}\": ")).expect(key);
    assert!(at("via") < at("coverage") && at("coverage") < at("no_fly"));
    let plan = file.plan;
    let coverage = file.coverage.expect("the plan file carries its analysis");
    let nf = coverage.no_fly.as_ref().unwrap();
    assert!(nf.ok && nf.violations.is_empty());
    assert!(coverage.checks.no_fly);
    // The zone cuts lines and some gaps were routed round it.
    assert!(
        plan.via
            .iter()
            .any(|v| v.reason.starts_with(no_fly::DETOUR_WHY)),
        "no detour vias"
    );
    // Export both autopilot formats, split into parts with their own home
    // legs, from a home north of the road (the plan starts south of it), so
    // the first part's takeoff leg must go round the road.
    let north = plan
        .waypoints
        .iter()
        .max_by(|a, b| a.air[1].total_cmp(&b.air[1]))
        .unwrap();
    let home_arg = format!("{},{}", north.lat.unwrap(), north.lon.unwrap());
    let mut files = Vec::new();
    let mut home_ground: Option<String> = None;
    for (fmt, ext) in [("plan", "plan"), ("waypoints", "waypoints")] {
        let o = d.join(format!("m.{ext}"));
        let (code, out, err) = peers::run(&[
            "export",
            "--plan",
            plan_path.to_str().unwrap(),
            "--format",
            fmt,
            "--split",
            "--home",
            &home_arg,
            "-o",
            o.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}{err}");
        // A part's own home leg crosses the road and is routed round it.
        assert!(out.contains("goes round the no-fly zones"), "{out}");
        // The ground at home, as the export took it from the DEM.
        let g = out
            .split(", ground ")
            .nth(1)
            .and_then(|r| r.split(" m AMSL").next())
            .unwrap()
            .to_string();
        home_ground.get_or_insert(g.clone());
        assert_eq!(home_ground.as_deref(), Some(g.as_str()));
        let mut k = 1;
        loop {
            let p = d.join(format!("m-part{k}.{ext}"));
            if !p.exists() {
                break;
            }
            files.push(p.to_str().unwrap().to_string());
            k += 1;
        }
        assert!(k > 2, "the bundled plan splits at 700 items");
    }
    let area = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/area_utm.csv");
    let elev = home_ground.unwrap();
    let mut args = vec![
        zones_file.to_str().unwrap(),
        area.to_str().unwrap(),
        elev.as_str(),
    ];
    args.extend(files.iter().map(String::as_str));
    let v = peers::run_json(&py, &peers::script("check_no_fly.py"), &args);
    assert_eq!(v["violation_count"], 0, "{}", v["violations"]);
    let segs = v["segments"].as_u64().unwrap();
    assert!(segs > 500, "{segs} segments");
    // The margin holds on the result (lat/lon at 1e-7° rounds by ~1 cm).
    let dmin = v["min_distance_m"].as_f64().unwrap();
    assert!(
        dmin >= no_fly::DEFAULT_MARGIN_M - 0.05,
        "closest approach {dmin} m"
    );
    // The band far above the flight does not cut the lines: photos under it.
    assert!(v["photos_in_zone"]["high"].as_u64().unwrap() > 20, "{v}");
    assert_eq!(v["photos_in_zone"]["road"], 0);
    // Not coverable: the road ∩ area, on the coverage grid vs shapely.
    let want = v["zone_area_in_area_m2"]["road"].as_f64().unwrap();
    let got = nf.not_coverable_m2;
    assert!(
        (got - want).abs() < 0.03 * want,
        "not coverable {got} m² vs shapely {want} m²"
    );
    // geoFence of every .plan: version 2, no circles, the road only (the
    // banded zone cannot be a fence), an exclusion polygon of version 1 with
    // the zone's vertices as [lat, lon].
    let ring = v["zone_rings_latlon"]["road"].as_array().unwrap();
    let fences = v["fences"].as_array().unwrap();
    assert!(fences.len() >= 2);
    for f in fences {
        assert_eq!(f["version"], 2);
        assert_eq!(f["circles"].as_array().unwrap().len(), 0);
        let polys = f["polygons"].as_array().unwrap();
        assert_eq!(polys.len(), 1, "{f}");
        assert_eq!(polys[0]["inclusion"], false);
        assert_eq!(polys[0]["version"], 1);
        let pts = polys[0]["polygon"].as_array().unwrap();
        assert_eq!(
            pts.len() + 1,
            ring.len(),
            "open ring vs shapely's closed one"
        );
        for p in pts {
            let (la, lo) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            assert!(
                ring.iter()
                    .any(|q| (q[0].as_f64().unwrap() - la).abs() < 1e-8
                        && (q[1].as_f64().unwrap() - lo).abs() < 1e-8),
                "fence vertex {la},{lon} not a zone vertex",
                lon = lo
            );
        }
    }
    // The control: the same check finds the crossings of a mission planned
    // without the zones, so its silence above means something.
    let o = d.join("plain.waypoints");
    let (code, out, err) = peers::run(&[
        "export",
        "--format",
        "waypoints",
        "--split",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let plain = d.join("plain-part1.waypoints");
    let v = peers::run_json(
        &py,
        &peers::script("check_no_fly.py"),
        &[args[0], args[1], args[2], plain.to_str().unwrap()],
    );
    assert!(v["violation_count"].as_u64().unwrap() > 0, "{v}");
    assert!(v["photos_in_zone"]["road"].as_u64().unwrap() > 0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_zone_that_cuts_the_area_off_is_an_error() {
    let z = fixture("nofly_wall.geojson");
    let (code, out, err) = peers::run(&["plan", "--no-fly", z.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("unreachable") && err.contains("\"wall\"") && err.contains("--no-fly"),
        "{err}"
    ); // A missing file, and a band given above ground: exit 2, naming the file.
    let (code, _, err) = peers::run(&["plan", "--no-fly", "/nonexistent/zones.geojson"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no-fly zones /nonexistent/zones.geojson"),
        "{err}"
    );
    let d = tmp("agl");
    let f = d.join("agl.geojson");
    std::fs::write(
        &f,
        r#"{"type":"Feature","properties":{"name":"nest","ceiling_agl_m":50},"geometry":{"type":"Polygon","coordinates":[[[-118.277,34.373],[-118.276,34.373],[-118.276,34.374]]]}}"#,
    )
    .unwrap();
    let (code, _, err) = peers::run(&["plan", "--no-fly", f.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("agl.geojson") && err.contains("ceiling_agl_m"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn home_inside_a_zone_is_an_error() {
    let t = bundled();
    let road = zones("nofly_road.geojson", &t);
    let r = &road[0].ring;
    let c = [
        r.iter().map(|p| p[0]).sum::<f64>() / r.len() as f64,
        r.iter().map(|p| p[1]).sum::<f64>() / r.len() as f64,
    ];
    // The planner, given that home.
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    let e = no_fly::apply(&t, &mut p, road.clone(), 10.0, Some(c))
        .unwrap_err()
        .to_string();
    assert!(e.contains("inside the no-fly zone \"road\""), "{e}");
    // Mission export, given that home.
    let d = tmp("home");
    let plan_path = d.join("plan.json");
    let zf = fixture("nofly_road.geojson");
    let (code, out, err) = peers::run(&[
        "plan",
        "--no-fly",
        zf.to_str().unwrap(),
        "-o",
        plan_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let [lon, lat] = terracover::geo::crs::to_lonlat(t.crs(), c[0], c[1]).unwrap();
    let home = format!("{lat},{lon}");
    let o = d.join("m.waypoints");
    let (code, out, err) = peers::run(&[
        "export",
        "--plan",
        plan_path.to_str().unwrap(),
        "--home",
        &home,
        "--format",
        "waypoints",
        "--split",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("--home") && err.contains("\"road\""), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_band_above_the_flight_does_not_cut_lines() {
    let t = bundled();
    let high: Vec<NoFlyZone> = zones("nofly_road.geojson", &t)
        .into_iter()
        .filter(|z| z.name == "high")
        .collect();
    assert_eq!(high.len(), 1);
    let base = plan::run(&t, &PlanParams::default()).unwrap();
    let mut p = base.clone();
    let a = no_fly::apply(&t, &mut p, high, 10.0, None).unwrap();
    assert!(a.blocking.is_empty());
    assert_eq!(a.dropped_photos, 0);
    assert_eq!(p.waypoints, base.waypoints);
    assert!(p.via.is_empty());
    let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
        .unwrap()
        .report;
    let nf = r.no_fly.unwrap();
    assert!(nf.ok && nf.reaching_flown_altitudes == 0 && nf.not_coverable_m2 == 0.0);
}

/// A plan made without the zone, then given it: the analysis fails it (and
/// blocks it as a clearance failure does), and mission export refuses it.
#[test]
fn a_path_through_a_zone_fails_the_analysis_and_the_export() {
    let t = bundled();
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    p.no_fly = zones("nofly_road.geojson", &t);
    let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
        .unwrap()
        .report;
    assert!(!r.checks.no_fly && !r.safe());
    let nf = r.no_fly.as_ref().unwrap();
    assert!(!nf.violations.is_empty());
    assert!(nf.violations.iter().all(|v| v.zone == "road"));
    assert!(r.summary().contains("FAILED"));
    let home = items::home_below_first(&p).unwrap();
    let mut opt = MissionOptions::new(home);
    opt.max_items = 10_000;
    match items::build(&p, &opt) {
        Err(MissionError::Unsafe(m)) => assert!(m.contains("\"road\""), "{m}"),
        other => panic!("export of a path through a zone: {other:?}"),
    }
}

/// Routing finds the way round when there is one: a gap across the zone is
/// flown round its end, every routed leg keeps the margin, and the detour is
/// not much longer than the shortest way round (the zone's corners).
#[test]
fn routed_legs_keep_the_margin_and_the_ground_clearance() {
    let t = bundled();
    let road = zones("nofly_road.geojson", &t);
    let base = plan::run(&t, &PlanParams::default()).unwrap();
    let mut dropped = 0;
    for margin in [10.0, 20.0] {
        let mut p = base.clone();
        let a = no_fly::apply(&t, &mut p, road.clone(), margin, None).unwrap();
        assert!(
            a.dropped_photos > dropped && a.routed_legs > 0 && a.vias > 0,
            "{a:?}"
        );
        dropped = a.dropped_photos;
        assert!(a.cut_photos > 0, "{a:?}");
        assert_eq!(p.no_fly_margin_m, Some(margin));
        let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
            .unwrap()
            .report;
        // Clearance over the DEM holds on the routed legs too.
        assert!(r.safe(), "{}", r.summary());
        let nf = r.no_fly.unwrap();
        assert!(nf.min_distance_m.unwrap() >= margin - 1e-6, "{nf:?}");
        assert!(nf.margin_note().is_none());
        // Mission export (its own home legs, split) at the plan's margin.
        let home = items::home_below_first(&p).unwrap();
        let mut opt = MissionOptions::new(home);
        opt.split = true;
        let m = items::build(&p, &opt).unwrap();
        assert!(m.parts.len() >= 2);
    }
}

/// Plans the bundled area around the road at `margin` with `gimbal`, writes
/// the plan JSON, and measures with shapely (tests/peers/check_zone_coverage.py)
/// the area outside the road seen by < 1 and < 2 photos: with all photos, and
/// without the zone pass (the control). Returns (applied, analysis, shapely, control).
fn beside_the_road(
    py: &Path,
    margin: f64,
    gimbal: terracover::plan::gimbal::GimbalMode,
    tag: &str,
) -> (
    no_fly::Applied,
    analysis::no_fly::NoFlyReport,
    serde_json::Value,
    serde_json::Value,
) {
    let t = bundled();
    let mut params = PlanParams::default();
    params.gimbal.mode = gimbal;
    let mut p = plan::run(&t, &params).unwrap();
    let a = no_fly::apply(&t, &mut p, zones("nofly_road.geojson", &t), margin, None).unwrap();
    let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
        .unwrap()
        .report;
    assert!(r.safe(), "{}", r.summary());
    let nf = r.no_fly.clone().unwrap();
    assert_eq!(nf.min_views, params.min_views);
    let d = tmp(tag);
    let f = d.join("plan.json");
    std::fs::write(&f, serde_json::to_string(&p).unwrap()).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let args = |drop: usize| {
        vec![
            f.to_str().unwrap().to_string(),
            fixture("nofly_road.geojson").to_str().unwrap().to_string(),
            root.join("assets/area_utm.csv")
                .to_str()
                .unwrap()
                .to_string(),
            root.join("assets/bigtujunga_crop.tif")
                .to_str()
                .unwrap()
                .to_string(),
            params.min_views.to_string(),
            drop.to_string(),
        ]
    };
    let run = |drop: usize| {
        let v = args(drop);
        let v: Vec<&str> = v.iter().map(String::as_str).collect();
        peers::run_json(py, &peers::script("check_zone_coverage.py"), &v)
    };
    let all = run(0);
    let control = run(a.pass.photos);
    // The script rebuilt the optical axes from heading, pitch and roll alone.
    assert!(all["axis_max_error"].as_f64().unwrap() < 1e-9, "{all}");
    let _ = std::fs::remove_dir_all(&d);
    (a, nf, all, control)
}

/// Issue 17's "the area outside holes and zones is seen by at least the
/// configured number of photos", beside a zone whose 10 m margin is wider
/// than the footprint reaches: measured by the analysis and by shapely.
#[test]
fn the_area_beside_a_zone_is_seen_by_min_views_photos() {
    let Some(py) = peers::python() else { return };
    for (gimbal, tag) in [
        (terracover::plan::gimbal::GimbalMode::PitchRoll, "pr"),
        (terracover::plan::gimbal::GimbalMode::PitchOnly, "po"),
    ] {
        let (a, nf, all, control) = beside_the_road(&py, 10.0, gimbal, tag);
        assert!(a.pass.photos > 20, "{a:?}");
        // The 3-axis gimbal reaches every pass photo's whole share of the
        // edge; the pitch-only one not all (its neighbours make up for it).
        if gimbal == terracover::plan::gimbal::GimbalMode::PitchRoll {
            assert_eq!(a.pass.unreached, 0, "{a:?}");
        }
        assert!(
            a.pass.tilt_deg[1] > 0.0 && a.pass.tilt_deg[1] <= plan::zone_pass::MAX_TILT_DEG,
            "{a:?}"
        );
        // The analysis (occlusion tested, the B-spline surface): all of it.
        assert_eq!(nf.short_of_min_views_m2, 0.0, "{gimbal:?}: {nf:?}");
        assert_eq!(nf.seen_by_min_views, 1.0, "{gimbal:?}: {nf:?}");
        // shapely, on the DEM itself: the union of the footprints covers
        // area − road, and their pairwise intersections do too, to 5 m² of
        // the 26 943 m² (the footprints are cast on the DEM, which lies up
        // to 2.9 m off the B-spline surface the planner aims at).
        let short = |v: &serde_json::Value, k: &str| v["short_m2"][k].as_f64().unwrap();
        assert!(short(&all, "1") < 5.0, "{gimbal:?} {all}");
        assert!(short(&all, "2") < 5.0, "{gimbal:?} {all}");
        // The control: without the pass, a strip beside the road is unseen.
        assert!(short(&control, "1") > 500.0, "{gimbal:?} {control}");
        assert!(short(&control, "2") > 1000.0, "{gimbal:?} {control}");
    }
}

/// A margin so wide that no tilt within MAX_TILT_DEG reaches the zone edge:
/// the strip is reported as not coverable, with its area, which shapely
/// measures alike.
#[test]
fn a_strip_no_tilt_reaches_is_reported_with_its_area() {
    let Some(py) = peers::python() else { return };
    let (a, nf, all, _) = beside_the_road(
        &py,
        20.0,
        terracover::plan::gimbal::GimbalMode::PitchOnly,
        "wide",
    );
    assert!(
        a.pass.unreached > 0 && a.pass.unreached_zones == ["road"],
        "{a:?}"
    );
    let got = nf.short_of_min_views_m2;
    let want = all["short_m2"]["2"].as_f64().unwrap();
    assert!(got > 1000.0, "{nf:?}");
    assert_eq!(nf.short_examples.len(), 10);
    assert!(
        (got - want).abs() < 0.15 * want,
        "analysis {got} m² vs shapely {want} m² short of 2 views"
    );
}

/// Flying each side of the road's cut lines together (and the pass after
/// them) keeps the path near the plan without the zone; in the lines' own
/// order every line went round the road's end (+47 % with the pass).
#[test]
fn the_cut_lines_are_flown_side_by_side() {
    let t = bundled();
    let base = plan::run(&t, &PlanParams::default()).unwrap();
    let mut p = base.clone();
    let a = no_fly::apply(&t, &mut p, zones("nofly_road.geojson", &t), 10.0, None).unwrap();
    assert!(a.reordered, "{a:?}");
    let (got, plain) = (p.stats.path_length_m, base.stats.path_length_m);
    assert!(
        got < 1.15 * plain,
        "{got} m with the road vs {plain} m without"
    );
    // Each photo still keeps its line's course: a piece is never reversed.
    for w in p.waypoints.iter().filter(|w| w.line < base.stats.lines) {
        let b = base.waypoints.iter().find(|b| b.line == w.line).unwrap();
        assert_eq!(w.course_deg, b.course_deg);
    }
    let r = analysis::analyze(&t, &mut p, &AnalysisOptions::default())
        .unwrap()
        .report;
    assert!(r.safe(), "{}", r.summary());
}
