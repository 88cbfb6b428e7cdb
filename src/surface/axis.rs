//! One axis of the surface in power form: the basis polynomials per knot
//! span and the axis map X(u), evaluated by Horner's rule and inverted by
//! Newton's method with a bisection safeguard.

use super::knots::{KnotVector, MAX_DEGREE};
use super::solve::solve_small;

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
        // reproduces linear functions), and need no Newton iteration. The
        // fitted higher coefficients carry the rounding of u = k/segs, which
        // grows with the span count (about 1e-11 of x[1] at 2 000 spans), so
        // the test allows 1e-9 of x[1]: treating such a span as affine moves
        // an inverse by at most 2e-9 of the span (nm on a metre cell), while
        // the clamped end spans are curved at about 0.1 of x[1].
        let linear = (0..segs)
            .map(|sg| {
                let x = &xpoly[sg * m..sg * m + m];
                x[2..].iter().all(|e| e.abs() <= 1e-9 * x[1].abs())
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
    pub(super) fn locate(&self, u: f64) -> (usize, f64) {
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

    /// Whether x lies in [X(0), X(1)] (within a 1e-9 relative slack): where
    /// [`AxisPoly::invert`] answers.
    #[inline]
    pub fn covers(&self, x: f64) -> bool {
        let (lo_x, hi_x) = (self.xbreak[0], self.xbreak[self.segs]);
        let tol = 1e-9 * (hi_x - lo_x).abs().max(1.0);
        x >= lo_x - tol && x <= hi_x + tol
    }

    /// u with X(u) = x, or None outside [X(0), X(1)] (beyond a 1e-9 relative slack).
    pub fn invert(&self, x: f64) -> Option<f64> {
        if !self.covers(x) {
            return None;
        }
        let (lo_x, hi_x) = (self.xbreak[0], self.xbreak[self.segs]);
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
