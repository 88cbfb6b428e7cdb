//! Coordinate reference systems and transforms.
//!
//! Only the CRSs a drone survey needs are supported: WGS 84 lon/lat
//! (EPSG:4326), WGS 84 / UTM north and south (EPSG:32601–32660, 32701–32760)
//! and Web Mercator (EPSG:3857). Transforms go through proj4rs, a pure-Rust
//! port of PROJ that agrees with it to well under a millimetre for these
//! projections, so no C library is needed.

use serde::{Deserialize, Serialize};

use proj4rs::proj::Proj;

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

    /// The UTM zone (1–60) and whether it is southern, for a WGS 84 / UTM code.
    pub fn utm_zone(&self) -> Option<(u32, bool)> {
        match self {
            Crs::Epsg(c @ 32601..=32660) => Some((c - 32600, false)),
            Crs::Epsg(c @ 32701..=32760) => Some((c - 32700, true)),
            _ => None,
        }
    }

    /// The PROJ string proj4rs needs for this CRS; errors name what is missing
    /// (a local frame has no CRS, other EPSG codes are not supported).
    pub fn proj_string(&self) -> Result<String, GeoError> {
        if let Some((zone, south)) = self.utm_zone() {
            let s = if south { " +south" } else { "" };
            return Ok(format!(
                "+proj=utm +zone={zone}{s} +datum=WGS84 +units=m +no_defs"
            ));
        }
        match self {
            Crs::Local => Err(GeoError::NoCrs),
            Crs::Epsg(4326) => Ok("+proj=longlat +datum=WGS84 +no_defs".to_string()),
            // PROJ's own EPSG:3857 definition: spherical Mercator on the WGS 84
            // semi-major axis, with no datum shift (`@null`).
            Crs::Epsg(3857) => Ok(concat!(
                "+proj=merc +a=6378137 +b=6378137 +lat_ts=0 +lon_0=0 +x_0=0 +y_0=0 +k=1 ",
                "+units=m +nadgrids=@null +wktext +no_defs"
            )
            .to_string()),
            other => Err(GeoError::UnsupportedCrs(other.label())),
        }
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

/// The WGS 84 / UTM EPSG code of the zone holding (lon, lat), with the grid's
/// two exceptions: south-west Norway (56–64° N, 3–12° E) is in zone 32, and
/// Svalbard (72–84° N) uses zones 31, 33, 35 and 37 only. (The UTM grid zone
/// definition, as in the `utm` Python package's `latlon_to_zone_number`.)
pub fn utm_epsg_for(lon: f64, lat: f64) -> u32 {
    let mut zone = (((lon + 180.0) / 6.0).floor() as i64).clamp(0, 59) as u32 + 1;
    if (56.0..64.0).contains(&lat) && (3.0..12.0).contains(&lon) {
        zone = 32;
    }
    if (72.0..84.0).contains(&lat) {
        zone = match lon {
            l if (0.0..9.0).contains(&l) => 31,
            l if (9.0..21.0).contains(&l) => 33,
            l if (21.0..33.0).contains(&l) => 35,
            l if (33.0..42.0).contains(&l) => 37,
            _ => zone,
        };
    }
    if lat >= 0.0 {
        32600 + zone
    } else {
        32700 + zone
    }
}

/// A transform between two supported CRSs, built once and applied to many
/// points (building a [`Proj`] parses a string, so it is worth reusing).
///
/// Geographic coordinates are in degrees on both sides; the radian convention
/// of proj4rs stays inside.
#[derive(Clone)]
pub struct Transformer {
    from: Crs,
    to: Crs,
    /// None when `from == to`: the identity needs no PROJ round trip.
    projs: Option<(Proj, Proj)>,
}

impl std::fmt::Debug for Transformer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transformer")
            .field("from", &self.from)
            .field("to", &self.to)
            .finish()
    }
}

impl Transformer {
    /// Builds the transform `from` → `to`. Fails with [`GeoError::NoCrs`] for a
    /// local frame and [`GeoError::UnsupportedCrs`] for other EPSG codes.
    pub fn new(from: &Crs, to: &Crs) -> Result<Self, GeoError> {
        let make = |crs: &Crs| -> Result<Proj, GeoError> {
            let s = crs.proj_string()?;
            Proj::from_proj_string(&s).map_err(|e| GeoError::Transform {
                from: from.label(),
                to: to.label(),
                x: f64::NAN,
                y: f64::NAN,
                msg: format!("cannot set up {}: {e}", crs.label()),
            })
        };
        // Check both ends even for the identity, so an unsupported CRS is
        // reported up front rather than passed through silently.
        let src = make(from)?;
        let dst = make(to)?;
        let projs = if from == to { None } else { Some((src, dst)) };
        Ok(Transformer {
            from: from.clone(),
            to: to.clone(),
            projs,
        })
    }

    pub fn from_crs(&self) -> &Crs {
        &self.from
    }

    pub fn to_crs(&self) -> &Crs {
        &self.to
    }

    /// Converts one point. Geographic input is (lon, lat) in degrees and must
    /// have |lat| ≤ 90; non-finite input or output is an error, not a NaN.
    pub fn convert(&self, x: f64, y: f64) -> Result<[f64; 2], GeoError> {
        let fail = |msg: String| GeoError::Transform {
            from: self.from.label(),
            to: self.to.label(),
            x,
            y,
            msg,
        };
        if !(x.is_finite() && y.is_finite()) {
            return Err(fail("coordinates are not finite".into()));
        }
        if self.from.is_geographic() && y.abs() > 90.0 {
            return Err(fail("latitude is outside [-90, 90]".into()));
        }
        let Some((src, dst)) = &self.projs else {
            return Ok([x, y]);
        };
        let mut p = if self.from.is_geographic() {
            (x.to_radians(), y.to_radians(), 0.0)
        } else {
            (x, y, 0.0)
        };
        proj4rs::transform::transform(src, dst, &mut p).map_err(|e| fail(e.to_string()))?;
        let out = if self.to.is_geographic() {
            [p.0.to_degrees(), p.1.to_degrees()]
        } else {
            [p.0, p.1]
        };
        if !(out[0].is_finite() && out[1].is_finite()) {
            return Err(fail("the projection gave no finite result".into()));
        }
        Ok(out)
    }

    /// Converts many points, failing on the first that cannot be converted.
    pub fn convert_all(&self, pts: &[[f64; 2]]) -> Result<Vec<[f64; 2]>, GeoError> {
        pts.iter().map(|p| self.convert(p[0], p[1])).collect()
    }
}

/// Planar (x, y) in `crs` → (lon, lat) in degrees (WGS 84).
pub fn to_lonlat(crs: &Crs, x: f64, y: f64) -> Result<[f64; 2], GeoError> {
    Transformer::new(crs, &Crs::Epsg(4326))?.convert(x, y)
}

/// (lon, lat) in degrees (WGS 84) → planar (x, y) in `crs`.
pub fn from_lonlat(crs: &Crs, lon: f64, lat: f64) -> Result<[f64; 2], GeoError> {
    Transformer::new(&Crs::Epsg(4326), crs)?.convert(lon, lat)
}
