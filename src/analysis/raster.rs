//! The coverage maps as rasters: Float32 GeoTIFF in the DEM's CRS, and a
//! colour-mapped PNG with a legend; plus what the renderer needs to drape a
//! map on the terrain ([`overlay_values`], [`colour_for`]).

use std::path::Path;

use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

use super::coverage::{CoverageGrid, GridGeom};
use super::AnalysisError;
use crate::geo::Crs;
use crate::scene::{Legend, Scene};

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

impl OverlayKind {
    pub fn parse(s: &str) -> Option<OverlayKind> {
        match s {
            "overlap" => Some(OverlayKind::Overlap),
            "gsd" => Some(OverlayKind::Gsd),
            _ => None,
        }
    }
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

/// Drapes `kind`'s map of `grid` on `scene`'s terrain and sets its legend.
/// Returns the number of vertices coloured and the value range.
pub fn drape(scene: &mut Scene, grid: &CoverageGrid, kind: OverlayKind) -> (usize, [f32; 2]) {
    let (geom, vals) = overlay_values(grid, kind);
    let range = value_range(kind, &vals);
    let n = crate::scene::drape_overlay(scene, |x, y| {
        geom.cell_at(x, y)
            .map(|(c, r)| colour_for(kind, vals[r * geom.cols + c], range))
    });
    // Overlap starts its ramp at one photo; GSD spans the range.
    let lo = match kind {
        OverlayKind::Overlap => 1.0,
        OverlayKind::Gsd => range[0],
    };
    let steps = 16;
    let ramp = (0..steps)
        .map(|k| {
            let v = lo + (range[1] - lo) * (k as f32 + 0.5) / steps as f32;
            colour_for(kind, v, range)
        })
        .collect();
    scene.legend = Legend::Map {
        title: kind.title().to_string(),
        range: [lo, range[1]],
        ramp,
        below: (kind == OverlayKind::Overlap)
            .then(|| (colour_for(kind, 0.0, range), "unseen".to_string())),
    };
    (n, range)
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

/// Writes a colour-mapped PNG of `values` with a legend bar on the right
/// (ticks labelled with the values; "0" in red for uncovered cells). Atomic.
pub fn write_png(
    path: &Path,
    geom: &GridGeom,
    values: &[f32],
    kind: OverlayKind,
) -> Result<(), AnalysisError> {
    let range = value_range(kind, values);
    // Enlarge small grids so the map and the legend's digits are legible.
    let scale = (600 / geom.cols.max(geom.rows).max(1)).clamp(1, 16);
    let (mw, mh) = (geom.cols * scale, geom.rows * scale);
    let legend_w = 90;
    let (w, h) = (mw + legend_w, mh.max(160));
    let mut img = vec![255u8; w * h * 4];
    let mut put = |x: usize, y: usize, c: [u8; 4]| {
        if x < w && y < h {
            img[(y * w + x) * 4..][..4].copy_from_slice(&c);
        }
    };
    for r in 0..geom.rows {
        for c in 0..geom.cols {
            let mut col = colour_for(kind, values[r * geom.cols + c], range);
            if col[3] == 0 {
                col = [255, 255, 255, 0];
            }
            for dy in 0..scale {
                for dx in 0..scale {
                    put(c * scale + dx, r * scale + dy, col);
                }
            }
        }
    }
    // Legend: a vertical bar from range max (top) to min (bottom).
    let (bx, by0, by1) = (mw + 10, 20usize, h - 20);
    for y in by0..=by1 {
        let t = 1.0 - (y - by0) as f32 / (by1 - by0) as f32;
        let v = range[0] + t * (range[1] - range[0]);
        let c = match kind {
            OverlayKind::Overlap => colour_for(kind, v.round().max(1.0), range),
            OverlayKind::Gsd => colour_for(kind, v, range),
        };
        for x in bx..bx + 16 {
            put(x, y, c);
        }
    }
    let black = [0, 0, 0, 255];
    let ticks: Vec<f32> = match kind {
        OverlayKind::Overlap => (1..=range[1] as u32).map(|v| v as f32).collect(),
        OverlayKind::Gsd => (0..5)
            .map(|i| range[0] + i as f32 / 4.0 * (range[1] - range[0]))
            .collect(),
    };
    let ypos = |v: f32| {
        let t = (v - range[0]) / (range[1] - range[0]);
        by1 - ((t * (by1 - by0) as f32).round() as usize).min(by1 - by0)
    };
    let step = (ticks.len() / 8).max(1);
    for (i, &v) in ticks.iter().enumerate() {
        if i % step != 0 && i + 1 != ticks.len() {
            continue;
        }
        let y = ypos(v);
        for x in bx + 16..bx + 20 {
            put(x, y, black);
        }
        let label = match kind {
            OverlayKind::Overlap => format!("{}", v as u32),
            OverlayKind::Gsd => format!("{v:.2}"),
        };
        draw_text(&mut put, bx + 22, y.saturating_sub(3), &label, black);
    }
    if kind == OverlayKind::Overlap {
        draw_text(&mut put, bx, by1 + 6, "0", [220, 30, 30, 255]);
    }
    let title = match kind {
        OverlayKind::Overlap => "PHOTOS",
        OverlayKind::Gsd => "GSD CM",
    };
    draw_text(&mut put, bx, 6, title, black);
    let mut bytes = Vec::new();
    {
        let mut e = png::Encoder::new(&mut bytes, w as u32, h as u32);
        e.set_color(png::ColorType::Rgba);
        e.set_depth(png::BitDepth::Eight);
        let png_err = |e: png::EncodingError| AnalysisError::Encode {
            what: format!("PNG {}", path.display()),
            msg: e.to_string(),
        };
        let mut wr = e.write_header().map_err(png_err)?;
        wr.write_image_data(&img).map_err(png_err)?;
    }
    crate::atomic::write(path, &bytes).map_err(|source| AnalysisError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// 3×5 pixel glyphs for the legend's labels, drawn at 1 px per bit.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'G' => [7, 4, 5, 5, 7],
        'H' => [5, 5, 7, 5, 5],
        'M' => [5, 7, 7, 5, 5],
        'O' => [7, 5, 5, 5, 7],
        'P' => [7, 5, 7, 4, 4],
        'S' => [7, 4, 7, 1, 7],
        'T' => [7, 2, 2, 2, 2],
        _ => [0; 5],
    }
}

fn draw_text(put: &mut impl FnMut(usize, usize, [u8; 4]), x: usize, y: usize, s: &str, c: [u8; 4]) {
    // Twice the glyph size: 6×10 px per character, 8 px advance.
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for d in 0..4 {
                        put(x + i * 8 + col * 2 + d % 2, y + row * 2 + d / 2, c);
                    }
                }
            }
        }
    }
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
