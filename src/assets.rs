//! The bundled real DEM and survey area, compiled into the binary so every
//! command works with no files at all. Sources and licence: assets/README.md.

use crate::dem::{self, Dem, DemError};
use crate::geo::{Crs, GeoError, Polygon};

/// A 60×60-cell (1.8 km) crop of the SRTM 30 m Big Tujunga tile, EPSG:32611.
pub const DEM_TIF: &[u8] = include_bytes!("../assets/bigtujunga_crop.tif");
/// The name the bundled DEM goes by in plans and messages.
pub const DEM_NAME: &str = "bundled:bigtujunga_crop.tif (SRTM 30 m)";
/// The bundled survey polygon, x,y in EPSG:32611.
pub const AREA_CSV: &str = include_str!("../assets/area_utm.csv");
/// The CRS of [`AREA_CSV`].
pub const AREA_CRS: Crs = Crs::Epsg(32611);

/// The bundled DEM.
pub fn dem() -> Result<Dem, DemError> {
    dem::geotiff::parse(DEM_TIF, DEM_NAME)
}

/// The bundled survey area in `target` (the bundled DEM's CRS, EPSG:32611).
pub fn area(target: &Crs) -> Result<Polygon, GeoError> {
    let mut pts = Vec::new();
    for line in AREA_CSV.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let mut it = line.split(',').map(|s| s.trim().parse::<f64>());
        if let (Some(Ok(x)), Some(Ok(y))) = (it.next(), it.next()) {
            pts.push([x, y]);
        }
    }
    if *target != AREA_CRS {
        let mut out = Vec::with_capacity(pts.len());
        for [x, y] in pts {
            let [lon, lat] = crate::geo::crs::to_lonlat(&AREA_CRS, x, y)?;
            out.push(crate::geo::crs::from_lonlat(target, lon, lat)?);
        }
        pts = out;
    }
    Polygon::new(pts)
}
