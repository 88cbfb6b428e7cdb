//! Survey-area reader: kml, with holes and several parts (`parse_region`),
//! then the region's convex cells (the sweep around holes).
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(r) =
        terracover::geo::area_file::parse_region(text, "kml", "fuzz.kml", &Crs::Epsg(32611))
    {
        // An accepted region has a real area, no more than its outer rings'.
        let outer: f64 = r.parts.iter().map(|p| p.outer.area()).sum();
        let a = r.area();
        assert!(a > 0.0 && a <= outer * (1.0 + 1e-9), "{a} of {outer}");
        // Its cells tile it: their areas sum to the region's, to 10⁻⁴ (f64
        // slab cuts of a 400 km × 100 m sliver lose 2·10⁻⁶; the bugs this
        // found were 3 % and 6 % off).
        let cells: f64 = r.cells().iter().map(|c| c.area()).sum();
        assert!((cells - a).abs() <= 1e-4 * a.max(1.0), "cells {cells} vs {a}");
    }
});
