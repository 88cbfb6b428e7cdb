//! Flights in the real ArduPilot firmware (ArduCopter SITL, ../shared/peers/sitl):
//! a small plan on the bundled SRTM DEM is exported, uploaded with
//! `terracover upload` over TCP (exit 0, verified by read-back), flown in
//! AUTO, and checked against the dataflash log: one camera trigger per photo
//! in order, each within 0.5 m horizontally and vertically of its air point,
//! the mount at the planned pitch and roll within 1°, the true heading within
//! 3°, no failsafe, landed at home.
//!
//! SITL's ground is flat at its home altitude, which is set to the mission's
//! home elevation: AMSL altitudes are then flown as given, and relative ones
//! (`--frame relative`) land on the same AMSL heights, so both are checked
//! against the plan's `alt_amsl_m`.
//!
//! Each test has its own SITL instance (from 30 up), port and scratch folder;
//! at most two fly at once (the CI machine has two cores).

mod peers;

use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use peers::sitl::{Sitl, SitlOptions};
use serde_json::Value;

/// A 60 m × 50 m area of the bundled DEM (EPSG:32611) with its south-west
/// corner at (x, y), as area CSV.
fn area(x: u32, y: u32) -> String {
    format!(
        "x,y\n{x},{y}\n{},{y}\n{},{}\n{x},{}\n",
        x + 60,
        x + 60,
        y + 50,
        y + 50
    )
}
/// On a slope of about 20°: pitch −83…−87°, roll up to 10°.
const SLOPE: (u32, u32) = (382600, 3804270);
/// Near the DEM's north-east corner: photos within 0.2° of straight down.
const FLAT: (u32, u32) = (383300, 3805000);
/// Over a crest: with --min-clearance 31.4 (d = 30 m) two segments dip
/// below it between their photos, whose air points clear it (31.5 m and
/// more above the higher of surface and DEM), so via points go in; the
/// gimbal roll stays within the SITL mount's ±30° (19° at most).
const CREST: (u32, u32) = (382050, 3803550);
/// Camera-to-ground distance: 6 photos on two lines over AREA.
const DISTANCE: &str = "30";
/// The SITL gimbal's roll limit (its parameters are set to the plan's limits).
const ROLL_LIMIT: f64 = 30.0;

/// At most two SITL flights at once.
static SLOTS: (Mutex<usize>, Condvar) = (Mutex::new(0), Condvar::new());

struct Slot;
impl Slot {
    fn take() -> Slot {
        let (m, c) = &SLOTS;
        let mut n = m.lock().unwrap_or_else(|e| e.into_inner());
        while *n >= 2 {
            n = c.wait(n).unwrap_or_else(|e| e.into_inner());
        }
        *n += 1;
        Slot
    }
}
impl Drop for Slot {
    fn drop(&mut self) {
        let (m, c) = &SLOTS;
        *m.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
        c.notify_one();
    }
}

/// One flight: how the plan and mission are made, and what was measured.
struct Case<'a> {
    name: &'a str,
    area: (u32, u32),
    instance: u32,
    plan_args: &'a [&'a str],
    upload_args: &'a [&'a str],
    rtl_after: Option<usize>,
}

/// What a flight measured (printed for the report; some fields only so).
#[derive(Debug, Default)]
#[allow(dead_code)]
struct Figures {
    photos: usize,
    horiz_max: f64,
    horiz_median: f64,
    vert_max: f64,
    mount_max: f64,
    heading_max: f64,
    flight_wall_s: f64,
    upload_s: f64,
    vias: usize,
    /// Photos whose mount was read from the servo outputs (pitch < −89°).
    servo_checked: usize,
}

fn s(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("no number {k} in {v}"))
}

/// Metres east/north of b from a (local tangent plane; the points are
/// within a few hundred metres).
fn enu(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    const R: f64 = 6_371_008.8;
    let lat = (0.5 * (a.0 + b.0)).to_radians();
    (
        (b.1 - a.1).to_radians() * R * lat.cos(),
        (b.0 - a.0).to_radians() * R,
    )
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The UTM grid convergence at (lat, lon) for a zone's central meridian:
/// true bearing = grid bearing + γ (Snyder, Map Projections, eq. 8-15's
/// first term; well under 0.01° off at a survey's extent).
fn convergence_deg(crs: &str, lat: f64, lon: f64) -> f64 {
    let zone: f64 = crs
        .strip_prefix("EPSG:326")
        .or_else(|| crs.strip_prefix("EPSG:327"))
        .and_then(|z| z.parse().ok())
        .unwrap_or_else(|| panic!("the test knows UTM only, got {crs}"));
    let lon0 = -183.0 + 6.0 * zone;
    ((lon - lon0).to_radians().tan() * lat.to_radians().sin())
        .atan()
        .to_degrees()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Plans, uploads, flies and checks one case; returns the figures.
fn fly(c: &Case) -> Option<Figures> {
    // Skip (or fail under CI) before planning when a peer is missing.
    peers::sitl::firmware()?;
    peers::python()?;
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let area = dir.join("area.csv");
    std::fs::write(&area, self::area(c.area.0, c.area.1)).unwrap();
    let plan_path = dir.join("plan.json");
    let mut args = vec![
        "plan",
        "--area",
        area.to_str().unwrap(),
        "--distance",
        DISTANCE,
        "--gimbal-roll",
        "30",
        "-o",
        plan_path.to_str().unwrap(),
    ];
    args.extend_from_slice(c.plan_args);
    let (code, out, err) = peers::run(&args);
    assert_eq!(code, 0, "{}: plan failed\n{out}{err}", c.name);
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let wps = plan["waypoints"].as_array().expect("waypoints").clone();
    // Home: the ground below the first photo (the export's default), given
    // explicitly so SITL and the mission share it.
    let home = (
        s(&wps[0], "lat"),
        s(&wps[0], "lon"),
        s(&wps[0], "alt_amsl_m") - s(&wps[0], "agl_m"),
    );
    let home_arg = format!("{:.8},{:.8},{:.3}", home.0, home.1, home.2);
    let mut mission_args = vec!["--plan", plan_path.to_str().unwrap(), "--home", &home_arg];
    mission_args.extend_from_slice(c.upload_args);

    // The export must accept the same flags.
    let wpl = dir.join("mission.waypoints");
    let mut ex = vec![
        "export",
        "--format",
        "waypoints",
        "-o",
        wpl.to_str().unwrap(),
    ];
    ex.extend_from_slice(&mission_args);
    if let Some(p) = c.upload_args.iter().position(|a| *a == "--part") {
        // export writes every part; --part is upload's.
        ex.retain(|a| *a != "--part" && *a != c.upload_args[p + 1]);
    }
    let (code, out, err) = peers::run(&ex);
    assert_eq!(code, 0, "{}: export failed\n{out}{err}", c.name);

    let _slot = Slot::take();
    let mut o = SitlOptions::new(&dir.join("sitl"), c.instance, home);
    o.gimbal_roll = ROLL_LIMIT;
    o.rtl_after = c.rtl_after;
    let sitl = Sitl::start(&o)?;
    let mut up = vec!["upload", "--connect", &sitl.connect];
    up.extend_from_slice(&mission_args);
    let t = Instant::now();
    let (code, out, err) = peers::run_limited(&up, Duration::from_secs(120));
    let upload_s = t.elapsed().as_secs_f64();
    assert_eq!(code, 0, "{}: upload failed\n{out}{err}", c.name);
    assert!(out.contains("verified them by read-back"), "{out}");
    eprintln!("{}: upload output\n{out}", c.name);

    // Which photos this mission flies: "part i/n  waypoints a–b".
    let part_line = out
        .lines()
        .filter(|l| l.starts_with("part "))
        .nth(
            c.upload_args
                .iter()
                .position(|a| *a == "--part")
                .map_or(0, |p| c.upload_args[p + 1].parse::<usize>().unwrap() - 1),
        )
        .expect("the part line");
    let range: Vec<usize> = part_line
        .split("waypoints ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .map(|r| r.split('–').map(|n| n.trim().parse().unwrap()).collect())
        .expect("a waypoint range");
    let (first, last) = (range[0], range[1]);

    let flight = sitl.fly();
    let log_note = format!("log {}", flight["log"]);
    let checked = if flight["ok"] == Value::Bool(true) {
        check(c, &plan, &wps[first..=last], home, &flight)
    } else {
        Err(format!("the flight failed: {flight}"))
    };
    let mut f = checked.unwrap_or_else(|e| {
        // Keep the scratch folder (log, SITL output) of a failed flight.
        let kept = tmp.keep();
        panic!("{}: {e}\n{log_note}; kept {}", c.name, kept.display())
    });
    f.upload_s = upload_s;
    eprintln!("{}: {f:?}", c.name);
    Some(f)
}

/// The flight's log against the planned photos `wps`.
fn check(
    c: &Case,
    plan: &Value,
    wps: &[Value],
    home: (f64, f64, f64),
    flight: &Value,
) -> Result<Figures, String> {
    let cams = flight["cam"].as_array().ok_or("no cam list")?;
    let expected = c.rtl_after.unwrap_or(wps.len());
    if cams.len() != expected {
        return Err(format!(
            "{} camera triggers for {expected} photos",
            cams.len()
        ));
    }
    let crs = plan["crs"].as_str().ok_or("plan without crs")?;
    let mut horiz = Vec::new();
    let mut f = Figures {
        photos: cams.len(),
        flight_wall_s: s(flight, "flight_wall_s"),
        ..Default::default()
    };
    for (k, (cam, w)) in cams.iter().zip(wps).enumerate() {
        let cm = &cam["cam"];
        // In order: the k-th trigger is nearest the k-th photo's air point.
        let p = (s(cm, "Lat"), s(cm, "Lng"));
        let d = |w: &Value| {
            let e = enu((s(w, "lat"), s(w, "lon")), p);
            e.0.hypot(e.1)
        };
        let nearest = wps
            .iter()
            .enumerate()
            .min_by(|a, b| d(a.1).total_cmp(&d(b.1)))
            .map(|(i, _)| i);
        if nearest != Some(k) {
            return Err(format!(
                "trigger {k} is nearest photo {nearest:?}: out of order"
            ));
        }
        let h = d(w);
        let v = (s(cm, "Alt") - s(w, "alt_amsl_m")).abs();
        if h > 0.5 || v > 0.5 {
            return Err(format!(
                "photo {k}: {h:.2} m horizontally, {v:.2} m vertically from its air point"
            ));
        }
        horiz.push(h);
        f.horiz_max = f.horiz_max.max(h);
        f.vert_max = f.vert_max.max(v);

        // Mount, earth frame: the servo gimbal holds body-frame angles equal
        // to the demand minus the vehicle's attitude (AP_Mount_Servo), so
        // body angle + vehicle attitude is the achieved earth-frame angle
        // (exact to first order; the vehicle hovers within a degree of level).
        let att = &cam["att"];
        let (ar, ap) = (s(att, "Roll"), s(att, "Pitch"));
        if ar.abs() > 5.0 || ap.abs() > 5.0 {
            return Err(format!(
                "photo {k}: vehicle attitude {ar:.1}°/{ap:.1}° at the trigger"
            ));
        }
        let plan_pitch = s(w, "gimbal_pitch_deg");
        let plan_roll = s(w, "gimbal_roll_deg");
        // At −90° the logged mount roll is degenerate: use the servo outputs.
        let (br, bp) = if plan_pitch < -89.0 {
            f.servo_checked += 1;
            (s(cam, "servo_roll_deg"), s(cam, "servo_pitch_deg"))
        } else {
            (s(&cam["mnt"], "Roll"), s(&cam["mnt"], "Pitch"))
        };
        let (mr, mp) = (br + ar, bp + ap);
        let me = (mr - plan_roll).abs().max((mp - plan_pitch).abs());
        if me > 1.0 {
            return Err(format!(
                "photo {k}: mount roll {mr:.2}° pitch {mp:.2}°, planned {plan_roll:.2}° / {plan_pitch:.2}°"
            ));
        }
        f.mount_max = f.mount_max.max(me);

        // Heading: the plan's is from grid north; the vehicle's from true north.
        let truth = s(w, "heading_deg") + convergence_deg(crs, s(w, "lat"), s(w, "lon"));
        let he = angle_diff(s(cm, "Y"), truth);
        if he > 3.0 {
            return Err(format!(
                "photo {k}: heading {:.2}°, planned {truth:.2}° true",
                s(cm, "Y")
            ));
        }
        f.heading_max = f.heading_max.max(he);
    }
    f.horiz_median = median(&mut horiz);

    // Via points (clearance) between the photos flown: passed within 0.5 m.
    let track = flight["track"].as_array().ok_or("no track")?;
    let (i0, i1) = (
        s(&wps[0], "index") as i64,
        s(&wps[wps.len() - 1], "index") as i64,
    );
    for v in plan["via"].as_array().into_iter().flatten() {
        let Some(after) = v["after_index"].as_i64() else {
            continue;
        };
        if after < i0 || after >= i1 || (c.rtl_after.is_some_and(|k| after as usize + 1 >= k)) {
            continue;
        }
        let (la, lo, alt) = (
            s(v, "lat"),
            s(v, "lon"),
            v["position"][2].as_f64().ok_or("via altitude")?,
        );
        let miss = track
            .iter()
            .map(|p| {
                let e = enu((la, lo), (s(p, "Lat"), s(p, "Lng")));
                e.0.hypot(e.1).hypot(s(p, "Alt") - alt)
            })
            .fold(f64::INFINITY, f64::min);
        // The track is sampled at 2 Hz at 5 m/s: 1.25 m between a sample
        // and the via at worst, plus the tracking error.
        if miss > 1.75 {
            return Err(format!(
                "via after photo {after}: the track passes {miss:.2} m from it"
            ));
        }
        f.vias += 1;
    }

    // No failsafe: no ERR record, no failsafe text, no mode change but the test's.
    if let Some(e) = flight["err"].as_array().filter(|e| !e.is_empty()) {
        return Err(format!("ERR records in the log: {e:?}"));
    }
    let texts = flight["msg"].as_array().ok_or("no msg list")?;
    if let Some(t) = texts
        .iter()
        .filter_map(Value::as_str)
        .find(|t| t.to_lowercase().contains("failsafe"))
    {
        return Err(format!("failsafe: {t}"));
    }
    let allowed: &[i64] = if c.rtl_after.is_some() {
        &[4, 3, 6]
    } else {
        &[4, 3]
    };
    for m in flight["modes"].as_array().ok_or("no modes")? {
        let mode = m["Mode"].as_i64().unwrap_or(-1);
        if !allowed.contains(&mode) {
            return Err(format!(
                "mode {mode} entered (GUIDED 4, AUTO 3, RTL 6 only): {m}"
            ));
        }
    }
    if c.rtl_after.is_some() {
        let rtl = flight["modes"]
            .as_array()
            .into_iter()
            .flatten()
            .any(|m| m["Mode"].as_i64() == Some(6));
        if !rtl || flight["rtl_commanded"] != Value::Bool(true) {
            return Err("the interrupted flight never entered RTL".into());
        }
    }
    // Landed at home (the helper returns once the vehicle disarmed).
    let last = &flight["last_pos"];
    let e = enu((home.0, home.1), (s(last, "Lat"), s(last, "Lng")));
    let dz = s(last, "Alt") - home.2;
    if e.0.hypot(e.1) > 1.5 || dz.abs() > 0.5 {
        return Err(format!(
            "landed {:.2} m from home, {dz:.2} m above it",
            e.0.hypot(e.1)
        ));
    }
    Ok(f)
}

#[test]
fn amsl_mission_flies_as_planned() {
    fly(&Case {
        name: "amsl",
        area: SLOPE,
        instance: 30,
        plan_args: &[],
        upload_args: &[],
        rtl_after: None,
    });
}

#[test]
fn relative_frame_flies_the_same_heights() {
    fly(&Case {
        name: "relative",
        area: SLOPE,
        instance: 32,
        plan_args: &[],
        upload_args: &["--frame", "relative"],
        rtl_after: None,
    });
}

#[test]
fn image_start_capture_triggers_the_camera() {
    fly(&Case {
        name: "capture",
        area: SLOPE,
        instance: 34,
        plan_args: &[],
        upload_args: &["--trigger", "capture"],
        rtl_after: None,
    });
}

#[test]
fn second_part_of_a_split_mission() {
    fly(&Case {
        name: "split",
        area: SLOPE,
        instance: 36,
        plan_args: &[],
        upload_args: &["--split", "--max-items", "16", "--part", "2"],
        rtl_after: None,
    });
}

#[test]
fn straight_down_photos_checked_on_the_servo_outputs() {
    let f = fly(&Case {
        name: "straight-down",
        area: FLAT,
        instance: 38,
        plan_args: &[],
        upload_args: &[],
        rtl_after: None,
    });
    if let Some(f) = f {
        assert!(
            f.servo_checked > 0,
            "no photo below −89°: the case does not test the servo path"
        );
    }
}

#[test]
fn clearance_vias_are_flown() {
    let f = fly(&Case {
        name: "vias",
        area: CREST,
        instance: 40,
        plan_args: &["--min-clearance", "31.4"],
        upload_args: &[],
        rtl_after: None,
    });
    if let Some(f) = f {
        assert!(
            f.vias > 0,
            "no via between the photos: the case does not test vias"
        );
    }
}

#[test]
fn interrupted_flight_returns_after_three_photos() {
    fly(&Case {
        name: "interrupted",
        area: SLOPE,
        instance: 42,
        plan_args: &[],
        upload_args: &[],
        rtl_after: Some(3),
    });
}

/// Whether a process is still running (a zombie counts as gone).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|st| {
            !st.rsplit(')')
                .next()
                .unwrap_or("")
                .trim_start()
                .starts_with('Z')
        })
        .unwrap_or(false)
}

fn gone_within(pid: u32, secs: u64) -> bool {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(secs) {
        if !alive(pid) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

#[test]
fn sitl_dies_with_its_guard_and_with_its_helper() {
    let tmp = tempfile::tempdir().unwrap();
    let home = (34.3733, -118.2766, 1100.0);
    // Dropped without flying (as on a test's panic): the firmware goes.
    let Some(s) = Sitl::start(&SitlOptions::new(&tmp.path().join("a"), 44, home)) else {
        return;
    };
    let fw = s.firmware_pid().expect("sitl.pid");
    assert!(alive(fw));
    drop(s);
    assert!(
        gone_within(fw, 5),
        "SITL {fw} still running after the guard dropped"
    );
    // The helper killed outright (SIGKILL, no cleanup): the firmware goes too.
    let s = Sitl::start(&SitlOptions::new(&tmp.path().join("b"), 46, home)).expect("second SITL");
    let fw = s.firmware_pid().expect("sitl.pid");
    let st = std::process::Command::new("kill")
        .args(["-9", &s.helper_pid().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    assert!(gone_within(fw, 5), "SITL {fw} outlived its killed helper");
}

/// Upload only (no flight): `--end land` and a fractional hover put more of
/// ArduPilot's normalisations through the read-back (NAV_LAND param4, the
/// hold in whole seconds); each is a note, and the upload verifies.
#[test]
fn land_end_and_fractional_hold_upload_verifies() {
    let Some(_) = peers::sitl::firmware() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let area_csv = dir.join("area.csv");
    std::fs::write(&area_csv, area(SLOPE.0, SLOPE.1)).unwrap();
    let plan = dir.join("plan.json");
    let (code, out, err) = peers::run(&[
        "plan",
        "--area",
        area_csv.to_str().unwrap(),
        "--distance",
        DISTANCE,
        "--gimbal-roll",
        "30",
        "--hover",
        "1.5",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let p: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let w = &p["waypoints"][0];
    let home = (s(w, "lat"), s(w, "lon"), s(w, "alt_amsl_m") - s(w, "agl_m"));
    let _slot = Slot::take();
    let Some(sitl) = Sitl::start(&SitlOptions::new(&dir.join("sitl"), 48, home)) else {
        return;
    };
    let home_arg = format!("{:.8},{:.8},{:.3}", home.0, home.1, home.2);
    let (code, out, err) = peers::run_limited(
        &[
            "upload",
            "--connect",
            &sitl.connect,
            "--plan",
            plan.to_str().unwrap(),
            "--home",
            &home_arg,
            "--end",
            "land",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("verified them by read-back"), "{out}");
    for rule in ["NAV_LAND param2-3", "whole seconds", "keep no frame"] {
        let n = out
            .lines()
            .filter(|l| l.starts_with("note") && l.contains(rule))
            .count();
        assert_eq!(n, 1, "one note for {rule:?}:\n{out}");
    }
    assert!(sitl.stop()["ok"] == Value::Bool(true));
}
