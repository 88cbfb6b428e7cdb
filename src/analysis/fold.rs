//! Folding of the normal offset: where d exceeds the radius of a concave
//! (valley-like) curvature of the terrain, the normals converge before they
//! reach the air points, so neighbouring air points cross or bunch up.
//!
//! Two criteria, both reported with the affected waypoints:
//! - curvature: at each footprint centre (and at quarter points towards the
//!   next centre of its line) the larger principal curvature κ₁ of
//!   the surface (positive where it bends towards the upward normal). The
//!   offset surface `C + d·n` folds where `d·κ₁ ≥ 1`, i.e. d ≥ the radius 1/κ₁.
//!   κ comes from the shape operator `I⁻¹·II` of the height field, with the
//!   gradient from the surface's exact derivatives and the Hessian by central
//!   differences of the surface's heights at a quarter of a DEM cell.
//! - order along each line: consecutive air points whose along-track order is
//!   reversed relative to their centres', or whose spacing shrinks below
//!   [`BUNCH_FRACTION`] of the centres' spacing.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::plan::{Plan, Terrain};
use crate::surface::Surface;

/// Air-point spacing below this fraction of the centres' spacing is "bunched".
pub const BUNCH_FRACTION: f64 = 0.25;

/// The folding check of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FoldReport {
    /// The smallest concave curvature radius at any footprint centre, metres
    /// (None: the terrain is nowhere concave under the centres).
    pub min_concave_radius_m: Option<f64>,
    /// The waypoint where it occurs.
    pub min_radius_waypoint: Option<usize>,
    /// Waypoints whose centre has a concave radius ≤ d.
    pub curvature_waypoints: Vec<usize>,
    /// Consecutive waypoints of a line whose air points are in reverse order.
    pub reversed_pairs: Vec<[usize; 2]>,
    /// Consecutive waypoints of a line whose air points bunch up.
    pub bunched_pairs: Vec<[usize; 2]>,
    /// Every waypoint named above, ascending.
    pub affected_waypoints: Vec<usize>,
    /// What to do about it, when something folds.
    pub suggestion: Option<String>,
}

impl FoldReport {
    pub fn folds(&self) -> bool {
        !self.affected_waypoints.is_empty()
    }
}

/// Principal curvatures (κ₁ ≥ κ₂) of the surface at planar (x, y), positive
/// where the surface bends towards its upward normal; None outside.
pub fn principal_curvatures(surface: &Surface, x: f64, y: f64, e: f64) -> Option<[f64; 2]> {
    let sp = surface.at_xy(x, y)?;
    let [p, q] = sp.gradient();
    let h = |dx: f64, dy: f64| surface.height_at(x + dx, y + dy);
    let z0 = sp.p.z;
    let zxx = (h(e, 0.0)? - 2.0 * z0 + h(-e, 0.0)?) / (e * e);
    let zyy = (h(0.0, e)? - 2.0 * z0 + h(0.0, -e)?) / (e * e);
    let zxy = (h(e, e)? - h(e, -e)? - h(-e, e)? + h(-e, -e)?) / (4.0 * e * e);
    let w = (1.0 + p * p + q * q).sqrt();
    // I = [[E, F], [F, G]], II = Hessian / w; eigenvalues of I⁻¹·II.
    let (ee, f, g) = (1.0 + p * p, p * q, 1.0 + q * q);
    let (l, m, n) = (zxx / w, zxy / w, zyy / w);
    let det_i = ee * g - f * f;
    let mean2 = (ee * n - 2.0 * f * m + g * l) / det_i; // κ₁ + κ₂
    let gauss = (l * n - m * m) / det_i; // κ₁ · κ₂
    let disc = (0.25 * mean2 * mean2 - gauss).max(0.0).sqrt();
    Some([0.5 * mean2 + disc, 0.5 * mean2 - disc])
}

/// Checks `plan` for folding of the normal offset over `terrain`.
pub fn check(terrain: &Terrain, plan: &Plan) -> FoldReport {
    let surface = &terrain.surface;
    let d = plan.params.distance_m;
    let e = 0.5 * super::coverage::march_step(terrain);
    let mut r = FoldReport::default();
    // Curvature at each centre and at quarter points towards the next centre
    // of its line (a valley between two centres folds their air points too);
    // a sample counts for the nearer waypoint.
    let wps = &plan.waypoints;
    for (k, w) in wps.iter().enumerate() {
        let next = wps.get(k + 1).filter(|n| n.line == w.line);
        let samples: &[f64] = if next.is_some() {
            &[0.0, 0.25, 0.5, 0.75]
        } else {
            &[0.0]
        };
        for &t in samples {
            let (x, y, idx) = match next {
                Some(n) => (
                    w.footprint[0] + t * (n.footprint[0] - w.footprint[0]),
                    w.footprint[1] + t * (n.footprint[1] - w.footprint[1]),
                    if t <= 0.5 { w.index } else { n.index },
                ),
                None => (w.footprint[0], w.footprint[1], w.index),
            };
            let Some([k1, _]) = principal_curvatures(surface, x, y, e) else {
                continue;
            };
            if k1 > 0.0 {
                let radius = 1.0 / k1;
                if r.min_concave_radius_m.is_none_or(|m| radius < m) {
                    r.min_concave_radius_m = Some(radius);
                    r.min_radius_waypoint = Some(idx);
                }
                if radius <= d && r.curvature_waypoints.last() != Some(&idx) {
                    r.curvature_waypoints.push(idx);
                }
            }
        }
    }
    r.curvature_waypoints.sort_unstable();
    r.curvature_waypoints.dedup();
    for pair in plan.waypoints.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if a.line != b.line {
            continue;
        }
        let dc = DVec3::from(b.footprint) - DVec3::from(a.footprint);
        let da = DVec3::from(b.air) - DVec3::from(a.air);
        let (sc, sa) = (dc.length(), da.length());
        if sc <= 0.0 {
            continue;
        }
        // In plan: the photos follow each other the way the footprints do.
        let along = dc.truncate().dot(da.truncate());
        if along <= 0.0 {
            r.reversed_pairs.push([a.index, b.index]);
        } else if sa < BUNCH_FRACTION * sc {
            r.bunched_pairs.push([a.index, b.index]);
        }
    }
    let mut all: Vec<usize> = r.curvature_waypoints.clone();
    all.extend(r.reversed_pairs.iter().flatten());
    all.extend(r.bunched_pairs.iter().flatten());
    all.sort_unstable();
    all.dedup();
    r.affected_waypoints = all;
    if r.folds() {
        let rad = r.min_concave_radius_m.unwrap_or(f64::NAN);
        let smooth = match plan.surface.mode {
            crate::surface::SurfaceMode::Interpolate => {
                "use the control-net surface mode (it smooths the DEM), or a coarser DEM"
            }
            crate::surface::SurfaceMode::ControlNet => {
                "smooth the terrain more (resample the DEM to a coarser cell)"
            }
        };
        r.suggestion = Some(format!(
            "the normal offset folds at {} waypoint(s) ({} with d = {d:.1} m ≥ the concave radius, smallest {rad:.1} m; {} reversed and {} bunched air-point pairs): lower the distance below {:.1} m, or {smooth}",
            r.affected_waypoints.len(),
            r.curvature_waypoints.len(),
            r.reversed_pairs.len(),
            r.bunched_pairs.len(),
            rad,
        ));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paraboloid_curvature_at_the_bottom() {
        // z = x²/(2R): κ = 1/R along x, 0 along y, at the origin.
        let rad = 20.0;
        let xs: Vec<f64> = (0..41).map(|i| -100.0 + 5.0 * i as f64).collect();
        let ys = xs.clone();
        let mut z = Vec::new();
        for &x in &xs {
            for _ in &ys {
                z.push(x * x / (2.0 * rad));
            }
        }
        let s = Surface::from_control(xs, ys, z, [3, 3]).unwrap();
        let [k1, k2] = principal_curvatures(&s, 0.0, 0.0, 0.5).unwrap();
        // The control net of a parabola gives the same parabola (degree ≥ 2,
        // uniform interior): κ is exact up to the finite difference.
        assert!((k1 - 1.0 / rad).abs() < 1e-3, "k1 {k1}");
        assert!(k2.abs() < 1e-6, "k2 {k2}");
    }
}
