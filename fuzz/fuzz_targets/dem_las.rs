//! LAS/LAZ point clouds: the header checks, the `las` crate's reader and LAZ
//! decoder behind them, and the gridding of the ground points (fit or bins).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(dem) = terracover::dem::las::parse(data, "fuzz.las") {
        assert_eq!(dem.z.len(), dem.cols * dem.rows);
        assert!(dem.cols >= 2 && dem.rows >= 2);
        assert!(dem.z.iter().all(|z| z.is_nan() || z.is_finite()));
    }
});
