//! The coverage maps as rasters: Float32 GeoTIFF in the DEM's CRS; plus the
//! values and colours a map draped on the terrain shows ([`overlay_values`],
//! [`colour_for`]; the scene drapes them, `scene::drape_coverage`). The PNG maps are drawn by [`crate::plot::map`].

use std::path::Path;

use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

use super::coverage::{CoverageGrid, GridGeom};
use super::AnalysisError;
use crate::geo::Crs;

/// Nodata of the GeoTIFFs (cells outside the survey area or unseen for GSD).
pub const NODATA: f32 = -9999.0;

/// Which per-cell map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverlayKind {
    /// Number of photos that see the cell.
    Overlap,
    /// GSD of the best photo, cm/px.
    Gsd,
}

/// The map's values on its grid, row-major from the north-west cell: the
/// overlap count (0 where unseen) or the best GSD in cm/px; NaN outside the
/// survey area (and, for GSD, where no photo sees the cell).
pub fn overlay_values(grid: &CoverageGrid, kind: OverlayKind) -> (GridGeom, Vec<f32>) {
    let v = (0..grid.geom.len())
        .map(|k| {
            if !grid.inside[k] {
                return f32::NAN;
            }
            match kind {
                OverlayKind::Overlap => grid.count[k] as f32,
                OverlayKind::Gsd => grid.gsd_cm[k],
            }
        })
        .collect();
    (grid.geom, v)
}

/// The value range a map is coloured over: [0, max(4, max count)] for
/// overlap, [min, max] of the finite values for GSD.
pub fn value_range(kind: OverlayKind, values: &[f32]) -> [f32; 2] {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    match kind {
        OverlayKind::Overlap => [0.0, hi.max(4.0)],
        OverlayKind::Gsd if lo.is_finite() => {
            if hi - lo < 1e-3 {
                [lo - 0.01, hi + 0.01]
            } else {
                [lo, hi]
            }
        }
        OverlayKind::Gsd => [0.0, 1.0],
    }
}

/// A perceptual ramp (viridis, 9 stops), t in [0, 1].
pub fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[u8; 3]; 9] = [
        [68, 1, 84],
        [71, 44, 122],
        [59, 81, 139],
        [44, 113, 142],
        [33, 144, 141],
        [39, 173, 129],
        [92, 200, 99],
        [170, 220, 50],
        [253, 231, 37],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (a[c] as f32 + f * (b[c] as f32 - a[c] as f32)).round() as u8)
}

/// The RGBA colour of one value: transparent for NaN; for overlap, red where
/// no photo sees the cell and the ramp over 1..=max otherwise; for GSD the
/// ramp over `range`.
pub fn colour_for(kind: OverlayKind, value: f32, range: [f32; 2]) -> [u8; 4] {
    if !value.is_finite() {
        return [0, 0, 0, 0];
    }
    let rgb = match kind {
        OverlayKind::Overlap if value < 0.5 => [220, 30, 30],
        OverlayKind::Overlap => ramp((value - 1.0) / (range[1] - 1.0).max(1.0)),
        OverlayKind::Gsd => ramp((value - range[0]) / (range[1] - range[0])),
    };
    [rgb[0], rgb[1], rgb[2], 255]
}

impl OverlayKind {
    /// The map's name as the CLI and the viewer say it.
    pub fn name(self) -> &'static str {
        match self {
            OverlayKind::Overlap => "overlap",
            OverlayKind::Gsd => "gsd",
        }
    }

    /// The legend's title: what a colour means.
    pub fn title(self) -> &'static str {
        match self {
            OverlayKind::Overlap => "photos",
            OverlayKind::Gsd => "GSD cm/px",
        }
    }
}

/// Writes `values` on `geom` as a single-band Float32 GeoTIFF (uncompressed,
/// pixel-is-area, EPSG code from `crs`; no GeoKeys for a local frame), NaN
/// written as [`NODATA`]. Atomic.
pub fn write_geotiff(
    path: &Path,
    geom: &GridGeom,
    values: &[f32],
    crs: &Crs,
) -> Result<(), AnalysisError> {
    let enc_err = |e: tiff::TiffError| AnalysisError::Encode {
        what: format!("GeoTIFF {}", path.display()),
        msg: e.to_string(),
    };
    let data: Vec<f32> = values
        .iter()
        .map(|&v| if v.is_finite() { v } else { NODATA })
        .collect();
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut tiff = TiffEncoder::new(&mut buf).map_err(enc_err)?;
        let mut img = tiff
            .new_image::<colortype::Gray32Float>(geom.cols as u32, geom.rows as u32)
            .map_err(enc_err)?;
        let d = img.encoder();
        d.write_tag(
            Tag::ModelPixelScaleTag,
            &[geom.cell_m, geom.cell_m, 0.0][..],
        )
        .map_err(enc_err)?;
        d.write_tag(
            Tag::ModelTiepointTag,
            &[0.0, 0.0, 0.0, geom.x_min, geom.y_max, 0.0][..],
        )
        .map_err(enc_err)?;
        if let Crs::Epsg(code) = crs {
            let code = u16::try_from(*code).map_err(|_| AnalysisError::Encode {
                what: format!("GeoTIFF {}", path.display()),
                msg: format!("EPSG code {code} does not fit a GeoKey"),
            })?;
            let (model, key) = if crs.is_geographic() {
                (2u16, 2048u16)
            } else {
                (1, 3072)
            };
            // Header (version 1.1.0, 3 keys), then model type, raster type
            // (1 = PixelIsArea), and the geographic or projected CRS.
            let keys: [u16; 16] = [
                1, 1, 0, 3, 1024, 0, 1, model, 1025, 0, 1, 1, key, 0, 1, code,
            ];
            d.write_tag(Tag::GeoKeyDirectoryTag, &keys[..])
                .map_err(enc_err)?;
        }
        d.write_tag(Tag::GdalNodata, &format!("{NODATA}")[..])
            .map_err(enc_err)?;
        img.write_data(&data).map_err(enc_err)?;
    }
    crate::atomic::write(path, buf.get_ref()).map_err(|source| AnalysisError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_overlap_colours() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(
            colour_for(OverlayKind::Overlap, 0.0, [0.0, 4.0]),
            [220, 30, 30, 255]
        );
        assert_eq!(colour_for(OverlayKind::Gsd, f32::NAN, [0.0, 1.0])[3], 0);
    }
}
