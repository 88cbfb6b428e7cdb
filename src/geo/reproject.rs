//! Bringing a geographic DEM into a metric UTM grid (to be completed by the geo work).

use super::GeoError;
use crate::dem::Dem;

/// Resamples a geographic (EPSG:4326) DEM into the UTM zone of `center`
/// (lon, lat), keeping about the native resolution. A projected DEM is returned
/// unchanged.
pub fn to_planar(dem: &Dem, center: [f64; 2]) -> Result<Dem, GeoError> {
    let _ = center;
    if dem.crs.is_geographic() {
        return Err(GeoError::UnsupportedCrs(dem.crs.label()));
    }
    Ok(dem.clone())
}
