//! Survey-area reader: kml.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(p) =
        terracover::geo::area_file::parse_area(text, "kml", "fuzz.kml", &Crs::Epsg(32611))
    {
        // An accepted area is a simple polygon with a real area.
        assert!(p.area() > 0.0);
    }
});
