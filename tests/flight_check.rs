//! `terracover check-flight`: a flight's dataflash log against its plan, and
//! the reshoot plan.
//!
//! - Synthetic logs built here from a real plan (no peer): missed, displaced
//!   and mis-pointed photos, a cut and garbled log, bad input.
//! - ArduCopter SITL (../shared/peers/sitl): a flight interrupted by RTL after
//!   K triggers gives a reshoot of exactly the photos after K; the reshoot
//!   plan uploads as usual, and flying it completes the survey. Missions go
//!   up with `terracover upload`; the flights run through the shared harness
//!   (tests/peers/sitl.rs, instances 7 and 8, each in its own scratch
//!   folder, SITL killed on every path), and pymavlink's DFReader reads the
//!   same triggers as ours.

mod peers;

use peers::sitl::{Sitl, SitlOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Value;

// ---------------------------------------------------------------- helpers

/// A small plan on the bundled DEM (real SRTM terrain): 45 × 40 m, 15 photos,
/// gimbal roll within the SITL mount's ±30°.
fn tiny_plan(dir: &Path) -> PathBuf {
    let area = dir.join("area.csv");
    std::fs::write(
        &area,
        "x,y\n382500,3804200\n382545,3804200\n382545,3804240\n382500,3804240\n",
    )
    .unwrap();
    let plan = dir.join("plan.json");
    let (code, out, err) = peers::run(&[
        "plan",
        "--area",
        area.to_str().unwrap(),
        "--gimbal-roll",
        "30",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "plan: {out}\n{err}");
    plan
}

fn load(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Home for SITL and export: below the first photo, at the lowest ground
/// under any photo (SITL's ground is flat at home: every photo stays above it).
fn home_of(plan: &Value) -> (f64, f64, f64) {
    let w = plan["waypoints"].as_array().unwrap();
    let ground = w
        .iter()
        .map(|w| f(&w["alt_amsl_m"]) - f(&w["agl_m"]))
        .fold(f64::INFINITY, f64::min);
    (f(&w[0]["lat"]), f(&w[0]["lon"]), ground)
}

fn export_waypoints(plan: &Path, home: (f64, f64, f64), out: &Path) {
    let h = format!("{:.7},{:.7},{:.2}", home.0, home.1, home.2);
    let (code, o, e) = peers::run(&[
        "export",
        "--plan",
        plan.to_str().unwrap(),
        "--format",
        "waypoints",
        "--home",
        &h,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "export: {o}\n{e}");
}

fn check_flight(plan: &Path, log: &Path, dir: &Path) -> (i32, String, String, PathBuf, PathBuf) {
    let report = dir.join("report.json");
    let reshoot = dir.join("reshoot.json");
    let (code, out, err) = peers::run(&[
        "check-flight",
        "--plan",
        plan.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "-o",
        report.to_str().unwrap(),
        "--reshoot",
        reshoot.to_str().unwrap(),
    ]);
    (code, out, err, report, reshoot)
}

/// The true heading of each photo, from the exported mission: the param4 of
/// each NAV_WAYPOINT followed by a DO_DIGICAM_CONTROL.
fn true_headings(waypoints: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(waypoints).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split('\t').collect())
        .collect();
    rows.windows(2)
        .filter(|w| w[0][3] == "16" && w[1][3] == "203")
        .map(|w| w[0][7].parse().unwrap())
        .collect()
}

// ------------------------------------------------------ a dataflash writer

/// Writes dataflash logs with the layouts ArduCopter 4.7 declares for CAM
/// and MNT (ArduPilot libraries/AP_Camera/LogStructure.h, AP_Mount/LogStructure.h).
struct Log(Vec<u8>);

impl Log {
    fn new() -> Log {
        let mut l = Log(Vec::new());
        l.fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
        l.fmt(
            81,
            46,
            "CAM",
            "QBHIHLLeeeccC",
            "TimeUS,I,Img,GPSTime,GPSWeek,Lat,Lng,Alt,RelAlt,GPSAlt,R,P,Y",
        );
        l.fmt(
            83,
            48,
            "MNT",
            "QBfffffffff",
            "TimeUS,I,DRoll,Roll,DPitch,Pitch,DYawB,YawB,DYawE,YawE,Dist",
        );
        l
    }

    fn fmt(&mut self, t: u8, len: u8, name: &str, chars: &str, cols: &str) {
        self.0.extend([0xA3, 0x95, 128, t, len]);
        for (s, n) in [(name, 4), (chars, 16), (cols, 64)] {
            let mut b = s.as_bytes().to_vec();
            b.resize(n, 0);
            self.0.extend(b);
        }
    }

    /// A trigger at (lat, lon, alt) with a level vehicle at true yaw `yaw`,
    /// and the mount sample the camera logs with it.
    fn trigger(&mut self, t_us: u64, img: u16, ll: (f64, f64, f64), yaw: f64, mount: (f32, f32)) {
        let mut p = vec![0xA3, 0x95, 81];
        p.extend(t_us.to_le_bytes());
        p.push(0);
        p.extend(img.to_le_bytes());
        p.extend([0u8; 6]);
        p.extend(((ll.0 * 1e7).round() as i32).to_le_bytes());
        p.extend(((ll.1 * 1e7).round() as i32).to_le_bytes());
        p.extend(((ll.2 * 100.0).round() as i32).to_le_bytes());
        p.extend(2000i32.to_le_bytes());
        p.extend(((ll.2 * 100.0).round() as i32).to_le_bytes());
        p.extend(0i16.to_le_bytes());
        p.extend(0i16.to_le_bytes());
        p.extend(((yaw.rem_euclid(360.0) * 100.0).round() as u16).to_le_bytes());
        assert_eq!(p.len(), 46);
        self.0.extend(p);
        let mut m = vec![0xA3, 0x95, 83];
        m.extend(t_us.to_le_bytes());
        m.push(0);
        for v in [mount.0, mount.0, mount.1, mount.1, 0.0, 0.0, 0.0, 0.0, 0.0] {
            m.extend(v.to_le_bytes());
        }
        self.0.extend(m);
    }
}

/// Offsets a lat/lon by `east` metres (roughly: enough to move it 1 m).
fn east(lat: f64, lon: f64, m: f64) -> (f64, f64) {
    (lat, lon + m / (111_320.0 * lat.to_radians().cos()))
}

// --------------------------------------------- synthetic logs (no peer)

#[test]
fn synthetic_log_missed_displaced_and_mispointed_photos_are_reshot() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = tiny_plan(dir.path());
    let plan = load(&plan_path);
    let wps = plan["waypoints"].as_array().unwrap().clone();
    let n = wps.len();
    assert!(n >= 10, "{n} photos");
    let mission = dir.path().join("m.waypoints");
    export_waypoints(&plan_path, home_of(&plan), &mission);
    let headings = true_headings(&mission);
    assert_eq!(headings.len(), n);

    // Photos 2 and 5 missed, 8 a metre off, 9 with the gimbal 2° off in pitch.
    let write_log = |skip: &[usize], path: &Path, garbage: bool| {
        let mut log = Log::new();
        for (k, w) in wps.iter().enumerate() {
            if skip.contains(&k) {
                continue;
            }
            let (mut lat, mut lon) = (f(&w["lat"]), f(&w["lon"]));
            if k == 8 && !skip.is_empty() {
                (lat, lon) = east(lat, lon, 1.0);
            }
            let pitch =
                f(&w["gimbal_pitch_deg"]) - if k == 9 && !skip.is_empty() { 2.0 } else { 0.0 };
            let mount = (f(&w["gimbal_roll_deg"]) as f32, pitch as f32);
            log.trigger(
                10_000_000 + k as u64 * 1_000_000,
                k as u16 + 1,
                (lat, lon, f(&w["alt_amsl_m"])),
                headings[k],
                mount,
            );
            if garbage && k == 3 {
                log.0.extend([0x00, 0xA3, 0x95, 0x07, 0xFF]);
            }
        }
        if garbage {
            log.0.extend([0xA3, 0x95, 81, 1, 2, 3]); // a trigger cut by a crash
        }
        std::fs::write(path, &log.0).unwrap();
    };

    let bad = dir.path().join("bad.BIN");
    write_log(&[2, 5], &bad, true);
    let (code, out, err, report, reshoot) = check_flight(&plan_path, &bad, dir.path());
    assert_eq!(code, 1, "{out}\n{err}");
    let r = load(&report);
    assert_eq!(r["taken"], n - 2);
    assert_eq!(r["missed"], 2);
    assert_eq!(r["out_of_tolerance"], 2);
    assert_eq!(r["log_skipped_bytes"], 5);
    assert_eq!(r["log_truncated_bytes"], 6);
    let photos = r["photos"].as_array().unwrap();
    let p8 = &photos[8];
    assert!((f(&p8["horizontal_error_m"]) - 1.0).abs() < 0.02, "{p8}");
    assert!(p8["problems"][0]
        .as_str()
        .unwrap()
        .contains("from its air point"));
    let p9 = &photos[9];
    assert!((f(&p9["pitch_error_deg"]) + 2.0).abs() < 0.01, "{p9}");
    for (k, p) in photos.iter().enumerate() {
        if ![2, 5, 8, 9].contains(&k) {
            assert_eq!(p["within_tolerance"], true, "photo {k}: {p}");
            assert!(f(&p["heading_error_deg"]).abs() < 0.01, "photo {k}: {p}");
            assert!(f(&p["axis_error_deg"]) < 0.01, "photo {k}: {p}");
        }
    }
    // Coverage of what was taken is below the plan's, measured by the analysis.
    let seen = |k: &str| f(&r[k]["seen_by_at_least"]["2"]);
    assert!(seen("achieved_coverage") < seen("planned_coverage"));

    // The reshoot: exactly photos 2, 5, 8, 9, in order, re-indexed, as planned.
    let rs = load(&reshoot);
    let got: Vec<&Value> = rs["waypoints"].as_array().unwrap().iter().collect();
    assert_eq!(got.len(), 4);
    for (j, (&k, w)) in [2usize, 5, 8, 9].iter().zip(&got).enumerate() {
        assert_eq!(w["index"], j);
        assert_eq!(w["air"], wps[k]["air"], "reshoot {j} is photo {k}");
        assert_eq!(w["gimbal_pitch_deg"], wps[k]["gimbal_pitch_deg"]);
    }
    assert_eq!(rs["stats"]["photos"], 4);
    assert_eq!(r["reshoot"]["photos"], serde_json::json!([2, 5, 8, 9]));
    // …and exports as any plan.
    export_waypoints(&reshoot, home_of(&plan), &dir.path().join("r.waypoints"));
    assert_eq!(true_headings(&dir.path().join("r.waypoints")).len(), 4);

    // A flight as planned: exit 0, and the stale reshoot plan is removed.
    let good = dir.path().join("good.BIN");
    write_log(&[], &good, false);
    let (code, out, err, report, reshoot) = check_flight(&plan_path, &good, dir.path());
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(load(&report)["ok"], true);
    assert!(!reshoot.exists());
}

#[test]
fn bad_input_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let plan = tiny_plan(dir.path());
    let text = dir.path().join("notes.BIN");
    std::fs::write(&text, "this is not a log\n").unwrap();
    let (code, _, err, _, _) = check_flight(&plan, &text, dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("notes.BIN") && err.contains("not an ArduPilot dataflash log"),
        "{err}"
    );
    let missing = dir.path().join("missing.BIN");
    let (code, _, err, _, _) = check_flight(&plan, &missing, dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.BIN"), "{err}");
    let (code, _, err, _, _) = check_flight(&dir.path().join("nope.json"), &text, dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nope.json"), "{err}");
    let (code, _, err) = peers::run(&[
        "check-flight",
        "--plan",
        plan.to_str().unwrap(),
        "--log",
        text.to_str().unwrap(),
        "--tol-position=-1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--tol-position"), "{err}");
}

// ------------------------------------------------------------ SITL flights

/// SITL tests run one at a time (they share instance numbers 7 and 8).
static SITL_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Uploads `plan` with `terracover upload` (exit 0: verified by read-back)
/// to a fresh SITL from instance `instance` whose home is `home`, and flies
/// it, commanding RTL after `rtl_after` triggers; the harness's report (its
/// `log` is the dataflash log). None: skipped, a peer is missing.
fn fly(
    plan: &Path,
    home: (f64, f64, f64),
    dir: &Path,
    instance: u32,
    rtl_after: Option<usize>,
) -> Option<Value> {
    let mut o = SitlOptions::new(dir, instance, home);
    o.gimbal_roll = 30.0;
    o.rtl_after = rtl_after;
    o.timeout_s = 180;
    let sitl = Sitl::start(&o)?;
    let h = format!("{:.7},{:.7},{:.2}", home.0, home.1, home.2);
    let (code, out, err) = peers::run_limited(
        &[
            "upload",
            "--connect",
            &sitl.connect,
            "--plan",
            plan.to_str().unwrap(),
            "--home",
            &h,
        ],
        Duration::from_secs(90),
    );
    assert_eq!(code, 0, "upload: {out}\n{err}");
    let flown = sitl.fly();
    assert_eq!(flown["ok"], true, "flight failed: {flown}");
    Some(flown)
}

fn log_of(flown: &Value) -> PathBuf {
    PathBuf::from(flown["log"].as_str().expect("the flight's log path"))
}

/// pymavlink's DFReader over the same log: the CAM messages as [img, time_us, lat, lon, alt].
fn pymavlink_cams(py: &Path, log: &Path) -> Vec<[f64; 5]> {
    let code = "import sys, json\nfrom pymavlink import DFReader\nr = DFReader.DFReader_binary(sys.argv[1])\nout = []\nwhile True:\n    m = r.recv_match(type='CAM')\n    if m is None: break\n    out.append([m.Img, m.TimeUS, m.Lat, m.Lng, m.Alt])\nprint(json.dumps(out))\n";
    let o = Command::new(py)
        .arg("-c")
        .arg(code)
        .arg(log)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn sitl_interrupted_flight_reshoot_covers_exactly_the_missed_photos() {
    let (Some(py), Some(_)) = (peers::python(), peers::sitl::firmware()) else {
        return;
    };
    let _one = SITL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let plan_path = tiny_plan(dir.path());
    let plan = load(&plan_path);
    let n = plan["waypoints"].as_array().unwrap().len();
    let k = n / 2;
    let home = home_of(&plan);
    // Flight 1: RTL commanded after k triggers.
    let Some(flown) = fly(&plan_path, home, &dir.path().join("sitl7"), 7, Some(k)) else {
        return;
    };
    assert_eq!(flown["rtl_commanded"], true, "{flown}");
    let log1 = log_of(&flown);
    let (code, out, err, report, reshoot) = check_flight(&plan_path, &log1, dir.path());
    eprintln!("{out}");
    assert_eq!(code, 1, "{out}\n{err}");
    let r = load(&report);
    assert_eq!(r["taken"], k, "{out}");
    assert_eq!(r["missed"], n - k);
    assert_eq!(r["out_of_tolerance"], 0, "{out}");
    assert_eq!(r["extra_triggers"], 0);
    let want: Vec<usize> = (k..n).collect();
    assert_eq!(r["reshoot"]["photos"], serde_json::json!(want));
    // Our reader's triggers are pymavlink's.
    let cams = pymavlink_cams(&py, &log1);
    assert_eq!(cams.len(), k);
    for (p, c) in r["photos"].as_array().unwrap().iter().zip(&cams) {
        assert_eq!(f(&p["image"]), c[0]);
        assert!((f(&p["time_s"]) * 1e6 - c[1]).abs() < 1.0);
        let l = p["logged"].as_array().unwrap();
        assert!((f(&l[0]) - c[2]).abs() < 1e-9 && (f(&l[1]) - c[3]).abs() < 1e-9);
        assert!((f(&l[2]) - c[4]).abs() < 1e-6);
    }
    let rs = load(&reshoot);
    let wps = plan["waypoints"].as_array().unwrap();
    let got = rs["waypoints"].as_array().unwrap();
    assert_eq!(got.len(), n - k);
    for (j, w) in got.iter().enumerate() {
        assert_eq!(w["air"], wps[k + j]["air"]);
    }

    // Flight 2: the reshoot, uploaded as any plan and flown whole.
    let Some(flown2) = fly(&reshoot, home, &dir.path().join("sitl8"), 8, None) else {
        return;
    };
    assert_eq!(flown2["rtl_commanded"], false);
    let log2 = log_of(&flown2);
    let dir2 = dir.path().join("check2");
    std::fs::create_dir(&dir2).unwrap();
    let (code, out, err, report2, reshoot2) = check_flight(&reshoot, &log2, &dir2);
    eprintln!("{out}");
    assert_eq!(code, 0, "{out}\n{err}");
    let r2 = load(&report2);
    assert_eq!(r2["taken"], n - k);
    assert!(!reshoot2.exists());
    // The two flights together took every photo of the plan within tolerance.
    assert_eq!(f(&r["taken"]) + f(&r2["taken"]), n as f64);
}

#[test]
fn sitl_nadir_photos_take_the_mount_from_the_servo_outputs() {
    if peers::python().is_none() || peers::sitl::firmware().is_none() {
        return;
    }
    let _one = SITL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    // Flat ground (UTM 11N): every photo at pitch −90°, where MNT's Euler
    // roll is degenerate (seen: 0.00 while the servo corrects a 0.12° roll).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dem");
    std::fs::copy(fixtures.join("bt_aaigrid.prj"), d.join("flat.prj")).unwrap();
    let mut asc = "ncols 12\nnrows 9\nxllcorner 388313.65\nyllcorner 3801647.83\ncellsize 30\nNODATA_value -9999\n".to_string();
    for _ in 0..9 {
        asc += &["1200"; 12].join(" ");
        asc += "\n";
    }
    std::fs::write(d.join("flat.asc"), asc).unwrap();
    std::fs::write(
        d.join("area.csv"),
        "x,y\n388400,3801700\n388445,3801700\n388445,3801740\n388400,3801740\n",
    )
    .unwrap();
    let plan_path = d.join("plan.json");
    let (code, out, err) = peers::run(&[
        "plan",
        "--dem",
        d.join("flat.asc").to_str().unwrap(),
        "--area",
        d.join("area.csv").to_str().unwrap(),
        "-o",
        plan_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let plan = load(&plan_path);
    let n = plan["waypoints"].as_array().unwrap().len();
    assert!(plan["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .all(|w| (f(&w["gimbal_pitch_deg"]) + 90.0).abs() < 1e-6));
    let home = home_of(&plan);
    let Some(flown) = fly(&plan_path, home, &d.join("sitl7"), 7, None) else {
        return;
    };
    let (code, out, err, report, _) = check_flight(&plan_path, &log_of(&flown), d);
    eprintln!("{out}");
    assert_eq!(code, 0, "{out}\n{err}");
    let r = load(&report);
    assert_eq!(r["taken"], n);
    for p in r["photos"].as_array().unwrap() {
        assert_eq!(p["mount_source"], "RCOU", "{p}");
    }
    assert!(f(&r["max_errors"]["roll_deg"]) < 1.0 && f(&r["max_errors"]["pitch_deg"]) < 1.0);
}
