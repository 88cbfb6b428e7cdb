//! The real viewer window under Xvfb: it opens, renders a terrain view and the
//! panels (not a black window), and a slider driven by xdotool changes the
//! statistics (read from the `TERRACOVER_STATS_FILE` test hook).
//!
//! Skipped with a message when Xvfb, xdotool or ImageMagick is missing, unless
//! `CI` is set: then it fails (scripts/test installs them).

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
        .arg(path)
        .env("DISPLAY", display)
        .status()
        .expect("running import");
    assert!(st.success(), "import failed");
    decode_png(&std::fs::read(path).expect("screenshot file")).expect("screenshot PNG")
}

fn stat(text: &str, key: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(key)?.trim().parse().ok())
}

#[test]
fn window_renders_and_a_slider_changes_the_statistics() {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import"]
        .into_iter()
        .filter(|t| !have(t))
        .collect();
    if !missing.is_empty() {
        let msg = format!(
            "viewer window test: missing {missing:?} (apt-get install xvfb xdotool imagemagick)"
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
    let stats = dir.path().join("stats.txt");
    let log = std::fs::File::create(dir.path().join("app.log")).unwrap();
    let mut app = Guard(
        Command::new(env!("CARGO_BIN_EXE_terracover"))
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .env("TERRACOVER_STATS_FILE", &stats)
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
    wait_for("the first statistics", Duration::from_secs(60), || {
        std::fs::read_to_string(&stats).is_ok_and(|t| t.contains("side_overlap_slider"))
    });
    // Let a few frames render.
    std::thread::sleep(Duration::from_secs(3));
    let shot1 = screenshot(&display, &dir.path().join("shot1.png"));
    let img = &shot1;
    let (mut panel, mut terrain, mut black) = (0usize, 0usize, 0usize);
    let mut hist = std::collections::HashSet::new();
    for p in img.rgba.chunks(4) {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        if r < 8 && g < 8 && b < 8 {
            black += 1;
        }
        // egui's dark panels: grey, 20–40.
        if (18..=45).contains(&r) && (r - g).abs() < 4 && (r - b).abs() < 4 {
            panel += 1;
        }
        // The height ramp and shading: saturated, not grey.
        if (r.max(g).max(b) - r.min(g).min(b)) > 40 {
            terrain += 1;
        }
        hist.insert((r / 16, g / 16, b / 16));
    }
    let total = img.rgba.len() / 4;
    eprintln!(
        "window {win}: {total} px, black {black}, panel {panel}, terrain {terrain}, colours {}",
        hist.len()
    );
    assert!(black < total / 2, "mostly black");
    assert!(panel > total / 20, "no panel-coloured region");
    assert!(terrain > total / 20, "no terrain-coloured region");
    assert!(hist.len() > 50, "too few colours: {}", hist.len());

    // Drive a slider: the side overlap (in the left panel) by keyboard. Click
    // its handle's track, then the arrow keys step it.
    let before = std::fs::read_to_string(&stats).unwrap();
    let lines0 = stat(&before, "lines ").expect("lines in stats");
    xdotool(&display, &["windowactivate", "--sync", &win]);
    // The slider's rectangle comes from the test hook; its rail is the left
    // `slider_width` (100 points) of it. Drag from its left end to its right.
    let r: Vec<u32> = before
        .lines()
        .find_map(|l| l.strip_prefix("side_overlap_slider "))
        .expect("slider rectangle in the stats file")
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    let (x0, x1, y) = (r[0] + 3, r[0] + 97, (r[1] + r[3]) / 2);
    xdotool(
        &display,
        &[
            "mousemove",
            "--window",
            &win,
            &x0.to_string(),
            &y.to_string(),
        ],
    );
    xdotool(&display, &["mousedown", "1"]);
    for k in 1..=10 {
        let x = x0 + (x1 - x0) * k / 10;
        xdotool(
            &display,
            &[
                "mousemove",
                "--window",
                &win,
                &x.to_string(),
                &y.to_string(),
            ],
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    xdotool(&display, &["mouseup", "1"]);
    let mut after = before.clone();
    wait_for("changed statistics", Duration::from_secs(60), || {
        after = std::fs::read_to_string(&stats).unwrap_or_default();
        stat(&after, "side_overlap ").is_some_and(|v| v > 0.6)
    });
    let lines1 = stat(&after, "lines ").unwrap();
    eprintln!("lines {lines0} → {lines1}\n{after}");
    assert!(lines1 > lines0, "more side overlap gives more lines");
    // Once the new plan settles, the background analysis reports its coverage.
    wait_for("the coverage analysis", Duration::from_secs(60), || {
        after = std::fs::read_to_string(&stats).unwrap_or_default();
        // The coverage lines only ever describe the plan they are written with.
        stat(&after, "side_overlap ").is_some_and(|v| v > 0.6)
            && stat(&after, "seen_by_1 ").is_some()
    });

    let seen = stat(&after, "seen_by_1 ").unwrap();
    assert!(seen > 0.99, "coverage {seen} of the new plan\n{after}");

    // The camera view: the panel's button looks through photo 0, N steps to
    // photo 1, Esc goes back to the orbit view.
    let photo = |t: &str| {
        t.lines()
            .find_map(|l| l.strip_prefix("photo_view "))
            .map(str::to_string)
    };
    assert_eq!(photo(&after).as_deref(), Some("none"));
    let b: Vec<u32> = after
        .lines()
        .find_map(|l| l.strip_prefix("look_through_button "))
        .expect("the look-through button's rectangle in the stats file")
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    let (bx, by) = ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2);
    xdotool(
        &display,
        &[
            "mousemove",
            "--window",
            &win,
            &bx.to_string(),
            &by.to_string(),
        ],
    );
    xdotool(&display, &["click", "1"]);
    let mut now = String::new();
    let mut wait_photo = |want: &str| {
        wait_for(
            &format!("photo_view {want}"),
            Duration::from_secs(30),
            || {
                now = std::fs::read_to_string(&stats).unwrap_or_default();
                photo(&now).as_deref() == Some(want)
            },
        );
    };
    wait_photo("0");
    // The profile panel marks the photo looked through.
    let key = |t: &str, k: &str| {
        t.lines()
            .find_map(|l| l.strip_prefix(k).map(str::trim).map(str::to_string))
    };
    let cur = std::fs::read_to_string(&stats).unwrap_or_default();
    assert_ne!(
        key(&cur, "profile_photo_m ").as_deref(),
        Some("none"),
        "the profile does not mark photo 0:\n{cur}"
    );
    std::thread::sleep(Duration::from_secs(1));
    let img = screenshot(&display, &dir.path().join("photo.png"));
    // The photo's frame is outlined in amber (255, 200, 60), which the orbit view lacks.
    let amber = |img: &terracover::headless::Image| {
        img.rgba
            .chunks(4)
            .filter(|p| p[0] >= 240 && p[1].abs_diff(200) <= 12 && p[2].abs_diff(60) <= 20)
            .count()
    };
    let (framed, orbit) = (amber(&img), amber(&shot1));
    eprintln!("photo frame: {framed} amber pixels (orbit view {orbit})");
    assert!(
        framed > 500 && framed > 5 * orbit,
        "no photo frame on screen: {framed} amber pixels (orbit view {orbit})"
    );
    // Keys go to the view (Xvfb has no window manager: give the window the
    // X focus first, or the keys go nowhere).
    xdotool(&display, &["windowfocus", "--sync", &win]);
    xdotool(&display, &["key", "n"]);
    wait_photo("1");
    xdotool(&display, &["key", "Escape"]);
    wait_photo("none");

    // Hovering the profile panel marks that path point in the 3D view, in
    // cyan (0, 230, 255), which nothing else on screen uses.
    let before = screenshot(&display, &dir.path().join("before-hover.png"));
    let r: Vec<u32> = key(&now, "profile_plot ")
        .expect("the profile plot's rectangle in the stats file")
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    let (px, py) = (r[0] + (r[2] - r[0]) * 2 / 5, (r[1] + r[3]) / 2);
    xdotool(
        &display,
        &[
            "mousemove",
            "--window",
            &win,
            &px.to_string(),
            &py.to_string(),
        ],
    );
    wait_for("the profile cursor", Duration::from_secs(30), || {
        now = std::fs::read_to_string(&stats).unwrap_or_default();
        key(&now, "profile_cursor_m ").is_some_and(|v| v != "none")
    });
    // The cursor is the distance under the pointer, 2/5 along the plot.
    let num = |k: &str| -> f64 { key(&now, k).and_then(|v| v.parse().ok()).unwrap() };
    let (d, len) = (num("profile_cursor_m "), num("profile_length_m "));
    assert!(
        (d - 0.4 * len).abs() < 0.03 * len,
        "cursor at {d} m of {len} m, the pointer 2/5 along the plot"
    );
    std::thread::sleep(Duration::from_secs(1));
    let hovered = screenshot(&display, &dir.path().join("hover.png"));
    // In the 3D view only (the panel's key and header use cyan too).
    let v: Vec<usize> = key(&now, "view_rect ")
        .expect("the 3D view's rectangle in the stats file")
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    let cyan = |img: &terracover::headless::Image| {
        let w = img.width as usize;
        img.rgba
            .chunks(4)
            .enumerate()
            .filter(|(i, p)| {
                let (x, y) = (i % w, i / w);
                (v[0]..v[2]).contains(&x)
                    && (v[1]..v[3]).contains(&y)
                    && p[0] < 40
                    && p[1].abs_diff(230) <= 20
                    && p[2] >= 235
            })
            .count()
    };
    let (on, off) = (cyan(&hovered), cyan(&before));
    eprintln!("profile marker: {on} cyan pixels in the 3D view (before hovering {off})");
    assert!(
        on > 40 && on > 4 * off.max(1),
        "no profile marker in the 3D view: {on} cyan pixels (before hovering {off})"
    );
    drop(app);
}

/// `view --no-fly`: the window plans around the zones (the statistics hook
/// reports the analysis' no-fly check and the area not coverable) and draws
/// them red.
#[test]
fn window_plans_around_no_fly_zones_and_draws_them() {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import"]
        .into_iter()
        .filter(|t| !have(t))
        .collect();
    if !missing.is_empty() {
        let msg = format!("viewer zones window test: missing {missing:?}");
        assert!(std::env::var_os("CI").is_none(), "{msg}");
        eprintln!("skipping: {msg}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Another display number than the test above's (they may run together).
    let n = (200..300)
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
    // A zone file that cannot be read: a usage error naming it, no window.
    let bad = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args(["view", "--no-fly"])
        .arg(dir.path().join("missing.geojson"))
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("running terracover");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(err.contains("missing.geojson"), "{err}");
    let zones = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/geo/nofly_road.geojson");
    let stats = dir.path().join("stats.txt");
    let log = std::fs::File::create(dir.path().join("app.log")).unwrap();
    let mut app = Guard(
        Command::new(env!("CARGO_BIN_EXE_terracover"))
            .arg("view")
            .arg("--no-fly")
            .arg(&zones)
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .env("TERRACOVER_STATS_FILE", &stats)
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
    let text = loop {
        if let Ok(Some(st)) = app.0.try_wait() {
            panic!("terracover exited early ({st}):\n{}", applog());
        }
        let t = std::fs::read_to_string(&stats).unwrap_or_default();
        if t.contains("no_fly_ok") {
            break t;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(90),
            "no no-fly statistics:\n{t}\n{}",
            applog()
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(stat(&text, "no_fly_zones"), Some(2.0), "{text}");
    assert!(text.contains("no_fly_ok true"), "{text}");
    assert_eq!(stat(&text, "no_fly_violations"), Some(0.0), "{text}");
    assert!(
        stat(&text, "not_coverable_m2").is_some_and(|a| a > 0.0),
        "{text}"
    );
    // Hover the road's footprint: the window names the zone under the pointer.
    let px = |t: &str| -> Option<(i32, i32)> {
        let l = t.lines().find_map(|l| l.strip_prefix("zone0_px "))?;
        let mut it = l.split_whitespace().map(|v| v.parse::<i32>().ok());
        Some((it.next()??, it.next()??))
    };
    let (x, y) = px(&text).expect("zone0_px in the statistics");
    let win = xdotool(&display, &["search", "--name", "^terracover$"]);
    let win = win.lines().next().expect("the window").to_string();
    xdotool(&display, &["windowactivate", "--sync", &win]);
    // Two moves: the first enters the window, the second hovers.
    for d in [5, 0] {
        let (u, v) = ((x + d).to_string(), (y + d).to_string());
        xdotool(&display, &["mousemove", "--window", &win, &u, &v]);
        std::thread::sleep(Duration::from_millis(300));
    }
    let t1 = Instant::now();
    while !std::fs::read_to_string(&stats).is_ok_and(|t| t.contains("hover_zone road")) {
        assert!(
            t1.elapsed() < Duration::from_secs(20),
            "no zone hovered at ({x}, {y}):\n{}\n{}",
            std::fs::read_to_string(&stats).unwrap_or_default(),
            applog()
                .lines()
                .rev()
                .take(5)
                .collect::<Vec<_>>()
                .join("\n")
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // egui shows a tooltip once the pointer rests: a tiny move repaints it.
    std::thread::sleep(Duration::from_secs(1));
    let (u, v) = ((x + 1).to_string(), y.to_string());
    xdotool(&display, &["mousemove", "--window", &win, &u, &v]);
    std::thread::sleep(Duration::from_secs(1));
    let shot = screenshot(&display, &dir.path().join("zones.png"));
    // Around the road's footprint the wall tints the terrain red.
    let (w, h) = (shot.width as i32, shot.height as i32);
    let mut reddish = 0;
    for dy in -6..=6 {
        for dx in -20..=-8 {
            let (u, v) = ((x + dx).clamp(0, w - 1), (y + dy).clamp(0, h - 1));
            let p = shot.pixel(u as u32, v as u32);
            reddish += usize::from(i32::from(p[0]) > i32::from(p[1]) + 10);
        }
    }
    // The terrain there is green (red under green); the wall's
    // translucent hatch tints about a third of the patch now that the
    // profile panel takes the bottom of the window (52 of 169 measured).
    assert!(
        reddish > 30,
        "{reddish} of 169 pixels left of the zone's centre are red-tinted"
    );
    if let Ok(d) = std::env::var("TERRACOVER_KEEP_SHOTS") {
        let _ = std::fs::copy(
            dir.path().join("zones.png"),
            Path::new(&d).join("viewer-zones.png"),
        );
    }
}
