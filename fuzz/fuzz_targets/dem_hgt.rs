//! SRTM .hgt tile: the first line is the file name (which gives the tile's
//! position); the rest, repeated to a whole 3″ tile when it is not empty,
//! the samples.
#![no_main]
use libfuzzer_sys::fuzz_target;

const TILE: usize = 1201 * 1201 * 2;

fuzz_target!(|data: &[u8]| {
    let (name, body) = match data.iter().position(|&b| b == b'\n') {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(name) = std::str::from_utf8(name) else {
        return;
    };
    let path = std::path::Path::new(name);
    // As given (almost always the wrong size), then as a whole tile.
    let _ = terracover::dem::hgt::parse(path, body);
    if !body.is_empty() {
        let tile: Vec<u8> = body.iter().copied().cycle().take(TILE).collect();
        if let Ok(dem) = terracover::dem::hgt::parse(path, &tile) {
            assert_eq!((dem.cols, dem.rows), (1201, 1201));
        }
    }
});
