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

// Issue 15, item 5: one test per message.

#[test]
fn a_missing_file_prints_its_cause_once() {
    for args in [
        vec!["plan", "--dem", "/nonexistent/dem.tif"],
        vec!["plan", "--area", "/nonexistent/area.geojson"],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.matches("os error 2").count(), 1, "{args:?}: {err}");
        assert_eq!(
            err.matches("No such file or directory").count(),
            1,
            "{args:?}: {err}"
        );
    }
}

/// The DEM's extent as a message states it: the text after "DEM's extent ".
fn stated_extent(err: &str) -> &str {
    let i = err.find("DEM's extent ").expect("an extent") + "DEM's extent ".len();
    let rest = &err[i..];
    &rest[..=rest.find(')').expect("the CRS in parentheses")]
}

#[test]
fn an_area_outside_the_dem_gets_the_hint_of_its_format() {
    let dir = tempfile::tempdir().unwrap();
    // WGS 84 by definition: asking about the DEM's CRS would mislead.
    let gj = dir.path().join("far.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[10,45],[10.001,45],[10.001,45.001],[10,45.001],[10,45]]]}"#,
    )
    .unwrap();
    let (code, _, err) = run(&["plan", "--area", gj.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("WGS 84"), "{err}");
    assert!(!err.contains("in the DEM's CRS?"), "{err}");
    assert!(err.contains("lon -118."), "the DEM's own lon/lat: {err}");
    // CSV is x, y in the DEM's CRS: there the CRS is the question.
    let csv = dir.path().join("far.csv");
    std::fs::write(&csv, "0,0\n100,0\n100,100\n0,100\n").unwrap();
    let (code, _, err) = run(&["plan", "--area", csv.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("CSV area is x, y in the DEM's CRS (EPSG:32611)"),
        "{err}"
    );
    assert!(!err.contains("WGS 84"), "{err}");
}

#[test]
fn one_dem_has_one_extent_in_every_message() {
    let dir = tempfile::tempdir().unwrap();
    // Far from the bundled DEM: the bounding-box message.
    let far = dir.path().join("far.csv");
    std::fs::write(&far, "0,0\n100,0\n100,100\n0,100\n").unwrap();
    // One vertex beyond the DEM's east edge (x ≈ 383498.7): the vertex message.
    let part = dir.path().join("part.csv");
    std::fs::write(
        &part,
        "383300,3804200\n383600,3804200\n383400,3804400\n383300,3804400\n",
    )
    .unwrap();
    let (c1, _, e1) = run(&["plan", "--area", far.to_str().unwrap()]);
    let (c2, _, e2) = run(&["plan", "--area", part.to_str().unwrap()]);
    assert_eq!((c1, c2), (2, 2), "{e1}\n{e2}");
    assert!(e2.contains("vertex (383600.0, 3804200.0)"), "{e2}");
    assert_eq!(stated_extent(&e1), stated_extent(&e2), "{e1}\n{e2}");
}

#[test]
fn an_area_off_a_grid_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let asset = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/bigtujunga_crop.tif");
    let bytes = std::fs::read(asset).unwrap();
    // The header and the tags, but not the pixels: a whole read fails.
    let cut = dir.path().join("cut.tif");
    std::fs::write(&cut, &bytes[..1200]).unwrap();
    let far = dir.path().join("far.csv");
    std::fs::write(&far, "0,0\n100,0\n100,100\n0,100\n").unwrap();
    let (code, _, err) = run(&[
        "plan",
        "--dem",
        cut.to_str().unwrap(),
        "--area",
        far.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not meet the DEM's extent"), "{err}");
    assert!(err.contains("CSV area is x, y in the DEM's CRS"), "{err}");
    // The file is damaged: an area on it reads pixels, and says so.
    let (code, _, damaged) = run(&["plan", "--dem", cut.to_str().unwrap()]);
    assert_eq!(code, 2, "{damaged}");
    assert!(damaged.contains("cannot decode"), "{damaged}");
    // The header's extent is the one a whole read states (an area over the
    // east edge is read whole, and refused by its vertex).
    let part = dir.path().join("part.csv");
    std::fs::write(
        &part,
        "383300,3804200\n383600,3804200\n383400,3804400\n383300,3804400\n",
    )
    .unwrap();
    let (code, _, whole) = run(&["plan", "--dem", asset, "--area", part.to_str().unwrap()]);
    assert_eq!(code, 2, "{whole}");
    assert!(whole.contains("vertex"), "{whole}");
    assert_eq!(stated_extent(&err), stated_extent(&whole), "{err}\n{whole}");
}

#[test]
fn cell_counts_say_what_they_count() {
    let (code, out, err) = run(&["analyze"]);
    assert_eq!(code, 0, "{err}");
    // "… of the 13601 grid cells of 1.50 m inside the area …"
    let cov = out
        .lines()
        .find(|l| l.starts_with("coverage"))
        .expect("coverage line");
    let inside: usize = cov
        .split(" of the ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{cov}"));
    assert!(
        cov.contains("grid cells of") && cov.contains("inside the area"),
        "{cov}"
    );
    // "analysed N photos on a 1.50 m grid of M cells (K inside the area)": K
    // is the coverage line's count, M the whole grid's.
    let last = err
        .lines()
        .find(|l| l.starts_with("analysed"))
        .expect("{err}");
    let k: usize = last
        .split(" (")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{last}"));
    let m: usize = last
        .split(" grid of ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{last}"));
    assert_eq!(k, inside, "{last}\n{cov}");
    assert!(m > k, "{last}");
    assert!(last.contains("inside the area"), "{last}");
    let (_, out, _) = run(&["plan"]);
    assert!(out.contains("60×60 samples"), "{out}");
    assert!(out.contains("1 convex cell(s)"), "{out}");
}

#[test]
fn the_kml_says_which_north_each_heading_is_from() {
    let dir = tempfile::tempdir().unwrap();
    let kml = dir.path().join("m.kml");
    let (code, _, err) = run(&["export", "--format", "kml", "-o", kml.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&kml).unwrap();
    let n = text.matches("<description>line ").count();
    assert!(n > 0, "no air points");
    assert_eq!(
        text.matches("° true (").count(),
        n,
        "every air point says true"
    );
    assert_eq!(text.matches("° grid)").count(), n, "and grid beside it");
    let csv = dir.path().join("m.csv");
    let (code, _, err) = run(&["export", "--format", "csv", "-o", csv.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.contains(",heading_grid_deg,heading_true_deg,"),
        "{text}"
    );
}

#[test]
fn help_shows_defaults_and_groups_the_plan_flags() {
    let (code, help, _) = run(&["plan", "--help"]);
    assert_eq!(code, 0);
    let line = |flag: &str| {
        help.lines()
            .find(|l| l.trim_start().starts_with(flag))
            .unwrap_or_else(|| panic!("{flag} missing: {help}"))
            .to_string()
    };
    assert!(line("--distance").contains("[default: 15]"), "{help}");
    assert!(
        line("--camera").contains("[default: phantom4pro]"),
        "{help}"
    );
    // The headings, in order, each above its flags.
    let pos = |s: &str| {
        help.find(s)
            .unwrap_or_else(|| panic!("{s:?} missing: {help}"))
    };
    let heads = [
        "DEM and area:",
        "Photogrammetry:",
        "Camera:",
        "Flight:",
        "Surface:",
        "Safety:",
    ];
    for w in heads.windows(2) {
        assert!(pos(w[0]) < pos(w[1]), "{help}");
    }
    for (head, flag) in [
        ("DEM and area:", "--dem <FILE>"),
        ("Camera:", "--focal-mm"),
        ("Photogrammetry:", "--side-overlap"),
        ("Flight:", "--speed"),
        ("Surface:", "--degree"),
        ("Safety:", "--min-clearance"),
    ] {
        let h = pos(head);
        let f = pos(flag);
        let next = heads
            .iter()
            .map(|x| pos(x))
            .filter(|&p| p > h)
            .min()
            .unwrap_or(help.len());
        assert!(h < f && f < next, "{flag} not under {head}: {help}");
    }
    // --gsd still sets the distance although --distance has a default.
    let (code, out, err) = run(&["plan", "--gsd", "0.5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("GSD 0.500 cm/px"), "{out}");
    let (code, _, err) = run(&["plan", "--distance", "20", "--gsd", "0.5"]);
    assert_eq!(code, 2, "{err}");
}

#[cfg(feature = "gpu")]
#[test]
fn render_takes_dash_o_and_documents_its_size_flags() {
    let (code, help, _) = run(&["render", "--help"]);
    assert_eq!(code, 0);
    let line = |flag: &str| {
        help.lines()
            .find(|l| l.contains(flag))
            .unwrap_or_else(|| panic!("{flag} missing: {help}"))
            .to_string()
    };
    assert!(line("-o, --out <FILE>").contains("PNG"), "{help}");
    assert!(line("--width <PX>").contains("width in pixels"), "{help}");
    assert!(line("--height <PX>").contains("height in pixels"), "{help}");
}

/// DISPLAY names a server that is not there: the message says which display
/// failed and what to do, without winit's source path.
#[cfg(feature = "gpu")]
#[test]
fn an_unreachable_display_reads_plainly() {
    let display = ":187";
    assert!(!std::path::Path::new("/tmp/.X11-unix/X187").exists());
    let out = bin()
        .args(["view"])
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run terracover");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("DISPLAY=:187"), "{err}");
    assert!(err.contains("terracover render -o"), "{err}");
    assert!(!err.contains(".rs:"), "{err}");
    assert!(!err.contains("/.cargo/"), "{err}");
}
