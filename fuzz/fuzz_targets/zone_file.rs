//! No-fly zone reader (`--no-fly`): the first byte picks GeoJSON, KML or
//! CSV, the rest is the file.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::geo::crs::Crs;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let (ext, crs) = match pick % 3 {
        0 => ("geojson", Crs::Epsg(32611)),
        1 => ("kml", Crs::Epsg(32611)),
        _ => ("csv", Crs::Local),
    };
    if let Ok(zones) = terracover::geo::zone_file::parse_zones(text, ext, "fuzz", &crs) {
        for z in &zones {
            // An accepted zone is a ring of finite vertices with an ordered band.
            assert!(z.ring.len() >= 3, "{z:?}");
            assert!(z.ring.iter().flatten().all(|v| v.is_finite()), "{z:?}");
            if let Some(b) = z.band {
                assert!(b.floor_amsl_m < b.ceiling_amsl_m, "{b:?}");
            }
        }
    }
});
