//! GeoTIFF DEM reader (tiff decoding, GeoKeys, tiepoints, GDAL_NODATA).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(dem) = terracover::dem::geotiff::parse(data, "fuzz.tif") {
        // A DEM that is accepted must be internally consistent.
        assert_eq!(dem.z.len(), dem.cols * dem.rows);
        assert!(dem.dx > 0.0 && dem.dy > 0.0);
    }
});
