//! The terrain surface: a tensor-product, quasi-uniform (clamped, uniform
//! interior) B-spline, the paper's eq. (1)–(2).
//!
//! Control points are `P_ij = (x_i, y_j, z_ij)`. Because `x_i` depends only on
//! `i` and `y_j` only on `j`, the surface separates: `S(u, v) = (X(u), Y(v),
//! Z(u, v))` with `X(u) = Σ x_i N_i(u)`. `X` is strictly increasing but not
//! linear near the clamped ends, so the point above a planar `(x, y)` is found
//! by inverting `X` and `Y` exactly (Newton with a bisection safeguard).
//!
//! Two modes:
//! - [`SurfaceMode::ControlNet`] (default, the paper's): the DEM nodes are the
//!   control points; the surface smooths the DEM and does not pass through it.
//! - [`SurfaceMode::Interpolate`]: control heights are solved so that the
//!   surface passes through every DEM sample at its node's (x, y).

mod axis;
mod knots;
mod solve;

pub use axis::AxisPoly;
pub use knots::{KnotVector, MAX_DEGREE};
pub(crate) use solve::solve_small;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// How DEM samples become control points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SurfaceMode {
    /// `P_ij` = DEM nodes (the paper's eq. 1).
    #[default]
    ControlNet,
    /// Control heights solved so that `S` interpolates the DEM samples.
    Interpolate,
}

impl SurfaceMode {
    pub fn label(self) -> &'static str {
        match self {
            SurfaceMode::ControlNet => "control-net",
            SurfaceMode::Interpolate => "interpolate",
        }
    }
}

/// Surface construction options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceOptions {
    /// Degree along u (x) and v (y); the paper uses 3×3.
    pub degree: [usize; 2],
    pub mode: SurfaceMode,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            degree: [3, 3],
            mode: SurfaceMode::ControlNet,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SurfaceError {
    #[error("surface degree {degree} along {axis} needs at least {need} control points, the grid has {have}; use a lower --degree or a larger area")]
    TooFewPoints {
        axis: &'static str,
        degree: usize,
        need: usize,
        have: usize,
    },
    #[error("surface degree must be between 1 and 5, got {0}")]
    BadDegree(usize),
    #[error(
        "control point ({i}, {j}) is not finite (nodata or NaN); the surface cannot pass over it"
    )]
    NotFinite { i: usize, j: usize },
    #[error("control coordinates along {0} must be strictly increasing")]
    NotIncreasing(&'static str),
    #[error("the interpolation system is singular along {0}")]
    Singular(&'static str),
}

/// A point of the surface with its first partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    pub u: f64,
    pub v: f64,
    /// S(u, v).
    pub p: DVec3,
    /// ∂S/∂u.
    pub su: DVec3,
    /// ∂S/∂v.
    pub sv: DVec3,
}

impl SurfacePoint {
    /// The unit upward normal `(Su × Sv)/|Su × Sv|`.
    #[inline]
    pub fn normal(&self) -> DVec3 {
        let n = self.su.cross(self.sv);
        n / n.length()
    }

    /// Terrain gradient `(∂z/∂x, ∂z/∂y)`.
    #[inline]
    pub fn gradient(&self) -> [f64; 2] {
        [self.su[2] / self.su[0], self.sv[2] / self.sv[1]]
    }
}

/// The B-spline terrain surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    pub options: SurfaceOptions,
    pub ku: KnotVector,
    pub kv: KnotVector,
    /// Control x, one per u index, strictly increasing.
    pub xs: Vec<f64>,
    /// Control y, one per v index, strictly increasing.
    pub ys: Vec<f64>,
    /// Control heights, `z[i * nv + j]`.
    pub z: Vec<f64>,
    /// Power-form bases of the two axes, for fast evaluation and inversion.
    pub pu: AxisPoly,
    pub pv: AxisPoly,
}

/// How far along a ray a gap of `gap` metres above the surface at `t` is
/// sure to stay open, when the gap changes by at most `rate` metres per metre
/// along the ray (from [`Surface::slope_bound`]): the samples before it can
/// be passed over. 1 µm and 1e-9 of the gap are kept back, far above the
/// rounding of the heights compared, so a passed-over sample is provably
/// above the surface. The occlusion march and [`Surface::first_hit_bounded`]
/// both skip by it.
#[inline]
pub fn clear_until(t: f64, gap: f64, rate: f64) -> f64 {
    t + (gap * (1.0 - 1e-9) - 1e-6) / rate
}

impl Surface {
    /// Builds a surface from control coordinates (`xs` along u, `ys` along v)
    /// and heights `z[i * ys.len() + j]` (the paper's mode).
    pub fn from_control(
        xs: Vec<f64>,
        ys: Vec<f64>,
        z: Vec<f64>,
        degree: [usize; 2],
    ) -> Result<Surface, SurfaceError> {
        for (axis, deg, have) in [("x", degree[0], xs.len()), ("y", degree[1], ys.len())] {
            if deg == 0 || deg > MAX_DEGREE {
                return Err(SurfaceError::BadDegree(deg));
            }
            if have < deg + 1 {
                return Err(SurfaceError::TooFewPoints {
                    axis,
                    degree: deg,
                    need: deg + 1,
                    have,
                });
            }
        }
        if !xs.windows(2).all(|w| w[1] > w[0]) {
            return Err(SurfaceError::NotIncreasing("x"));
        }
        if !ys.windows(2).all(|w| w[1] > w[0]) {
            return Err(SurfaceError::NotIncreasing("y"));
        }
        let nv = ys.len();
        assert_eq!(z.len(), xs.len() * nv, "control grid size");
        if let Some(k) = z.iter().position(|v| !v.is_finite()) {
            return Err(SurfaceError::NotFinite {
                i: k / nv,
                j: k % nv,
            });
        }
        let ku = KnotVector::clamped_uniform(xs.len(), degree[0]);
        let kv = KnotVector::clamped_uniform(nv, degree[1]);
        Ok(Surface {
            options: SurfaceOptions {
                degree,
                mode: SurfaceMode::ControlNet,
            },
            pu: AxisPoly::new(&ku, &xs),
            pv: AxisPoly::new(&kv, &ys),
            ku,
            kv,
            xs,
            ys,
            z,
        })
    }

    /// Builds the surface of a planar height grid: node (i, j) at
    /// (`xs[i]`, `ys[j]`) has height `z[i * ys.len() + j]`. Both axes strictly
    /// increase (x east, y north, so that the normal points up); every height
    /// must be finite (the terrain builder fills or rejects nodata first).
    /// [`SurfaceMode::ControlNet`] takes the heights as control points (the
    /// paper), [`SurfaceMode::Interpolate`] makes the surface pass through them.
    ///
    /// # Errors
    /// [`SurfaceError`] when there are fewer nodes than the degree needs along
    /// an axis, the axes do not strictly increase, `z` has the wrong length,
    /// or a height is not finite.
    ///
    /// # Examples
    /// ```
    /// use terracover::surface::{Surface, SurfaceOptions};
    ///
    /// // A plane tilted up to the east, z = 100 + 0.1·x, on a 10 m grid; the
    /// // B-spline reproduces it exactly (its basis sums to one).
    /// let xs: Vec<f64> = (0..8).map(|i| 10.0 * i as f64).collect();
    /// let ys = xs.clone();
    /// let z: Vec<f64> = xs
    ///     .iter()
    ///     .flat_map(|&x| ys.iter().map(move |_| 100.0 + 0.1 * x))
    ///     .collect();
    /// let s = Surface::from_grid(xs, ys, z, SurfaceOptions::default())?;
    /// // Evaluate by parameters, or above a planar point.
    /// let p = s.eval(0.5, 0.5);
    /// assert!((p.p[2] - (100.0 + 0.1 * p.p[0])).abs() < 1e-9);
    /// let h = s.height_at(35.0, 20.0).expect("inside the grid");
    /// assert!((h - 103.5).abs() < 1e-6);
    /// # Ok::<(), terracover::surface::SurfaceError>(())
    /// ```
    pub fn from_grid(
        xs: Vec<f64>,
        ys: Vec<f64>,
        z: Vec<f64>,
        options: SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        let mut s = Surface::from_control(xs, ys, z, options.degree)?;
        if options.mode == SurfaceMode::Interpolate {
            s.interpolate_in_place()?;
        }
        s.options.mode = options.mode;
        Ok(s)
    }

    pub fn nu(&self) -> usize {
        self.xs.len()
    }
    pub fn nv(&self) -> usize {
        self.ys.len()
    }

    /// Planar extent `[xmin, ymin, xmax, ymax]` of the surface.
    pub fn domain_xy(&self) -> [f64; 4] {
        [
            self.xs[0],
            self.ys[0],
            *self.xs.last().unwrap_or(&0.0),
            *self.ys.last().unwrap_or(&0.0),
        ]
    }

    /// S(u, v) with ∂S/∂u and ∂S/∂v, u and v in [0, 1].
    #[inline]
    pub fn eval(&self, u: f64, v: f64) -> SurfacePoint {
        let (p, q) = (self.ku.degree, self.kv.degree);
        // The paper's bicubic with constant sizes, so the loops unroll.
        if (p, q) == (3, 3) {
            self.eval_sized(u, v, 3, 3)
        } else {
            self.eval_sized(u, v, p, q)
        }
    }

    #[inline(always)]
    fn eval_sized(&self, u: f64, v: f64, p: usize, q: usize) -> SurfacePoint {
        let (a0, nu_, du) = self.pu.basis(u);
        let (b0, nv_, dv) = self.pv.basis(v);
        let nv = self.nv();
        let (mut x, mut xu, mut y, mut yv) = (0.0, 0.0, 0.0, 0.0);
        for a in 0..=p {
            x += nu_[a] * self.xs[a0 + a];
            xu += du[a] * self.xs[a0 + a];
        }
        for b in 0..=q {
            y += nv_[b] * self.ys[b0 + b];
            yv += dv[b] * self.ys[b0 + b];
        }
        let (mut z, mut zu, mut zv) = (0.0, 0.0, 0.0);
        for a in 0..=p {
            let row = &self.z[(a0 + a) * nv + b0..][..=q];
            let (mut s0, mut s1) = (0.0, 0.0);
            for b in 0..=q {
                s0 += nv_[b] * row[b];
                s1 += dv[b] * row[b];
            }
            z += nu_[a] * s0;
            zu += du[a] * s0;
            zv += nu_[a] * s1;
        }
        SurfacePoint {
            u,
            v,
            p: DVec3::new(x, y, z),
            su: DVec3::new(xu, 0.0, zu),
            sv: DVec3::new(0.0, yv, zv),
        }
    }

    /// S(u, v) by the Cox–de Boor recursion (eq. 2) directly: the reference
    /// that the power-form [`Surface::eval`] is tested against.
    pub fn eval_de_boor(&self, u: f64, v: f64) -> SurfacePoint {
        let (p, q) = (self.ku.degree, self.kv.degree);
        let (su, sv) = (self.ku.span(u), self.kv.span(v));
        let (nu_, du) = self.ku.basis_and_deriv(su, u);
        let (nv_, dv) = self.kv.basis_and_deriv(sv, v);
        let nv = self.nv();
        let mut out = [[0.0; 3]; 3];
        for a in 0..=p {
            for b in 0..=q {
                let (i, j) = (su - p + a, sv - q + b);
                let pt = [self.xs[i], self.ys[j], self.z[i * nv + j]];
                for c in 0..3 {
                    out[0][c] += nu_[a] * nv_[b] * pt[c];
                    out[1][c] += du[a] * nv_[b] * pt[c];
                    out[2][c] += nu_[a] * dv[b] * pt[c];
                }
            }
        }
        SurfacePoint {
            u,
            v,
            p: out[0].into(),
            su: out[1].into(),
            sv: out[2].into(),
        }
    }

    /// The parameters (u, v) of the surface point above planar (x, y), or None
    /// outside the surface's domain.
    pub fn uv_at(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        Some((self.pu.invert(x)?, self.pv.invert(y)?))
    }

    /// The surface point vertically above planar (x, y), or None outside.
    #[inline]
    pub fn at_xy(&self, x: f64, y: f64) -> Option<SurfacePoint> {
        let (u, v) = self.uv_at(x, y)?;
        Some(self.eval(u, v))
    }

    /// Where the ray `o + t·dir` first goes below the surface, marching in steps of `step`
    /// and bisected to `tol`; or its last point above the surface, at `max_t` or where it
    /// leaves the domain. The analysis and the planner's side check cast with it alike.
    pub fn first_hit(&self, o: DVec3, dir: DVec3, step: f64, max_t: f64, tol: f64) -> DVec3 {
        self.first_hit_bounded(o, dir, step, max_t, tol, None)
    }

    /// [`Surface::first_hit`], passing over the samples that a slope bound
    /// proves above the surface: `bound` is a planar box and bounds on
    /// |∂z/∂x|, |∂z/∂y| over it ([`Surface::slope_bound`]). Where a sample is
    /// g metres above the surface, the gap cannot close for g / L metres
    /// along the ray (L: its largest rate of change there), so the samples in
    /// that stretch are stepped over, as long as they lie in the box and in
    /// the domain. The samples are the same `t += step` sequence as without
    /// the bound, and every one passed over is provably above the surface by
    /// more than rounding, so the answer is bit for bit the plain march's.
    pub fn first_hit_bounded(
        &self,
        o: DVec3,
        dir: DVec3,
        step: f64,
        max_t: f64,
        tol: f64,
        bound: Option<([f64; 4], [f64; 2])>,
    ) -> DVec3 {
        let u = dir / dir.length();
        let at = |t: f64| o + t * u;
        let heights = |p: DVec3| self.height_at(p.x, p.y);
        let below = |p: DVec3| heights(p).map(|h| p.z < h);
        let rate = bound.map(|(_, sl)| u.z.abs() + u.x.abs() * sl[0] + u.y.abs() * sl[1]);
        let in_box = |p: DVec3| {
            bound.is_some_and(|(b, _)| p.x >= b[0] && p.x <= b[2] && p.y >= b[1] && p.y <= b[3])
        };
        let (mut lo, mut t) = (0.0, step);
        while t <= max_t {
            let p = at(t);
            let h = heights(p);
            if let (Some(h), Some(rate)) = (h, rate) {
                if p.z >= h && rate.is_finite() && rate > 0.0 && in_box(p) {
                    let safe = clear_until(t, p.z - h, rate);
                    lo = t;
                    t += step;
                    while t < safe && t <= max_t {
                        let q = at(t);
                        if !(in_box(q) && self.pu.covers(q.x) && self.pv.covers(q.y)) {
                            break;
                        }
                        lo = t;
                        t += step;
                    }
                    continue;
                }
            }
            match h.map(|h| p.z < h) {
                Some(true) => {
                    let mut hi = t;
                    while hi - lo > tol {
                        let mid = 0.5 * (lo + hi);
                        if below(at(mid)) == Some(true) {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    return at(hi);
                }
                Some(false) => lo = t,
                None => break,
            }
            t += step;
        }
        at(lo)
    }

    /// Terrain height z at planar (x, y), or None outside: `at_xy(x, y)`'s
    /// height bit for bit, without the derivatives (the occlusion march's hot path).
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let (u, v) = self.uv_at(x, y)?;
        let (q, nv) = (self.kv.degree, self.nv());
        let (a0, nu_) = self.pu.values(u);
        let (b0, nv_) = self.pv.values(v);
        let mut z = 0.0;
        for (a, &na) in nu_[..=self.ku.degree].iter().enumerate() {
            let row = &self.z[(a0 + a) * nv + b0..][..=q];
            let mut s0 = 0.0;
            for b in 0..=q {
                s0 += nv_[b] * row[b];
            }
            z += na * s0;
        }
        Some(z)
    }

    /// Bounds on |∂z/∂x| and |∂z/∂y| over the planar box `[xmin, ymin, xmax, ymax]`
    /// (clipped to the domain). ∂z/∂x = Σ_j N_j(v) Σ_i w_i Δz_ij / Σ_i w_i Δx_i with
    /// the same weights w_i ≥ 0 (the derivative of a B-spline, Piegl & Tiller eq. 3.4)
    /// above and below, so it is at most max |Δz_ij| / Δx_i over the control
    /// differences whose basis functions reach the box (likewise along y).
    pub fn slope_bound(&self, bb: [f64; 4]) -> [f64; 2] {
        let (p, q) = (self.ku.degree, self.kv.degree);
        let (nu, nv) = (self.nu(), self.nv());
        let idx = |ax: &AxisPoly, lo: f64, hi: f64, deg: usize, n: usize| {
            let d = ax.breaks();
            let u0 = ax.invert(lo.max(d[0])).unwrap_or(0.0);
            let u1 = ax.invert(hi.min(d[d.len() - 1])).unwrap_or(1.0);
            let (s0, s1) = (ax.locate(u0).0, ax.locate(u1).0);
            (s0, (s1 + deg + 1).min(n))
        };
        let (i0, i1) = idx(&self.pu, bb[0], bb[2], p, nu);
        let (j0, j1) = idx(&self.pv, bb[1], bb[3], q, nv);
        let (mut sx, mut sy) = (0.0f64, 0.0f64);
        for i in i0..i1 {
            let row = &self.z[i * nv..(i + 1) * nv];
            if i + 1 < i1 {
                let next = &self.z[(i + 1) * nv..(i + 2) * nv];
                let dx = self.xs[i + 1] - self.xs[i];
                for j in j0..j1 {
                    sx = sx.max((next[j] - row[j]).abs() / dx);
                }
            }
            for j in j0..j1.saturating_sub(1) {
                sy = sy.max((row[j + 1] - row[j]).abs() / (self.ys[j + 1] - self.ys[j]));
            }
        }
        [sx, sy]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 6×5 grid of ../shared/peers/bspline_reference.py.
    fn reference_surface() -> Surface {
        let (nu, nv) = (6usize, 5usize);
        let xs: Vec<f64> = (0..nu).map(|i| i as f64).collect();
        let ys: Vec<f64> = (0..nv).map(|j| j as f64).collect();
        let mut z = vec![0.0; nu * nv];
        for i in 0..nu {
            for j in 0..nv {
                let (x, y) = (i as f64, j as f64);
                z[i * nv + j] = x.sin() * (0.7 * y).cos() + 0.1 * x * y;
            }
        }
        Surface::from_control(xs, ys, z, [3, 3]).unwrap()
    }

    /// A wavy net on unevenly spaced controls (the clamped ends and the
    /// uneven spacing are where an index slip would show).
    fn wavy(deg: usize) -> Surface {
        let (nu, nv) = (23usize, 17usize);
        let xs: Vec<f64> = (0..nu)
            .map(|i| 500_000.0 + 3.0 * i as f64 + 0.4 * (i as f64 * 1.3).sin())
            .collect();
        let ys: Vec<f64> = (0..nv)
            .map(|j| 3_800_000.0 + 2.0 * j as f64 + 0.3 * (j as f64 * 0.7).cos())
            .collect();
        let mut z = vec![0.0; nu * nv];
        for i in 0..nu {
            for j in 0..nv {
                let (x, y) = (i as f64, j as f64);
                z[i * nv + j] = 900.0 + 4.0 * (0.9 * x).sin() * (0.6 * y).cos() + 0.3 * x * y;
            }
        }
        Surface::from_control(xs, ys, z, [deg, deg]).unwrap()
    }

    #[test]
    fn height_at_is_at_xy_height_bit_for_bit() {
        for deg in [1, 2, 3, 4] {
            let s = wavy(deg);
            let d = s.domain_xy();
            for k in 0..2000 {
                let fx = (k as f64 * 0.618_034).fract();
                let fy = (k as f64 * 0.414_214).fract();
                let (x, y) = (d[0] + fx * (d[2] - d[0]), d[1] + fy * (d[3] - d[1]));
                let want = s.at_xy(x, y).map(|p| p.p[2]);
                assert_eq!(s.height_at(x, y).map(f64::to_bits), want.map(f64::to_bits));
            }
            assert_eq!(s.height_at(d[0] - 10.0, d[1]), None);
        }
    }

    #[test]
    fn slope_bound_holds_over_every_box() {
        for deg in [1, 2, 3] {
            let s = wavy(deg);
            let d = s.domain_xy();
            let (w, h) = (d[2] - d[0], d[3] - d[1]);
            let mut tight = 0.0f64;
            for bx in 0..6 {
                for by in 0..6 {
                    let bb = [
                        d[0] + bx as f64 * w / 6.0,
                        d[1] + by as f64 * h / 6.0,
                        d[0] + (bx as f64 + 0.7) * w / 6.0,
                        d[1] + (by as f64 + 0.7) * h / 6.0,
                    ];
                    // 1e-9 below: the reference quotient su/sx rounds at a UTM
                    // coordinate's scale (~1e-11), the bound does not.
                    let [sx, sy] = s.slope_bound(bb);
                    for k in 0..=20 {
                        for l in 0..=20 {
                            let x = bb[0] + (bb[2] - bb[0]) * k as f64 / 20.0;
                            let y = bb[1] + (bb[3] - bb[1]) * l as f64 / 20.0;
                            let p = s.at_xy(x, y).unwrap();
                            let (gx, gy) = (p.su[2] / p.su[0], p.sv[2] / p.sv[1]);
                            assert!(
                                gx.abs() <= sx * (1.0 + 1e-9),
                                "deg {deg} x at {x},{y}: {gx} > {sx}"
                            );
                            assert!(
                                gy.abs() <= sy * (1.0 + 1e-9),
                                "deg {deg} y at {x},{y}: {gy} > {sy}"
                            );
                            tight = tight.max(gx.abs() / sx);
                        }
                    }
                }
            }
            // A bound, not a blanket: somewhere it comes within a factor 2.
            assert!(
                tight > 0.5,
                "deg {deg}: the bound is loose everywhere ({tight})"
            );
        }
    }

    #[test]
    fn knots_match_reference_script() {
        let k = KnotVector::clamped_uniform(6, 3);
        assert_eq!(
            k.knots,
            vec![0., 0., 0., 0., 1. / 3., 2. / 3., 1., 1., 1., 1.]
        );
    }

    #[test]
    fn partition_of_unity_and_derivative_sum() {
        let k = KnotVector::clamped_uniform(9, 3);
        for s in 0..=100 {
            let u = s as f64 / 100.0;
            let (n, d) = k.basis_and_deriv(k.span(u), u);
            let sum: f64 = n[..4].iter().sum();
            let dsum: f64 = d[..4].iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "sum {sum} at {u}");
            assert!(dsum.abs() < 1e-12, "dsum {dsum} at {u}");
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let s = reference_surface();
        let (u, v, h) = (0.37, 0.61, 1e-6);
        let p = s.eval(u, v);
        let pu = s.eval(u + h, v).p;
        let pm = s.eval(u - h, v).p;
        for c in 0..3 {
            let fd = (pu[c] - pm[c]) / (2.0 * h);
            assert!((fd - p.su[c]).abs() < 1e-6, "c={c} fd={fd} an={}", p.su[c]);
        }
    }

    #[test]
    fn inversion_is_exact_near_clamped_ends() {
        let s = reference_surface();
        for &x in &[0.0, 1e-9, 0.05, 0.3, 1.7, 4.99, 5.0] {
            let (u, _) = s.uv_at(x, 2.0).unwrap();
            let back = s.eval(u, 0.5).p[0];
            assert!((back - x).abs() < 1e-12, "x={x} back={back}");
        }
        assert!(s.uv_at(-0.1, 2.0).is_none());
        assert!(s.uv_at(2.0, 4.2).is_none());
    }

    #[test]
    fn inversion_is_exact_on_affine_spans_at_utm_coordinates() {
        // 30 m cells at a UTM easting: interior spans are affine, the clamped
        // end spans are not; both invert to within an ulp or two of x.
        let n = 24;
        let xs: Vec<f64> = (0..n).map(|i| 389_015.0 + 30.0 * i as f64).collect();
        let ys: Vec<f64> = (0..5).map(|j| j as f64).collect();
        let s = Surface::from_control(xs.clone(), ys, vec![0.0; n * 5], [3, 3]).unwrap();
        assert!(s.pu.is_affine_at(0.5) && !s.pu.is_affine_at(0.01) && !s.pu.is_affine_at(0.99));
        for k in 0..=1000 {
            let x = xs[0] + (xs[n - 1] - xs[0]) * k as f64 / 1000.0;
            let u = s.pu.invert(x).unwrap();
            let back = s.eval(u, 0.5).p[0];
            assert!((back - x).abs() <= 2e-10, "x={x} back={back}");
        }
    }

    #[test]
    fn every_interior_span_of_a_long_axis_is_affine() {
        // The power-form fit's rounding grows with the span count (u = k/segs);
        // at 20 000 nodes half the interior spans once failed the affine test
        // and paid Newton's method in every inversion (issue 14). Only the
        // clamped ends (degree − 1 spans each side) are curved.
        for (x0, dx, n) in [(384_000.0, 1.0, 20_000), (3_804_000.0, 6.0, 2_000)] {
            let xs: Vec<f64> = (0..n).map(|i| x0 + dx * i as f64).collect();
            let ys: Vec<f64> = (0..4).map(|j| j as f64).collect();
            let s = Surface::from_control(xs.clone(), ys, vec![0.0; n * 4], [3, 3]).unwrap();
            let segs = n - 3;
            let affine = (0..segs)
                .filter(|&k| s.pu.is_affine_at((k as f64 + 0.5) / segs as f64))
                .count();
            assert_eq!(affine, segs - 4, "x0 {x0}, {n} nodes");
            for k in 0..=997 {
                let x = xs[0] + (xs[n - 1] - xs[0]) * k as f64 / 997.0;
                let back = s.eval(s.pu.invert(x).unwrap(), 0.5).p[0];
                assert!((back - x).abs() <= 1e-8 * dx, "x={x} back={back}");
            }
        }
    }

    #[test]
    fn power_form_equals_de_boor_for_every_degree() {
        for p in 1..=MAX_DEGREE {
            for q in [1, p, MAX_DEGREE.min(p + 1)] {
                let (nu, nv) = (p + 4, q + 3);
                let xs: Vec<f64> = (0..nu)
                    .map(|i| i as f64 * 3.0 + 0.1 * (i * i) as f64)
                    .collect();
                let ys: Vec<f64> = (0..nv).map(|j| j as f64 * 2.0).collect();
                let z: Vec<f64> = (0..nu * nv)
                    .map(|k| ((k * 7919) % 23) as f64 - 11.0)
                    .collect();
                let s = Surface::from_control(xs, ys, z, [p, q]).unwrap();
                for k in 0..=40 {
                    let (u, v) = (k as f64 / 40.0, ((k * 17) % 41) as f64 / 40.0);
                    let (a, b) = (s.eval(u, v), s.eval_de_boor(u, v));
                    for c in 0..3 {
                        for (x, y) in [(a.p[c], b.p[c]), (a.su[c], b.su[c]), (a.sv[c], b.sv[c])] {
                            assert!(
                                (x - y).abs() <= 1e-10 * y.abs().max(1.0),
                                "p={p} q={q} u={u} v={v}: {x} vs {y}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn interpolate_mode_passes_through_samples() {
        let s = reference_surface();
        let mut t = s.clone();
        t.interpolate_in_place().unwrap();
        for i in 0..6 {
            for j in 0..5 {
                let h = t.height_at(i as f64, j as f64).unwrap();
                let want = s.z[i * 5 + j];
                assert!((h - want).abs() < 1e-10, "({i},{j}) {h} vs {want}");
            }
        }
    }
}
