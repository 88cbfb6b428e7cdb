//! GeoTIFF elevation rasters, decoded with the `tiff` crate (which undoes LZW,
//! DEFLATE and predictors 2 and 3) and georeferenced from the GeoTIFF tags
//! ourselves: ModelPixelScale + ModelTiepoint, the GeoKeyDirectory (EPSG code,
//! pixel-is-area or -point) and GDAL_NODATA.
//!
//! Width × height is checked against [`super::MAX_CELLS`] from the tags before
//! any pixel is decoded.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use glam::Vec3;
use tiff::decoder::{ChunkType, Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

use super::{check_size, Dem, DemError, Grid, NodeRange, Window, MAX_CELLS};
use crate::geo::crs::Crs;

const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
/// GeoTIFF's "user-defined" code: a CRS we cannot name with an EPSG code.
const USER_DEFINED: u16 = 32767;

/// What the GeoKeyDirectory tells us.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GeoKeys {
    pub crs: Crs,
    /// GTRasterTypeGeoKey = 2 (RasterPixelIsPoint).
    pub pixel_is_point: bool,
}

/// Reads a single-band GeoTIFF DEM.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|source| DemError::Io {
        path: name.clone(),
        source,
    })?;
    decode(BufReader::new(file), &name, MAX_CELLS)
}

/// Parses GeoTIFF bytes held in memory (the bundled DEM); `name` names them in messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<Dem, DemError> {
    decode(std::io::Cursor::new(bytes), name, MAX_CELLS)
}

/// [`parse`] with a lower cell limit than [`MAX_CELLS`] (the fuzz target's, so
/// that a header claiming a large but allowed raster is not an OOM report).
pub fn parse_limited(bytes: &[u8], name: &str, max_cells: usize) -> Result<Dem, DemError> {
    decode(std::io::Cursor::new(bytes), name, max_cells.min(MAX_CELLS))
}

/// TIFF compression code 1: samples stored as they are.
const COMPRESSION_NONE: u16 = 1;

/// An opened single-band GeoTIFF: the decoder on its first (full-resolution)
/// image, checked and georeferenced, no sample decoded yet.
struct Opened<R: std::io::Read + std::io::Seek> {
    dec: Decoder<R>,
    name: String,
    grid: Grid,
    nodata: Option<f64>,
}

fn tiff_err(name: &str, what: &str, e: tiff::TiffError) -> DemError {
    DemError::malformed(
        name,
        format!("{what}: {e}; the file is damaged or not a TIFF (check it with gdalinfo)"),
    )
}

fn open<R: std::io::Read + std::io::Seek>(
    mut reader: R,
    name: &str,
    max_cells: usize,
) -> Result<Opened<R>, DemError> {
    let io = |e: std::io::Error| DemError::Io {
        path: name.to_string(),
        source: e,
    };
    let file_len = reader.seek(std::io::SeekFrom::End(0)).map_err(io)?;
    reader.seek(std::io::SeekFrom::Start(0)).map_err(io)?;
    let name = name.to_string();
    let bad = |msg: String| DemError::malformed(&name, msg);
    // The whole image may be decoded at once: allow up to MAX_CELLS f64
    // samples (check_size bounds the real size first).
    let mut limits = Limits::default();
    limits.decoding_buffer_size = max_cells * 8;
    let mut dec = Decoder::new(reader)
        .map_err(|e| tiff_err(&name, "cannot read the TIFF header", e))?
        .with_limits(limits);

    let (w, h) = dec
        .dimensions()
        .map_err(|e| tiff_err(&name, "cannot read the image size", e))?;
    check_size(&name, w as usize, h as usize)?;
    if (w as usize).saturating_mul(h as usize) > max_cells {
        return Err(DemError::TooLarge {
            path: name.clone(),
            cols: w as usize,
            rows: h as usize,
            max: max_cells,
        });
    }
    match dec.colortype() {
        Ok(ColorType::Gray(bits)) => {
            // Uncompressed samples must all be in the file: a short file that
            // claims a big raster is refused before its buffer is allocated.
            let compression = dec
                .find_tag_unsigned::<u16>(Tag::Compression)
                .ok()
                .flatten()
                .unwrap_or(COMPRESSION_NONE);
            let need = w as u64 * h as u64 * (bits as u64).div_ceil(8);
            if compression == COMPRESSION_NONE && need > file_len {
                return Err(bad(format!(
                    "the header claims {w}×{h} uncompressed {bits}-bit samples ({need} bytes) \
                     but the file has {file_len} bytes; it is truncated or damaged"
                )));
            }
        }
        Ok(other) => {
            let samples = num_samples_hint(&mut dec);
            return Err(bad(format!(
                "is a {other:?} image with {samples} samples per pixel, not a single-band \
                 elevation raster; extract the elevation band with `gdal_translate -b 1`"
            )));
        }
        Err(e) => return Err(tiff_err(&name, "unsupported sample layout", e)),
    }

    let geo = georeference(&mut dec, &name)?;
    let keys = geokeys(&mut dec, &name)?;
    let nodata = match find_tag(&mut dec, Tag::GdalNodata, &name)? {
        Some(v) => Some(parse_nodata(v).map_err(|e| bad(e.to_string()))?),
        None => None,
    };
    // Node (0,0): the tiepoint maps raster (I,J) to (X,Y); for pixel-is-area the
    // raster's (0,0) is a pixel corner, so the first centre is at (0.5, 0.5);
    // for pixel-is-point raster (0,0) is the first pixel's point itself.
    let Georef { sx, sy, i, j, x, y } = geo;
    let off = if keys.pixel_is_point { 0.0 } else { 0.5 };
    let grid = Grid {
        crs: keys.crs,
        cols: w as usize,
        rows: h as usize,
        x0: x + (off - i) * sx,
        y0: y - (off - j) * sy,
        dx: sx,
        dy: sy,
    };
    Ok(Opened {
        dec,
        name,
        grid,
        nodata,
    })
}

fn decode<R: std::io::Read + std::io::Seek>(
    reader: R,
    name: &str,
    max_cells: usize,
) -> Result<Dem, DemError> {
    let Opened {
        mut dec,
        name,
        grid,
        nodata,
    } = open(reader, name, max_cells)?;
    let bad = |msg: String| DemError::malformed(&name, msg);
    let (w, h) = (grid.cols, grid.rows);
    let decoded = dec
        .read_image()
        .map_err(|e| tiff_err(&name, "cannot decode the pixels", e))?;
    let (z, f32_data) = to_f64(decoded).ok_or_else(|| bad("unsupported sample type".into()))?;
    if z.len() != w * h {
        return Err(bad(format!(
            "decoded {} samples for a {w}×{h} raster; the file is damaged",
            z.len()
        )));
    }
    let z = nodata_or_err(z, nodata, f32_data, w, [0, 0], &name)?;
    Dem::new(
        name.clone(),
        grid.crs,
        w,
        h,
        grid.x0,
        grid.y0,
        grid.dx,
        grid.dy,
        z,
    )
}

/// [`apply_nodata`] with the message every reader gives; `offset` places the
/// samples' first cell in the file.
fn nodata_or_err(
    z: Vec<f64>,
    nodata: Option<f64>,
    f32_data: bool,
    cols: usize,
    offset: [usize; 2],
    name: &str,
) -> Result<Vec<f64>, DemError> {
    apply_nodata(z, nodata, f32_data, cols).map_err(|(col, row, v)| {
        let nd = nodata.map_or("none".to_string(), |v| v.to_string());
        let (col, row) = (col + offset[0], row + offset[1]);
        DemError::malformed(
            name,
            format!(
                "cell (column {col}, row {row}) holds {v}, which is not a valid elevation and not \
                 the declared nodata ({nd}); set the nodata value \
                 (e.g. `gdal_edit.py -a_nodata nan`) or fix the data"
            ),
        )
    })
}

fn open_file(path: &Path) -> Result<Opened<BufReader<File>>, DemError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|source| DemError::Io {
        path: name.clone(),
        source,
    })?;
    open(BufReader::new(file), &name, MAX_CELLS)
}

/// The node geometry of a GeoTIFF DEM, from its tags alone.
pub fn read_grid(path: &Path) -> Result<Grid, DemError> {
    Ok(open_file(path)?.grid)
}

/// Reads the nodes `range` of a GeoTIFF DEM, decoding only the tiles or strips
/// that meet it (each chunk through the `tiff` crate, so every compression and
/// predictor it undoes is handled as in [`read`]). The range is clamped to the
/// raster; a COG's first image is its full resolution, which is what is read.
pub fn read_window(path: &Path, range: NodeRange) -> Result<Dem, DemError> {
    let Opened {
        mut dec,
        name,
        grid,
        nodata,
    } = open_file(path)?;
    let (w, h) = (grid.cols, grid.rows);
    let (c0, r0, c1, r1) = (range.c0, range.r0, range.c1.min(w), range.r1.min(h));
    if c1 <= c0 + 1 || r1 <= r0 + 1 {
        return Err(DemError::malformed(
            &name,
            format!("window [{c0},{c1})×[{r0},{r1}) leaves fewer than 2×2 nodes"),
        ));
    }
    let (z, f32_data) = window_samples(&mut dec, &name, [w, h], [c0, r0, c1, r1])?;
    let ww = c1 - c0;
    let z = nodata_or_err(z, nodata, f32_data, ww, [c0, r0], &name)?;
    let mut dem = Dem::new(
        name.clone(),
        grid.crs,
        ww,
        r1 - r0,
        grid.x0 + c0 as f64 * grid.dx,
        grid.y0 - r0 as f64 * grid.dy,
        grid.dx,
        grid.dy,
        z,
    )?;
    dem.window = Some(Window {
        file_size: [w, h],
        offset: [c0, r0],
    });
    Ok(dem)
}

/// Samples `[c0, c1) × [r0, r1)` (row-major) from the chunks that meet them,
/// and whether they were floating point of at most 32 bits.
fn window_samples<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    name: &str,
    [w, h]: [usize; 2],
    [c0, r0, c1, r1]: [usize; 4],
) -> Result<(Vec<f64>, bool), DemError> {
    let bad = |msg: String| DemError::malformed(name, msg);
    let (cw, ch, count) = match dec.get_chunk_type() {
        ChunkType::Tile => {
            let (cw, ch) = dec.chunk_dimensions();
            let n = dec
                .tile_count()
                .map_err(|e| tiff_err(name, "cannot read the tile layout", e))?;
            (cw as usize, ch as usize, n as usize)
        }
        ChunkType::Strip => {
            let (_, ch) = dec.chunk_dimensions();
            let n = dec
                .strip_count()
                .map_err(|e| tiff_err(name, "cannot read the strip layout", e))?;
            (w, ch as usize, n as usize)
        }
    };
    if cw == 0 || ch == 0 {
        return Err(bad(format!(
            "chunks of {cw}×{ch} pixels; the file is damaged"
        )));
    }
    let across = w.div_ceil(cw);
    if count < across * h.div_ceil(ch) {
        return Err(bad(format!(
            "{count} tiles or strips for a {w}×{h} raster in chunks of {cw}×{ch}; the file is damaged"
        )));
    }
    let ww = c1 - c0;
    let mut out = vec![f64::NAN; ww * (r1 - r0)];
    let mut f32_data = false;
    for ty in r0 / ch..=(r1 - 1) / ch {
        for tx in c0 / cw..=(c1 - 1) / cw {
            let index = ty * across + tx;
            let chunk = dec
                .read_chunk(index as u32)
                .map_err(|e| tiff_err(name, "cannot decode the pixels", e))?;
            let (v, is_f32) = to_f64(chunk).ok_or_else(|| bad("unsupported sample type".into()))?;
            f32_data = is_f32;
            // Edge chunks are cut to the raster (no padding) by the decoder.
            let (dw, dh) = ((w - tx * cw).min(cw), (h - ty * ch).min(ch));
            if v.len() != dw * dh {
                return Err(bad(format!(
                    "decoded {} samples for a {dw}×{dh} chunk; the file is damaged",
                    v.len()
                )));
            }
            let (x0, y0) = (tx * cw, ty * ch);
            let (xa, xb) = (c0.max(x0), c1.min(x0 + dw));
            for r in r0.max(y0)..r1.min(y0 + dh) {
                let src = (r - y0) * dw + (xa - x0);
                let dst = (r - r0) * ww + (xa - c0);
                out[dst..dst + (xb - xa)].copy_from_slice(&v[src..src + (xb - xa)]);
            }
        }
    }
    Ok((out, f32_data))
}

/// An 8-bit RGB GeoTIFF (an orthophoto), georeferenced as the DEMs are.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbRaster {
    pub source: String,
    pub crs: Crs,
    pub cols: usize,
    pub rows: usize,
    /// Centre of the first (top-left) pixel, and the pixel size (y down).
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
    /// RGB, rows top first.
    pub rgb: Vec<u8>,
}

impl RgbRaster {
    /// Bilinear colour at (x, y) in the raster's CRS; None outside its pixel centres.
    pub fn sample(&self, x: f64, y: f64) -> Option<[f32; 3]> {
        let fc = (x - self.x0) / self.dx;
        let fr = (self.y0 - y) / self.dy;
        let (cmax, rmax) = ((self.cols - 1) as f64, (self.rows - 1) as f64);
        if !(fc >= 0.0 && fr >= 0.0 && fc <= cmax && fr <= rmax) {
            return None;
        }
        let (c0, r0) = (fc.floor() as usize, fr.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.cols - 1), (r0 + 1).min(self.rows - 1));
        let (tx, ty) = ((fc - c0 as f64) as f32, (fr - r0 as f64) as f32);
        let px = |c: usize, r: usize| {
            let i = (r * self.cols + c) * 3;
            Vec3::new(
                self.rgb[i] as f32,
                self.rgb[i + 1] as f32,
                self.rgb[i + 2] as f32,
            )
        };
        let top = px(c0, r0) * (1.0 - tx) + px(c1, r0) * tx;
        let bottom = px(c0, r1) * (1.0 - tx) + px(c1, r1) * tx;
        Some(((top * (1.0 - ty) + bottom * ty) / 255.0).to_array())
    }
}

/// Reads an 8-bit RGB (or RGBA, alpha dropped) GeoTIFF.
pub fn read_rgb(path: &Path) -> Result<RgbRaster, DemError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|source| DemError::Io {
        path: name.clone(),
        source,
    })?;
    let bad = |msg: String| DemError::malformed(&name, msg);
    let tiff_err = |what: &str, e: tiff::TiffError| {
        DemError::malformed(
            &name,
            format!("{what}: {e}; the file is damaged or not a TIFF (check it with gdalinfo)"),
        )
    };
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_CELLS * 4;
    let mut dec = Decoder::new(BufReader::new(file))
        .map_err(|e| tiff_err("cannot read the TIFF header", e))?
        .with_limits(limits);
    let (w, h) = dec
        .dimensions()
        .map_err(|e| tiff_err("cannot read the image size", e))?;
    check_size(&name, w as usize, h as usize)?;
    let channels = match dec.colortype() {
        Ok(ColorType::RGB(8)) => 3,
        Ok(ColorType::RGBA(8)) => 4,
        Ok(other) => {
            return Err(bad(format!(
                "is a {other:?} image, not an 8-bit RGB orthophoto; convert it with \
                 `gdal_translate -ot Byte -b 1 -b 2 -b 3`"
            )))
        }
        Err(e) => return Err(tiff_err("unsupported sample layout", e)),
    };
    let geo = georeference(&mut dec, &name)?;
    let keys = geokeys(&mut dec, &name)?;
    let data = match dec
        .read_image()
        .map_err(|e| tiff_err("cannot decode the pixels", e))?
    {
        DecodingResult::U8(v) => v,
        _ => return Err(bad("the samples are not 8-bit".into())),
    };
    let n = w as usize * h as usize;
    if data.len() != n * channels {
        return Err(bad(format!(
            "decoded {} samples for a {w}×{h} image of {channels} channels; the file is damaged",
            data.len()
        )));
    }
    let rgb = if channels == 3 {
        data
    } else {
        data.chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect()
    };
    let Georef { sx, sy, i, j, x, y } = geo;
    let off = if keys.pixel_is_point { 0.0 } else { 0.5 };
    Ok(RgbRaster {
        source: name.clone(),
        crs: keys.crs,
        cols: w as usize,
        rows: h as usize,
        x0: x + (off - i) * sx,
        y0: y - (off - j) * sy,
        dx: sx,
        dy: sy,
        rgb,
    })
}

/// Samples per pixel, for the error message on multi-band files.
fn num_samples_hint<R: std::io::Read + std::io::Seek>(dec: &mut Decoder<R>) -> u16 {
    dec.find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
        .ok()
        .flatten()
        .unwrap_or(1)
}

fn find_tag<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    tag: Tag,
    name: &str,
) -> Result<Option<tiff::decoder::ifd::Value>, DemError> {
    dec.find_tag(tag).map_err(|e| {
        DemError::malformed(
            name,
            format!(
                "cannot read TIFF tag {}: {e}; the file is damaged (check it with gdalinfo)",
                tag.to_u16()
            ),
        )
    })
}

/// An axis-aligned georeference: scale and one tiepoint (I,J) → (X,Y).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Georef {
    sx: f64,
    sy: f64,
    i: f64,
    j: f64,
    x: f64,
    y: f64,
}

/// The GeoKey directory (tag 34735): the CRS and the raster type; none means a local grid.
fn geokeys<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    name: &str,
) -> Result<GeoKeys, DemError> {
    let bad = |msg: String| DemError::malformed(name, msg);
    Ok(match find_tag(dec, Tag::GeoKeyDirectoryTag, name)? {
        Some(v) => parse_geokeys(
            &to_u16s(v)
                .ok_or_else(|| bad("GeoKeyDirectory (tag 34735) is not a list of SHORTs".into()))?,
        )
        .map_err(|e| bad(e.to_string()))?,
        None => GeoKeys {
            crs: Crs::Local,
            pixel_is_point: false,
        },
    })
}

fn georeference<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    name: &str,
) -> Result<Georef, DemError> {
    let bad = |msg: String| DemError::malformed(name, msg);
    let doubles =
        |v: Option<tiff::decoder::ifd::Value>, tag: &str| -> Result<Option<Vec<f64>>, DemError> {
            v.map(|v| to_f64s(v).ok_or_else(|| bad(format!("{tag} is not a list of numbers"))))
                .transpose()
        };
    let scale = doubles(
        find_tag(dec, Tag::ModelPixelScaleTag, name)?,
        "ModelPixelScale (33550)",
    )?;
    let ties = doubles(
        find_tag(dec, Tag::ModelTiepointTag, name)?,
        "ModelTiepoint (33922)",
    )?;
    let matrix = doubles(
        find_tag(dec, Tag::ModelTransformationTag, name)?,
        "ModelTransformation (34264)",
    )?;
    if let Some(m) = matrix {
        if m.len() < 16 {
            return Err(bad(format!(
                "ModelTransformation (34264) has {} values, 16 expected",
                m.len()
            )));
        }
        // x = m0·I + m1·J + m3, y = m4·I + m5·J + m7.
        let north_up = m[1] == 0.0 && m[4] == 0.0 && m[0] > 0.0 && m[5] < 0.0;
        if !north_up {
            return Err(bad(
                "is rotated or sheared (GeoTIFF ModelTransformation); terracover needs a north-up grid: \
                 resample it with `gdalwarp -t_srs <its CRS>` first"
                    .into(),
            ));
        }
        return check_georef(
            Georef {
                sx: m[0],
                sy: -m[5],
                i: 0.0,
                j: 0.0,
                x: m[3],
                y: m[7],
            },
            name,
        );
    }
    let (scale, ties) = match (scale, ties) {
        (Some(s), Some(t)) => (s, t),
        _ => {
            return Err(bad(
                "has no georeferencing (ModelPixelScale 33550 and ModelTiepoint 33922 tags); \
                 assign it with `gdal_translate -a_srs EPSG:<code> -a_ullr ...` or use a GeoTIFF"
                    .into(),
            ))
        }
    };
    if scale.len() < 2 {
        return Err(bad(format!(
            "ModelPixelScale (33550) has {} values, at least 2 expected",
            scale.len()
        )));
    }
    if ties.len() < 6 || ties.len() % 6 != 0 {
        return Err(bad(format!(
            "ModelTiepoint (33922) has {} values, a multiple of 6 expected",
            ties.len()
        )));
    }
    if ties.len() > 6 {
        return Err(bad(format!(
            "is georeferenced by {} ground control points, not a regular grid: \
             warp it with `gdalwarp` first",
            ties.len() / 6
        )));
    }
    if scale[1] < 0.0 && scale[1].is_finite() {
        return Err(bad(
            "has a negative y pixel scale (south-up); flip it to north-up with `gdalwarp` first"
                .into(),
        ));
    }
    check_georef(
        Georef {
            sx: scale[0],
            sy: scale[1],
            i: ties[0],
            j: ties[1],
            x: ties[3],
            y: ties[4],
        },
        name,
    )
}

fn check_georef(g: Georef, name: &str) -> Result<Georef, DemError> {
    if !(g.sx.is_finite() && g.sx > 0.0 && g.sy.is_finite() && g.sy > 0.0) {
        return Err(DemError::malformed(
            name,
            format!(
                "pixel size ({}, {}) must be finite and positive; fix the georeferencing (gdal_edit.py -a_ullr)",
                g.sx, g.sy
            ),
        ));
    }
    if ![g.i, g.j, g.x, g.y].iter().all(|v| v.is_finite()) {
        return Err(DemError::malformed(name, "the tiepoint is not finite"));
    }
    Ok(g)
}

fn to_f64s(v: tiff::decoder::ifd::Value) -> Option<Vec<f64>> {
    use tiff::decoder::ifd::Value::*;
    match v {
        List(vs) => vs.into_iter().map(scalar_f64).collect(),
        other => Some(vec![scalar_f64(other)?]),
    }
}

fn scalar_f64(v: tiff::decoder::ifd::Value) -> Option<f64> {
    use tiff::decoder::ifd::Value::*;
    Some(match v {
        Double(x) => x,
        Float(x) => f64::from(x),
        Byte(x) => f64::from(x),
        Short(x) => f64::from(x),
        Unsigned(x) => f64::from(x),
        SignedShort(x) => f64::from(x),
        Signed(x) => f64::from(x),
        _ => return None,
    })
}

fn to_u16s(v: tiff::decoder::ifd::Value) -> Option<Vec<u16>> {
    v.into_u16_vec().ok()
}

/// A GeoKey directory or GDAL tag we cannot take a CRS or nodata value from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum GeoKeyError {
    #[error("GeoKeyDirectory (tag 34735) has {0} values, at least 4 expected")]
    Short(usize),
    #[error("GeoKeyDirectory (tag 34735) announces {count} keys but holds only {len} values")]
    Truncated { count: usize, len: usize },
    #[error("GTRasterTypeGeoKey is {0}, expected 1 (area) or 2 (point)")]
    RasterType(u16),
    #[error(
        "the {0} CRS is user-defined (no EPSG code); reproject it to an EPSG CRS with \
         `gdalwarp -t_srs EPSG:<code>`"
    )]
    UserDefined(&'static str),
    #[error(
        "GeoKeyDirectory says projected but has no ProjectedCSTypeGeoKey (3072); \
         assign the CRS with `gdal_edit.py -a_srs EPSG:<code>`"
    )]
    NoProjectedCode,
    #[error(
        "GeoKeyDirectory says geographic but has no GeographicTypeGeoKey (2048); \
         assign the CRS with `gdal_edit.py -a_srs EPSG:4326`"
    )]
    NoGeographicCode,
    #[error("GTModelTypeGeoKey is {0} (not projected or geographic); reproject with gdalwarp")]
    ModelType(u16),
    #[error("GDAL_NODATA (tag 42113) is not text")]
    NodataNotText,
    #[error("GDAL_NODATA (tag 42113) {0:?} is not a number")]
    NodataNotNumber(String),
}

/// Decodes the GeoKeyDirectory: `[version, revision, minor, count]` then
/// `count` entries of `[key, location, count, value]`.
pub(crate) fn parse_geokeys(d: &[u16]) -> Result<GeoKeys, GeoKeyError> {
    if d.len() < 4 {
        return Err(GeoKeyError::Short(d.len()));
    }
    let count = d[3] as usize;
    if d.len() < 4 + 4 * count {
        return Err(GeoKeyError::Truncated {
            count,
            len: d.len(),
        });
    }
    let mut model = None;
    let mut raster = None;
    let mut geographic = None;
    let mut projected = None;
    for e in d[4..4 + 4 * count].chunks_exact(4) {
        // Location 0: the value is in the entry itself (all keys we read).
        let value = (e[1] == 0).then_some(e[3]);
        match e[0] {
            GT_MODEL_TYPE => model = value,
            GT_RASTER_TYPE => raster = value,
            GEOGRAPHIC_TYPE => geographic = value,
            PROJECTED_CS_TYPE => projected = value,
            _ => {}
        }
    }
    let pixel_is_point = match raster {
        None | Some(1) => false,
        Some(2) => true,
        Some(v) => return Err(GeoKeyError::RasterType(v)),
    };
    let user = GeoKeyError::UserDefined;
    let crs = match (model, projected, geographic) {
        (Some(1) | None, Some(USER_DEFINED), _) => return Err(user("projected")),
        (Some(1) | None, Some(code), _) => Crs::Epsg(u32::from(code)),
        (Some(1), None, _) => return Err(GeoKeyError::NoProjectedCode),
        (Some(2) | None, _, Some(USER_DEFINED)) => return Err(user("geographic")),
        (Some(2) | None, _, Some(code)) => Crs::Epsg(u32::from(code)),
        (Some(2), _, None) => return Err(GeoKeyError::NoGeographicCode),
        (None, None, None) => Crs::Local,
        (Some(m), _, _) => return Err(GeoKeyError::ModelType(m)),
    };
    Ok(GeoKeys {
        crs,
        pixel_is_point,
    })
}

/// GDAL_NODATA is ASCII: a number, or "nan".
fn parse_nodata(v: tiff::decoder::ifd::Value) -> Result<f64, GeoKeyError> {
    let s = match v {
        tiff::decoder::ifd::Value::Ascii(s) => s,
        other => return scalar_f64(other).ok_or(GeoKeyError::NodataNotText),
    };
    let t = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
    t.parse::<f64>()
        .map_err(|_| GeoKeyError::NodataNotNumber(t.to_string()))
}

/// Samples as f64, and whether they were f32 (so nodata is compared in f32).
fn to_f64(r: DecodingResult) -> Option<(Vec<f64>, bool)> {
    fn conv<T: Copy>(v: Vec<T>, f: impl Fn(T) -> f64) -> Vec<f64> {
        v.into_iter().map(f).collect()
    }
    Some(match r {
        DecodingResult::I16(v) => (conv(v, f64::from), false),
        DecodingResult::U16(v) => (conv(v, f64::from), false),
        DecodingResult::I32(v) => (conv(v, f64::from), false),
        DecodingResult::U32(v) => (conv(v, f64::from), false),
        DecodingResult::I8(v) => (conv(v, f64::from), false),
        DecodingResult::U8(v) => (conv(v, f64::from), false),
        DecodingResult::F32(v) => (conv(v, f64::from), true),
        DecodingResult::F64(v) => (v, false),
        DecodingResult::F16(v) => (conv(v, |x| x.to_f64()), true),
        DecodingResult::I64(v) => (conv(v, |x| x as f64), false),
        DecodingResult::U64(v) => (conv(v, |x| x as f64), false),
    })
}

/// Nodata → NaN; any other non-finite sample is an error `(col, row, value)`.
fn apply_nodata(
    mut z: Vec<f64>,
    nodata: Option<f64>,
    f32_data: bool,
    cols: usize,
) -> Result<Vec<f64>, (usize, usize, f64)> {
    for (k, v) in z.iter_mut().enumerate() {
        let is_nodata = match nodata {
            Some(nd) if nd.is_nan() => v.is_nan(),
            // GDAL writes the nodata of an f32 raster in full precision: compare as f32.
            Some(nd) if f32_data => (*v as f32) == (nd as f32),
            Some(nd) => *v == nd,
            None => false,
        };
        if is_nodata {
            *v = f64::NAN;
        } else if !v.is_finite() {
            return Err((k % cols, k / cols, *v));
        }
    }
    Ok(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geokeys() {
        // Projected 32611, pixel-is-area.
        let d = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32611];
        assert_eq!(
            parse_geokeys(&d),
            Ok(GeoKeys {
                crs: Crs::Epsg(32611),
                pixel_is_point: false
            })
        );
        let d = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 2, 2048, 0, 1, 4326];
        assert_eq!(
            parse_geokeys(&d),
            Ok(GeoKeys {
                crs: Crs::Epsg(4326),
                pixel_is_point: true
            })
        );
        assert!(parse_geokeys(&[1, 1, 0, 5, 1024, 0, 1, 1]).is_err());
        assert!(parse_geokeys(&[1, 1]).is_err());
        assert!(parse_geokeys(&[1, 1, 0, 1, 3072, 0, 1, 32767])
            .unwrap_err()
            .to_string()
            .contains("user-defined"));
        assert!(parse_geokeys(&[1, 1, 0, 1, 1024, 0, 1, 1]).is_err());
    }

    #[test]
    fn nodata_in_f32() {
        let nd = -3.4028234663852886e38;
        let z = vec![1.0, f64::from(f32::MIN), 2.0, 3.0];
        let out = apply_nodata(z, Some(nd), true, 2).unwrap();
        assert!(out[1].is_nan());
        match apply_nodata(vec![1.0, 2.0, 3.0, f64::NAN], None, true, 2) {
            Err((1, 1, v)) => assert!(v.is_nan()),
            other => panic!("{other:?}"),
        }
    }
}
