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

/// A clamped knot vector with uniform interior knots on [0, 1]:
/// `[0; p+1], 1/(n−p), 2/(n−p), …, [1; p+1]` for `n` control points.
#[derive(Debug, Clone, PartialEq)]
pub struct KnotVector {
    pub degree: usize,
    pub n_ctrl: usize,
    pub knots: Vec<f64>,
}

/// The largest degree supported (basis arrays live on the stack).
pub const MAX_DEGREE: usize = 5;

impl KnotVector {
    /// The quasi-uniform clamped knot vector for `n_ctrl` points of `degree`.
    pub fn clamped_uniform(n_ctrl: usize, degree: usize) -> KnotVector {
        let segs = n_ctrl - degree;
        let mut knots = vec![0.0; degree];
        knots.extend((0..=segs).map(|k| k as f64 / segs as f64));
        knots.extend(std::iter::repeat_n(1.0, degree));
        KnotVector {
            degree,
            n_ctrl,
            knots,
        }
    }

    /// The span index `k` with `knots[k] ≤ u < knots[k+1]` (the last span for u = 1).
    /// Uniform interior knots make this O(1).
    #[inline]
    pub fn span(&self, u: f64) -> usize {
        let p = self.degree;
        let segs = (self.n_ctrl - p) as f64;
        let k = (u.clamp(0.0, 1.0) * segs) as usize;
        p + k.min(self.n_ctrl - p - 1)
    }

    /// Non-zero basis functions `N_{span−p..=span}(u)` and their first
    /// derivatives (The NURBS Book, A2.2 and A2.3 for order 1).
    #[inline]
    pub fn basis_and_deriv(
        &self,
        span: usize,
        u: f64,
    ) -> ([f64; MAX_DEGREE + 1], [f64; MAX_DEGREE + 1]) {
        let p = self.degree;
        let t = &self.knots;
        let mut n = [0.0; MAX_DEGREE + 1];
        let mut d = [0.0; MAX_DEGREE + 1];
        let mut left = [0.0; MAX_DEGREE + 1];
        let mut right = [0.0; MAX_DEGREE + 1];
        n[0] = 1.0;
        // Degree p−1 values are kept to form the derivatives.
        let mut prev = [0.0; MAX_DEGREE + 1];
        for j in 1..=p {
            left[j] = u - t[span + 1 - j];
            right[j] = t[span + j] - u;
            if j == p {
                prev[..p].copy_from_slice(&n[..p]);
            }
            let mut saved = 0.0;
            for r in 0..j {
                let denom = right[r + 1] + left[j - r];
                // 0/0 := 0 (eq. 2); with clamped knots the denominator is never 0
                // inside a valid span, but be defensive.
                let tmp = if denom != 0.0 { n[r] / denom } else { 0.0 };
                n[r] = saved + right[r + 1] * tmp;
                saved = left[j - r] * tmp;
            }
            n[j] = saved;
        }
        if p == 0 {
            return (n, d);
        }
        // N'_{i,p} = p (N_{i,p−1}/(t_{i+p}−t_i) − N_{i+1,p−1}/(t_{i+p+1}−t_{i+1})).
        let pf = p as f64;
        for r in 0..=p {
            let i = span - p + r;
            let a = if r >= 1 {
                let den = t[i + p] - t[i];
                if den != 0.0 {
                    prev[r - 1] / den
                } else {
                    0.0
                }
            } else {
                0.0
            };
            let b = if r < p {
                let den = t[i + p + 1] - t[i + 1];
                if den != 0.0 {
                    prev[r] / den
                } else {
                    0.0
                }
            } else {
                0.0
            };
            d[r] = pf * (a - b);
        }
        (n, d)
    }
}

/// One axis of the surface in power form: on each knot span, the p+1
/// non-zero basis functions as polynomials in the span's local parameter
/// t ∈ [0, 1], and the axis map X(u) = Σ x_i N_i(u) likewise. Evaluation is
/// then a few multiply-adds per basis function, with no recursion, and the
/// inverse of X is Newton's method on one cubic.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisPoly {
    degree: usize,
    segs: usize,
    /// `coef[(s * (p+1) + r) * (p+1) + e]`: coefficient of t^e of basis r in span s.
    coef: Vec<f64>,
    /// `xpoly[s * (p+1) + e]`: coefficient of t^e of X on span s.
    xpoly: Vec<f64>,
    /// X at the span boundaries, `segs + 1` values, strictly increasing.
    xbreak: Vec<f64>,
    /// Spans where X is affine (higher coefficients at rounding level).
    linear: Vec<bool>,
}

impl AxisPoly {
    /// Converts the B-spline basis of `k` and the control coordinates `c`.
    pub fn new(k: &KnotVector, c: &[f64]) -> AxisPoly {
        let p = k.degree;
        let segs = k.n_ctrl - p;
        let m = p + 1;
        let mut coef = vec![0.0; segs * m * m];
        let mut xpoly = vec![0.0; segs * m];
        // Fit each polynomial through p+1 samples in the span (exact: the basis
        // functions are polynomials of degree p there).
        let ts: Vec<f64> = (0..m).map(|q| q as f64 / p as f64).collect();
        let mut vand = vec![0.0; m * m];
        for (q, &t) in ts.iter().enumerate() {
            for e in 0..m {
                vand[q * m + e] = t.powi(e as i32);
            }
        }
        for sg in 0..segs {
            let span = sg + p;
            let mut vals = vec![0.0; m * m]; // vals[q * m + r]
            for (q, &t) in ts.iter().enumerate() {
                let u = (sg as f64 + t) / segs as f64;
                let (n, _) = k.basis_and_deriv(span, u);
                vals[q * m..q * m + m].copy_from_slice(&n[..m]);
            }
            for r in 0..m {
                let rhs: Vec<f64> = (0..m).map(|q| vals[q * m + r]).collect();
                let sol = solve_small(&vand, &rhs, m);
                coef[(sg * m + r) * m..(sg * m + r) * m + m].copy_from_slice(&sol);
                // Relative to the span's first control coordinate: the basis
                // sums to 1 and its derivatives to 0, so this is the same
                // polynomial, without the rounding of a large coordinate (a
                // UTM easting) in the higher coefficients.
                for e in 0..m {
                    xpoly[sg * m + e] += sol[e] * (c[sg + r] - c[sg]);
                }
            }
            xpoly[sg * m] += c[sg];
        }
        let mut xbreak: Vec<f64> = (0..segs).map(|sg| xpoly[sg * m]).collect();
        xbreak.push(c[c.len() - 1]);
        xbreak[0] = c[0];
        // Interior spans of uniformly spaced controls are affine (the basis
        // reproduces linear functions), and need no Newton iteration.
        let linear = (0..segs)
            .map(|sg| {
                let x = &xpoly[sg * m..sg * m + m];
                x[2..].iter().all(|e| e.abs() <= 1e-12 * x[1].abs())
            })
            .collect();
        AxisPoly {
            degree: p,
            segs,
            coef,
            xpoly,
            xbreak,
            linear,
        }
    }

    /// X at the knots: the span boundaries, strictly increasing.
    pub fn breaks(&self) -> &[f64] {
        &self.xbreak
    }

    /// Whether X is affine on the span containing u, so that u is an affine
    /// function of x there.
    pub fn is_affine_at(&self, u: f64) -> bool {
        self.linear[self.locate(u).0]
    }

    /// Segment index and local parameter of u ∈ [0, 1].
    #[inline]
    fn locate(&self, u: f64) -> (usize, f64) {
        let f = u.clamp(0.0, 1.0) * self.segs as f64;
        let sg = (f as usize).min(self.segs - 1);
        (sg, f - sg as f64)
    }

    /// The p+1 non-zero basis functions at u and their u-derivatives; the
    /// first is the basis of control index `span − p` (returned as `first`).
    #[inline]
    pub fn basis(&self, u: f64) -> (usize, [f64; MAX_DEGREE + 1], [f64; MAX_DEGREE + 1]) {
        // A fixed size per degree lets the compiler unroll the products.
        match self.degree {
            1 => self.basis_m::<2>(u),
            2 => self.basis_m::<3>(u),
            3 => self.basis_m::<4>(u),
            4 => self.basis_m::<5>(u),
            _ => self.basis_m::<{ MAX_DEGREE + 1 }>(u),
        }
    }

    /// [`AxisPoly::basis`] for degree `M − 1`.
    #[inline(always)]
    fn basis_m<const M: usize>(
        &self,
        u: f64,
    ) -> (usize, [f64; MAX_DEGREE + 1], [f64; MAX_DEGREE + 1]) {
        let (sg, t) = self.locate(u);
        let mut pw = [0.0; M];
        let mut dpw = [0.0; M];
        pw[0] = 1.0;
        for e in 1..M {
            dpw[e] = e as f64 * pw[e - 1];
            pw[e] = pw[e - 1] * t;
        }
        let mut n = [0.0; MAX_DEGREE + 1];
        let mut d = [0.0; MAX_DEGREE + 1];
        let scale = self.segs as f64;
        let coef = &self.coef[sg * M * M..(sg + 1) * M * M];
        for r in 0..M {
            let c = &coef[r * M..r * M + M];
            let (mut a, mut b) = (0.0, 0.0);
            for e in 0..M {
                a += c[e] * pw[e];
                b += c[e] * dpw[e];
            }
            n[r] = a;
            d[r] = b * scale;
        }
        (sg, n, d)
    }

    /// The p+1 non-zero basis functions at u without their derivatives: the
    /// same numbers as [`AxisPoly::basis`] gives, bit for bit, at about half the work.
    #[inline]
    pub fn values(&self, u: f64) -> (usize, [f64; MAX_DEGREE + 1]) {
        match self.degree {
            1 => self.values_m::<2>(u),
            2 => self.values_m::<3>(u),
            3 => self.values_m::<4>(u),
            4 => self.values_m::<5>(u),
            _ => self.values_m::<{ MAX_DEGREE + 1 }>(u),
        }
    }

    /// [`AxisPoly::values`] for degree `M − 1` (the arithmetic of `basis_m`'s values).
    #[inline(always)]
    fn values_m<const M: usize>(&self, u: f64) -> (usize, [f64; MAX_DEGREE + 1]) {
        let (sg, t) = self.locate(u);
        let mut pw = [0.0; M];
        pw[0] = 1.0;
        for e in 1..M {
            pw[e] = pw[e - 1] * t;
        }
        let mut n = [0.0; MAX_DEGREE + 1];
        let coef = &self.coef[sg * M * M..(sg + 1) * M * M];
        for r in 0..M {
            let c = &coef[r * M..r * M + M];
            let mut a = 0.0;
            for e in 0..M {
                a += c[e] * pw[e];
            }
            n[r] = a;
        }
        (sg, n)
    }

    /// u with X(u) = x, or None outside [X(0), X(1)] (beyond a 1e-9 relative slack).
    pub fn invert(&self, x: f64) -> Option<f64> {
        let (lo_x, hi_x) = (self.xbreak[0], self.xbreak[self.segs]);
        let tol = 1e-9 * (hi_x - lo_x).abs().max(1.0);
        if !(x >= lo_x - tol && x <= hi_x + tol) {
            return None;
        }
        if x <= lo_x {
            return Some(0.0);
        }
        if x >= hi_x {
            return Some(1.0);
        }
        // The span: a guess from the mean spacing, then a local walk.
        let mut sg = (((x - lo_x) / (hi_x - lo_x)) * self.segs as f64) as usize;
        sg = sg.min(self.segs - 1);
        while sg > 0 && self.xbreak[sg] > x {
            sg -= 1;
        }
        while sg + 1 < self.segs && self.xbreak[sg + 1] <= x {
            sg += 1;
        }
        let m = self.degree + 1;
        let c = &self.xpoly[sg * m..sg * m + m];
        let (x0, x1) = (self.xbreak[sg], self.xbreak[sg + 1]);
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        // Relative to the span's start, so that rounding in f is that of the
        // span's width, not of the coordinate: at a UTM easting it would be
        // a thousand ulps of t, and the stopping test would wait for bisection.
        let dx = x - c[0];
        let mut t = (dx / (x1 - x0)).clamp(0.0, 1.0);
        if self.linear[sg] {
            return Some(((sg as f64 + t) / self.segs as f64).clamp(0.0, 1.0));
        }
        for _ in 0..60 {
            let (mut f, mut df) = (0.0, 0.0);
            for e in (1..m).rev() {
                df = df * t + f;
                f = f * t + c[e];
            }
            df = df * t + f;
            f = f * t - dx;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let mut next = t - f / df;
            if !(next > lo && next < hi && next.is_finite()) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - t).abs() <= 2.0 * f64::EPSILON;
            t = next;
            if done || hi - lo <= f64::EPSILON {
                break;
            }
        }
        Some(((sg as f64 + t) / self.segs as f64).clamp(0.0, 1.0))
    }
}

/// Solves the small dense system `a · x = b` (m ≤ 7) by Gaussian elimination
/// with partial pivoting.
pub(crate) fn solve_small(a: &[f64], b: &[f64], m: usize) -> Vec<f64> {
    let mut a = a.to_vec();
    let mut b = b.to_vec();
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))
            .unwrap_or(col);
        if piv != col {
            for e in 0..m {
                a.swap(col * m + e, piv * m + e);
            }
            b.swap(col, piv);
        }
        let d = a[col * m + col];
        for r in col + 1..m {
            let f = a[r * m + col] / d;
            for e in col..m {
                a[r * m + e] -= f * a[col * m + e];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; m];
    for r in (0..m).rev() {
        let mut acc = b[r];
        for e in r + 1..m {
            acc -= a[r * m + e] * x[e];
        }
        x[r] = acc / a[r * m + r];
    }
    x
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

    /// Builds the surface of a planar DEM grid. Every node must be finite: the
    /// terrain builder fills or rejects nodata first.
    pub fn from_dem(
        dem: &crate::dem::Dem,
        options: SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        let xs: Vec<f64> = (0..dem.cols).map(|c| dem.node_xy(c, 0)[0]).collect();
        // v runs south to north so that Y(v) increases and the normal points up.
        let ys: Vec<f64> = (0..dem.rows).rev().map(|r| dem.node_xy(0, r)[1]).collect();
        let nv = dem.rows;
        let mut z = vec![0.0; dem.cols * nv];
        for i in 0..dem.cols {
            for j in 0..nv {
                z[i * nv + j] = dem.at(i, dem.rows - 1 - j);
            }
        }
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
        let u = dir / dir.length();
        let at = |t: f64| o + t * u;
        let below = |p: DVec3| self.height_at(p.x, p.y).map(|h| p.z < h);
        let (mut lo, mut t) = (0.0, step);
        while t <= max_t {
            match below(at(t)) {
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

    /// Replaces the control heights (currently the samples) with those whose
    /// surface interpolates the samples at their nodes' (x, y).
    fn interpolate_in_place(&mut self) -> Result<(), SurfaceError> {
        let (nu, nv) = (self.nu(), self.nv());
        // Parameters where X(u_k) = x_k and Y(v_l) = y_l.
        let uk: Vec<f64> = self
            .xs
            .iter()
            .map(|&x| self.pu.invert(x).unwrap_or(0.0))
            .collect();
        let vl: Vec<f64> = self
            .ys
            .iter()
            .map(|&y| self.pv.invert(y).unwrap_or(0.0))
            .collect();
        let a = Banded::collocation(&self.ku, &uk).ok_or(SurfaceError::Singular("x"))?;
        let b = Banded::collocation(&self.kv, &vl).ok_or(SurfaceError::Singular("y"))?;
        // Solve A · C · Bᵀ = Z: first along u for each column j, then along v.
        let mut col = vec![0.0; nu];
        for j in 0..nv {
            for (i, c) in col.iter_mut().enumerate() {
                *c = self.z[i * nv + j];
            }
            a.solve(&mut col);
            for (i, c) in col.iter().enumerate() {
                self.z[i * nv + j] = *c;
            }
        }
        for i in 0..nu {
            b.solve(&mut self.z[i * nv..(i + 1) * nv]);
        }
        Ok(())
    }
}

/// A banded collocation matrix `A[k][i] = N_i(t_k)`, LU-factored without
/// pivoting (B-spline collocation matrices are totally positive, de Boor).
struct Banded {
    n: usize,
    /// Band half-width: non-zeros lie in `|i − k| ≤ w`.
    w: usize,
    /// Row-major dense band storage `a[k * (2w+1) + (i − k + w)]`, holding L and U.
    a: Vec<f64>,
}

impl Banded {
    fn collocation(kv: &KnotVector, t: &[f64]) -> Option<Banded> {
        let n = kv.n_ctrl;
        let p = kv.degree;
        let w = p;
        let stride = 2 * w + 1;
        let mut a = vec![0.0; n * stride];
        for (k, &tk) in t.iter().enumerate() {
            let s = kv.span(tk);
            let (nb, _) = kv.basis_and_deriv(s, tk);
            for (r, &val) in nb.iter().enumerate().take(p + 1) {
                let i = s - p + r;
                if i + w < k || i > k + w {
                    if val.abs() > 1e-12 {
                        return None;
                    }
                    continue;
                }
                a[k * stride + (i + w - k)] = val;
            }
        }
        let mut m = Banded { n, w, a };
        m.factor()?;
        Some(m)
    }

    fn idx(&self, k: usize, i: usize) -> usize {
        k * (2 * self.w + 1) + (i + self.w - k)
    }

    fn factor(&mut self) -> Option<()> {
        let (n, w) = (self.n, self.w);
        for k in 0..n {
            let piv = self.a[self.idx(k, k)];
            if piv.abs() < 1e-14 {
                return None;
            }
            for r in k + 1..(k + w + 1).min(n) {
                let ir = self.idx(r, k);
                let f = self.a[ir] / piv;
                self.a[ir] = f;
                for c in k + 1..(k + w + 1).min(n) {
                    if c + w < r {
                        continue;
                    }
                    let (irc, ikc) = (self.idx(r, c), self.idx(k, c));
                    self.a[irc] -= f * self.a[ikc];
                }
            }
        }
        Some(())
    }

    fn solve(&self, b: &mut [f64]) {
        let (n, w) = (self.n, self.w);
        for r in 0..n {
            for c in r.saturating_sub(w)..r {
                b[r] -= self.a[self.idx(r, c)] * b[c];
            }
        }
        for r in (0..n).rev() {
            for c in r + 1..(r + w + 1).min(n) {
                b[r] -= self.a[self.idx(r, c)] * b[c];
            }
            b[r] /= self.a[self.idx(r, r)];
        }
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
