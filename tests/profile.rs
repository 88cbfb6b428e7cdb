//! Issue 15, item 3: the elevation and clearance profile along the flown path
//! (analysis::profile, data) and its PNG (plot::profile, `analyze --profile-png`).

use std::path::Path;
use std::process::Command;

use terracover::analysis::{self, profile, AnalysisOptions};
use terracover::dem::Dem;
use terracover::geo::Polygon;
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

/// The DEM's own bilinear height at (x, y), from its nodes (not through
/// the terrain model).
fn bilinear(d: &Dem, x: f64, y: f64) -> f64 {
    let fc = (x - d.x0) / d.dx;
    let fr = (d.y0 - y) / d.dy;
    let (c0, r0) = (fc.floor() as usize, fr.floor() as usize);
    let (tx, ty) = (fc - c0 as f64, fr - r0 as f64);
    let top = d.at(c0, r0) * (1.0 - tx) + d.at(c0 + 1, r0) * tx;
    let bottom = d.at(c0, r0 + 1) * (1.0 - tx) + d.at(c0 + 1, r0 + 1) * tx;
    top * (1.0 - ty) + bottom * ty
}

fn bundled() -> (Dem, Terrain, plan::Plan, analysis::Analysis) {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    (dem, t, p, a)
}

#[test]
fn the_profile_follows_the_checked_path_over_the_dem() {
    let (dem, t, p, a) = bundled();
    let c = &a.report.clearance;
    let parts = [0, 150, 300];
    let pr = profile::profile(&t, &p, c, &parts);
    assert!(pr.samples.len() > 2 * p.waypoints.len());
    // Distance never goes back; it ends at the whole plan-view length.
    for w in pr.samples.windows(2) {
        assert!(w[1].distance_m >= w[0].distance_m, "{w:?}");
    }
    let last = pr.samples.last().unwrap();
    assert!((last.distance_m - pr.length_m).abs() < 1e-9);
    assert!(pr.length_m > p.stats.path_length_m * 0.9, "{}", pr.length_m);
    // The terrain is the DEM's own height where the profile says DEM, and the
    // surface within the deviation the analysis reports.
    let mut n = 0;
    for s in &pr.samples {
        if let Some(z) = s.dem_m {
            assert!((z - bilinear(&dem, s.x, s.y)).abs() < 1e-6, "{s:?}");
            n += 1;
        }
        if let (Some(z), Some(g)) = (s.surface_m, s.dem_m) {
            assert!((z - g).abs() < 5.0, "{s:?}");
        }
    }
    assert!(n > pr.samples.len() / 2, "DEM heights at {n} samples");
    // The same minimum clearance as the analysis, to the sample.
    assert!(
        (pr.min_clearance_m - c.min_clearance_m).abs() < 1e-9,
        "profile {} vs analysis {}",
        pr.min_clearance_m,
        c.min_clearance_m
    );
    assert!((pr.max_agl_m - c.max_agl_m).abs() < 1e-9);
    // Every photo once, in flight order, at its air point's altitude.
    assert_eq!(pr.photos.len(), p.waypoints.len());
    for (k, m) in pr.photos.iter().enumerate() {
        assert_eq!(m.index, Some(k));
        assert!((m.altitude_m - p.waypoints[k].air[2]).abs() < 1e-9);
    }
    // Part boundaries at their first photos (part 1 marks nothing).
    assert_eq!(pr.part_starts_m.len(), 2);
    assert_eq!(pr.part_starts_m[0], pr.photos[150].distance_m);
    assert_eq!(pr.part_starts_m[1], pr.photos[300].distance_m);
}

/// Big Tujunga's valley case (tests/safety.rs): the return leg follows the
/// terrain through vias, which the profile marks where they are flown.
#[test]
fn vias_are_marked_where_they_are_flown() {
    let dem = terracover::dem::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/dem/srtm_bigtujunga30m_utm11.tif"
    )))
    .unwrap();
    let area = Polygon::new(vec![
        [385403.0, 3794777.0],
        [385763.0, 3794777.0],
        [385763.0, 3795137.0],
        [385403.0, 3795137.0],
    ])
    .unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let params = PlanParams {
        distance_m: 30.0,
        ..PlanParams::default()
    };
    let mut p = plan::run(&t, &params).unwrap();
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    assert!(!p.via.is_empty(), "the case needs vias");
    let pr = profile::profile(&t, &p, &a.report.clearance, &[0]);
    assert_eq!(pr.vias.len(), p.via.len());
    let last_photo = pr.photos.last().unwrap().distance_m;
    for (m, v) in pr.vias.iter().zip(&p.via) {
        assert!((m.altitude_m - v.position[2]).abs() < 1e-9);
        assert_eq!(m.index, v.after_index);
        if v.after_index == Some(p.waypoints.len() - 1) {
            assert!(
                m.distance_m >= last_photo,
                "a return via before the last photo"
            );
        }
    }
    assert!((pr.min_clearance_m - a.report.clearance.min_clearance_m).abs() < 1e-9);
    // The PNG shows them: via magenta and the flight blue are drawn.
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("profile.png");
    terracover::plot::profile::write_png(&png, &pr, "EGM96", 1200, 560).unwrap();
    let (w, h, px) = decode(&png);
    assert_eq!((w, h), (1200, 560));
    let count = |c: [u8; 3]| px.chunks(3).filter(|p| *p == c).count();
    assert!(
        count([180, 0, 180]) > 20 * pr.vias.len().min(5),
        "via markers"
    );
    assert!(count([20, 80, 200]) > 2000, "flight line and photos");
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let img = image::open(path).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgb8);
    (img.width(), img.height(), img.into_bytes())
}

#[test]
fn analyze_writes_the_profile_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("profile.png");
    let out = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "analyze",
            "--profile-png",
            png.to_str().unwrap(),
            "--battery-min",
            "6",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let (w, h, px) = decode(&png);
    assert_eq!((w, h), (1400, 620));
    // Battery part boundaries: black dashes, several columns of them.
    let black_cols = (0..w as usize)
        .filter(|&x| {
            (0..h as usize)
                .filter(|&y| px[(y * w as usize + x) * 3..][..3] == [0, 0, 0])
                .count()
                > 150
        })
        .count();
    assert!(black_cols >= 2, "part boundaries: {black_cols} columns");
    // A bad limit names its flag.
    let out = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "analyze",
            "--profile-png",
            png.to_str().unwrap(),
            "--battery-min",
            "0",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--battery-min"), "{err}");
}

/// Runs the binary; returns (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs of adjacent columns with over 150 pure black pixels right of the y
/// axis (itself such a column, at x ≈ 92): the part boundaries (text has far
/// fewer per column).
fn black_runs(w: u32, h: u32, px: &[u8]) -> usize {
    let col = |x: usize| {
        (0..h as usize)
            .filter(|&y| px[(y * w as usize + x) * 3..][..3] == [0, 0, 0])
            .count()
            > 150
    };
    (0..w as usize)
        .filter(|&x| x > 100 && col(x) && !col(x - 1))
        .count()
}

#[test]
fn without_a_battery_limit_the_profile_marks_the_parts_export_split_writes() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let (code, err) = run(&["plan", "-o", &f("plan.json")]);
    assert_eq!(code, Some(0), "{err}");
    let (code, err) = run(&[
        "export",
        "--plan",
        &f("plan.json"),
        "--format",
        "waypoints",
        "--split",
        "-o",
        &f("m.waypoints"),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let files = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name();
            let n = n.to_string_lossy();
            n.starts_with("m-part") && n.ends_with(".waypoints")
        })
        .count();
    assert!(files >= 2, "the bundled plan no longer splits: {files}");
    let (code, err) = run(&[
        "analyze",
        "--plan",
        &f("plan.json"),
        "--profile-png",
        &f("profile.png"),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (w, h, px) = decode(Path::new(&f("profile.png")));
    assert_eq!(
        black_runs(w, h, &px),
        files - 1,
        "one boundary per new part"
    );
}

#[test]
fn the_agl_limit_does_not_squeeze_the_terrain_and_flight_lines() {
    // The bundled plan flies 10–45 m above the ground under a 120 m limit:
    // scaled to the limit, the flight line filled a fifth of the height.
    let (_, t, p, a) = bundled();
    let pr = profile::profile(&t, &p, &a.report.clearance, &[0]);
    assert!(pr.max_agl_limit_m - pr.max_agl_m > 50.0, "the case changed");
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("profile.png");
    terracover::plot::profile::write_png(&png, &pr, "EGM96", 1400, 620).unwrap();
    let (w, _, px) = decode(&png);
    let rows: Vec<usize> = px
        .chunks(3)
        .enumerate()
        .filter(|(_, c)| *c == [20, 80, 200])
        .map(|(i, _)| i / w as usize)
        .collect();
    let (lo, hi) = (rows.iter().min().unwrap(), rows.iter().max().unwrap());
    // The legend's flight swatches sit above the plot (rows < 88).
    let plot_rows: Vec<usize> = rows.iter().copied().filter(|&r| r > 90).collect();
    let top = plot_rows.iter().min().unwrap();
    assert!(hi - top > 230, "flight line spans rows {top}..{hi} ({lo})");
    // The limit is named at the chart's edge instead (orange text).
    let orange = px.chunks(3).filter(|c| *c == [230, 120, 0]).count();
    assert!(orange > 150, "the AGL limit label: {orange} px");
}
