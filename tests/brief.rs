//! Issue 15, item 4: `terracover brief` writes one self-contained HTML page;
//! headless Chromium (Debian's chromium, installed by scripts/test) renders
//! it: its images decode (the page's own check says so in the DOM), the
//! briefing's text is there, and a screenshot shows a page, not a blank.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terracover"))
}

/// A Chromium process that is killed if the test ends before it does.
struct Browser(Child);

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn chromium() -> PathBuf {
    let p = PathBuf::from("/usr/bin/chromium");
    assert!(
        p.exists(),
        "headless Chromium is needed: apt-get install chromium (scripts/test installs it)"
    );
    p
}

/// Runs Chromium headless on `page` with `args`, returning its stdout; its
/// own empty profile and no background networking (the machine has none).
fn run_chromium(page: &Path, args: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let mut cmd = Command::new(chromium());
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--virtual-time-budget=5000",
    ])
    .arg(format!("--user-data-dir={}", profile.path().display()))
    .args(args)
    .arg(format!("file://{}", page.display()))
    .stdout(Stdio::piped())
    .stderr(Stdio::null());
    let mut b = Browser(cmd.spawn().expect("start chromium"));
    let mut out = b.0.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).ok();
        s
    });
    let t0 = Instant::now();
    loop {
        if let Some(st) = b.0.try_wait().unwrap() {
            assert!(st.success(), "chromium failed: {st}");
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(90),
            "chromium did not finish"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    reader.join().unwrap()
}

#[test]
fn the_briefing_page_renders_in_chromium_with_its_images_and_text() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let page = dir.path().join("brief.html");
    let out = bin()
        .args(["plan", "-o", plan.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let mut args = vec![
        "brief",
        "--plan",
        plan.to_str().unwrap(),
        "-o",
        page.to_str().unwrap(),
        "--battery-min",
        "6",
    ];
    // Without the renderer there is no 3D view to embed.
    if !cfg!(feature = "gpu") {
        args.push("--no-3d");
    }
    let xdg = tempfile::tempdir().unwrap();
    let out = bin()
        .args(&args)
        .env("XDG_RUNTIME_DIR", xdg.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: every image is a data URI, nothing is fetched.
    let imgs = html.matches("<img ").count();
    let want = if cfg!(feature = "gpu") { 4 } else { 3 };
    assert_eq!(imgs, want);
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), imgs);
    assert!(!html.contains("http://") && !html.contains("https://"));

    let dom = run_chromium(&page, &["--dump-dom"]);
    assert!(
        dom.contains(&format!("images loaded: {imgs} of {imgs}")),
        "the page's image check: {}",
        dom.split("img-check")
            .nth(1)
            .unwrap_or("missing")
            .chars()
            .take(80)
            .collect::<String>()
    );
    for text in [
        "Field briefing",
        "Altitudes and takeoff",
        "AMSL (MAV_FRAME_GLOBAL, 0)",
        "EGM96",
        "Takeoff (home)",
        "1 of 6",
        "6 of 6",
        "Gimbal must roll ±",
        "Camera: phantom4pro",
        "Checklist",
        "Warnings (",
        "min 10.0 m above the ground (limit 5.0 m)",
    ] {
        assert!(
            dom.contains(text),
            "{text:?} missing from the rendered page"
        );
    }

    let shot = dir.path().join("shot.png");
    let arg = format!("--screenshot={}", shot.display());
    run_chromium(&page, &[&arg, "--window-size=1200,3600"]);
    let img = image::open(&shot).unwrap();
    assert_eq!((img.width(), img.height()), (1200, 3600));
    let n = usize::from(img.color().channel_count());
    let px = img.as_bytes();
    let total = px.len() / n;
    // The maps and the profile are colour; text and tables are grey.
    let colour = px
        .chunks(n)
        .filter(|p| {
            let (mx, mn) = (p[..3].iter().max().unwrap(), p[..3].iter().min().unwrap());
            mx - mn > 60
        })
        .count();
    assert!(colour > total / 20, "{colour} colour pixels of {total}");
}
