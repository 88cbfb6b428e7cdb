//! The `.prj` sidecar of ESRI grids and point files: a WKT string, parsed by
//! [`crate::geo::wkt`].

use std::path::{Path, PathBuf};

use super::DemError;
use crate::geo::crs::Crs;
pub use crate::geo::wkt::{parse_wkt_crs, WktError};

/// The `.prj` beside `path` (same stem), if there is one.
pub fn prj_path(path: &Path) -> Option<PathBuf> {
    crate::geo::sidecar(path, "prj")
}

/// The CRS of the data file `path`: from its `.prj` sidecar, or
/// [`Crs::Local`] when there is none.
pub fn crs_beside(path: &Path) -> Result<Crs, DemError> {
    match prj_path(path) {
        Some(prj) => read_prj(&prj),
        None => Ok(Crs::Local),
    }
}

/// Reads a `.prj` file and returns its CRS; an unrecognised one is an error
/// naming the file and what it holds.
pub fn read_prj(prj: &Path) -> Result<Crs, DemError> {
    let bytes = super::read_bytes(prj)?;
    let text = String::from_utf8_lossy(&bytes);
    parse_wkt_crs(&text).map_err(|msg| {
        DemError::malformed(
            &prj.display().to_string(),
            format!(
                "cannot tell the CRS from this .prj: {msg}; write an EPSG WKT into it \
                 (e.g. from `gdalsrsinfo -o wkt1 EPSG:32611`) or delete it to use local coordinates"
            ),
        )
    })
}
