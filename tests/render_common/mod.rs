//! Fixture plans for the scene and render tests, and the snapshot checker.
#![allow(dead_code)]

#[cfg(feature = "gpu")]
pub mod snapshot;

use terracover::dem::Dem;
use terracover::geo::Polygon;
use terracover::plan::{self, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

/// `f(x, y)` on a `cols × rows` grid of `cell` metres, south-west node at the origin.
pub fn synthetic_dem(cols: usize, rows: usize, cell: f64, f: impl Fn(f64, f64) -> f64) -> Dem {
    Dem::from_fn(cols, rows, cell, f).expect("a valid synthetic DEM")
}

fn build(dem: &Dem, area: &[[f64; 2]], params: &PlanParams) -> (Plan, Terrain) {
    let t = Terrain::build(
        dem,
        Polygon::new(area.to_vec()).unwrap(),
        SurfaceOptions::default(),
    )
    .unwrap();
    let p = plan::run(&t, params).unwrap();
    (p, t)
}

/// Flat ground at 100 m, a 200 × 100 m rectangle: the image is easy to reason
/// about (straight rows of points, a rectangle outline, one colour of terrain).
pub fn flat() -> (Plan, Terrain) {
    let dem = synthetic_dem(40, 40, 10.0, |_, _| 100.0);
    let p = PlanParams {
        distance_m: 25.0,
        ..PlanParams::default()
    };
    build(
        &dem,
        &[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]],
        &p,
    )
}

/// A hill with a ridge, under an L-shaped (non-convex, so several cells) area.
pub fn hill() -> (Plan, Terrain) {
    let dem = synthetic_dem(61, 61, 10.0, |x, y| {
        let g = |cx: f64, cy: f64, s: f64| {
            (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp()
        };
        200.0 + 60.0 * g(320.0, 330.0, 90.0) + 25.0 * g(180.0, 200.0, 60.0) + 0.05 * x
    });
    let p = PlanParams {
        distance_m: 40.0,
        ..PlanParams::default()
    };
    build(
        &dem,
        &[
            [120.0, 120.0],
            [480.0, 120.0],
            [480.0, 300.0],
            [300.0, 300.0],
            [300.0, 480.0],
            [120.0, 480.0],
        ],
        &p,
    )
}

/// The bundled real DEM's plan with default parameters, or the reason it cannot be made.
pub fn bundled() -> Result<(Plan, Terrain), String> {
    let dem = terracover::assets::dem().map_err(|e| e.to_string())?;
    let target = plan::terrain::planning_crs(&dem);
    let area = terracover::assets::area(&target).map_err(|e| e.to_string())?;
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).map_err(|e| e.to_string())?;
    let p = plan::run(&t, &PlanParams::default()).map_err(|e| e.to_string())?;
    Ok((p, t))
}
