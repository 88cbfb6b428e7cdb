//! Issue 15, item 1: the 2D maps drawn with plotters (plot::map): the raster
//! is masked at the polygon, not at the cells; unseen area has its own
//! colour; the PNGs carry the area outline and the CLI writes all three.

use std::path::Path;
use std::process::Command;

use terracover::analysis::{self, AnalysisOptions};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::plot::map::{self, MapInput, MapKind, UNSEEN};
use terracover::surface::SurfaceOptions;

fn bundled() -> (Terrain, analysis::Analysis) {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut p, &AnalysisOptions::default()).unwrap();
    (t, a)
}

/// The area's box, as the raster extent.
fn extent(t: &Terrain) -> [f64; 4] {
    let b = t.area.bbox();
    [b[0] - 5.0, b[1] - 5.0, b[2] + 5.0, b[3] + 5.0]
}

#[test]
fn the_map_is_masked_at_the_polygon_not_at_the_cells() {
    let (t, a) = bundled();
    let e = extent(&t);
    let (pw, ph) = (500u32, 400u32);
    let px = map::raster_pixels(MapKind::Overlap, &a.grid, &t.area, e, pw, ph);
    assert_eq!(px.len(), (pw * ph) as usize);
    let g = &a.grid.geom;
    let mut edge_pixels = 0;
    for (i, c) in px.iter().enumerate() {
        let x = e[0] + ((i % pw as usize) as f64 + 0.5) * (e[2] - e[0]) / pw as f64;
        let y = e[3] - ((i / pw as usize) as f64 + 0.5) * (e[3] - e[1]) / ph as f64;
        // Painted exactly where the pixel's centre is inside the polygon.
        assert_eq!(
            c.is_some(),
            t.area.contains([x, y]),
            "pixel {i} at ({x}, {y})"
        );
        // Inside the polygon over a cell whose centre is outside: painted
        // all the same (a cell mask would leave a staircase there).
        if c.is_some() {
            let (cc, rr) = g.cell_at(x, y).unwrap();
            if !a.grid.inside[rr * g.cols + cc] {
                edge_pixels += 1;
            }
        }
    }
    assert!(edge_pixels > 50, "only {edge_pixels} edge pixels");
    // Everything is seen on the bundled plan: no unseen colour.
    let unseen = [UNSEEN.0, UNSEEN.1, UNSEEN.2];
    assert!(!px.contains(&Some(unseen)));
}

#[test]
fn unseen_area_has_its_own_colour() {
    let (t, mut a) = bundled();
    // No photo sees the western third of the grid.
    let g = a.grid.geom;
    for r in 0..g.rows {
        for c in 0..g.cols / 3 {
            a.grid.count[r * g.cols + c] = 0;
        }
    }
    let e = extent(&t);
    let unseen = [UNSEEN.0, UNSEEN.1, UNSEEN.2];
    for kind in [MapKind::Overlap, MapKind::Gsd, MapKind::ViewAngle] {
        let px = map::raster_pixels(kind, &a.grid, &t.area, e, 300, 240);
        let n = px.iter().filter(|c| **c == Some(unseen)).count();
        let inside = px.iter().filter(|c| c.is_some()).count();
        assert!(n > inside / 10 && n < inside, "{kind:?}: {n} of {inside}");
    }
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let img = image::open(path).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgb8);
    (img.width(), img.height(), img.into_bytes())
}

#[test]
fn the_png_has_the_map_its_outline_and_the_unseen_swatch() {
    let (t, a) = bundled();
    let crs = t.crs().clone();
    let inp = MapInput {
        grid: &a.grid,
        area: &t.area,
        cells: &t.cells,
        crs: &crs,
        subtitle: "test".into(),
    };
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("gsd.png");
    map::write_png(&png, MapKind::Gsd, &inp, 1000).unwrap();
    let (w, h, px) = decode(&png);
    assert_eq!(w, 1000);
    assert!(h > 300, "{h}");
    let count = |f: &dyn Fn(&[u8]) -> bool| px.chunks(3).filter(|p| f(p)).count();
    // The unseen swatch in the colour bar, though nothing is unseen here.
    assert!(count(&|p| p == [UNSEEN.0, UNSEEN.1, UNSEEN.2]) > 100);
    // Black: the outline, the frame, the text, the arrow.
    assert!(count(&|p| p == [0, 0, 0]) > 2000);
    // The map itself: many distinct ramp colours (viridis is never grey).
    let coloured = count(&|p| !(p[0] == p[1] && p[1] == p[2]));
    assert!(coloured > 100_000, "{coloured}");
}

#[test]
fn analyze_writes_the_three_maps() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "analyze",
            "--overlap-png",
            &f("o.png"),
            "--gsd-png",
            &f("g.png"),
            "--view-angle-png",
            &f("v.png"),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    for n in ["o.png", "g.png", "v.png"] {
        let (w, _, _) = decode(Path::new(&f(n)));
        assert_eq!(w, 1100, "{n}");
    }
}
