//! Finding the Python peers (pymavlink, MAVSDK, pyproj) and running them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The peers' Python: $TERRACOVER_PYTHON, else .venv-peers in the repo.
/// Missing: a failure under CI, a skip (None, with a message) elsewhere.
pub fn python() -> Option<PathBuf> {
    let p = std::env::var_os("TERRACOVER_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-peers/bin/python"));
    if p.exists() {
        return Some(p);
    }
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but the peers' Python {} is missing; create .venv-peers (see ../shared/peers/README.md)", p.display());
    }
    eprintln!(
        "skipping: no peers' Python at {} (set TERRACOVER_PYTHON or create .venv-peers)",
        p.display()
    );
    None
}

pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/peers")
        .join(name)
}

/// The shared MAVSDK vehicle.
pub fn vehicle_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers/mavsdk_vehicle.py")
}

/// Runs a peer script, returning its stdout parsed as JSON (last JSON line).
pub fn run_json(py: &Path, script: &Path, args: &[&str]) -> serde_json::Value {
    let out = Command::new(py)
        .arg(script)
        .args(args)
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{} {:?} failed: {}\n{}",
        script.display(),
        args,
        stdout,
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    serde_json::from_str(line).expect("JSON")
}

/// The terracover binary.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terracover"))
}

/// Runs terracover; (exit code, stdout, stderr).
pub fn run(args: &[&str]) -> (i32, String, String) {
    let o = bin().args(args).output().expect("run terracover");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs terracover, killing it past `limit`; (exit code, stdout, stderr), or
/// a panic naming the limit: a test fails rather than hangs.
pub fn run_limited(args: &[&str], limit: std::time::Duration) -> (i32, String, String) {
    use std::io::Read;
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run terracover");
    // Read both pipes on threads so a chatty child cannot block on them.
    let pipe = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = pipe(Box::new(child.stdout.take().unwrap()));
    let err = pipe(Box::new(child.stderr.take().unwrap()));
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for terracover") {
            break st;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "terracover {args:?} still running after {limit:?}; killed it\n{}{}",
                out.join().unwrap_or_default(),
                err.join().unwrap_or_default()
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    (
        status.code().unwrap_or(-1),
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    )
}

/// A free localhost UDP port.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Writes the bundled DEM's plan JSON into `dir`, returning its path.
pub fn bundled_plan(dir: &Path) -> PathBuf {
    let p = dir.join("plan.json");
    let (code, out, err) = run(&["plan", "-o", p.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    p
}
pub mod sitl;
