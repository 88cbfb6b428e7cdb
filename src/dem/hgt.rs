//! SRTM `.hgt` tiles: big-endian i16 on a 1201² (3″) or 3601² (1″) grid, no
//! header. The grid is told by the file size and the position by the name
//! (`N34W119.hgt`: south-west corner at 34° N, 119° W). Samples are points
//! (the tile's edges are shared with its neighbours), so nodes are the samples.

use std::path::Path;

use super::{Dem, DemError};
use crate::geo::crs::Crs;

/// SRTM's nodata value (voids).
pub const HGT_NODATA: i16 = -32768;

/// Reads an SRTM `.hgt` tile (WGS 84 degrees, EPSG:4326).
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let name = path.display().to_string();
    let len = std::fs::metadata(path)
        .map_err(|source| DemError::Io {
            path: name.clone(),
            source,
        })?
        .len();
    // Refuse a wrong name or size before reading the whole file.
    tile_origin(path).ok_or_else(|| bad_name(&name))?;
    side(len).map_err(|e| DemError::malformed(&name, e.to_string()))?;
    let bytes = super::read_bytes(path)?;
    parse(path, &bytes)
}

fn bad_name(name: &str) -> DemError {
    DemError::malformed(
        name,
        "an SRTM .hgt file name must start with its south-west corner, like N34W119.hgt; \
         rename the file so its position is known",
    )
}

/// A file size that is no SRTM tile's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{len} bytes is neither a 3″ tile (1201×1201×2 = 2884802 bytes) nor a 1″ tile \
     (3601×3601×2 = 25934402 bytes); the file is truncated or not SRTM"
)]
pub struct TileSizeError {
    pub len: u64,
}

/// The grid side told by the file size: 1201 (3″) or 3601 (1″).
pub fn side(len: u64) -> Result<usize, TileSizeError> {
    match len {
        2_884_802 => Ok(1201),
        25_934_402 => Ok(3601),
        _ => Err(TileSizeError { len }),
    }
}

/// Parses an SRTM tile's bytes; `path` gives the position (its file name) and
/// names it in messages.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Dem, DemError> {
    let name = path.display().to_string();
    let origin = tile_origin(path).ok_or_else(|| bad_name(&name))?;
    let n = side(bytes.len() as u64).map_err(|e| DemError::malformed(&name, e.to_string()))?;
    decode(name, origin, n, bytes)
}

/// The size-generic core of [`parse`]: `bytes` as an `n`×`n` grid of
/// big-endian i16 samples whose south-west corner is `origin` (lat, lon) and
/// which spans one degree. Public so that the fuzz target can drive it with
/// small tiles (a real tile is 2.9 MB); `parse` calls it with 1201 or 3601.
pub fn decode(name: String, origin: (i32, i32), n: usize, bytes: &[u8]) -> Result<Dem, DemError> {
    let (lat, lon) = origin;
    if n < 2 || n.checked_mul(n).and_then(|c| c.checked_mul(2)) != Some(bytes.len()) {
        return Err(DemError::malformed(
            &name,
            format!("{} bytes do not hold {n}×{n} 16-bit samples", bytes.len()),
        ));
    }
    let z = bytes
        .chunks_exact(2)
        .map(|b| match i16::from_be_bytes([b[0], b[1]]) {
            HGT_NODATA => f64::NAN,
            v => f64::from(v),
        })
        .collect();
    let step = 1.0 / (n - 1) as f64;
    Dem::new(
        name,
        Crs::Epsg(4326),
        n,
        n,
        f64::from(lon),
        f64::from(lat) + 1.0,
        step,
        step,
        z,
    )
}

/// (lat, lon) of the south-west corner from a name like `N34W119…`.
pub fn tile_origin(path: &Path) -> Option<(i32, i32)> {
    let stem = path.file_name()?.to_str()?.to_ascii_uppercase();
    let b = stem.as_bytes();
    if b.len() < 7 || !b[1..3].iter().chain(&b[4..7]).all(u8::is_ascii_digit) {
        return None;
    }
    let lat: i32 = stem[1..3].parse().ok()?;
    let lon: i32 = stem[4..7].parse().ok()?;
    let lat = match b[0] {
        b'N' => lat,
        b'S' => -lat,
        _ => return None,
    };
    let lon = match b[3] {
        b'E' => lon,
        b'W' => -lon,
        _ => return None,
    };
    ((-90..90).contains(&lat) && (-180..180).contains(&lon)).then_some((lat, lon))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(tile_origin(Path::new("/x/N34W119.hgt")), Some((34, -119)));
        assert_eq!(
            tile_origin(Path::new("s01e010.SRTMGL1.hgt")),
            Some((-1, 10))
        );
        assert_eq!(tile_origin(Path::new("N95W119.hgt")), None);
        assert_eq!(tile_origin(Path::new("dem.hgt")), None);
        assert_eq!(tile_origin(Path::new("X34W119.hgt")), None);
    }

    #[test]
    fn decode_checks_the_size_and_maps_nodata() {
        let b: Vec<u8> = [1i16, HGT_NODATA, -3, 700]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let d = decode("t".into(), (34, -119), 2, &b).unwrap();
        assert_eq!(
            (d.cols, d.rows, d.dx, d.x0, d.y0),
            (2, 2, 1.0, -119.0, 35.0)
        );
        assert_eq!(d.at(0, 0), 1.0);
        assert!(d.at(1, 0).is_nan());
        assert_eq!((d.at(0, 1), d.at(1, 1)), (-3.0, 700.0));
        let e = decode("t".into(), (34, -119), 3, &b)
            .unwrap_err()
            .to_string();
        assert!(e.contains("8 bytes do not hold 3×3"), "{e}");
        assert!(decode("t".into(), (0, 0), 1, &b[..2]).is_err());
        assert!(decode("t".into(), (0, 0), usize::MAX, &b).is_err());
    }
}
