//! Survey-area reader: ESRI shapefile bytes (`parse_shp_region`: the record
//! walk, the shapefile crate's decoding, ring winding into parts and holes),
//! in the DEM's CRS (no .prj) of a UTM DEM and of a local one, then the
//! region's convex cells.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    for target in [Crs::Epsg(32611), Crs::Local] {
        if let Ok(r) =
            terracover::geo::area_file::parse_shp_region(data, None, "fuzz.shp", &target)
        {
            // An accepted region has a real area, no more than its outer rings'.
            let outer: f64 = r.parts.iter().map(|p| p.outer.area()).sum();
            let a = r.area();
            assert!(a > 0.0 && a <= outer * (1.0 + 1e-9), "{a} of {outer}");
            // Its cells tile it (as in area_kml).
            let cells: f64 = r.cells().iter().map(|c| c.area()).sum();
            assert!((cells - a).abs() <= 1e-4 * a.max(1.0), "cells {cells} vs {a}");
        }
    }
});
