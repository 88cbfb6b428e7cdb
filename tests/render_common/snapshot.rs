//! Snapshot comparison with golden PNGs under tests/snapshots/.
//!
//! - `UPDATE_SNAPSHOTS=1` rewrites goldens that differ (or are missing).
//! - A failure writes `name.new.png` and `name.diff.png` beside the golden
//!   (gitignored) and names the adapter.
//! - A missing golden is a failure.
//! - Goldens are made on GL / Mesa llvmpipe (EGL surfaceless), which is what
//!   [`headless`] asks for; with no adapter the test skips, except under `CI`.

use std::path::PathBuf;

use terracover::headless::{self, Headless, Image};
use terracover::render::BackendChoice;

/// The only tolerance of the snapshot tests.
///
/// A pixel fails when any channel differs by more than `channel`; the image
/// fails when more than `max_failed_fraction` of its pixels fail. Bounded by
/// what was measured: reruns on llvmpipe are byte-identical, GL and Vulkan
/// differ by 33 pixels in a 1080p frame (0.0016 %), so 0.05 % (38 pixels at
/// 320×240) absorbs rasteriser rounding but not a moved point (~30 pixels
/// each) or a changed colour. `channel` = 16 lets through 1-step rounding of
/// lighting and egui's text, not a change of ramp or marker colour.
pub fn tolerance() -> (u8, f64) {
    (16, 0.0005)
}

/// The headless renderer on the golden's backend, or None (skip) when this
/// machine has no adapter; under `CI` a missing adapter fails.
pub fn headless() -> Option<Headless> {
    match Headless::new(BackendChoice::Gl, true) {
        Ok(h) => Some(h),
        Err(e) if std::env::var_os("CI").is_some() => panic!("CI has no GL adapter: {e}"),
        Err(e) => {
            eprintln!("skipping: {e}");
            None
        }
    }
}

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots")
}

/// Compares `img` with golden `name`.png, failing with the adapter named.
pub fn check(name: &str, img: &Image, adapter: &str) {
    let golden = dir().join(format!("{name}.png"));
    let new = dir().join(format!("{name}.new.png"));
    let diff = dir().join(format!("{name}.diff.png"));
    let update = std::env::var("UPDATE_SNAPSHOTS").is_ok_and(|v| v == "1");
    let _ = std::fs::create_dir_all(dir());
    let old = std::fs::read(&golden)
        .ok()
        .map(|b| headless::decode_png(&b).expect("golden is a PNG"));
    let verdict = match &old {
        None => Err("no golden".to_string()),
        Some(g) => compare(g, img, &diff),
    };
    match verdict {
        Ok(()) => {
            let _ = std::fs::remove_file(&new);
            let _ = std::fs::remove_file(&diff);
        }
        Err(why) if update => {
            headless::write_png(&golden, img).unwrap();
            let _ = std::fs::remove_file(&new);
            let _ = std::fs::remove_file(&diff);
            eprintln!("updated {} ({why})", golden.display());
        }
        Err(why) => {
            headless::write_png(&new, img).unwrap();
            panic!(
                "snapshot {name}: {why}\n  golden {}\n  actual {}\n  diff   {}\n  adapter {adapter}\n  rerun with UPDATE_SNAPSHOTS=1 to accept",
                golden.display(),
                new.display(),
                diff.display()
            );
        }
    }
}

fn compare(golden: &Image, img: &Image, diff_path: &std::path::Path) -> Result<(), String> {
    if (golden.width, golden.height) != (img.width, img.height) {
        return Err(format!(
            "size {}×{} differs from the golden's {}×{}",
            img.width, img.height, golden.width, golden.height
        ));
    }
    let (channel, frac) = tolerance();
    let mut failed = 0usize;
    let mut diff = Vec::with_capacity(img.rgba.len());
    for (a, b) in golden.rgba.chunks(4).zip(img.rgba.chunks(4)) {
        let d = (0..4).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
        if d > channel {
            failed += 1;
            diff.extend_from_slice(&[255, 0, 255, 255]);
        } else {
            // The golden, dimmed, for context.
            diff.extend_from_slice(&[a[0] / 4, a[1] / 4, a[2] / 4, 255]);
        }
    }
    let total = (img.width * img.height) as usize;
    if failed as f64 > frac * total as f64 {
        let d = Image {
            width: img.width,
            height: img.height,
            rgba: diff,
        };
        let _ = headless::write_png(diff_path, &d);
        return Err(format!(
            "{failed} of {total} pixels differ by more than {channel} (budget {:.0})",
            frac * total as f64
        ));
    }
    Ok(())
}
