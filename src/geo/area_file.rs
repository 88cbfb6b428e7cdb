//! Reading survey areas: GeoJSON, KML, CSV (to be completed by the geo work).

use std::path::Path;

use super::{Crs, GeoError, Polygon};

/// Reads a survey polygon from `path` and returns it in `target` (the DEM's
/// planning CRS).
pub fn read_area(path: &Path, target: &Crs) -> Result<Polygon, GeoError> {
    let _ = target;
    Err(GeoError::BadArea {
        path: Some(path.display().to_string()),
        msg: "area files are not supported yet".into(),
    })
}
