//! How honest the surface is about the ground: its deviation from the DEM's
//! own samples over the area, and the camera-to-ground distance d as achieved
//! to the DEM (not to the smoothed surface the plan was made on).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::coverage::CoverageGrid;
use crate::plan::{Plan, Terrain};

/// Above this fraction of d, the surface's deviation from the DEM is warned
/// about: d as flown differs from d as planned by more than that.
pub const DEVIATION_WARN_FRACTION: f64 = 0.10;

/// Surface height minus the DEM's bilinear height, over the area's cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct SurfaceDeviation {
    /// Median and maximum of |surface − DEM|, metres.
    pub median_abs_m: f64,
    pub max_abs_m: f64,
    /// The most negative (surface below the DEM) and most positive deviation.
    pub min_m: f64,
    pub max_m: f64,
    /// Cells measured (the area's cells inside the DEM).
    pub cells: usize,
}

/// Per photo, the distance from its air point to the DEM along the optical
/// axis (docs/analysis.md): min / median / max over photos, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct DistanceToDem {
    pub min: f64,
    pub median: f64,
    pub max: f64,
    pub planned: f64,
    /// Photos whose axis does not meet the DEM within 4·d (not counted).
    pub missed: usize,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The deviation of the surface from the DEM at the centres of the area's cells.
pub fn deviation(terrain: &Terrain, grid: &CoverageGrid) -> SurfaceDeviation {
    let g = &grid.geom;
    let mut devs: Vec<f64> = (0..g.len())
        .filter(|&k| grid.inside[k] && grid.z[k].is_finite())
        .filter_map(|k| {
            let [x, y] = g.centre(k % g.cols, k / g.cols);
            terrain.dem_height_at(x, y).map(|d| grid.z[k] - d)
        })
        .collect();
    if devs.is_empty() {
        return SurfaceDeviation::default();
    }
    let (lo, hi) = devs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| {
            (a.min(d), b.max(d))
        });
    let cells = devs.len();
    for d in devs.iter_mut() {
        *d = d.abs();
    }
    SurfaceDeviation {
        median_abs_m: median(&mut devs),
        max_abs_m: lo.abs().max(hi.abs()),
        min_m: lo,
        max_m: hi,
        cells,
    }
}

/// Distance from `o` along the unit `axis` to where it first meets the DEM,
/// marched at `step` then bisected to 1 mm; None within `reach`.
fn hit_dem(terrain: &Terrain, o: DVec3, axis: DVec3, step: f64, reach: f64) -> Option<f64> {
    let above = |t: f64| {
        let p = o + t * axis;
        terrain.dem_height_at(p.x, p.y).map(|z| p.z > z)
    };
    let mut t0 = 0.0;
    if above(t0) != Some(true) {
        return None;
    }
    let mut t = step;
    while t <= reach {
        match above(t)? {
            true => t0 = t,
            false => {
                let (mut lo, mut hi) = (t0, t);
                while hi - lo > 1e-3 {
                    let m = 0.5 * (lo + hi);
                    if above(m)? {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                return Some(0.5 * (lo + hi));
            }
        }
        t += step;
    }
    None
}

/// d as achieved to the DEM, per photo along its optical axis.
pub fn distance_to_dem(terrain: &Terrain, plan: &Plan) -> DistanceToDem {
    let d = plan.params.distance_m;
    let step = 0.25 * terrain.dem.dx.min(terrain.dem.dy).min(d);
    let mut ds = Vec::with_capacity(plan.waypoints.len());
    let mut missed = 0;
    for w in &plan.waypoints {
        match hit_dem(terrain, w.air.into(), w.optical_axis.into(), step, 4.0 * d) {
            Some(t) => ds.push(t),
            None => missed += 1,
        }
    }
    let (lo, hi) = ds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    DistanceToDem {
        min: lo,
        median: median(&mut ds),
        max: hi,
        planned: d,
        missed,
    }
}

/// The warning when the surface strays from the DEM by more than
/// [`DEVIATION_WARN_FRACTION`] of d, naming the mode that fixes it.
pub fn warning(
    dev: &SurfaceDeviation,
    dist: &DistanceToDem,
    mode_is_interpolate: bool,
) -> Option<String> {
    let limit = DEVIATION_WARN_FRACTION * dist.planned;
    if dev.max_abs_m <= limit {
        return None;
    }
    let fix = if mode_is_interpolate {
        "a finer DEM or a larger --distance".to_string()
    } else {
        "--surface-mode interpolate makes the surface pass through the DEM's samples at its nodes"
            .to_string()
    };
    Some(format!(
        "the surface deviates from the DEM by up to {:.2} m (median {:.2} m) over the area, more than {:.0} % of d = {:.1} m: the distance to the DEM is {:.2}–{:.2} m instead of {:.1} m; {fix}",
        dev.max_abs_m,
        dev.median_abs_m,
        DEVIATION_WARN_FRACTION * 100.0,
        dist.planned,
        dist.min,
        dist.max,
        dist.planned
    ))
}
