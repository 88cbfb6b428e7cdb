//! Coordinates and survey areas: CRS transforms, polygons (validation,
//! decomposition into convex cells) and reading survey-area files.

pub mod area_file;
pub mod area_shp;
pub mod crs;
pub mod decompose;
pub mod polygon;
pub mod region;
pub mod sweep;
pub mod wkt;
pub mod zone;
pub mod zone_file;
pub mod zone_geom;

pub use crs::Crs;
pub use polygon::Polygon;
pub use region::{Part, Region};

use std::path::{Path, PathBuf};

/// The sidecar of `path` with extension `ext` (a shapefile's `.prj`, `.shx`,
/// `.dbf`; a grid's `.prj`), in lower or upper case, if there is one.
pub fn sidecar(path: &Path, ext: &str) -> Option<PathBuf> {
    [ext.to_ascii_lowercase(), ext.to_ascii_uppercase()]
        .iter()
        .map(|e| path.with_extension(e))
        .find(|p| p.is_file())
}

/// Errors about coordinates and areas. Messages name the file or field.
#[derive(Debug, thiserror::Error)]
pub enum GeoError {
    #[error("unsupported CRS {0}; terracover handles EPSG:4326, WGS 84 / UTM (EPSG:326xx, 327xx) and EPSG:3857")]
    UnsupportedCrs(String),
    #[error("coordinate transform {from} → {to} failed for ({x}, {y}): {msg}")]
    Transform {
        from: String,
        to: String,
        x: f64,
        y: f64,
        msg: String,
    },
    #[error("the DEM has no CRS, so latitude/longitude are unknown; give a DEM with a CRS (.prj next to an .asc) or area coordinates in the DEM's own frame")]
    NoCrs,
    #[error("survey area{}: {msg}", .path.as_ref().map(|p| format!(" {p}")).unwrap_or_default())]
    BadArea { path: Option<String>, msg: String },
    #[error("cannot bring DEM {dem} into a metric grid: {msg}")]
    Reproject { dem: String, msg: String },
    #[error("no-fly zones {path}: {msg}")]
    BadZone { path: String, msg: String },
    #[error("cannot read survey area {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the obstacle surface (--obstacles) {dsm} does not cover the flown path: {count} path sample(s) lie outside it or next to its nodata posts, e.g. ({x:.1}, {y:.1}) on the {segment} segment; nothing is known to stand there, so the clearance cannot be checked: give a DSM that covers the whole flight (the area, its turns, and the takeoff and return legs to home), or fill its holes (e.g. gdal_fillnodata.py)")]
    ObstaclesUncovered {
        dsm: String,
        count: usize,
        x: f64,
        y: f64,
        segment: String,
    },
}

impl GeoError {
    /// Attaches the file a [`GeoError::BadArea`] came from (polygon validation
    /// does not know it; the reader does).
    pub fn with_path(self, path: &std::path::Path) -> GeoError {
        match self {
            GeoError::BadArea { path: None, msg } => GeoError::BadArea {
                path: Some(path.display().to_string()),
                msg,
            },
            other => other,
        }
    }
}
