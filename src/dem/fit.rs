//! Least-squares fit of a bicubic clamped B-spline to scattered points, then
//! sampled on a regular grid: how sparse survey points (e.g. ~100 total-station
//! shots) become a [`Dem`].
//!
//! The spline has few control points (several data points per coefficient) and
//! a small thin-plate-like penalty on second divided differences of the
//! coefficients (taken at the Greville abscissae, so planes carry no penalty and
//! are reproduced exactly). The penalty keeps the normal equations positive
//! definite where data is sparse. The normal matrix is banded (bandwidth
//! `3·nu + 3`), solved by a band Cholesky.

use super::{check_size, Dem, DemError};
use crate::geo::crs::Crs;
use crate::surface::KnotVector;

/// Fewer points than this cannot sensibly determine a 4×4 bicubic patch.
pub const MIN_POINTS: usize = 16;
/// The most spline coefficients we solve for (dense-band normal equations).
pub const MAX_UNKNOWNS: usize = 2500;
/// Aimed-at data points per spline coefficient.
const POINTS_PER_COEF: f64 = 4.0;
/// Penalty weight relative to the data term (trace ratio).
const LAMBDA: f64 = 1e-4;
const DEGREE: usize = 3;

/// How a scattered-point fit turned out.
#[derive(Debug, Clone, PartialEq)]
pub struct FitStats {
    /// Control points along x and y.
    pub ctrl: [usize; 2],
    /// RMS and largest absolute residual of the fit at the input points.
    pub rms: f64,
    pub max_abs: f64,
}

/// Fits points `[x, y, z]` and samples the fit on a grid of node spacing
/// `cell` (None: from the point density) covering the points' bounding box.
pub fn fit_points(
    source: &str,
    pts: &[[f64; 3]],
    cell: Option<f64>,
    crs: Crs,
) -> Result<(Dem, FitStats), DemError> {
    let bad = |msg: String| DemError::malformed(source, msg);
    if pts.len() < MIN_POINTS {
        return Err(bad(format!(
            "{} points are too few to fit a surface; at least {MIN_POINTS} are needed",
            pts.len()
        )));
    }
    if let Some(k) = pts.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(bad(format!("point {} is not finite: {:?}", k + 1, pts[k])));
    }
    check_spread(pts).map_err(|e| bad(e.to_string()))?;

    let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        xmin = xmin.min(p[0]);
        xmax = xmax.max(p[0]);
        ymin = ymin.min(p[1]);
        ymax = ymax.max(p[1]);
    }
    let (wx, wy) = (xmax - xmin, ymax - ymin);
    let cell = match cell {
        Some(c) if c.is_finite() && c > 0.0 => c,
        Some(c) => return Err(bad(format!("grid cell {c} must be positive"))),
        None => nice_floor((wx * wy / pts.len() as f64).sqrt() / 2.0),
    };
    let nodes = |w: f64| -> usize {
        let n = (w / cell * (1.0 - 1e-12)).ceil();
        if n.is_finite() && n < 1e12 {
            n as usize + 1
        } else {
            usize::MAX
        }
    };
    let (cols, rows) = (nodes(wx).max(2), nodes(wy).max(2));
    check_size(source, cols, rows)?;
    // The grid is centred on the bounding box; the spline's domain is the grid.
    let (gx, gy) = ((cols - 1) as f64 * cell, (rows - 1) as f64 * cell);
    let x0 = xmin - (gx - wx) / 2.0;
    let y_south = ymin - (gy - wy) / 2.0;
    let y0 = y_south + gy;

    let (nu, nv) = control_counts(pts.len(), gx, gy);
    if nu * nv > MAX_UNKNOWNS {
        return Err(bad(format!(
            "{nu}×{nv} spline coefficients exceed the limit of {MAX_UNKNOWNS}; grid the points with \
             GDAL (gdal_grid) and read the raster instead"
        )));
    }
    let ku = KnotVector::clamped_uniform(nu, DEGREE);
    let kv = KnotVector::clamped_uniform(nv, DEGREE);
    let param = |p: &[f64; 3]| ((p[0] - x0) / gx, (p[1] - y_south) / gy);

    let zmean = pts.iter().map(|p| p[2]).sum::<f64>() / pts.len() as f64;
    let n = nu * nv;
    let b = 3 * nu + 3;
    let mut ata = Band::new(n, b);
    let mut rhs = vec![0.0; n];
    for p in pts {
        let (u, v) = param(p);
        let (idx, w) = basis16(&ku, &kv, u, v, nu);
        for a in 0..16 {
            rhs[idx[a]] += w[a] * (p[2] - zmean);
            for c in 0..16 {
                if idx[c] <= idx[a] {
                    ata.add(idx[a], idx[c], w[a] * w[c]);
                }
            }
        }
    }
    let pen = penalty(&ku, &kv, gx, gy);
    let (tr_a, tr_r) = (ata.trace(), pen.trace());
    let lambda = if tr_r > 0.0 {
        LAMBDA * tr_a / tr_r
    } else {
        0.0
    };
    for (dst, src) in ata.a.iter_mut().zip(&pen.a) {
        *dst += lambda * src;
    }
    let coef = ata.solve(rhs).ok_or_else(|| {
        bad(
            "the points do not determine a surface (singular fit); add points spread over the area"
                .into(),
        )
    })?;

    let eval = |u: f64, v: f64| {
        let (idx, w) = basis16(&ku, &kv, u, v, nu);
        zmean + (0..16).map(|a| w[a] * coef[idx[a]]).sum::<f64>()
    };
    let (mut ss, mut max_abs) = (0.0, 0.0f64);
    for p in pts {
        let (u, v) = param(p);
        let r = eval(u, v) - p[2];
        ss += r * r;
        max_abs = max_abs.max(r.abs());
    }
    let mut z = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        let v = 1.0 - r as f64 / (rows - 1) as f64;
        for c in 0..cols {
            z.push(eval(c as f64 / (cols - 1) as f64, v));
        }
    }
    let dem = Dem::new(source, crs, cols, rows, x0, y0, cell, cell, z)?;
    Ok((
        dem,
        FitStats {
            ctrl: [nu, nv],
            rms: (ss / pts.len() as f64).sqrt(),
            max_abs,
        },
    ))
}

/// Points whose (x, y) all lie on one line (or at one place).
#[derive(Debug, thiserror::Error)]
#[error("all points lie on one line (or at one place) in plan; a surface needs points spread in x and y")]
struct Collinear;

/// Refuses point sets whose (x, y) all lie on one line (or one point): the
/// surface across that line would be pure guesswork.
fn check_spread(pts: &[[f64; 3]]) -> Result<(), Collinear> {
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    // Smallest / largest eigenvalue of the 2×2 scatter matrix.
    let disc = ((tr * tr / 4.0) - det).max(0.0).sqrt();
    let (hi, lo) = (tr / 2.0 + disc, tr / 2.0 - disc);
    if hi.is_nan() || hi <= 0.0 || lo <= 1e-10 * hi {
        return Err(Collinear);
    }
    Ok(())
}

/// Control points per axis: about `n / POINTS_PER_COEF` in all, shared in
/// the aspect ratio of the area, 4 (one cubic span) to 50 per axis.
fn control_counts(n: usize, gx: f64, gy: f64) -> (usize, usize) {
    let m = (n as f64 / POINTS_PER_COEF).max(16.0);
    let aspect = (gx / gy).clamp(1e-3, 1e3);
    let nu = (m * aspect).sqrt().round().clamp(4.0, 50.0) as usize;
    let nv = (m / nu as f64).round().clamp(4.0, 50.0) as usize;
    (nu, nv)
}

/// The largest of 1, 2, 5 × 10^k not above `x` (a tidy grid spacing).
pub(crate) fn nice_floor(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let k = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    k * p
}

/// The 16 non-zero tensor basis values at (u, v) and their coefficient indices
/// `j·nu + i`.
fn basis16(
    ku: &KnotVector,
    kv: &KnotVector,
    u: f64,
    v: f64,
    nu: usize,
) -> ([usize; 16], [f64; 16]) {
    let (u, v) = (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
    let (su, sv) = (ku.span(u), kv.span(v));
    let (bu, _) = ku.basis_and_deriv(su, u);
    let (bv, _) = kv.basis_and_deriv(sv, v);
    let mut idx = [0; 16];
    let mut w = [0.0; 16];
    for b in 0..4 {
        for a in 0..4 {
            idx[b * 4 + a] = (sv - DEGREE + b) * nu + su - DEGREE + a;
            w[b * 4 + a] = bu[a] * bv[b];
        }
    }
    (idx, w)
}

/// Greville abscissae of a knot vector: where each coefficient "sits".
fn greville(k: &KnotVector) -> Vec<f64> {
    (0..k.n_ctrl)
        .map(|i| k.knots[i + 1..=i + k.degree].iter().sum::<f64>() / k.degree as f64)
        .collect()
}

/// Thin-plate-like energy of the coefficients: squared second divided
/// differences along x, along y and mixed (×2), in physical units, each
/// weighted by the area it stands for.
fn penalty(ku: &KnotVector, kv: &KnotVector, gx: f64, gy: f64) -> Band {
    let (nu, nv) = (ku.n_ctrl, kv.n_ctrl);
    let xs: Vec<f64> = greville(ku).iter().map(|g| g * gx).collect();
    let ys: Vec<f64> = greville(kv).iter().map(|g| g * gy).collect();
    let mut r = Band::new(nu * nv, 3 * nu + 3);
    let (hx_mean, hy_mean) = (gx / (nu - 1) as f64, gy / (nv - 1) as f64);
    let second = |s: &[f64], i: usize| -> [f64; 3] {
        let (h0, h1) = (s[i] - s[i - 1], s[i + 1] - s[i]);
        let m = (h0 + h1) / 2.0;
        [1.0 / (h0 * m), -(1.0 / h0 + 1.0 / h1) / m, 1.0 / (h1 * m)]
    };
    for j in 0..nv {
        for i in 1..nu - 1 {
            let c = second(&xs, i);
            let w = (xs[i + 1] - xs[i - 1]) / 2.0 * hy_mean;
            r.add_stencil(
                &[
                    (j * nu + i - 1, c[0]),
                    (j * nu + i, c[1]),
                    (j * nu + i + 1, c[2]),
                ],
                w,
            );
        }
    }
    for i in 0..nu {
        for j in 1..nv - 1 {
            let c = second(&ys, j);
            let w = (ys[j + 1] - ys[j - 1]) / 2.0 * hx_mean;
            r.add_stencil(
                &[
                    ((j - 1) * nu + i, c[0]),
                    (j * nu + i, c[1]),
                    ((j + 1) * nu + i, c[2]),
                ],
                w,
            );
        }
    }
    for j in 0..nv - 1 {
        for i in 0..nu - 1 {
            let (hx, hy) = (xs[i + 1] - xs[i], ys[j + 1] - ys[j]);
            let c = 1.0 / (hx * hy);
            let k = j * nu + i;
            r.add_stencil(
                &[(k, c), (k + 1, -c), (k + nu, -c), (k + nu + 1, c)],
                2.0 * hx * hy,
            );
        }
    }
    r
}

/// A symmetric band matrix, lower part: `a[k·(b+1) + (k−j)] = A[k][j]`, `k−b ≤ j ≤ k`.
struct Band {
    n: usize,
    b: usize,
    a: Vec<f64>,
}

impl Band {
    fn new(n: usize, b: usize) -> Band {
        let b = b.min(n.saturating_sub(1));
        Band {
            n,
            b,
            a: vec![0.0; n * (b + 1)],
        }
    }

    /// `A[k][j] += v` for `j ≤ k` (the symmetric twin is implied).
    fn add(&mut self, k: usize, j: usize, v: f64) {
        debug_assert!(j <= k && k - j <= self.b);
        self.a[k * (self.b + 1) + (k - j)] += v;
    }

    fn add_stencil(&mut self, d: &[(usize, f64)], w: f64) {
        for &(k1, c1) in d {
            for &(k2, c2) in d {
                if k2 <= k1 {
                    self.add(k1, k2, w * c1 * c2);
                }
            }
        }
    }

    fn trace(&self) -> f64 {
        (0..self.n).map(|k| self.a[k * (self.b + 1)]).sum()
    }

    /// Solves `A x = rhs` by band Cholesky; None if A is not positive definite.
    fn solve(mut self, mut rhs: Vec<f64>) -> Option<Vec<f64>> {
        let (n, b) = (self.n, self.b);
        let w = b + 1;
        let dmax = (0..n).map(|k| self.a[k * w]).fold(0.0f64, f64::max);
        let tol = dmax * 1e-13;
        for k in 0..n {
            for j in k.saturating_sub(b)..=k {
                let lo = k.saturating_sub(b).max(j.saturating_sub(b));
                let mut s = self.a[k * w + (k - j)];
                for m in lo..j {
                    s -= self.a[k * w + (k - m)] * self.a[j * w + (j - m)];
                }
                if j == k {
                    // Not positive definite (NaN included).
                    if s.is_nan() || s <= tol {
                        return None;
                    }
                    self.a[k * w] = s.sqrt();
                } else {
                    self.a[k * w + (k - j)] = s / self.a[j * w];
                }
            }
        }
        // L y = rhs, then Lᵀ x = y.
        for k in 0..n {
            let lo = k.saturating_sub(b);
            let row = &self.a[k * w..k * w + w];
            let s: f64 = (lo..k).map(|m| row[k - m] * rhs[m]).sum();
            rhs[k] = (rhs[k] - s) / row[0];
        }
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n.min(k + b + 1))
                .map(|m| self.a[m * w + (m - k)] * rhs[m])
                .sum();
            rhs[k] = (rhs[k] - s) / self.a[k * w];
        }
        Some(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_cholesky_solves() {
        // Tridiagonal 2, -1 with a diagonal shift: compare with a direct check.
        let n = 6;
        let mut a = Band::new(n, 2);
        for k in 0..n {
            a.add(k, k, 3.0);
            if k > 0 {
                a.add(k, k - 1, -1.0);
            }
            if k > 1 {
                a.add(k, k - 2, 0.5);
            }
        }
        let x: Vec<f64> = (0..n).map(|k| k as f64 - 2.0).collect();
        let full = |i: usize, j: usize| -> f64 {
            let (k, l) = if i >= j { (i, j) } else { (j, i) };
            match k - l {
                0 => 3.0,
                1 => -1.0,
                2 => 0.5,
                _ => 0.0,
            }
        };
        let rhs: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| full(i, j) * x[j]).sum())
            .collect();
        let got = a.solve(rhs).unwrap();
        for (g, e) in got.iter().zip(&x) {
            assert!((g - e).abs() < 1e-12, "{got:?}");
        }
    }

    #[test]
    fn singular_band_is_none() {
        let mut a = Band::new(3, 1);
        a.add(0, 0, 1.0);
        assert!(a.solve(vec![1.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn nice_cells() {
        assert_eq!(nice_floor(4.6), 2.0);
        assert_eq!(nice_floor(7.0), 5.0);
        assert_eq!(nice_floor(0.013), 0.01);
    }

    #[test]
    fn control_counts_follow_aspect() {
        assert_eq!(control_counts(116, 100.0, 100.0), (5, 6));
        let (nu, nv) = control_counts(10_000_000, 1.0, 1.0);
        assert!(nu * nv <= MAX_UNKNOWNS);
        let (nu, nv) = control_counts(400, 400.0, 100.0);
        assert!(nu > nv, "{nu} {nv}");
    }
}
