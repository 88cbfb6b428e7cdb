//! One smoke test of the real viewer window under Xvfb: it opens, renders a
//! terrain view between the two panels (not a black window), and exits
//! cleanly when the window is closed. What the panels do is tested through
//! egui itself (tests/viewer_panels.rs).
//!
//! Skipped with a message when Xvfb, xdotool, ImageMagick or python3 (which
//! sends the close request) is missing, unless `CI` is set: then it fails
//! (scripts/test installs them).

#![cfg(feature = "gpu")]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use terracover::headless::decode_png;

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Kills the child when dropped, so a failing assertion leaves nothing running.
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_for(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn xdotool(display: &str, args: &[&str]) -> String {
    let out = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .output()
        .expect("running xdotool");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn screenshot(display: &str, path: &Path) -> terracover::headless::Image {
    let st = Command::new("import")
        .args(["-window", "root"])
        // RGBA whatever the picture: a black screen would be written grey.
        .arg(format!("PNG32:{}", path.display()))
        .env("DISPLAY", display)
        .status()
        .expect("running import");
    assert!(st.success(), "import failed");
    decode_png(&std::fs::read(path).expect("screenshot file")).expect("screenshot PNG")
}

/// Sends the window manager's close request (WM_DELETE_WINDOW), as a close
/// button would; Xvfb has no window manager, and xdotool's windowclose
/// destroys the window instead of asking.
const CLOSE: &str = r#"
import ctypes, sys
x = ctypes.cdll.LoadLibrary("libX11.so.6")
x.XOpenDisplay.restype = ctypes.c_void_p
x.XOpenDisplay.argtypes = [ctypes.c_char_p]
x.XInternAtom.restype = ctypes.c_ulong
x.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
x.XSendEvent.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_long, ctypes.c_void_p]
x.XFlush.argtypes = [ctypes.c_void_p]
class ClientMessage(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                ("display", ctypes.c_void_p), ("window", ctypes.c_ulong),
                ("message_type", ctypes.c_ulong), ("format", ctypes.c_int), ("l", ctypes.c_long * 5)]
class Event(ctypes.Union):
    _fields_ = [("xclient", ClientMessage), ("pad", ctypes.c_long * 24)]
d = x.XOpenDisplay(None)
assert d, "no display"
w = int(sys.argv[1])
e = Event()
e.xclient.type = 33  # ClientMessage
e.xclient.window = w
e.xclient.message_type = x.XInternAtom(d, b"WM_PROTOCOLS", 0)
e.xclient.format = 32
e.xclient.l[0] = x.XInternAtom(d, b"WM_DELETE_WINDOW", 0)
assert x.XSendEvent(d, w, 0, 0, ctypes.byref(e)), "XSendEvent failed"
x.XFlush(d)
"#;

#[test]
fn window_renders_the_view_and_both_panels_and_closes_cleanly() {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import", "python3"]
        .into_iter()
        .filter(|t| !have(t))
        .collect();
    if !missing.is_empty() {
        let msg = format!(
            "viewer window test: missing {missing:?} (apt-get install xvfb xdotool imagemagick python3)"
        );
        assert!(std::env::var_os("CI").is_none(), "{msg}");
        eprintln!("skipping: {msg}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A free display number: the first without a lock file.
    let n = (90..200)
        .find(|n| !Path::new(&format!("/tmp/.X{n}-lock")).exists())
        .expect("a free X display number");
    let display = format!(":{n}");
    let _xvfb = Guard(
        Command::new("Xvfb")
            .args([
                display.as_str(),
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting Xvfb"),
    );
    wait_for("Xvfb", Duration::from_secs(20), || {
        Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
    });
    let log = std::fs::File::create(dir.path().join("app.log")).unwrap();
    let mut app = Guard(
        Command::new(env!("CARGO_BIN_EXE_terracover"))
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .env(
                "WGPU_BACKEND",
                std::env::var("WGPU_BACKEND").unwrap_or("gl".into()),
            )
            .current_dir(dir.path())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .expect("starting terracover"),
    );
    let applog = || std::fs::read_to_string(dir.path().join("app.log")).unwrap_or_default();
    let t0 = Instant::now();
    let win = loop {
        if let Ok(Some(st)) = app.0.try_wait() {
            panic!("terracover exited early ({st}):\n{}", applog());
        }
        let w = xdotool(&display, &["search", "--name", "^terracover$"]);
        if let Some(id) = w.lines().next().filter(|l| !l.is_empty()) {
            break id.to_string();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no window:\n{}",
            applog()
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    // The first frames: until the terrain shows (software GL is slow to start).
    let t0 = Instant::now();
    let (img, counts) = loop {
        std::thread::sleep(Duration::from_secs(1));
        let img = screenshot(&display, &dir.path().join("shot.png"));
        let c = colours(&img);
        let total = img.rgba.len() / 4;
        if c.terrain > total / 20 || t0.elapsed() > Duration::from_secs(60) {
            break (img, c);
        }
    };
    let total = img.rgba.len() / 4;
    eprintln!("window {win}: {total} px, {counts:?}");
    assert!(counts.black < total / 2, "mostly black");
    assert!(counts.panel > total / 20, "no panel-coloured region");
    assert!(counts.terrain > total / 20, "no terrain-coloured region");
    assert!(counts.distinct > 50, "too few colours: {}", counts.distinct);
    // Both panels: egui's grey on the left and on the right of the view.
    let w = img.width as usize;
    let grey_at = |x0: usize, x1: usize| {
        img.rgba
            .chunks(4)
            .enumerate()
            .filter(|(i, p)| (x0..x1).contains(&(i % w)) && is_panel(p))
            .count()
    };
    let h = img.height as usize;
    assert!(grey_at(0, 200) > 200 * h / 2, "no left panel");
    assert!(grey_at(w - 200, w) > 200 * h / 2, "no tools panel");

    // Closing the window ends the process with success.
    let st = Command::new("python3")
        .args(["-c", CLOSE, &win])
        .env("DISPLAY", &display)
        .status()
        .expect("running python3");
    assert!(st.success(), "sending the close request failed");
    let t0 = Instant::now();
    let status = loop {
        if let Ok(Some(st)) = app.0.try_wait() {
            break st;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "still running 30 s after the close request:\n{}",
            applog()
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "exit {status}:\n{}", applog());
}

#[derive(Debug, Default)]
struct Colours {
    black: usize,
    panel: usize,
    terrain: usize,
    distinct: usize,
}

/// egui's dark panels: grey, 18–45.
fn is_panel(p: &[u8]) -> bool {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    (18..=45).contains(&r) && (r - g).abs() < 4 && (r - b).abs() < 4
}

fn colours(img: &terracover::headless::Image) -> Colours {
    let mut c = Colours::default();
    let mut hist = std::collections::HashSet::new();
    for p in img.rgba.chunks(4) {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        c.black += usize::from(r < 8 && g < 8 && b < 8);
        c.panel += usize::from(is_panel(p));
        // The height ramp and shading: saturated, not grey.
        c.terrain += usize::from((r.max(g).max(b) - r.min(g).min(b)) > 40);
        hist.insert((r / 16, g / 16, b / 16));
    }
    c.distinct = hist.len();
    c
}
