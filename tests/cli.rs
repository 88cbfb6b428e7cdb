//! The real binary: exit codes, messages that name the flag or file, outputs.

use std::process::Command;

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terracover"))
}

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("run terracover");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_exit_2_and_name_the_flag() {
    for (args, needle) in [
        (vec!["plan", "--front-overlap", "1.0"], "--front-overlap"),
        (vec!["plan", "--side-overlap", "-0.1"], "--side-overlap"),
        (vec!["plan", "--distance", "0"], "--distance"),
        (vec!["plan", "--camera", "hasselblad"], "--camera"),
        (vec!["plan", "--gsd", "-2"], "--gsd"),
        (vec!["plan", "--degree", "9"], "--degree"),
        (vec!["plan", "--speed", "0"], "--speed"),
        (vec!["plan", "--front-overlap", "abc"], "--front-overlap"),
        (vec!["plan", "--no-such-flag"], "--no-such-flag"),
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: message does not name {needle}: {err}"
        );
    }
}

#[test]
fn missing_and_broken_files_exit_2_and_name_the_file() {
    let (code, _, err) = run(&["plan", "--dem", "/nonexistent/dem.tif"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent/dem.tif"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.asc");
    std::fs::write(
        &bad,
        "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5\n",
    )
    .unwrap();
    let (code, _, err) = run(&["plan", "--dem", bad.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("broken.asc"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn plan_writes_the_documented_json_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.json");
    let (code, stdout, err) = run(&["plan", "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("waypoints"), "{stdout}");
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(plan["format"], "terracover-plan");
    assert_eq!(plan["version"], 1);
    assert_eq!(plan["crs"], "EPSG:32611");
    assert_eq!(plan["surface"]["kind"], "bspline");
    assert_eq!(plan["surface"]["mode"], "control-net");
    assert_eq!(plan["params"]["front_overlap"], 0.356);
    assert_eq!(plan["params"]["distance_m"], 15.0);
    for k in [
        "sensor_width_mm",
        "sensor_height_mm",
        "focal_length_mm",
        "image_width_px",
        "image_height_px",
    ] {
        assert!(plan["params"]["camera"][k].as_f64().unwrap() > 0.0, "{k}");
    }
    for k in [
        "polygon",
        "scan_edge",
        "opposite_vertex",
        "width_m",
        "line_bearing_deg",
    ] {
        assert!(!plan["cells"][0][k].is_null(), "cells[0].{k}");
    }
    let wps = plan["waypoints"].as_array().unwrap();
    assert!(wps.len() > 50);
    for k in [
        "cell",
        "line",
        "index",
        "footprint",
        "normal",
        "air",
        "heading_deg",
        "gimbal_pitch_deg",
        "gimbal_roll_deg",
        "optical_axis",
        "lat",
        "lon",
        "alt_amsl_m",
    ] {
        assert!(!wps[0][k].is_null(), "waypoints[0].{k}");
    }
    assert_eq!(
        plan["stats"]["waypoints"].as_u64().unwrap() as usize,
        wps.len()
    );
    assert_eq!(plan["altitude"]["frame"], "AMSL");
    // No temporary file is left beside the output.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn plan_to_stdout_is_pure_json() {
    let (code, stdout, err) = run(&["plan", "-o", "-", "--distance", "30"]);
    assert_eq!(code, 0, "{err}");
    let plan: Value = serde_json::from_str(&stdout).expect("stdout is JSON");
    assert_eq!(plan["params"]["distance_m"], 30.0);
    assert!(err.contains("waypoints"), "summary goes to stderr: {err}");
}

#[test]
fn gsd_sets_the_distance() {
    let (code, stdout, err) = run(&["plan", "-o", "-", "--gsd", "1.0"]);
    assert_eq!(code, 0, "{err}");
    let plan: Value = serde_json::from_str(&stdout).unwrap();
    assert!((plan["params"]["gsd_cm"].as_f64().unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn local_dem_plans_without_lat_lon() {
    // landlab's Hugo site: ESRI ASCII, no CRS, nodata around the edges.
    let dem = format!("{SHARED}/landlab_hugo_site.asc");
    let dir = tempfile::tempdir().unwrap();
    let area = dir.path().join("area.csv");
    // Inside the valid data of the 76×55, 10 m grid.
    std::fs::write(&area, "x,y\n330,160\n600,170\n610,380\n320,390\n").unwrap();
    let (code, stdout, err) = run(&[
        "plan",
        "--dem",
        &dem,
        "--area",
        area.to_str().unwrap(),
        "-o",
        "-",
    ]);
    assert_eq!(code, 0, "{err}");
    let plan: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(plan["crs"], "local");
    assert!(plan["waypoints"][0]["lat"].is_null());
}

#[cfg(feature = "gpu")]
#[test]
fn no_display_says_so_and_points_to_render() {
    for args in [vec![], vec!["view"]] {
        let out = bin()
            .args(&args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET")
            .output()
            .expect("run terracover");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("no display") && err.contains("terracover render"),
            "{args:?}: {err}"
        );
    }
}

/// `terracover plan -o - | head -c 100`: the reader goes away early; the
/// tool ends quietly (SIGPIPE, as cat does), with no error message or panic.
#[cfg(unix)]
#[test]
fn closed_stdout_ends_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = bin()
        .args(["plan", "-o", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run terracover");
    let mut stdout = child.stdout.take().expect("stdout");
    let mut first = [0u8; 100];
    stdout
        .read_exact(&mut first)
        .expect("the start of the JSON");
    assert!(
        first.starts_with(b"{"),
        "{:?}",
        String::from_utf8_lossy(&first)
    );
    drop(stdout);
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked") && !stderr.contains("error"),
        "stderr: {stderr}"
    );
    // The JSON (about 500 kB) outgrows the pipe's buffer, so the write
    // meets the closed pipe: SIGPIPE (13 on Linux and the BSDs).
    assert_eq!(out.status.signal(), Some(13), "{:?}", out.status);
}
