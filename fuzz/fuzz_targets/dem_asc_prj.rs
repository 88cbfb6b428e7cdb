//! ESRI ASCII grid with its .prj: the bytes before the first NUL are the WKT,
//! the rest the grid.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    let (prj, asc) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (&[][..], data),
    };
    let crs = match std::str::from_utf8(prj) {
        Ok(wkt) if !wkt.is_empty() => {
            terracover::dem::prj::parse_wkt_crs(wkt).unwrap_or(Crs::Local)
        }
        _ => Crs::Local,
    };
    if let Ok(dem) = terracover::dem::asc::parse("fuzz.asc", asc, crs) {
        assert_eq!(dem.z.len(), dem.cols * dem.rows);
    }
});
