//! Export formats checked by their real consumers: pymavlink's MAVWPLoader
//! (.waypoints), MAVSDK's QGC importer (.plan), pyproj (lat/lon), an XML
//! parser and shapely (KML, GeoJSON); plus refusals and exit codes.

mod common;
mod peers;

use std::path::Path;

use terracover::mission::items::{cmd, home_below_first};
use terracover::mission::{self, MissionItem, MissionOptions};
use terracover::plan::Plan;

fn load_plan(p: &Path) -> Plan {
    Plan::from_json(&std::fs::read_to_string(p).unwrap(), "plan.json").unwrap()
}

/// The parts the CLI builds from `--plan` with default options (+ split):
/// the plan's (bundled) DEM reloaded, the legs checked on its ground.
fn our_parts(plan: &Plan, relative: bool) -> Vec<Vec<MissionItem>> {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::geo::Polygon::new(plan.area.clone()).unwrap();
    let surf = terracover::surface::SurfaceOptions {
        degree: plan.surface.degree,
        mode: plan.surface.mode,
    };
    let t = terracover::plan::Terrain::build(&dem, area, surf).unwrap();
    let ground = |x: f64, y: f64| t.ground_at(x, y);
    let mut o = MissionOptions::new(home_below_first(plan).unwrap());
    o.terrain = Some(&ground);
    o.terrain_step_m = terracover::analysis::coverage::march_step(&t).min(5.0);
    o.split = true;
    if relative {
        o.frame = mission::AltFrame::RelativeHome;
    }
    mission::build(plan, &o)
        .unwrap()
        .parts
        .into_iter()
        .map(|p| p.items)
        .collect()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn waypoints_load_in_pymavlink_and_equal_the_plan() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan_path = peers::bundled_plan(dir.path());
    let plan = load_plan(&plan_path);
    for relative in [false, true] {
        let out = dir.path().join(if relative {
            "rel.waypoints"
        } else {
            "m.waypoints"
        });
        let mut args = vec![
            "export",
            "--plan",
            plan_path.to_str().unwrap(),
            "--format",
            "waypoints",
            "--split",
            "-o",
            out.to_str().unwrap(),
        ];
        if relative {
            args.extend(["--frame", "relative"]);
        }
        let (code, stdout, stderr) = peers::run(&args);
        assert_eq!(code, 0, "{stdout}{stderr}");
        assert!(
            stdout.contains("altitude frame") && stdout.contains("vertical datum"),
            "{stdout}"
        );
        let parts = our_parts(&plan, relative);
        assert!(
            parts.len() >= 2,
            "the bundled plan needs splitting at 700 items"
        );
        let mut photo = 0;
        let home_elev = home_below_first(&plan).unwrap().elevation_amsl_m;
        for (i, items) in parts.iter().enumerate() {
            let p = out.with_file_name(format!(
                "{}-part{}.waypoints",
                if relative { "rel" } else { "m" },
                i + 1
            ));
            let v = peers::run_json(
                &py,
                &peers::script("check_waypoints.py"),
                &[p.to_str().unwrap()],
            );
            let got = v["items"].as_array().unwrap();
            assert_eq!(got.len(), items.len());
            for (g, it) in got.iter().zip(items) {
                let g = g.as_array().unwrap();
                assert_eq!(g[0].as_u64().unwrap(), it.seq as u64);
                assert_eq!(g[1].as_u64().unwrap(), it.frame as u64);
                assert_eq!(g[2].as_u64().unwrap(), it.command as u64);
                assert_eq!(g[4].as_u64().unwrap(), it.autocontinue as u64);
                for k in 0..4 {
                    assert_eq!(
                        f(&g[5 + k]) as f32,
                        it.params[k],
                        "item {} param{}",
                        it.seq,
                        k + 1
                    );
                }
                let (p5, p6) = it.param5_6();
                assert!(
                    (f(&g[9]) - p5).abs() < 1e-7 && (f(&g[10]) - p6).abs() < 1e-7,
                    "item {}",
                    it.seq
                );
                assert!((f(&g[11]) - it.z as f64).abs() < 0.01);
                // Every frame is the mission's own (or MAV_FRAME_MISSION for commands).
                assert!(it.frame == 2 || it.frame == if relative { 3 } else { 0 });
            }
            // Photo waypoints equal the plan's air points.
            for w in items.windows(2) {
                if w[0].command == cmd::NAV_WAYPOINT && w[1].command == cmd::DO_DIGICAM_CONTROL {
                    let pw = &plan.waypoints[photo];
                    assert!((w[0].x as f64 / 1e7 - pw.lat.unwrap()).abs() <= 0.5e-7 + 1e-12);
                    assert!((w[0].y as f64 / 1e7 - pw.lon.unwrap()).abs() <= 0.5e-7 + 1e-12);
                    let want = if relative {
                        pw.alt_amsl_m - home_elev
                    } else {
                        pw.alt_amsl_m
                    };
                    assert!((w[0].z as f64 - want).abs() < 0.01, "photo {photo}");
                    photo += 1;
                }
            }
        }
        assert_eq!(photo, plan.waypoints.len());
    }
}

#[test]
fn plan_files_parse_in_mavsdk() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan_path = peers::bundled_plan(dir.path());
    let plan = load_plan(&plan_path);
    let out = dir.path().join("m.plan");
    let (code, o, e) = peers::run(&[
        "export",
        "--plan",
        plan_path.to_str().unwrap(),
        "--format",
        "plan",
        "--split",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{o}{e}");
    for (i, items) in our_parts(&plan, false).iter().enumerate() {
        let p = dir.path().join(format!("m-part{}.plan", i + 1));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(json["terracover"]["mav_frame"], 0);
        assert!(json["terracover"]["vertical_datum"].is_string());
        let port = peers::free_udp_port().to_string();
        let v = peers::run_json(
            &py,
            &peers::script("check_plan.py"),
            &[p.to_str().unwrap(), &port],
        );
        let got = v["items"].as_array().unwrap();
        // .plan keeps home in plannedHomePosition, not in the items.
        assert_eq!(got.len(), items.len() - 1);
        for (g, it) in got.iter().zip(&items[1..]) {
            let g = g.as_array().unwrap();
            assert_eq!(g[2].as_u64().unwrap(), it.command as u64);
            assert_eq!(g[1].as_u64().unwrap(), it.frame as u64);
            for k in 0..4 {
                assert_eq!(f(&g[5 + k]) as f32, it.params[k]);
            }
            assert_eq!(g[9].as_i64().unwrap(), it.x as i64, "item {}", it.seq);
            assert_eq!(g[10].as_i64().unwrap(), it.y as i64);
            assert!((f(&g[11]) - it.z as f64).abs() < 0.01);
        }
    }
}

#[test]
fn kml_geojson_parse_and_latlon_agree_with_pyproj() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan_path = peers::bundled_plan(dir.path());
    let plan = load_plan(&plan_path);
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    for (fmt, name) in [
        ("kml", "m.kml"),
        ("geojson", "m.geojson"),
        ("waypoints", "m.waypoints"),
    ] {
        // Plan flags here (not --plan): the same plan, planned on the fly.
        let mut args = vec![
            "export".to_string(),
            "--format".into(),
            fmt.into(),
            "-o".into(),
            d(name),
        ];
        if fmt == "waypoints" {
            args.push("--split".into());
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, o, e) = peers::run(&a);
        assert_eq!(code, 0, "{o}{e}");
    }
    let n = plan.waypoints.len();
    let mut args = vec![
        plan_path.to_str().unwrap().to_string(),
        d("m.kml"),
        d("m.geojson"),
    ];
    for i in 1..=5 {
        let p = dir.path().join(format!("m-part{i}.waypoints"));
        if p.exists() {
            args.push(p.to_str().unwrap().to_string());
        }
    }
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = peers::run_json(&py, &peers::script("check_geo.py"), &a);
    assert_eq!(v["placemarks"].as_u64().unwrap() as usize, 2 + 2 * n, "{v}");
    assert_eq!(v["path_points"].as_u64().unwrap() as usize, n);
    assert_eq!(v["kml_alt_mode"], "absolute");
    assert_eq!(
        v["polygon_points"].as_u64().unwrap() as usize,
        plan.area.len() + 1
    );
    assert!(v["kml_description"].as_str().unwrap().contains("AMSL"));
    assert_eq!(
        v["geojson_kinds"]["air_point"].as_u64().unwrap() as usize,
        n
    );
    assert_eq!(
        v["geojson_kinds"]["footprint_centre"].as_u64().unwrap() as usize,
        n
    );
    assert!(v["air_props_keys"].to_string().contains("gimbal_roll_deg"));
    assert_eq!(v["photos"].as_u64().unwrap() as usize, n);
    eprintln!(
        "lat/lon vs pyproj: worst {} m (waypoints file), {} m (plan)",
        v["worst_m"], v["worst_plan_m"]
    );
    assert!(f(&v["worst_m"]) < 0.01, "{v}");
    assert!(f(&v["worst_plan_m"]) < 0.01, "{v}");
    assert!(f(&v["worst_alt_m"]) < 0.01, "{v}");
}

fn local_plan_file(dir: &Path) -> std::path::PathBuf {
    let dem = common::synthetic_dem(40, 40, 10.0, |x, _| 100.0 + 0.1 * x);
    let area = common::poly(&[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]]);
    let t = terracover::plan::Terrain::build(&dem, area, Default::default()).unwrap();
    let plan = terracover::plan::run(&t, &Default::default()).unwrap();
    let p = dir.join("local.json");
    std::fs::write(&p, serde_json::to_string(&plan).unwrap()).unwrap();
    p
}

#[test]
fn local_plan_refuses_latlon_formats_but_writes_csv() {
    let dir = tempfile::tempdir().unwrap();
    let p = local_plan_file(dir.path());
    for fmt in ["waypoints", "plan", "kml", "geojson"] {
        let out = dir.path().join(format!("x.{fmt}"));
        let (code, _, err) = peers::run(&[
            "export",
            "--plan",
            p.to_str().unwrap(),
            "--format",
            fmt,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{fmt}: {err}");
        assert!(
            err.contains("no latitude/longitude") && err.contains(fmt),
            "{err}"
        );
        assert!(!out.exists());
    }
    let out = dir.path().join("x.csv");
    let (code, o, e) = peers::run(&[
        "export",
        "--plan",
        p.to_str().unwrap(),
        "--format",
        "csv",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{o}{e}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# terracover plan; altitudes AMSL"));
}

#[test]
fn too_many_items_is_refused_and_the_old_file_kept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.waypoints");
    std::fs::write(&out, "keep").unwrap();
    let (code, _, err) = peers::run(&[
        "export",
        "--format",
        "waypoints",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("more than the limit of 700") && err.contains("--split"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
    let (code, o, e) = peers::run(&[
        "export",
        "--format",
        "waypoints",
        "--max-items",
        "2000",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{o}{e}");
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .starts_with("QGC WPL 110\n0\t1\t0\t16\t"));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temporary files left"
    );
}

#[test]
fn battery_split_gives_parts_that_each_take_off_and_return() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b.waypoints");
    let (code, o, e) = peers::run(&[
        "export",
        "--format",
        "waypoints",
        "--battery-min",
        "6",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{o}{e}");
    let parts: Vec<_> = (1..20)
        .map(|i| dir.path().join(format!("b-part{i}.waypoints")))
        .take_while(|p| p.exists())
        .collect();
    assert!(parts.len() >= 3, "{o}");
    for p in parts {
        let t = std::fs::read_to_string(p).unwrap();
        let rows: Vec<Vec<&str>> = t.lines().skip(1).map(|l| l.split('\t').collect()).collect();
        assert_eq!(rows[1][3], "22", "takeoff first");
        assert_eq!(rows.last().unwrap()[3], "20", "RTL last");
    }
    for line in o.lines().filter(|l| l.starts_with("part ")) {
        let min: f64 = line
            .split("about ")
            .nth(1)
            .unwrap()
            .trim_end_matches(" min")
            .parse()
            .unwrap();
        assert!(min <= 6.0, "{line}");
    }
}

#[test]
fn serial_and_bad_links_are_input_errors() {
    // A serial device that is not there: bad input, named, with where to look.
    let dev = "/dev/terracover-no-such-tty";
    let (code, _, err) = peers::run(&["upload", "--connect", &format!("serial:{dev}:57600")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("no such serial device {dev}")) && err.contains("/dev/ttyUSB"),
        "{err}"
    );
    let (code, _, err) = peers::run(&["upload", "--connect", "udpout:localhost"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--connect udpout:localhost"), "{err}");
}

/// The viewing formats (KML, GeoJSON, CSV) are not missions an autopilot
/// loads, so MAVLink's 65 535-item limit does not apply to them: a survey too
/// large for one mission is still drawn whole, while the mission formats
/// refuse it (or split it, with `split`).
#[test]
fn viewing_formats_have_no_item_limit() {
    use terracover::mission::export::{export, Format};
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = terracover::plan::Terrain::build(&dem, area, Default::default()).unwrap();
    let mut p = terracover::plan::run(&t, &terracover::plan::PlanParams::default()).unwrap();
    // The bundled plan's photos flown over and over: far beyond 65 535 items.
    let one = p.waypoints.clone();
    while p.waypoints.len() < 40_000 {
        p.waypoints.extend(one.iter().cloned());
    }
    for (i, w) in p.waypoints.iter_mut().enumerate() {
        w.index = i;
    }
    let dir = tempfile::tempdir().unwrap();
    let opts = || MissionOptions::new(home_below_first(&p).unwrap());
    for f in [Format::Kml, Format::GeoJson, Format::Csv] {
        let out = dir.path().join(format!("big.{}", f.name()));
        let w = export(&p, f, &out, opts()).unwrap_or_else(|e| panic!("{f:?}: {e}"));
        assert_eq!(w.files[0].1, p.waypoints.len(), "{f:?}");
        let m = w.mission.expect("the mission it was drawn from");
        let items: usize = m.parts.iter().map(|x| x.items.len()).sum();
        assert!(items > 65_535, "{f:?}: {items} items");
    }
    let mut o = opts();
    o.max_items = 65_535;
    let out = dir.path().join("big.plan");
    match export(&p, Format::QgcPlan, &out, o) {
        Err(mission::MissionError::TooManyItems { count, limit }) => {
            assert!(count > limit && limit == 65_535, "{count} > {limit}")
        }
        other => panic!(
            "a .plan of that size must be refused: {:?}",
            other.map(|w| w.files)
        ),
    }
    assert!(!out.exists());
}

/// `--max-items` is checked before the plan is read (a 100 km² plan takes
/// seconds to load): a missing plan file is not what the error names.
#[test]
fn max_items_is_refused_before_the_plan_is_read() {
    for bad in ["5", "70000", "18446744073709551615"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_terracover"))
            .args([
                "export",
                "--plan",
                "/nonexistent/plan.json",
                "--format",
                "plan",
            ])
            .args(["--max-items", bad, "-o", "/nonexistent/x.plan"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--max-items: must be between 10 and 65535") && err.contains(bad),
            "{bad}: {err}"
        );
    }
}
