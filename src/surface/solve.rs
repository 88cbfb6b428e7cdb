//! The surface's linear solves: the small dense systems of the power-form
//! conversion, and the banded collocation systems of [`SurfaceMode::Interpolate`]
//! (a B-spline collocation matrix is totally positive, so LU without pivoting).
//!
//! [`SurfaceMode::Interpolate`]: super::SurfaceMode::Interpolate

use super::knots::KnotVector;
use super::{Surface, SurfaceError};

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

impl Surface {
    /// Replaces the control heights (currently the samples) with those whose
    /// surface interpolates the samples at their nodes' (x, y).
    pub(super) fn interpolate_in_place(&mut self) -> Result<(), SurfaceError> {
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
