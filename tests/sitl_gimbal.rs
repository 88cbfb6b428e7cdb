//! A pitch-only plan flown in the real ArduPilot firmware (ArduCopter SITL,
//! ../shared/peers/sitl) with a mount that has no roll servo (SERVO9_FUNCTION
//! 0, MNT1_ROLL_MIN/MAX 0): at each camera trigger the vehicle's true heading
//! is the photo's within 3° and the mount's pitch within 1°.
//!
//! SITL runs through tests/peers/sitl_fly.py (its protocol is in that file) on
//! instance 5 (MAVLink on tcp 5810–5813) in a scratch folder of its own; the
//! helper and the firmware are killed when the guard drops, also on a panic.

mod peers;

use std::time::Duration;

use peers::sitl::{Sitl, SitlOptions};
use serde_json::Value;

/// 60 m × 50 m on a slope of the bundled DEM (EPSG:32611): 6 photos at 30 m
/// whose headings are 15°–115° off their lines' courses.
const AREA: &str = "x,y\n382600,3804270\n382660,3804270\n382660,3804320\n382600,3804320\n";
const INSTANCE: u32 = 5;
/// Wall seconds for the helper's whole run.
const TIMEOUT_S: u64 = 150;

fn num(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("no number {k} in {v}"))
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// UTM grid convergence (true = grid + γ), Snyder eq. 8-15's first term.
fn convergence_deg(zone: f64, lat: f64, lon: f64) -> f64 {
    let lon0 = -183.0 + 6.0 * zone;
    ((lon - lon0).to_radians().tan() * lat.to_radians().sin())
        .atan()
        .to_degrees()
}

#[test]
fn pitch_only_gimbal_without_a_roll_servo_flies_its_headings() {
    if peers::sitl::firmware().is_none() || peers::python().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let area = dir.join("area.csv");
    std::fs::write(&area, AREA).unwrap();
    let plan_path = dir.join("plan.json");
    let plan_s = plan_path.to_str().unwrap();
    let (code, out, err) = peers::run(&[
        "plan",
        "--area",
        area.to_str().unwrap(),
        "--distance",
        "30",
        "--gimbal",
        "pitch-only",
        "--gimbal-roll",
        "0",
        "-o",
        plan_s,
    ]);
    assert_eq!(code, 0, "plan failed\n{out}{err}");
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    assert_eq!(plan["params"]["gimbal"]["mode"], "pitch-only");
    let wps = plan["waypoints"].as_array().expect("waypoints").clone();
    assert!(wps.len() >= 4, "{} photos", wps.len());
    // The case must turn the vehicle off its course, or it tests nothing.
    let off_course = wps
        .iter()
        .filter(|w| angle_diff(num(w, "heading_deg"), num(w, "course_deg")) > 10.0)
        .count();
    assert!(
        off_course >= wps.len() / 2,
        "{off_course} of {} photos off course",
        wps.len()
    );
    let zone: f64 = plan["crs"]
        .as_str()
        .and_then(|c| c.strip_prefix("EPSG:326"))
        .and_then(|z| z.parse().ok())
        .expect("a UTM north CRS");

    let home = (
        num(&wps[0], "lat"),
        num(&wps[0], "lon"),
        num(&wps[0], "alt_amsl_m") - num(&wps[0], "agl_m"),
    );
    let home_arg = format!("{:.8},{:.8},{:.3}", home.0, home.1, home.2);
    let mut o = SitlOptions::new(&dir.join("sitl"), INSTANCE, home);
    o.gimbal_roll = 0.0;
    o.timeout_s = TIMEOUT_S;
    o.params = vec!["SERVO9_FUNCTION=0".into()];
    let Some(sitl) = Sitl::start(&o) else { return };
    let connect = sitl.connect.clone();

    let (code, out, err) = peers::run_limited(
        &[
            "upload",
            "--connect",
            &connect,
            "--plan",
            plan_s,
            "--home",
            &home_arg,
        ],
        Duration::from_secs(90),
    );
    assert_eq!(code, 0, "upload failed\n{out}{err}");
    let flight = sitl.fly();
    assert_eq!(flight["ok"], true, "flight failed: {flight}");
    // The mount really has no roll: the parameters the firmware flew with.
    let params = &flight["params"];
    assert_eq!(params["SERVO9_FUNCTION"].as_f64(), Some(0.0), "{params}");
    assert_eq!(
        (
            params["MNT1_ROLL_MIN"].as_f64(),
            params["MNT1_ROLL_MAX"].as_f64()
        ),
        (Some(0.0), Some(0.0))
    );

    let cams = flight["cam"].as_array().expect("cam list");
    assert_eq!(cams.len(), wps.len(), "one trigger per photo");
    let (mut worst_h, mut worst_p) = (0.0f64, 0.0f64);
    for (k, (cam, w)) in cams.iter().zip(&wps).enumerate() {
        let truth = num(w, "heading_deg") + convergence_deg(zone, num(w, "lat"), num(w, "lon"));
        let he = angle_diff(num(&cam["cam"], "Y"), truth);
        // Earth-frame pitch: the servo mount holds body angles = demand −
        // attitude, so body pitch + vehicle pitch (nearly level at the hold).
        // Near −90° the logged mount angles are degenerate: the servo's.
        let att_pitch = num(&cam["att"], "Pitch");
        let plan_pitch = num(w, "gimbal_pitch_deg");
        let body = if plan_pitch < -89.0 {
            num(cam, "servo_pitch_deg")
        } else {
            num(&cam["mnt"], "Pitch")
        };
        let pe = (body + att_pitch - plan_pitch).abs();
        eprintln!("photo {k}: heading {:.2}° (planned {truth:.2}° true), pitch {:.2}° (planned {plan_pitch:.2}°)", num(&cam["cam"], "Y"), body + att_pitch);
        assert!(he <= 3.0, "photo {k}: heading off by {he:.2}°");
        assert!(pe <= 1.0, "photo {k}: mount pitch off by {pe:.2}°");
        worst_h = worst_h.max(he);
        worst_p = worst_p.max(pe);
    }
    eprintln!(
        "pitch-only SITL flight: {} triggers, heading within {worst_h:.2}°, pitch within {worst_p:.2}°, flight {} s wall",
        cams.len(),
        flight["flight_wall_s"]
    );
}
