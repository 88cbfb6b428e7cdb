//! The knot vectors of the surface's two axes: clamped, with uniform interior
//! knots, and the B-spline basis on them (Cox–de Boor, with first derivatives).
//! The reference the power form ([`super::axis`]) is converted from and
//! checked against.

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
