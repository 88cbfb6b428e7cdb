//! Upload to MAVSDK's MissionRawServer vehicle (../shared/peers/mavsdk_vehicle.py)
//! on localhost: directly, through a lossy duplicating relay, and with the
//! vehicle cut off mid-upload. Bounded: every loop and process has a deadline.

mod peers;

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

struct Vehicle {
    child: Child,
    port: u16,
}

impl Drop for Vehicle {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn vehicle(py: &std::path::Path, wait_s: u32) -> Vehicle {
    vehicle_with(py, &peers::vehicle_script(), wait_s, 8)
}

/// `linger_s`: how long the vehicle keeps serving after the mission arrived
/// (the read-back needs it).
fn vehicle_with(
    py: &std::path::Path,
    script: &std::path::Path,
    wait_s: u32,
    linger_s: u32,
) -> Vehicle {
    let port = peers::free_udp_port();
    let url = format!("udpin://127.0.0.1:{port}");
    Vehicle {
        child: spawn_vehicle(py, script, &url, wait_s, linger_s),
        port,
    }
}

/// The vehicle script listening on `url` (any MAVSDK connection URL).
fn spawn_vehicle(
    py: &std::path::Path,
    script: &std::path::Path,
    url: &str,
    wait_s: u32,
    linger_s: u32,
) -> Child {
    let child = Command::new(py)
        .arg(script)
        .args([url.to_string(), wait_s.to_string(), linger_s.to_string()])
        .stdout(Stdio::piped())
        .stderr(vehicle_log())
        .spawn()
        .expect("start the MAVSDK vehicle");
    std::thread::sleep(Duration::from_millis(800));
    child
}

/// The vehicle's stderr: discarded, or appended to $TERRACOVER_VEHICLE_LOG
/// (with MAVSDK_MISSION_TRANSFER_DEBUGGING=1 it logs every transfer step).
fn vehicle_log() -> Stdio {
    std::env::var_os("TERRACOVER_VEHICLE_LOG")
        .and_then(|p| {
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .ok()
        })
        .map_or_else(Stdio::null, Stdio::from)
}

/// The items the vehicle printed (JSON lines), up to its `done` line. The
/// MAVSDK process may linger after printing it, so this reads on a thread
/// with a deadline and the vehicle is killed on drop.
fn received(v: &mut Vehicle) -> Vec<serde_json::Value> {
    let out = v.child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            let done = line.starts_with("done");
            if tx.send(line).is_err() || done {
                break;
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut items = Vec::new();
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(line) if line.starts_with('{') => items.push(serde_json::from_str(&line).unwrap()),
            Ok(line) if line.starts_with("done") => break,
            Ok(line) => eprintln!("vehicle: {line}"),
            Err(_) => break,
        }
    }
    items
}

/// A UDP relay: front (the uploader's side) ⇄ back (to the vehicle). Drops
/// `drop` of the packets each way and sends `dup` of them twice; after
/// `cut_after` packets from the vehicle it forwards nothing more.
fn relay(
    vehicle_port: u16,
    drop: f64,
    dup: f64,
    cut_after: Option<usize>,
    stop: Arc<AtomicBool>,
) -> u16 {
    let front = UdpSocket::bind("127.0.0.1:0").unwrap();
    let back = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = front.local_addr().unwrap().port();
    let vehicle: SocketAddr = format!("127.0.0.1:{vehicle_port}").parse().unwrap();
    front
        .set_read_timeout(Some(Duration::from_millis(5)))
        .unwrap();
    back.set_read_timeout(Some(Duration::from_millis(5)))
        .unwrap();
    // A new loss pattern each run ($TERRACOVER_RELAY_SEED repeats one).
    let seed = std::env::var("TERRACOVER_RELAY_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        })
        | 1;
    eprintln!("relay: drop {drop}, duplicate {dup}, seed {seed}");
    std::thread::spawn(move || {
        let mut rng = seed;
        let mut rand = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut gcs: Option<SocketAddr> = None;
        let mut from_vehicle = 0usize;
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut buf = [0u8; 2048];
        while !stop.load(Ordering::Relaxed) && Instant::now() < deadline {
            if let Ok((n, from)) = front.recv_from(&mut buf) {
                gcs = Some(from);
                if rand() >= drop {
                    let _ = back.send_to(&buf[..n], vehicle);
                    if rand() < dup {
                        let _ = back.send_to(&buf[..n], vehicle);
                    }
                }
            }
            if let Ok((n, _)) = back.recv_from(&mut buf) {
                from_vehicle += 1;
                let cut = cut_after.is_some_and(|c| from_vehicle > c);
                if let (Some(g), false) = (gcs, cut) {
                    if rand() >= drop {
                        let _ = front.send_to(&buf[..n], g);
                        if rand() < dup {
                            let _ = front.send_to(&buf[..n], g);
                        }
                    }
                }
            }
        }
    });
    port
}

fn plan_file(dir: &std::path::Path) -> String {
    peers::bundled_plan(dir).to_str().unwrap().to_string()
}

fn check_received(items: &[serde_json::Value], wpl: &std::path::Path) {
    let text = std::fs::read_to_string(wpl).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split('\t').collect())
        .collect();
    assert_eq!(
        items.len(),
        rows.len(),
        "the vehicle holds exactly the mission"
    );
    for (it, r) in items.iter().zip(&rows) {
        assert_eq!(it["seq"].to_string(), r[0]);
        assert_eq!(it["frame"].to_string(), r[2]);
        assert_eq!(it["command"].to_string(), r[3]);
        for k in 0..4 {
            let want: f32 = r[4 + k].parse().unwrap();
            assert_eq!(
                it["params"][k].as_f64().unwrap() as f32,
                want,
                "seq {} param{}",
                r[0],
                k + 1
            );
        }
        let (x, y): (f64, f64) = (r[8].parse().unwrap(), r[9].parse().unwrap());
        let scale = if r[2] == "2" { 1.0 } else { 1e7 };
        assert_eq!(
            it["x"].as_i64().unwrap(),
            (x * scale).round() as i64,
            "seq {}",
            r[0]
        );
        assert_eq!(it["y"].as_i64().unwrap(), (y * scale).round() as i64);
        let z: f64 = r[10].parse().unwrap();
        assert!((it["z"].as_f64().unwrap() - z).abs() < 0.01);
    }
}

/// `terracover export --format waypoints -o wpl` with `flags`: the file the
/// vehicle's mission is checked against.
fn export_waypoints(wpl: &Path, flags: &[&str]) {
    let out = wpl.to_str().expect("a UTF-8 temporary path");
    let args = [&["export", "--format", "waypoints", "-o", out][..], flags].concat();
    let (code, o, e) = peers::run(&args);
    assert_eq!(code, 0, "{o}{e}");
}

#[test]
fn upload_to_mavsdk_vehicle_and_verify() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_file(dir.path());
    let wpl = dir.path().join("m.waypoints");
    let common = ["--plan", &plan, "--split"];
    export_waypoints(&wpl, &common);
    let mut v = vehicle(&py, 30);
    let t = Instant::now();
    let connect = format!("udpout:127.0.0.1:{}", v.port);
    let (code, o, e) = peers::run(
        &[
            &["upload", "--connect", &connect, "--part", "1"],
            &common[..],
        ]
        .concat(),
    );
    eprintln!("upload: {:.2} s wall\n{o}", t.elapsed().as_secs_f64());
    assert_eq!(code, 0, "{o}{e}");
    assert!(o.contains("verified them by read-back"), "{o}");
    // Not ArduPilot: the read-back is compared strictly, nothing normalised.
    assert!(!o.contains("ArduPilot"), "{o}");
    check_received(&received(&mut v), &dir.path().join("m-part1.waypoints"));
}

/// 20 % loss each way and 10 % duplicates, both directions. Two things made
/// this fail before (docs/mission.md, "Lossy links"): the client resent its
/// last item every timeout, and MAVSDK restarts its 0.5 s re-request timer on
/// every MISSION_ITEM_INT, even one it ignores, so a lost request was never
/// re-requested; and the vehicle script stopped serving 8 s after the upload,
/// before a lossy read-back was through. The timeout of 100 ms is a few
/// round trips of this relay; (30 + 1) × 100 ms outlasts MAVSDK's own give-up
/// (5 requests × 0.5 s), so a restart never lands in a live transfer.
#[test]
fn upload_through_a_lossy_relay_completes() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_file(dir.path());
    let wpl = dir.path().join("l.waypoints");
    let common = ["--plan", &plan, "--split", "--max-items", "150"];
    export_waypoints(&wpl, &common);
    // MAVSDK reports BUSY on a duplicated MISSION_COUNT (and the transfer
    // goes on); the shared script would stop there, this one waits for
    // SUCCESS and then serves the read-back until it is killed.
    let mut v = vehicle_with(&py, &peers::script("vehicle_until_success.py"), 90, 90);
    let stop = Arc::new(AtomicBool::new(false));
    let port = relay(v.port, 0.2, 0.1, None, stop.clone());
    let t = Instant::now();
    let connect = format!("udpout:127.0.0.1:{port}");
    let (code, o, e) = peers::run_limited(
        &[
            &[
                "upload",
                "--connect",
                &connect,
                "--part",
                "1",
                "--item-timeout-ms",
                "100",
                "--retries",
                "30",
            ],
            &common[..],
        ]
        .concat(),
        Duration::from_secs(90),
    );
    let took = t.elapsed().as_secs_f64();
    eprintln!("lossy upload: {took:.2} s wall\n{o}");
    stop.store(true, Ordering::Relaxed);
    let got = received(&mut v);
    assert_eq!(code, 0, "{o}{e}");
    assert!(o.contains("verified"), "{o}");
    assert!(took < 60.0, "took {took:.1} s");
    check_received(&got, &dir.path().join("l-part1.waypoints"));
}

#[test]
fn vehicle_gone_mid_upload_fails_clearly() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_file(dir.path());
    let v = vehicle(&py, 30);
    let stop = Arc::new(AtomicBool::new(false));
    let port = relay(v.port, 0.0, 0.0, Some(40), stop.clone());
    let connect = format!("udpout:127.0.0.1:{port}");
    let t = Instant::now();
    let (code, o, e) = peers::run(&[
        "upload",
        "--plan",
        &plan,
        "--split",
        "--part",
        "1",
        "--connect",
        &connect,
        "--item-timeout-ms",
        "300",
    ]);
    stop.store(true, Ordering::Relaxed);
    assert_eq!(code, 1, "{o}{e}");
    assert!(
        e.contains("no answer from the vehicle") && e.contains("upload"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(20));
    drop(v);
}

#[test]
fn no_vehicle_is_a_clear_error() {
    let port = peers::free_udp_port();
    let connect = format!("udpout:127.0.0.1:{port}");
    let t = Instant::now();
    let (code, _, e) = peers::run(&[
        "upload",
        "--connect",
        &connect,
        "--wait",
        "1",
        "--max-items",
        "5000",
    ]);
    assert_eq!(code, 1, "{e}");
    assert!(
        e.contains("no vehicle heartbeat on udpout:127.0.0.1"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(10));
}

/// A null-modem pair of pseudo-terminals (tests/peers/pty_bridge.py): what is
/// written to one end comes out of the other. Closed on drop.
struct PtyPair {
    child: Child,
    a: String,
    b: String,
}

impl Drop for PtyPair {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn pty_pair(py: &std::path::Path) -> PtyPair {
    let mut child = Command::new(py)
        .arg(peers::script("pty_bridge.py"))
        .arg("120")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the pty bridge");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .expect("the bridge prints its ends");
    let ends: serde_json::Value = serde_json::from_str(&line).expect("JSON ends");
    PtyPair {
        a: ends["a"].as_str().unwrap().to_string(),
        b: ends["b"].as_str().unwrap().to_string(),
        child,
    }
}

/// `--connect serial:` end to end without hardware: the MAVSDK vehicle opens
/// one end of a pty pair as `serial:///dev/pts/N:57600` (MAVSDK's own serial
/// connection), terracover the other end through the serialport crate.
#[test]
fn upload_over_serial_to_mavsdk_vehicle_and_verify() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_file(dir.path());
    let wpl = dir.path().join("s.waypoints");
    let common = ["--plan", &plan, "--split"];
    export_waypoints(&wpl, &common);
    let pty = pty_pair(&py);
    let mut v = Vehicle {
        child: spawn_vehicle(
            &py,
            &peers::vehicle_script(),
            &format!("serial://{}:57600", pty.a),
            30,
            8,
        ),
        port: 0,
    };
    let connect = format!("serial:{}:57600", pty.b);
    let t = Instant::now();
    let (code, o, e) = peers::run_limited(
        &[
            &["upload", "--connect", &connect, "--part", "1"],
            &common[..],
        ]
        .concat(),
        Duration::from_secs(60),
    );
    eprintln!(
        "serial upload: {:.2} s wall\n{o}",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(code, 0, "{o}{e}");
    assert!(o.contains("verified them by read-back"), "{o}");
    check_received(&received(&mut v), &dir.path().join("s-part1.waypoints"));
    drop(pty);
}

#[test]
fn missing_serial_device_is_bad_input() {
    let t = Instant::now();
    let (code, _, e) = peers::run(&[
        "upload",
        "--connect",
        "serial:/dev/terracover-no-such-tty:57600",
        "--max-items",
        "5000",
    ]);
    assert_eq!(code, 2, "{e}");
    assert!(
        e.contains("no such serial device /dev/terracover-no-such-tty"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(10));
}
