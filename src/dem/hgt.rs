//! Reader stub (to be completed by the DEM work).

use std::path::Path;

use super::{Dem, DemError};

pub fn read(path: &Path) -> Result<Dem, DemError> {
    Err(DemError::Unsupported {
        path: path.display().to_string(),
        msg: "hgt reader not implemented yet".into(),
    })
}
