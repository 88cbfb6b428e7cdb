//! SRTM .hgt tile. The first byte picks a small side n = 2 + byte % 63
//! (2..=64); up to the first newline after it is the file name (which gives
//! the tile's position); the rest are the samples. The size-generic core
//! (`hgt::decode`) gets the samples cycled to a whole n×n tile, so a run costs
//! kilobytes, not the 2.9 MB of a real 3″ tile; `hgt::parse` gets them as
//! given (its name and size checks), and `side` the length.
#![no_main]
use libfuzzer_sys::fuzz_target;
use terracover::dem::hgt;

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    let n = 2 + usize::from(first % 63);
    let (name, body) = match rest.iter().position(|&b| b == b'\n') {
        Some(i) => (&rest[..i], &rest[i + 1..]),
        None => (rest, &[][..]),
    };
    let Ok(name) = std::str::from_utf8(name) else {
        return;
    };
    let path = std::path::Path::new(name);
    let origin = hgt::tile_origin(path);
    if let Some((lat, lon)) = origin {
        assert!((-90..90).contains(&lat) && (-180..180).contains(&lon));
    }
    // As given: the real reader's name and size checks (a body of exactly a
    // real tile's size is out of reach of the fuzzer's input lengths).
    let side = hgt::side(body.len() as u64);
    if let Ok(dem) = hgt::parse(path, body) {
        assert_eq!(Ok(dem.cols), side);
        assert!(origin.is_some());
    }
    // The core on a small tile: its grid, position and nodata mapping.
    let Some(origin) = origin else { return };
    let tile: Vec<u8> = if body.is_empty() {
        Vec::new()
    } else {
        body.iter().copied().cycle().take(n * n * 2).collect()
    };
    match hgt::decode(name.to_string(), origin, n, &tile) {
        Ok(dem) => {
            assert_eq!((dem.cols, dem.rows), (n, n));
            assert_eq!(dem.x0, f64::from(origin.1));
            assert_eq!(dem.y0, f64::from(origin.0) + 1.0);
            assert!((dem.dx * (n - 1) as f64 - 1.0).abs() < 1e-12);
            for (i, s) in tile.chunks_exact(2).enumerate() {
                let v = i16::from_be_bytes([s[0], s[1]]);
                let z = dem.at(i % n, i / n);
                assert!(if v == hgt::HGT_NODATA {
                    z.is_nan()
                } else {
                    z == f64::from(v)
                });
            }
        }
        Err(_) => assert!(tile.is_empty()),
    }
});
