//! The real binary: `terracover render` on the bundled DEM writes a PNG of the
//! requested size, not blank, with red and blue pixels where the plan's
//! footprint centres and air points project.
#![cfg(feature = "gpu")]

mod render_common;

use std::process::Command;

use terracover::headless::decode_png;
use terracover::render::{ViewCamera, ViewPreset};
use terracover::scene::{self, LayerId, SceneOptions};

#[test]
fn render_writes_the_bundled_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shot.png");
    let (w, h) = (480u32, 320u32);
    let run = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "render",
            "--backend",
            "gl",
            "--view",
            "iso",
            "--width",
            &w.to_string(),
            "--height",
            &h.to_string(),
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    if !run.status.success()
        && stderr.contains("no graphics adapter")
        && std::env::var_os("CI").is_none()
    {
        eprintln!("skipping: {stderr}");
        return;
    }
    assert!(run.status.success(), "render failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("adapter"), "prints the adapter: {stdout}");
    let img = decode_png(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!((img.width, img.height), (w, h));
    // Not blank: many distinct colours.
    let mut colours: Vec<[u8; 4]> = img
        .rgba
        .chunks(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 500, "only {} colours", colours.len());
    // No temporary file is left beside the output.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

    // Where the points project, with the same plan and camera as the binary.
    let (plan, terrain) = render_common::bundled().unwrap();
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    let cam = ViewCamera::preset(ViewPreset::Iso, &s, w as f32 / h as f32);
    let m = cam.matrices(w as f32 / h as f32, &s.bounds);
    let near = |p: [f32; 3], want: &dyn Fn([u8; 4]) -> bool| {
        let Some(q) = m.project(p, w, h) else {
            return false;
        };
        let (cx, cy) = (q[0] as i64, q[1] as i64);
        (-2..=2).any(|dy| {
            (-2..=2).any(|dx| {
                let (x, y) = (cx + dx, cy + dy);
                x >= 0
                    && y >= 0
                    && x < w as i64
                    && y < h as i64
                    && want(img.pixel(x as u32, y as u32))
            })
        })
    };
    let red = |p: [u8; 4]| p[0] > 170 && p[1] < 80 && p[2] < 80;
    let blue = |p: [u8; 4]| p[2] > 170 && p[0] < 90 && p[1] < 150;
    let n = plan.waypoints.len();
    let blue_hits = s
        .points_of(LayerId::Air)
        .iter()
        .filter(|a| near(a.pos, &blue))
        .count();
    let red_hits = s
        .points_of(LayerId::Centres)
        .iter()
        .filter(|c| near(c.pos, &red))
        .count();
    assert!(
        blue_hits * 10 >= n * 9,
        "{blue_hits} of {n} air points are blue"
    );
    assert!(red_hits * 2 >= n, "{red_hits} of {n} centres are red");
}

/// `render --photo K`: the view through photo K, or exit 2 naming the range.
#[test]
fn render_looks_through_a_photo() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("photo.png");
    let run = |k: &str| {
        Command::new(env!("CARGO_BIN_EXE_terracover"))
            .args([
                "render",
                "--backend",
                "gl",
                "--width",
                "320",
                "--height",
                "200",
            ])
            .args(["--photo", k, "--out"])
            .arg(&out)
            .output()
            .unwrap()
    };
    let bad = run("100000");
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--photo") && err.contains("numbered 0 to"),
        "{err}"
    );
    assert!(!out.exists());

    let ok = run("5");
    let stderr = String::from_utf8_lossy(&ok.stderr);
    if !ok.status.success()
        && stderr.contains("no graphics adapter")
        && std::env::var_os("CI").is_none()
    {
        eprintln!("skipping: {stderr}");
        return;
    }
    assert!(ok.status.success(), "render --photo failed: {stderr}");
    let stdout = String::from_utf8_lossy(&ok.stdout);
    assert!(stdout.contains("through photo 5 of"), "{stdout}");
    let img = decode_png(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!((img.width, img.height), (320, 200));
    // The frame's amber outline is there.
    let amber = img
        .rgba
        .chunks(4)
        .filter(|p| p[0] >= 240 && p[1].abs_diff(200) <= 12 && p[2].abs_diff(60) <= 20)
        .count();
    assert!(amber > 300, "{amber} amber pixels");
}
