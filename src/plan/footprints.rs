//! Footprint centres along a scan line, spaced by arc length on the surface
//! (the paper's eq. 5–6).
//!
//! The terrain curve of a line is the vertical plane through it cut with the
//! surface: `τ ↦ S(x(τ), y(τ))` for planar distance τ along the line. Its 3D
//! arc length is `∫ √(1 + (dz/dτ)²) dτ`, with `dz/dτ = ∇z · t` taken from the
//! surface's exact derivatives. Centres sit every `l·(1−h)` of arc length,
//! the first `l/2` in from the start and the last `l/2` before the end, so
//! that footprints keep the front overlap on slopes and reach both ends.

use super::lines::ScanLine;
use super::{PlanError, PlanParams};
use crate::surface::{Surface, SurfacePoint};

/// A footprint centre C on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centre {
    /// C = S(u, v).
    pub point: [f64; 3],
    /// Unit upward normal at C.
    pub normal: [f64; 3],
    /// Arc length from the line's start.
    pub s: f64,
}

/// The centres of one line, in the line's own direction (a → b).
#[derive(Debug, Clone, PartialEq)]
pub struct LineCentres {
    pub centres: Vec<Centre>,
    /// 3D arc length S_i of the terrain curve.
    pub arc_length: f64,
    /// Planar length of the line.
    pub planar_length: f64,
}

/// Nodes of 3-point Gauss–Legendre on [0, 1] and their weights.
const GL3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_3, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

/// The terrain curve of one line.
pub struct TerrainCurve<'a> {
    surface: &'a Surface,
    line: ScanLine,
    t: [f64; 2],
    /// Planar positions of the integration nodes.
    taus: Vec<f64>,
    /// Arc length at each of `taus`.
    cum: Vec<f64>,
}

impl<'a> TerrainCurve<'a> {
    /// Tabulates the arc length of `line` on `surface` at a step of a quarter
    /// of the DEM's cell, fine enough that the quadrature is exact to well
    /// below a millimetre on real terrain.
    pub fn new(surface: &'a Surface, line: ScanLine) -> Result<Self, PlanError> {
        let len = line.length();
        let t = if len > 0.0 {
            [(line.b[0] - line.a[0]) / len, (line.b[1] - line.a[1]) / len]
        } else {
            [1.0, 0.0]
        };
        let cell = (surface.xs[1] - surface.xs[0]).min(surface.ys[1] - surface.ys[0]);
        let segs = ((len / (cell / 4.0)).ceil() as usize).max(1);
        let mut curve = TerrainCurve {
            surface,
            line,
            t,
            taus: Vec::with_capacity(segs + 1),
            cum: Vec::with_capacity(segs + 1),
        };
        let mut acc = 0.0;
        curve.taus.push(0.0);
        curve.cum.push(0.0);
        for k in 0..segs {
            let (a, b) = (
                len * k as f64 / segs as f64,
                len * (k + 1) as f64 / segs as f64,
            );
            acc += curve.integrate(a, b)?;
            curve.taus.push(b);
            curve.cum.push(acc);
        }
        Ok(curve)
    }

    /// Total 3D arc length.
    pub fn arc_length(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// The surface point at planar distance τ along the line.
    pub fn at(&self, tau: f64) -> Result<SurfacePoint, PlanError> {
        let (x, y) = (
            self.line.a[0] + tau * self.t[0],
            self.line.a[1] + tau * self.t[1],
        );
        self.surface.at_xy(x, y).ok_or_else(|| {
            PlanError::Geometry(format!(
                "scan line point ({x:.2}, {y:.2}) is outside the terrain surface; the footprint is too large for the DEM around the area (reduce --distance or use a larger DEM)"
            ))
        })
    }

    fn speed(&self, tau: f64) -> Result<f64, PlanError> {
        let g = self.at(tau)?.gradient();
        let dz = g[0] * self.t[0] + g[1] * self.t[1];
        Ok((1.0 + dz * dz).sqrt())
    }

    fn integrate(&self, a: f64, b: f64) -> Result<f64, PlanError> {
        let h = b - a;
        let mut s = 0.0;
        for (x, w) in GL3 {
            s += w * self.speed(a + x * h)?;
        }
        Ok(s * h)
    }

    /// The planar τ at which the arc length equals `s` (Newton in one segment).
    pub fn tau_at_arc(&self, s: f64) -> Result<f64, PlanError> {
        let s = s.clamp(0.0, self.arc_length());
        let k = match self.cum.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(k) => return Ok(self.taus[k]),
            Err(k) => k.saturating_sub(1).min(self.taus.len().saturating_sub(2)),
        };
        let (ta, tb) = (self.taus[k], self.taus[k + 1]);
        let base = self.cum[k];
        let mut tau = ta + (s - base) / (self.cum[k + 1] - base) * (tb - ta);
        // Newton converges quadratically from the linear guess: once a step is
        // under a millimetre the next would be under a micrometre, so stop.
        for _ in 0..8 {
            let f = base + self.integrate(ta, tau)? - s;
            let step = f / self.speed(tau)?;
            tau = (tau - step).clamp(ta, tb);
            if step.abs() < 1e-3 {
                break;
            }
        }
        Ok(tau)
    }
}

/// More photos than this on one line means a footprint far too small.
pub const MAX_PHOTOS_PER_LINE: usize = super::MAX_PHOTOS;

/// Arc-length positions of the centres on a curve of length `arc`, with
/// footprint length `l`, front overlap `h`, and `edge` the arc length kept
/// between an end of the line and the nearest centre (l/2 in the paper; less
/// by the edge margin): the first `edge` in, then every `l(1−h)`, the last
/// pulled back to `arc − edge` so no footprint passes the end. Empty when
/// there would be more than [`MAX_PHOTOS_PER_LINE`].
pub fn centre_positions(arc: f64, l: f64, h: f64, edge: f64) -> Vec<f64> {
    if arc <= 2.0 * edge {
        return vec![arc / 2.0];
    }
    let step = l * (1.0 - h);
    let n = (((arc - 2.0 * edge) / step - 1e-9).ceil().clamp(0.0, 1e12) as usize).saturating_add(1);
    if n > MAX_PHOTOS_PER_LINE {
        return Vec::new();
    }
    let mut s: Vec<f64> = (0..n).map(|k| edge + k as f64 * step).collect();
    if let Some(last) = s.last_mut() {
        *last = last.min(arc - edge);
    }
    s
}

/// Places the footprint centres of one line.
pub fn place(
    surface: &Surface,
    line: &ScanLine,
    params: &PlanParams,
) -> Result<LineCentres, PlanError> {
    let curve = TerrainCurve::new(surface, *line)?;
    let arc = curve.arc_length();
    let l = params.footprint_length();
    let edge = 0.5 * l * (1.0 - params.spacing.edge_margin());
    let positions = centre_positions(arc, l, params.overlap.front, edge);
    if positions.is_empty() {
        return Err(PlanError::Param {
            field: "--distance",
            msg: format!(
                "more than {MAX_PHOTOS_PER_LINE} photos on one line; increase the distance"
            ),
        });
    }
    let mut centres = Vec::with_capacity(positions.len());
    for s in positions {
        let tau = curve.tau_at_arc(s)?;
        let p = curve.at(tau)?;
        centres.push(Centre {
            point: p.p,
            normal: p.normal(),
            s,
        });
    }
    Ok(LineCentres {
        centres,
        arc_length: arc,
        planar_length: line.length(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(slope: f64) -> Surface {
        let n = 20;
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * 10.0).collect();
        let ys = xs.clone();
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                z[i * n + j] = slope * xs[i];
            }
        }
        Surface::from_control(xs, ys, z, [3, 3]).unwrap()
    }

    #[test]
    fn arc_length_on_a_slope_is_exact() {
        // A plane's control net reproduces the plane (linear precision).
        let s = plane(0.5);
        let line = ScanLine {
            a: [10.0, 50.0],
            b: [150.0, 50.0],
            offset: 0.0,
        };
        let c = TerrainCurve::new(&s, line).unwrap();
        let want = 140.0 * (1.0f64 + 0.25).sqrt();
        assert!((c.arc_length() - want).abs() < 1e-9, "{}", c.arc_length());
        let tau = c.tau_at_arc(want / 2.0).unwrap();
        assert!((tau - 70.0).abs() < 1e-8, "{tau}");
    }

    #[test]
    fn centres_keep_spacing_and_reach_both_ends() {
        let s = centre_positions(100.0, 15.0, 0.356, 7.5);
        let step = 15.0 * (1.0 - 0.356);
        assert!((s[0] - 7.5).abs() < 1e-12);
        assert!((s.last().unwrap() - 92.5).abs() < 1e-12);
        for w in s.windows(2) {
            assert!(w[1] - w[0] <= step + 1e-9 && w[1] > w[0]);
        }
        assert_eq!(centre_positions(10.0, 15.0, 0.3, 7.5), vec![5.0]);
        // A margin pulls the end centres in.
        let m = centre_positions(100.0, 15.0, 0.356, 7.0);
        assert!((m[0] - 7.0).abs() < 1e-12 && (m.last().unwrap() - 93.0).abs() < 1e-12);
    }
}
