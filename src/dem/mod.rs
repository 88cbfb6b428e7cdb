//! Reading terrain: digital elevation models in several formats, all brought
//! into one [`Dem`]: a regular grid of node elevations with its georeferencing.
//!
//! Nodes are where the B-spline control points go. For a pixel-is-area raster
//! (ESRI ASCII, most GeoTIFFs) they are the cell centres, as GDAL reads them;
//! for a pixel-is-point raster they are the points themselves.

pub mod asc;
pub mod fit;
pub mod geotiff;
pub mod hgt;
pub mod las;
pub mod prj;
pub mod reproject;
pub mod xyz;

pub use prj::read_prj;

use std::path::Path;

use crate::geo::crs::Crs;

/// The largest raster we agree to allocate (cells). A header that claims more is
/// refused before any allocation, so a corrupt file cannot ask for gigabytes.
pub const MAX_CELLS: usize = 200_000_000;

/// Metres of DEM kept around a survey area (the planner's crop,
/// `plan::terrain`), so footprints up to this size need no rebuild. Here, so
/// the readers that window a file ([`xyz::read_window`]) can size it.
pub const MARGIN_M: f64 = 150.0;

/// A regular elevation grid in a planar or geographic CRS.
///
/// Row 0 is the northern-most row; node (col, row) sits at
/// `(x0 + col·dx, y0 − row·dy)`. Elevations are metres above mean sea level.
/// Nodata is stored as NaN (a NaN in the *file* that is not declared nodata is
/// refused by the readers).
#[derive(Debug, Clone, PartialEq)]
pub struct Dem {
    /// Where it came from (a path, or a description for synthetic DEMs).
    pub source: String,
    pub crs: Crs,
    pub cols: usize,
    pub rows: usize,
    /// x (easting, or longitude in degrees) of column 0's nodes.
    pub x0: f64,
    /// y (northing, or latitude in degrees) of row 0's nodes.
    pub y0: f64,
    /// Node spacing along x, > 0.
    pub dx: f64,
    /// Node spacing along y, > 0 (rows go south).
    pub dy: f64,
    /// Row-major elevations, `rows × cols`, NaN = nodata.
    pub z: Vec<f64>,
    /// Set when only a window of the file was read ([`load_window`]): the
    /// grid is then exactly the nodes the planner keeps, and is not cropped again.
    pub window: Option<Window>,
}

/// Which part of a file's raster a [`Dem`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// [cols, rows] of the whole raster in the file.
    pub file_size: [usize; 2],
    /// (col, row) in the file of the window's first node.
    pub offset: [usize; 2],
}

/// A raster's node geometry without its samples: what a header tells, enough
/// to choose a window before any sample is decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub crs: Crs,
    pub cols: usize,
    pub rows: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

impl Grid {
    /// Bounding box of the nodes: `[xmin, ymin, xmax, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        [
            self.x0,
            self.y0 - (self.rows.max(1) - 1) as f64 * self.dy,
            self.x0 + (self.cols.max(1) - 1) as f64 * self.dx,
            self.y0,
        ]
    }
}

/// Nodes `[c0, c1) × [r0, r1)` of a raster.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeRange {
    pub c0: usize,
    pub r0: usize,
    pub c1: usize,
    pub r1: usize,
}

/// Errors from reading a DEM. Every message names the file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    #[error("cannot read DEM {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("DEM {path}: {msg}")]
    Malformed { path: String, msg: String },
    #[error("DEM {path}: unsupported format ({msg}); use an ESRI ASCII grid (.asc), GeoTIFF (.tif), SRTM .hgt, XYZ/CSV points, or a LAS/LAZ point cloud")]
    Unsupported { path: String, msg: String },
    #[error("DEM {path}: raster of {cols}×{rows} cells exceeds the limit of {max} cells; crop it first (e.g. gdal_translate -projwin)")]
    TooLarge {
        path: String,
        cols: usize,
        rows: usize,
        max: usize,
    },
}

impl DemError {
    pub(crate) fn malformed(path: &str, msg: impl Into<String>) -> Self {
        DemError::Malformed {
            path: path.to_string(),
            msg: msg.into(),
        }
    }
}

impl Dem {
    /// A DEM in a local frame (no CRS) with heights `f(x, y)`: `cols × rows`
    /// posts `cell` metres apart, the south-west post at (0, 0). For tests,
    /// benches and examples.
    pub fn from_fn(
        cols: usize,
        rows: usize,
        cell: f64,
        f: impl Fn(f64, f64) -> f64,
    ) -> Result<Dem, DemError> {
        let y0 = rows.saturating_sub(1) as f64 * cell;
        let mut z = Vec::with_capacity(cols * rows);
        for r in 0..rows {
            for c in 0..cols {
                z.push(f(c as f64 * cell, y0 - r as f64 * cell));
            }
        }
        Dem::new("synthetic", Crs::Local, cols, rows, 0.0, y0, cell, cell, z)
    }

    /// Builds a DEM, checking sizes and spacing. `z` is row-major from the north.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        source: impl Into<String>,
        crs: Crs,
        cols: usize,
        rows: usize,
        x0: f64,
        y0: f64,
        dx: f64,
        dy: f64,
        z: Vec<f64>,
    ) -> Result<Self, DemError> {
        let source = source.into();
        if cols < 2 || rows < 2 {
            return Err(DemError::malformed(
                &source,
                format!("grid of {cols}×{rows} nodes is too small; at least 2×2 are needed"),
            ));
        }
        if cols.checked_mul(rows) != Some(z.len()) {
            return Err(DemError::malformed(
                &source,
                format!("{} elevations for a {cols}×{rows} grid", z.len()),
            ));
        }
        if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
            return Err(DemError::malformed(
                &source,
                format!("cell size ({dx}, {dy}) must be finite and positive"),
            ));
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return Err(DemError::malformed(&source, "origin is not finite"));
        }
        Ok(Dem {
            source,
            crs,
            cols,
            rows,
            x0,
            y0,
            dx,
            dy,
            z,
            window: None,
        })
    }

    /// The node geometry.
    pub fn grid(&self) -> Grid {
        Grid {
            crs: self.crs.clone(),
            cols: self.cols,
            rows: self.rows,
            x0: self.x0,
            y0: self.y0,
            dx: self.dx,
            dy: self.dy,
        }
    }

    /// Elevation at node (col, row); NaN for nodata.
    #[inline]
    pub fn at(&self, col: usize, row: usize) -> f64 {
        self.z[row * self.cols + col]
    }

    /// Planar position of node (col, row).
    #[inline]
    pub fn node_xy(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.x0 + col as f64 * self.dx,
            self.y0 - row as f64 * self.dy,
        ]
    }

    /// Bounding box of the nodes: `[xmin, ymin, xmax, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        [
            self.x0,
            self.y0 - (self.rows - 1) as f64 * self.dy,
            self.x0 + (self.cols - 1) as f64 * self.dx,
            self.y0,
        ]
    }

    /// Minimum and maximum of the valid elevations, or None if all are nodata.
    pub fn elevation_range(&self) -> Option<(f64, f64)> {
        let mut it = self.z.iter().copied().filter(|z| !z.is_nan());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), z| (lo.min(z), hi.max(z))))
    }

    /// A sub-grid of nodes `[c0, c1) × [r0, r1)`.
    pub fn crop(&self, c0: usize, r0: usize, c1: usize, r1: usize) -> Result<Dem, DemError> {
        let (c1, r1) = (c1.min(self.cols), r1.min(self.rows));
        if c1 <= c0 + 1 || r1 <= r0 + 1 {
            return Err(DemError::malformed(
                &self.source,
                format!("crop [{c0},{c1})×[{r0},{r1}) leaves fewer than 2×2 nodes"),
            ));
        }
        let mut z = Vec::with_capacity((c1 - c0) * (r1 - r0));
        for r in r0..r1 {
            z.extend_from_slice(&self.z[r * self.cols + c0..r * self.cols + c1]);
        }
        let [x0, y0] = self.node_xy(c0, r0);
        Dem::new(
            self.source.clone(),
            self.crs.clone(),
            c1 - c0,
            r1 - r0,
            x0,
            y0,
            self.dx,
            self.dy,
            z,
        )
    }
}

/// Reads a DEM, choosing the reader by extension (`.asc`, `.tif`/`.tiff`,
/// `.hgt`, `.xyz`/`.csv`/`.txt`, `.las`/`.laz`).
///
/// # Errors
///
/// Every message names the file:
/// - [`DemError::Io`] when the file (or its `.prj` sidecar) cannot be read;
/// - [`DemError::Unsupported`] for an unknown extension;
/// - [`DemError::TooLarge`] for a raster over the cell limit;
/// - [`DemError::Malformed`] for a file that does not parse or that the
///   readers do not take (e.g. a multi-band GeoTIFF), a CRS the `.prj` or the
///   GeoKeys do not tell, or a grid that is too small or irregular.
pub fn load(path: &Path) -> Result<Dem, DemError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "asc" => asc::read(path),
        "tif" | "tiff" => geotiff::read(path),
        "hgt" => hgt::read(path),
        "xyz" | "csv" | "txt" => xyz::read(path, &xyz::FitOptions::default()),
        "las" | "laz" => las::read(path),
        _ => Err(DemError::Unsupported {
            path: path.display().to_string(),
            msg: format!("unknown extension {ext:?}"),
        }),
    }
}

/// The node geometry of the DEM at `path` from its header alone, for the
/// formats that can be read by window (GeoTIFF, ESRI ASCII); None for the others, which
/// are read whole.
pub fn read_grid(path: &Path) -> Result<Option<Grid>, DemError> {
    match extension(path).as_str() {
        "tif" | "tiff" => geotiff::read_grid(path).map(Some),
        "asc" => asc::read_grid(path).map(Some),
        _ => Ok(None),
    }
}

/// Reads only the nodes `range` of the DEM at `path` (a format [`read_grid`]
/// knows); the result carries its [`Window`]. Memory follows the window.
pub fn load_window(path: &Path, range: NodeRange) -> Result<Dem, DemError> {
    match extension(path).as_str() {
        "tif" | "tiff" => geotiff::read_window(path, range),
        "asc" => asc::read_window(path, range),
        _ => load(path),
    }
}

/// The file's extension in lower case ("" without one): what picks its reader.
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads a whole file with a size cap, mapping errors to [`DemError::Io`].
#[allow(dead_code)] // used by the readers
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, DemError> {
    std::fs::read(path).map_err(|source| DemError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Refuses rasters above [`MAX_CELLS`] before allocating them.
#[allow(dead_code)] // used by the readers
pub(crate) fn check_size(path: &str, cols: usize, rows: usize) -> Result<(), DemError> {
    match cols.checked_mul(rows) {
        Some(n) if n <= MAX_CELLS => Ok(()),
        _ => Err(DemError::TooLarge {
            path: path.to_string(),
            cols,
            rows,
            max: MAX_CELLS,
        }),
    }
}
