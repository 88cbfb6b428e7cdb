//! A pitch-only plan flown in the real ArduPilot firmware (ArduCopter SITL,
//! ../shared/peers/sitl) with a mount that has no roll servo (SERVO9_FUNCTION
//! 0, MNT1_ROLL_MIN/MAX 0): at each camera trigger the vehicle's true heading
//! is the photo's within 3° and the mount's pitch within 1°.
//!
//! SITL runs through tests/peers/sitl_fly.py (its protocol is in that file) on
//! instance 5 (MAVLink on tcp 5810–5813) in a scratch folder of its own; the
//! helper and the firmware are killed when the guard drops, also on a panic.

mod peers;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::Duration;

use serde_json::Value;

/// 60 m × 50 m on a slope of the bundled DEM (EPSG:32611): 6 photos at 30 m
/// whose headings are 15°–115° off their lines' courses.
const AREA: &str = "x,y\n382600,3804270\n382660,3804270\n382660,3804320\n382600,3804320\n";
const INSTANCE: u32 = 5;
/// Wall seconds for the helper's whole run.
const TIMEOUT_S: u64 = 150;

/// The SITL firmware, or None (a skip) outside CI when it is missing.
fn firmware() -> Option<PathBuf> {
    let p = std::env::var_os("TERRACOVER_SITL")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers/sitl"));
    if p.join("arducopter").exists() {
        return Some(p);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but the SITL firmware {} is missing",
        p.display()
    );
    eprintln!("skipping: no SITL firmware at {}", p.display());
    None
}

/// sitl_fly.py and its SITL, killed on drop.
struct Guard {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    dir: PathBuf,
}

impl Guard {
    fn next_json(&self) -> Value {
        let limit = Duration::from_secs(TIMEOUT_S + 30);
        let t = std::time::Instant::now();
        loop {
            let line = self
                .lines
                .recv_timeout(limit.saturating_sub(t.elapsed()))
                .unwrap_or_else(|e| {
                    panic!(
                        "sitl_fly.py gave no result ({e}); see {}",
                        self.dir.display()
                    )
                });
            if line.starts_with('{') {
                return serde_json::from_str(&line).expect("the helper's JSON");
            }
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        // EOF on stdin makes the helper stop SITL; then kill it, and the
        // firmware by the pid it wrote if that is still an arducopter.
        self.stdin.take();
        let t = std::time::Instant::now();
        while t.elapsed() < Duration::from_secs(10) && matches!(self.child.try_wait(), Ok(None)) {
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Ok(pid) = std::fs::read_to_string(self.dir.join("sitl.pid")) {
            let pid = pid.trim();
            let cmdline = Path::new("/proc").join(pid).join("cmdline");
            if pid.parse::<u32>().is_ok()
                && String::from_utf8_lossy(&std::fs::read(cmdline).unwrap_or_default())
                    .contains("arducopter")
            {
                let _ = Command::new("kill").args(["-9", pid]).status();
            }
        }
    }
}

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
    let Some(fw) = firmware() else { return };
    let Some(py) = peers::python() else { return };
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
    let sdir = dir.join("sitl");
    std::fs::create_dir_all(&sdir).unwrap();
    let mut child = Command::new(py)
        .arg(peers::script("sitl_fly.py"))
        .arg("--sitl")
        .arg(&fw)
        .arg("--dir")
        .arg(&sdir)
        .args([
            "--instance",
            &INSTANCE.to_string(),
            "--home",
            &format!("{home_arg},0"),
        ])
        .args(["--gimbal-pitch", "-90", "30", "--gimbal-roll", "0"])
        .args([
            "--param",
            "SERVO9_FUNCTION=0",
            "--timeout",
            &TIMEOUT_S.to_string(),
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start tests/peers/sitl_fly.py");
    let stdin = child.stdin.take();
    let stdout = child.stdout.take().expect("the helper's stdout");
    let (tx, lines) = channel();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    let mut g = Guard {
        child,
        stdin,
        lines,
        dir: sdir,
    };
    let ready = g.next_json();
    assert_eq!(ready["ready"], true, "SITL did not come up: {ready}");
    let connect = ready["connect"].as_str().expect("connect").to_string();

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
    if let Some(mut i) = g.stdin.take() {
        writeln!(i, "fly").expect("tell the helper to fly");
        g.stdin = Some(i);
    }
    let flight = g.next_json();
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
