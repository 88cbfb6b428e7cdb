//! XYZ/CSV survey points and the B-spline fit that turns them into a grid.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(pts) = terracover::dem::xyz::parse_points("fuzz.xyz", text) else {
        return;
    };
    if let Ok((dem, _)) = terracover::dem::fit::fit_points("fuzz.xyz", &pts, None, Crs::Local) {
        assert_eq!(dem.z.len(), dem.cols * dem.rows);
    }
});
