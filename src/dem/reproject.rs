//! Bringing a geographic DEM into a metric UTM grid.
//!
//! The surface fit and the planner work in metres with square cells, so a
//! lon/lat DEM (SRTM, Copernicus) is resampled once, up front, onto a regular
//! grid in the UTM zone of the survey. The new grid lies inside the old one
//! (every new node has four geographic neighbours) and keeps about the native
//! resolution, so no data is invented at the edges and little is lost.

use super::{Dem, MAX_CELLS};
use crate::geo::crs::{utm_epsg_for, Transformer};
use crate::geo::{Crs, GeoError};

/// Metres per degree of latitude (WGS 84, mid-latitudes) and of longitude at
/// the equator: only used to choose a cell size, so a round figure is enough.
const M_PER_DEG_LAT: f64 = 110_574.0;
const M_PER_DEG_LON: f64 = 111_320.0;

/// Samples per edge when projecting the geographic rectangle's boundary:
/// edges curve in UTM, and the inner rectangle must clear every sample.
const EDGE_SAMPLES: usize = 64;

/// Resamples a geographic (EPSG:4326) DEM into the UTM zone of `center`
/// (lon, lat), keeping about the native resolution. A projected DEM is returned
/// unchanged.
///
/// Cell size: the native spacing in metres at the centre latitude (the smaller
/// of dx·111320·cos(lat) and dy·110574), rounded down to two significant
/// figures (25.5 m → 25 m). Extent: the largest axis-aligned UTM rectangle
/// inside the projected bounding box of the valid nodes, on multiples of the
/// cell size. Values: bilinear in lon/lat, NaN where any of the four
/// neighbours is nodata.
pub fn to_planar(dem: &Dem, center: [f64; 2]) -> Result<Dem, GeoError> {
    let utm = Crs::Epsg(utm_epsg_for(center[0], center[1]));
    to_planar_in(dem, &utm, center)
}

/// As [`to_planar`], into the given UTM zone `utm` (the planning CRS, which
/// the caller's coordinates are in: the zone of `center` may be another one
/// when the DEM straddles a zone boundary).
pub fn to_planar_in(dem: &Dem, utm: &Crs, center: [f64; 2]) -> Result<Dem, GeoError> {
    if !dem.crs.is_geographic() {
        return Ok(dem.clone());
    }
    let fail = |msg: String| GeoError::Reproject {
        dem: dem.source.clone(),
        msg,
    };
    if !(center[0].is_finite() && center[1].is_finite() && center[1].abs() < 84.0) {
        return Err(fail(format!(
            "centre ({}, {}) is not a finite lon/lat within UTM's ±84° latitude",
            center[0], center[1]
        )));
    }
    if utm.utm_zone().is_none() {
        return Err(fail(format!("{utm} is not a WGS 84 / UTM zone")));
    }
    let utm = utm.clone();
    let cell = cell_size(dem.dx, dem.dy, center[1]).ok_or_else(|| {
        fail(format!(
            "cannot choose a cell size from spacing ({}°, {}°)",
            dem.dx, dem.dy
        ))
    })?;

    // The lon/lat rectangle of the valid nodes.
    let (c0, r0, c1, r1) =
        valid_bounds(dem).ok_or_else(|| fail("every node is nodata".to_string()))?;
    let [lon0, lat1] = dem.node_xy(c0, r0);
    let [lon1, lat0] = dem.node_xy(c1, r1);

    // The inner UTM rectangle of its projected boundary.
    let fwd = Transformer::new(&Crs::Epsg(4326), &utm)?;
    let proj = |lon: f64, lat: f64| {
        fwd.convert(lon, lat)
            .map_err(|e| fail(format!("projecting the DEM's edge: {e}")))
    };
    let (mut xmin, mut xmax) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut ymin, mut ymax) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..=EDGE_SAMPLES {
        let t = k as f64 / EDGE_SAMPLES as f64;
        let (lon, lat) = (lon0 + t * (lon1 - lon0), lat0 + t * (lat1 - lat0));
        xmin = xmin.max(proj(lon0, lat)?[0]);
        xmax = xmax.min(proj(lon1, lat)?[0]);
        ymin = ymin.max(proj(lon, lat0)?[1]);
        ymax = ymax.min(proj(lon, lat1)?[1]);
    }
    // Nodes on multiples of the cell size, strictly inside.
    let x0 = (xmin / cell).ceil() * cell;
    let y0 = (ymax / cell).floor() * cell;
    let span = |a: f64, b: f64| {
        let n = ((b - a) / cell).floor();
        if n.is_finite() && n >= 1.0 {
            Some(n as usize + 1)
        } else {
            None
        }
    };
    let (Some(cols), Some(rows)) = (span(x0, xmax), span(ymin, y0)) else {
        return Err(fail(format!(
            "the DEM's valid area is too small for two {cell} m cells in {utm}"
        )));
    };
    match cols.checked_mul(rows) {
        Some(n) if n <= MAX_CELLS => {}
        _ => {
            return Err(fail(format!(
                "the UTM grid would be {cols}×{rows} cells of {cell} m, over the limit of {MAX_CELLS}; crop the DEM first"
            )))
        }
    }

    let inv = Transformer::new(&utm, &Crs::Epsg(4326))?;
    let mut z = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        let y = y0 - r as f64 * cell;
        for c in 0..cols {
            let x = x0 + c as f64 * cell;
            let [lon, lat] = inv
                .convert(x, y)
                .map_err(|e| fail(format!("node ({c}, {r}): {e}")))?;
            z.push(bilinear(dem, lon, lat));
        }
    }
    Dem::new(dem.source.clone(), utm, cols, rows, x0, y0, cell, cell, z)
        .map_err(|e| fail(e.to_string()))
}

/// The native spacing in metres at `lat`, rounded down to 2 significant
/// figures so that the grid has a readable cell size.
fn cell_size(dx: f64, dy: f64, lat: f64) -> Option<f64> {
    let m = (dx * M_PER_DEG_LON * lat.to_radians().cos()).min(dy * M_PER_DEG_LAT);
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    let unit = 10f64.powf(m.log10().floor() - 1.0);
    // Guard against 24.999… from the division landing just below an integer.
    let r = ((m / unit) * (1.0 + 1e-12)).floor() * unit;
    Some(if r > 0.0 { r } else { m })
}

/// Columns and rows `(c0, r0, c1, r1)`, inclusive, of the bounding box of the
/// valid nodes.
fn valid_bounds(dem: &Dem) -> Option<(usize, usize, usize, usize)> {
    let (mut c0, mut r0, mut c1, mut r1) = (usize::MAX, usize::MAX, 0, 0);
    for r in 0..dem.rows {
        for c in 0..dem.cols {
            if !dem.at(c, r).is_nan() {
                c0 = c0.min(c);
                r0 = r0.min(r);
                c1 = c1.max(c);
                r1 = r1.max(r);
            }
        }
    }
    (c0 < c1 && r0 < r1).then_some((c0, r0, c1, r1))
}

/// Bilinear interpolation of the geographic grid at (lon, lat); NaN outside
/// the grid or if any of the four surrounding nodes is nodata.
fn bilinear(dem: &Dem, lon: f64, lat: f64) -> f64 {
    let fc = (lon - dem.x0) / dem.dx;
    let fr = (dem.y0 - lat) / dem.dy;
    let (cmax, rmax) = ((dem.cols - 1) as f64, (dem.rows - 1) as f64);
    // A hair of slack for nodes that land on the last row or column.
    let tol = 1e-9;
    if !(fc >= -tol && fc <= cmax + tol && fr >= -tol && fr <= rmax + tol) {
        return f64::NAN;
    }
    let c = (fc.floor().max(0.0) as usize).min(dem.cols - 2);
    let r = (fr.floor().max(0.0) as usize).min(dem.rows - 2);
    let (u, v) = (fc - c as f64, fr - r as f64);
    let (z00, z10) = (dem.at(c, r), dem.at(c + 1, r));
    let (z01, z11) = (dem.at(c, r + 1), dem.at(c + 1, r + 1));
    // NaN propagates through the arithmetic, as wanted.
    (1.0 - v) * ((1.0 - u) * z00 + u * z10) + v * ((1.0 - u) * z01 + u * z11)
}
