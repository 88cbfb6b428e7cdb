//! Scattered XYZ/CSV points fitted to a grid (to be completed by the DEM work).

use std::path::Path;

use super::{Dem, DemError};

/// Options of the least-squares fit of scattered points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitOptions {
    /// Output node spacing in metres; None chooses one from the point density.
    pub cell: Option<f64>,
}

pub fn read(path: &Path, opts: &FitOptions) -> Result<Dem, DemError> {
    let _ = opts;
    Err(DemError::Unsupported {
        path: path.display().to_string(),
        msg: "xyz reader not implemented yet".into(),
    })
}
