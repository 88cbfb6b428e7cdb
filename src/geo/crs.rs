//! Coordinate reference systems and transforms (to be completed by the geo work).

use serde::{Deserialize, Serialize};

use super::GeoError;

/// A coordinate reference system: an EPSG code, or a local frame with no CRS.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Crs {
    Epsg(u32),
    /// A local metric frame (no georeferencing): no latitude/longitude.
    Local,
}

impl Crs {
    /// "EPSG:32611" or "local".
    pub fn label(&self) -> String {
        match self {
            Crs::Epsg(c) => format!("EPSG:{c}"),
            Crs::Local => "local".to_string(),
        }
    }

    /// Parses "EPSG:32611" (case-insensitive) or "local".
    pub fn parse(s: &str) -> Result<Crs, GeoError> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("local") {
            return Ok(Crs::Local);
        }
        let code = t
            .get(..5)
            .filter(|p| p.eq_ignore_ascii_case("EPSG:"))
            .and_then(|_| t[5..].parse::<u32>().ok())
            .ok_or_else(|| GeoError::UnsupportedCrs(t.to_string()))?;
        Ok(Crs::Epsg(code))
    }

    /// Geographic (degrees) rather than projected (metres).
    pub fn is_geographic(&self) -> bool {
        matches!(self, Crs::Epsg(4326))
    }
}

impl From<Crs> for String {
    fn from(c: Crs) -> String {
        c.label()
    }
}

impl TryFrom<String> for Crs {
    type Error = GeoError;
    fn try_from(s: String) -> Result<Crs, GeoError> {
        Crs::parse(&s)
    }
}

impl std::fmt::Display for Crs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

/// The WGS 84 / UTM EPSG code of the zone holding (lon, lat).
pub fn utm_epsg_for(lon: f64, lat: f64) -> u32 {
    let zone = (((lon + 180.0) / 6.0).floor() as i64).clamp(0, 59) as u32 + 1;
    if lat >= 0.0 {
        32600 + zone
    } else {
        32700 + zone
    }
}

/// Planar (x, y) in `crs` → (lon, lat) in degrees (WGS 84).
pub fn to_lonlat(crs: &Crs, x: f64, y: f64) -> Result<[f64; 2], GeoError> {
    let _ = (x, y);
    match crs {
        Crs::Local => Err(GeoError::NoCrs),
        other => Err(GeoError::UnsupportedCrs(other.label())),
    }
}

/// (lon, lat) in degrees (WGS 84) → planar (x, y) in `crs`.
pub fn from_lonlat(crs: &Crs, lon: f64, lat: f64) -> Result<[f64; 2], GeoError> {
    let _ = (lon, lat);
    match crs {
        Crs::Local => Err(GeoError::NoCrs),
        other => Err(GeoError::UnsupportedCrs(other.label())),
    }
}
