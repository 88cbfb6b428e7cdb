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
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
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
