//! GeoTIFF DEM reader (tiff decoding, GeoKeys, tiepoints, GDAL_NODATA), with
//! a 4·10⁶-cell limit: a header claiming up to MAX_CELLS is valid and allocates
//! up to 1.6 GB, which is no finding (tests/limits.rs covers the limit).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(dem) = terracover::dem::geotiff::parse_limited(data, "fuzz.tif", 4_000_000) {
        // A DEM that is accepted must be internally consistent.
        assert_eq!(dem.z.len(), dem.cols * dem.rows);
        assert!(dem.dx > 0.0 && dem.dy > 0.0);
    }
});
