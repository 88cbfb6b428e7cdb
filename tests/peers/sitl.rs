//! ArduCopter SITL as a test peer, through tests/peers/sitl_fly.py: start it
//! in a scratch folder, upload over its TCP link, fly, read the log.
//!
//! ```ignore
//! let Some(s) = Sitl::start(&SitlOptions::new(dir, 30, home)) else { return };
//! // terracover upload --connect s.connect …
//! let flight = s.fly();          // GUIDED, arm, AUTO, until disarmed
//! ```
//! The SITL process is killed when the [`Sitl`] is dropped (also on a
//! panic): the Python helper first, then the firmware by the pid it wrote.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::Duration;

use serde_json::Value;

/// The SITL firmware folder: $TERRACOVER_SITL, else ../shared/peers/sitl.
/// Missing: a failure under CI, a skip (None, with a message) elsewhere.
pub fn firmware() -> Option<PathBuf> {
    let p = std::env::var_os("TERRACOVER_SITL")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers/sitl"));
    if p.join("arducopter").exists() {
        return Some(p);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "CI is set but the ArduCopter SITL firmware {} is missing (see ../shared/peers/sitl/README.md)",
            p.join("arducopter").display()
        );
    }
    eprintln!(
        "skipping: no SITL firmware at {} (set TERRACOVER_SITL)",
        p.display()
    );
    None
}

/// How to start and fly.
#[derive(Debug, Clone)]
pub struct SitlOptions {
    pub dir: PathBuf,
    /// First instance to try (-I); the helper takes the first free one from here.
    pub instance: u32,
    /// LAT,LON,ALT_AMSL: SITL's home, and its flat ground.
    pub home: (f64, f64, f64),
    pub gimbal_pitch: (f64, f64),
    pub gimbal_roll: f64,
    /// Command RTL after this many camera triggers (an interrupted flight).
    pub rtl_after: Option<usize>,
    /// Wall seconds for the helper's whole run (start, upload wait, flight).
    pub timeout_s: u64,
    /// Extra NAME=VALUE parameters.
    pub params: Vec<String>,
}

impl SitlOptions {
    pub fn new(dir: &Path, instance: u32, home: (f64, f64, f64)) -> SitlOptions {
        SitlOptions {
            dir: dir.to_path_buf(),
            instance,
            home,
            gimbal_pitch: (-90.0, 30.0),
            gimbal_roll: 30.0,
            rtl_after: None,
            timeout_s: 240,
            params: Vec::new(),
        }
    }
}

/// A running SITL, ready for an upload on `connect`.
pub struct Sitl {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    dir: PathBuf,
    timeout: Duration,
    /// tcp:127.0.0.1:PORT for `terracover upload --connect`.
    pub connect: String,
    pub instance: u64,
    /// The helper's "ready" line.
    pub ready: Value,
}

impl Sitl {
    /// Starts SITL and waits until it is ready; None (skipped) without the
    /// firmware or the peers' Python outside CI.
    pub fn start(o: &SitlOptions) -> Option<Sitl> {
        let fw = firmware()?;
        let py = super::python()?;
        std::fs::create_dir_all(&o.dir).expect("scratch dir");
        let mut cmd = Command::new(py);
        cmd.arg(super::script("sitl_fly.py"))
            .arg("--sitl")
            .arg(&fw)
            .arg("--dir")
            .arg(&o.dir)
            .args(["--instance", &o.instance.to_string()])
            .args([
                "--home",
                &format!("{:.8},{:.8},{:.3},0", o.home.0, o.home.1, o.home.2),
            ])
            .args([
                "--gimbal-pitch",
                &o.gimbal_pitch.0.to_string(),
                &o.gimbal_pitch.1.to_string(),
            ])
            .args(["--gimbal-roll", &o.gimbal_roll.to_string()])
            .args(["--timeout", &o.timeout_s.to_string()]);
        if let Some(k) = o.rtl_after {
            cmd.args(["--rtl-after", &k.to_string()]);
        }
        for p in &o.params {
            cmd.args(["--param", p]);
        }
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start tests/peers/sitl_fly.py");
        let stdin = child.stdin.take();
        let out = child.stdout.take().expect("helper stdout");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let mut s = Sitl {
            child,
            stdin,
            lines,
            dir: o.dir.clone(),
            timeout: Duration::from_secs(o.timeout_s + 30),
            connect: String::new(),
            instance: 0,
            ready: Value::Null,
        };
        let ready = s.next_json();
        assert_eq!(
            ready["ready"],
            Value::Bool(true),
            "SITL did not come up: {ready}"
        );
        s.connect = ready["connect"].as_str().expect("connect").to_string();
        s.instance = ready["instance"].as_u64().expect("instance");
        s.ready = ready;
        Some(s)
    }

    /// The helper's process id.
    pub fn helper_pid(&self) -> u32 {
        self.child.id()
    }

    /// The firmware's process id (from the helper's sitl.pid).
    pub fn firmware_pid(&self) -> Option<u32> {
        std::fs::read_to_string(self.dir.join("sitl.pid"))
            .ok()
            .and_then(|p| p.trim().parse().ok())
    }

    /// The helper's next JSON line, within the run's timeout.
    fn next_json(&mut self) -> Value {
        let t = std::time::Instant::now();
        loop {
            let left = self.timeout.saturating_sub(t.elapsed());
            let line = self.lines.recv_timeout(left).unwrap_or_else(|e| {
                panic!(
                    "sitl_fly.py gave no result ({e}); see {}",
                    self.dir.display()
                )
            });
            if line.starts_with('{') {
                return serde_json::from_str(&line).expect("helper JSON");
            }
        }
    }

    /// Flies the uploaded mission and returns the helper's report: `ok`,
    /// `log` (the .BIN path), `cam` (per trigger: CAM, ATT, MNT, RCOU, servo
    /// angles), `modes`, `err`, `msg`, `last_pos`, `texts`, `flight_wall_s`.
    pub fn fly(mut self) -> Value {
        self.say("fly");
        let r = self.next_json();
        let _ = self.child.wait();
        r
    }

    /// Stops SITL without flying; returns the helper's report.
    pub fn stop(mut self) -> Value {
        self.say("stop");
        let r = self.next_json();
        let _ = self.child.wait();
        r
    }

    fn say(&mut self, word: &str) {
        if let Some(mut i) = self.stdin.take() {
            let _ = writeln!(i, "{word}");
        }
    }
}

impl Drop for Sitl {
    fn drop(&mut self) {
        // Closing stdin makes the helper stop SITL itself; killing it is the
        // fallback, and the firmware's own pid the last resort.
        self.stdin.take();
        let t = std::time::Instant::now();
        while t.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Ok(pid) = std::fs::read_to_string(self.dir.join("sitl.pid")) {
            let pid = pid.trim();
            if pid.parse::<u32>().is_ok() && Path::new("/proc").join(pid).join("cmdline").exists() {
                let cmdline =
                    std::fs::read(Path::new("/proc").join(pid).join("cmdline")).unwrap_or_default();
                if String::from_utf8_lossy(&cmdline).contains("arducopter") {
                    let _ = Command::new("kill").args(["-9", pid]).status();
                }
            }
        }
    }
}
