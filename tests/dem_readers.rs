//! The DEM readers against GDAL (via rasterio reference values recorded by
//! tests/fixtures/dem/make_fixtures.py), the real shared DEMs, and malformed
//! files that must give a clear error, never a panic or a huge allocation.

use std::path::{Path, PathBuf};

use serde_json::Value;
use terracover::dem::{self, Dem, DemError};
use terracover::geo::crs::Crs;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/dem");
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn fixture(name: &str) -> PathBuf {
    Path::new(FIXTURES).join(name)
}

fn reference() -> Value {
    let text = std::fs::read_to_string(fixture("rasterio_reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Compares a DEM with what rasterio read from the same file.
fn check_against_rasterio(d: &Dem, r: &Value) {
    assert_eq!(d.cols as u64, r["width"].as_u64().unwrap(), "{}", d.source);
    assert_eq!(d.rows as u64, r["height"].as_u64().unwrap(), "{}", d.source);
    match r["epsg"].as_u64() {
        Some(code) => assert_eq!(d.crs, Crs::Epsg(code as u32), "{}", d.source),
        None => assert_eq!(d.crs, Crs::Local),
    }
    let t: Vec<f64> = r["transform"].as_array().unwrap().iter().map(f).collect();
    let tol = 1e-9 * t[0].abs().max(1.0);
    assert!((d.dx - t[0]).abs() < tol, "dx {} vs {}", d.dx, t[0]);
    assert!((d.dy + t[4]).abs() < tol, "dy {} vs {}", d.dy, -t[4]);
    let n00 = &r["node00"];
    assert!(
        (d.x0 - f(&n00[0])).abs() < 1e-6 && (d.y0 - f(&n00[1])).abs() < 1e-6,
        "{}: node (0,0) at ({}, {}), rasterio says ({}, {})",
        d.source,
        d.x0,
        d.y0,
        n00[0],
        n00[1]
    );
    for s in r["samples"].as_array().unwrap() {
        let (row, col) = (
            s[0].as_u64().unwrap() as usize,
            s[1].as_u64().unwrap() as usize,
        );
        let z = d.at(col, row);
        match s[2].as_f64() {
            Some(v) => assert_eq!(z, v, "{} cell (col {col}, row {row})", d.source),
            None => assert!(
                z.is_nan(),
                "{} cell (col {col}, row {row}) should be nodata",
                d.source
            ),
        }
    }
    let nodata = d.z.iter().filter(|v| v.is_nan()).count();
    assert_eq!(
        nodata as u64,
        r["nodata_count"].as_u64().unwrap(),
        "{}",
        d.source
    );
    let (lo, hi) = d.elevation_range().unwrap();
    assert_eq!((lo, hi), (f(&r["min"]), f(&r["max"])), "{}", d.source);
}

fn err_text(r: Result<Dem, DemError>) -> String {
    match r {
        Ok(d) => panic!("expected an error, got a {}×{} DEM", d.cols, d.rows),
        Err(e) => e.to_string(),
    }
}

// ---------------------------------------------------------------- GeoTIFF

#[test]
fn geotiff_variants_match_rasterio() {
    let r = reference();
    for name in [
        "bt_lzw_pred2_i16.tif",
        "bt_deflate_pred3_f32.tif",
        "bt_strip_i32.tif",
        "bt_f64.tif",
        "bt_point_i16.tif",
        "bt_tiled16_i16.tif",
        "bt_u16.tif",
        "ps_geo_i16.tif",
    ] {
        let d = dem::load(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_against_rasterio(&d, &r[name]);
    }
}

#[test]
fn geotiff_pixel_is_point_nodes_are_the_points() {
    let area = dem::load(&fixture("bt_u16.tif")).unwrap();
    let point = dem::load(&fixture("bt_point_i16.tif")).unwrap();
    // Same transform written by rasterio; GDAL puts the point raster's tiepoint
    // at the pixel centre, so both read to the same nodes.
    assert_eq!((area.x0, area.y0), (point.x0, point.y0));
    assert_eq!(reference()["bt_point_i16.tif"]["area_or_point"], "Point");
}

#[test]
fn real_big_tujunga() {
    let d = dem::load(&Path::new(SHARED).join("srtm_bigtujunga30m_utm11.tif")).unwrap();
    assert_eq!((d.cols, d.rows), (1197, 643));
    assert_eq!(d.crs, Crs::Epsg(32611));
    let r = &reference()["real"]["srtm_bigtujunga30m_utm11.tif"];
    check_against_rasterio(&d, r);
    assert_eq!(d.elevation_range(), Some((315.0, 2295.0)));
    assert_eq!((d.dx, d.dy), (30.0, 30.0));
}

#[test]
fn real_pysheds_geographic() {
    let d = dem::load(&Path::new(SHARED).join("pysheds_dem.tif")).unwrap();
    assert_eq!((d.cols, d.rows), (367, 359));
    assert_eq!(d.crs, Crs::Epsg(4326));
    check_against_rasterio(&d, &reference()["real"]["pysheds_dem.tif"]);
    // Longitude/latitude degrees, 3 arc-seconds.
    assert!((d.dx - 1.0 / 1200.0).abs() < 1e-9 && (-98.0..-97.0).contains(&d.x0));
}

#[test]
fn geotiff_bad_files_are_clear_errors() {
    let e = err_text(dem::load(&fixture("bad_nan_undeclared_f32.tif")));
    assert!(
        e.contains("bad_nan_undeclared_f32.tif") && e.contains("column 6, row 4"),
        "{e}"
    );
    let e = err_text(dem::load(&fixture("bad_rotated.tif")));
    assert!(e.contains("rotated") && e.contains("gdalwarp"), "{e}");
    let e = err_text(dem::load(&fixture("bad_rgb.tif")));
    assert!(
        e.contains("3 samples") && e.contains("gdal_translate -b 1"),
        "{e}"
    );
}
