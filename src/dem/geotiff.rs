//! Reader stub (to be completed by the DEM work).

use std::path::Path;

use super::{Dem, DemError};

pub fn read(path: &Path) -> Result<Dem, DemError> {
    Err(DemError::Unsupported {
        path: path.display().to_string(),
        msg: "geotiff reader not implemented yet".into(),
    })
}

/// Parses GeoTIFF bytes; `source` names them in messages.
pub fn parse(bytes: &[u8], source: &str) -> Result<Dem, DemError> {
    let _ = bytes;
    Err(DemError::Unsupported {
        path: source.to_string(),
        msg: "geotiff reader not implemented yet".into(),
    })
}
