//! Footprint centres along a scan line, spaced by arc length on the surface
//! (the paper's eq. 5–6).
//!
//! The terrain curve of a line is the vertical plane through it cut with the
//! surface: `τ ↦ S(x(τ), y(τ))` for planar distance τ along the line. Its 3D
//! arc length is `∫ √(1 + (dz/dτ)²) dτ`, with `dz/dτ = ∇z · t` taken from the
//! surface's exact derivatives. The end centres sit `l/2` of arc in from the
//! line's ends (less the edge margin); the others are spread evenly, at the
//! longest spacing whose front overlap, with the footprints projected onto the
//! terrain ([`super::projected`]), is h (see [`place`] and docs/method.md).
//!
//! The curve is smooth between the points where the line crosses a knot of
//! either axis, so it is cut there into pieces of at most a DEM cell, and each
//! piece is integrated by 7-point Gauss–Legendre. Within a piece the arc length
//! is the integral of the polynomial through the speeds at its nodes, so a
//! centre is placed by Newton's method on that polynomial, with no further
//! surface evaluation; both are within 1e-6 m of a fine-step reference (see
//! the tests).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::LazyLock;

use super::lines::ScanLine;
use super::projected::{self, Edges};
use super::{PlanError, PlanParams};
use glam::DVec3;

use crate::surface::{solve_small, Surface, SurfacePoint};

/// A footprint centre C on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centre {
    /// C = S(u, v).
    pub point: DVec3,
    /// Unit upward normal at C.
    pub normal: DVec3,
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

/// Gauss–Legendre order on each piece of a curve.
const GL_N: usize = 7;

/// Nodes of 7-point Gauss–Legendre on [0, 1] and their weights.
const GL: [(f64, f64); GL_N] = [
    (0.025446043828620757, 0.06474248308443485),
    (0.12923440720030277, 0.1398526957446383),
    (0.2970774243113014, 0.19091502525255946),
    (0.5, 0.2089795918367347),
    (0.7029225756886985, 0.19091502525255946),
    (0.8707655927996972, 0.1398526957446383),
    (0.9745539561713792, 0.06474248308443485),
];

/// Longest piece, in DEM cells. Knots are about a cell apart, so a piece between
/// crossings is at most √2 cells long (a diagonal line); such long ones are
/// halved, to keep the speed's interpolant as accurate as on axis lines.
const MAX_PIECE_CELLS: f64 = 1.0;

/// `INTERP[k][i]`: coefficient of σ^k in the Lagrange polynomial of node i,
/// so `Σ_i INTERP[k][i]·f_i` are the power coefficients of the polynomial
/// through the speeds at the nodes.
static INTERP: LazyLock<[[f64; GL_N]; GL_N]> = LazyLock::new(|| {
    let mut vand = [0.0; GL_N * GL_N];
    for (i, (x, _)) in GL.iter().enumerate() {
        for k in 0..GL_N {
            vand[i * GL_N + k] = x.powi(k as i32);
        }
    }
    let mut m = [[0.0; GL_N]; GL_N];
    for i in 0..GL_N {
        let mut e = [0.0; GL_N];
        e[i] = 1.0;
        for (k, c) in solve_small(&vand, &e, GL_N).into_iter().enumerate() {
            m[k][i] = c;
        }
    }
    m
});

/// A stretch of the terrain curve inside one knot span of each axis, where
/// the curve is smooth (the surface's polynomial pieces meet only at knots).
#[derive(Debug, Clone, Copy)]
struct Piece {
    /// Planar distance of the start along the line, and the piece's length.
    tau0: f64,
    len: f64,
    /// Arc length at the start.
    s0: f64,
    /// The arc length from the start, `Σ b_k σ^(k+1)` at σ = (τ − τ0)/len:
    /// the integral of the polynomial through the speeds at the Gauss nodes,
    /// so that it ends at exactly the Gauss–Legendre arc length of the piece.
    b: [f64; GL_N],
    /// Σ b_k: the piece's arc length.
    arc: f64,
    /// (u, v) at the start and the end where both axis maps are affine over
    /// the piece: then (u, v) is linear in σ and needs no inversion.
    affine_uv: Option<[(f64, f64); 2]>,
}

impl Piece {
    /// (u, v) at σ, when the piece is affine.
    fn uv_at(&self, sigma: f64) -> Option<(f64, f64)> {
        self.affine_uv
            .map(|[(u0, v0), (u1, v1)]| (u0 + sigma * (u1 - u0), v0 + sigma * (v1 - v0)))
    }

    /// Arc length from the start at σ and its derivative dS/dσ.
    fn arc_at(&self, sigma: f64) -> (f64, f64) {
        let (mut f, mut df) = (0.0, 0.0);
        for (k, b) in self.b.iter().enumerate().rev() {
            f = f * sigma + b;
            df = df * sigma + (k + 1) as f64 * b;
        }
        (f * sigma, df)
    }

    /// σ ∈ [0, 1] where the arc length from the start is `r` (Newton on the
    /// polynomial, bracketed by bisection).
    fn sigma_at(&self, r: f64) -> f64 {
        let total = self.arc;
        if total.is_nan() || total <= 0.0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut sigma = (r / total).clamp(0.0, 1.0);
        for _ in 0..60 {
            let (f, df) = self.arc_at(sigma);
            let f = f - r;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = sigma;
            } else {
                hi = sigma;
            }
            let mut next = sigma - f / df;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            // Quadratic convergence: after a step δ the error is about
            // (z''/4)·δ², so a step under 0.1 mm leaves nanometres.
            let done = (next - sigma).abs() * self.len <= 1e-4;
            sigma = next;
            if done || hi - lo <= f64::EPSILON {
                break;
            }
        }
        sigma
    }
}

/// The terrain curve of one line.
pub struct TerrainCurve<'a> {
    surface: &'a Surface,
    line: ScanLine,
    t: [f64; 2],
    /// Consecutive pieces from τ = 0 to the line's length.
    pieces: Vec<Piece>,
}

impl<'a> TerrainCurve<'a> {
    /// Splits `line` where it crosses the surface's knots (and pieces longer
    /// than a cell in equal parts), and integrates the arc length of each
    /// piece by 7-point Gauss–Legendre, far below a micrometre on a smooth one.
    pub fn new(surface: &'a Surface, line: ScanLine) -> Result<Self, PlanError> {
        let len = line.length();
        let t = if len > 0.0 {
            line.direction().to_array()
        } else {
            [1.0, 0.0]
        };
        let mut curve = TerrainCurve {
            surface,
            line,
            t,
            pieces: Vec::new(),
        };
        let cell = (surface.xs[1] - surface.xs[0]).min(surface.ys[1] - surface.ys[0]);
        let max_piece = MAX_PIECE_CELLS * cell;
        let breaks = curve.knot_crossings(len);
        let (mut s0, mut start) = (0.0, (0.0, curve.uv(0.0)?));
        for w in breaks.windows(2) {
            let n = ((w[1] - w[0]) / max_piece).ceil().max(1.0) as usize;
            for k in 1..=n {
                let tau = if k == n {
                    w[1]
                } else {
                    w[0] + (w[1] - w[0]) * k as f64 / n as f64
                };
                let end = (tau, curve.uv(tau)?);
                let piece = curve.piece(start, end, s0)?;
                s0 += piece.arc;
                curve.pieces.push(piece);
                start = end;
            }
        }
        Ok(curve)
    }

    /// 0, the distances along the line where it crosses a knot of either
    /// axis, and `len`, in increasing order.
    fn knot_crossings(&self, len: f64) -> Vec<f64> {
        let mut taus = vec![0.0, len];
        for (axis, a, t) in [
            (&self.surface.pu, self.line.a[0], self.t[0]),
            (&self.surface.pv, self.line.a[1], self.t[1]),
        ] {
            if t == 0.0 {
                continue;
            }
            let knots = axis.breaks();
            // Interior knots only: the ends of the domain are no joins.
            for &k in &knots[1..knots.len() - 1] {
                let tau = (k - a) / t;
                if tau > 0.0 && tau < len {
                    taus.push(tau);
                }
            }
        }
        taus.sort_unstable_by(f64::total_cmp);
        // Crossings a hair apart (a line through a knot corner) make no piece.
        taus.dedup_by(|later, kept| *later - *kept <= 1e-9);
        if let Some(last) = taus.last_mut() {
            *last = len;
        }
        taus
    }

    /// The piece between two points (τ, (u, v)) of the line, starting at arc
    /// length `s0`.
    fn piece(
        &self,
        start: (f64, (f64, f64)),
        end: (f64, (f64, f64)),
        s0: f64,
    ) -> Result<Piece, PlanError> {
        let (tau0, (u0, v0)) = start;
        let h = end.0 - tau0;
        let (um, vm) = (0.5 * (u0 + end.1 .0), 0.5 * (v0 + end.1 .1));
        // Inside one span of each axis: where both axis maps are affine there,
        // the parameters are linear in τ.
        let affine = self.surface.pu.is_affine_at(um) && self.surface.pv.is_affine_at(vm);
        let mut piece = Piece {
            tau0,
            len: h,
            s0,
            b: [0.0; GL_N],
            arc: 0.0,
            affine_uv: affine.then_some([start.1, end.1]),
        };
        let mut speeds = [0.0; GL_N];
        for (f, (x, _)) in speeds.iter_mut().zip(GL) {
            let (u, v) = match piece.uv_at(x) {
                Some(uv) => uv,
                None => self.uv(tau0 + x * h)?,
            };
            *f = self.speed(&self.surface.eval(u, v));
        }
        for (k, bk) in piece.b.iter_mut().enumerate() {
            let a: f64 = INTERP[k].iter().zip(&speeds).map(|(m, f)| m * f).sum();
            *bk = h * a / (k + 1) as f64;
        }
        piece.arc = piece.b.iter().sum();
        Ok(piece)
    }

    /// Total 3D arc length.
    pub fn arc_length(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.s0 + p.arc)
    }

    /// The surface point at planar distance τ along the line.
    pub fn at(&self, tau: f64) -> Result<SurfacePoint, PlanError> {
        let (u, v) = self.uv(tau)?;
        Ok(self.surface.eval(u, v))
    }

    /// The surface parameters above planar distance τ along the line.
    fn uv(&self, tau: f64) -> Result<(f64, f64), PlanError> {
        let (x, y) = (
            self.line.a[0] + tau * self.t[0],
            self.line.a[1] + tau * self.t[1],
        );
        self.surface.uv_at(x, y).ok_or_else(|| {
            PlanError::Geometry(format!(
                "scan line point ({x:.2}, {y:.2}) is outside the terrain surface; the footprint is too large for the DEM around the area (reduce --distance or use a larger DEM)"
            ))
        })
    }

    /// dS/dτ = √(1 + (dz/dτ)²) at a point of the curve.
    fn speed(&self, p: &SurfacePoint) -> f64 {
        let g = p.gradient();
        let dz = g[0] * self.t[0] + g[1] * self.t[1];
        (1.0 + dz * dz).sqrt()
    }

    /// The planar τ at which the arc length equals `s`: no surface
    /// evaluations, only the piece's arc-length polynomial.
    pub fn tau_at_arc(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.arc_length());
        let k = self.pieces.partition_point(|p| p.s0 <= s).saturating_sub(1);
        match self.pieces.get(k) {
            Some(p) => p.tau0 + p.sigma_at(s - p.s0) * p.len,
            None => 0.0,
        }
    }

    /// The surface point at arc length `s`, and the index of its piece.
    /// Centres come in increasing `s`, so the search walks on from piece
    /// `from` (the previous centre's).
    pub fn at_arc(&self, s: f64, from: usize) -> Result<(SurfacePoint, usize), PlanError> {
        let s = s.clamp(0.0, self.arc_length());
        let mut k = from.min(self.pieces.len().saturating_sub(1));
        if self.pieces.get(k).is_some_and(|p| p.s0 > s) {
            k = 0;
        }
        while self.pieces.get(k + 1).is_some_and(|p| p.s0 <= s) {
            k += 1;
        }
        let Some(p) = self.pieces.get(k) else {
            return Ok((self.at(0.0)?, 0));
        };
        let sigma = p.sigma_at(s - p.s0);
        let point = match p.uv_at(sigma) {
            Some((u, v)) => self.surface.eval(u, v),
            None => self.at(p.tau0 + sigma * p.len)?,
        };
        Ok((point, k))
    }
}

/// More photos than this on one line means a footprint far too small.
pub const MAX_PHOTOS_PER_LINE: usize = super::MAX_PHOTOS;

/// The tangent-plane placement, the fast first guess: centres evenly spread
/// over `[edge, arc − edge]` at the least count whose spacing is at most
/// `l(1−h)` of arc length (`l` the footprint length, `h` the front overlap,
/// `edge` the arc length kept between an end of the line and the nearest
/// centre: l/2 in the paper, less by the edge margin). One centre in the
/// middle when the line is shorter than `2·edge`; two at least half a step
/// apart, about the middle, when the usable length is shorter than that.
/// Empty when there would be more than [`MAX_PHOTOS_PER_LINE`].
pub fn centre_positions(arc: f64, l: f64, h: f64, edge: f64) -> Vec<f64> {
    if arc <= 2.0 * edge {
        return vec![arc / 2.0];
    }
    let step = l * (1.0 - h);
    let usable = arc - 2.0 * edge;
    let n = ((usable / step - 1e-9).ceil().clamp(0.0, 1e12) as usize).saturating_add(1);
    if n > MAX_PHOTOS_PER_LINE {
        return Vec::new();
    }
    if n == 2 && usable < 0.5 * step {
        let mid = 0.5 * arc;
        let half = (0.25 * step).min(mid);
        return vec![mid - half, mid + half];
    }
    let gap = usable / (n - 1) as f64;
    (0..n)
        .map(|k| {
            if k + 1 == n {
                arc - edge
            } else {
                edge + k as f64 * gap
            }
        })
        .collect()
}

/// Projected footprints of the photos of one line at tabulated arc
/// lengths, linearly interpolated in between (the edges move smoothly with
/// the centre; see [`TABLE_STEP_CELLS`]).
struct EdgeTable<'c, 'a> {
    curve: &'c TerrainCurve<'a>,
    frame: projected::LineFrame,
    camera: &'c super::Camera,
    d: f64,
    s: Vec<f64>,
    e: Vec<[f64; projected::EDGE_VALUES]>,
}

/// Tabulation step, in DEM cells. The surface is a cubic on each cell, so its
/// footprints vary on the scale of a cell: on the bundled plan the overlaps
/// of the placed photos, recomputed with exact footprints, are within 2e-3
/// of those from the table (tests/plan_front.rs measures the result).
const TABLE_STEP_CELLS: f64 = 1.0;

impl<'c, 'a> EdgeTable<'c, 'a> {
    fn new(curve: &'c TerrainCurve<'a>, params: &'c PlanParams) -> Self {
        EdgeTable {
            curve,
            frame: projected::LineFrame::new(curve.line.a, curve.t),
            camera: &params.camera,
            d: params.distance_m,
            s: Vec::new(),
            e: Vec::new(),
        }
    }

    /// The exact projected footprint of a centre at arc length `s`.
    fn exact(&self, s: f64, piece: usize) -> Result<(Edges, usize), PlanError> {
        let (p, k) = self.curve.at_arc(s, piece)?;
        let e = projected::edges(self.curve.surface, &p, self.camera, self.d, &self.frame);
        Ok((e, k))
    }

    /// Tabulates `[s0, s1]` at `m + 1` evenly spread arc lengths (the table
    /// is looked up by index, so it must stay even).
    fn fill(&mut self, s0: f64, s1: f64, m: usize) -> Result<(), PlanError> {
        self.s.clear();
        self.e.clear();
        let mut piece = 0;
        for k in 0..=m {
            let s = if k == m {
                s1
            } else {
                s0 + (s1 - s0) * k as f64 / m.max(1) as f64
            };
            let (e, p) = self.exact(s, piece)?;
            piece = p;
            self.s.push(s);
            self.e.push(e.to_array());
        }
        Ok(())
    }

    /// The interpolated footprint at arc length `s` (clamped to the table).
    fn at(&self, s: f64) -> Edges {
        let n = self.s.len();
        if n < 2 {
            return Edges::from_array(&self.e[0]);
        }
        let (first, dt) = (self.s[0], self.s[1] - self.s[0]);
        let x = ((s - first) / dt).clamp(0.0, (n - 1) as f64);
        let k = (x.floor() as usize).min(n - 2);
        let f = x - k as f64;
        let (a, b) = (&self.e[k], &self.e[k + 1]);
        let mut out = [0.0; projected::EDGE_VALUES];
        for i in 0..out.len() {
            out[i] = a[i] + f * (b[i] - a[i]);
        }
        Edges::from_array(&out)
    }

    /// The longest step from `c` (at most `max`) after which the projected
    /// front overlap is still `h`, by regula falsi (Illinois) from the
    /// tangent-plane step `guess`, to a millimetre.
    fn reach(&self, c: f64, max: f64, guess: f64, h: f64, tol: f64) -> f64 {
        self.reach_dir(c, 1.0, max, guess, h, tol)
    }

    /// [`Self::reach`] forwards (`dir` = 1) or backwards (−1) from `c`.
    fn reach_dir(&self, c: f64, dir: f64, max: f64, guess: f64, h: f64, tol: f64) -> f64 {
        let ec = self.at(c);
        let area = ec.area();
        let phi = |step: f64| projected::overlap_with(&ec, area, &self.at(c + dir * step)) - h;
        let f_max = phi(max);
        if f_max >= 0.0 {
            return max;
        }
        let (mut lo, mut f_lo) = (0.0, 1.0 - h);
        let (mut hi, mut f_hi) = (max, f_max);
        if max.is_nan() || max <= 0.0 {
            return 0.0;
        }
        let g = guess.max(1e-3).min(max);
        let fg = phi(g);
        // The tangent-plane step is exact on a plane: a rounding short of h
        // there must not cost a photo.
        if fg >= -ROUNDING {
            (lo, f_lo) = (g, fg);
        } else {
            (hi, f_hi) = (g, fg);
        }
        let mut side = 0i8;
        for _ in 0..60 {
            if hi - lo <= tol {
                break;
            }
            let mut x = lo + (hi - lo) * f_lo / (f_lo - f_hi);
            if !(x > lo && x < hi) {
                x = 0.5 * (lo + hi);
            }
            let fx = phi(x);
            if fx >= 0.0 {
                (lo, f_lo) = (x, fx);
                if side == 1 {
                    f_hi *= 0.5;
                }
                side = 1;
            } else {
                (hi, f_hi) = (x, fx);
                if side == -1 {
                    f_lo *= 0.5;
                }
                side = -1;
            }
        }
        lo
    }

    fn overlap(&self, a: f64, b: f64) -> f64 {
        projected::overlap(&self.at(a), &self.at(b))
    }
}

/// Tolerances of the longest step: when counting the photos of a line (the
/// count does not hang on centimetres), and for a step that is taken (1 mm
/// of step is 7e-5 of overlap at l = 15 m).
const COUNT_TOL_M: f64 = 0.02;

/// Overlaps short of h by no more than this are h: the arc length carries
/// rounding of 1e-10 m, and a plane must not get a photo more for it.
const ROUNDING: f64 = 1e-9;
const STEP_TOL_M: f64 = 1e-3;

/// Centres from `s0` to `s1` (both ends taken), spread evenly in units of
/// the longest step the projected front overlap allows: with that step r(s)
/// found at each tabulated centre, σ(s) = ∫ ds / r counts the steps needed,
/// the line gets ⌈σ(s1)⌉ gaps, and centre k sits where σ = k·σ(s1)/gaps, so
/// that every gap is the same fraction (at most 1) of the step allowed there.
/// On terrain of one slope that is even spacing in arc length. Each gap is
/// checked on the table and cut back to the longest allowed step where the
/// interpolation fell short; if the last gap then is too long, the line gets
/// one more photo.
fn spread(table: &EdgeTable, s0: f64, s1: f64, guess: f64, h: f64) -> Result<Vec<f64>, PlanError> {
    let too_many = || PlanError::Param {
        param: super::Param::Distance,
        msg: format!("more than {MAX_PHOTOS_PER_LINE} photos on one line; increase the distance"),
    };
    let m = table.s.len();
    let mut inv = Vec::with_capacity(m);
    let mut last = guess;
    for &c in &table.s {
        // Near the end the table stops short of the longest step forwards:
        // there it is measured backwards (the overlap is symmetric).
        let mut r = table.reach(c, s1 - c, last, h, COUNT_TOL_M);
        if r >= s1 - c - COUNT_TOL_M {
            r = table.reach_dir(c, -1.0, c - s0, last, h, COUNT_TOL_M);
            if r >= c - s0 - COUNT_TOL_M {
                r = last; // a line shorter than a step both ways
            }
        }
        last = r.max(1e-3);
        inv.push(1.0 / last);
    }
    // σ at each tabulated centre (trapezoids on 1/r).
    let mut sigma = Vec::with_capacity(m);
    sigma.push(0.0);
    for k in 1..m {
        let ds = table.s[k] - table.s[k - 1];
        sigma.push(sigma[k - 1] + 0.5 * ds * (inv[k - 1] + inv[k]));
    }
    let total = sigma[m - 1];
    if total.is_nan() || total >= MAX_PHOTOS_PER_LINE as f64 {
        return Err(too_many());
    }
    // The arc length where σ = x (linear between the tabulated centres).
    let s_at = |x: f64| {
        let k = sigma.partition_point(|&v| v <= x).clamp(1, m - 1);
        let (a, b) = (sigma[k - 1], sigma[k]);
        let f = if b > a {
            ((x - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        table.s[k - 1] + f * (table.s[k] - table.s[k - 1])
    };
    let mut n = ((total - 1e-9).ceil().max(1.0) as usize) + 1;
    let mut retries = 0;
    loop {
        let mut out = Vec::with_capacity(n);
        out.push(s0);
        let mut ok = true;
        for k in 1..n {
            let prev = out[k - 1];
            if k + 1 == n {
                ok = table.overlap(prev, s1) + ROUNDING >= h;
                out.push(s1);
                break;
            }
            let target = s_at(total * k as f64 / (n - 1) as f64).max(prev);
            let next = if table.overlap(prev, target) + ROUNDING >= h {
                target
            } else {
                prev + table
                    .reach(prev, target - prev, guess, h, STEP_TOL_M)
                    .max(1e-3)
            };
            out.push(next);
        }
        if ok || n >= MAX_PHOTOS_PER_LINE {
            return Ok(out);
        }
        retries += 1;
        if retries > MAX_RETRIES {
            break;
        }
        n += 1;
    }
    // Terrain the table cannot follow (a spike in the DEM): the longest steps
    // from the start, each allowed by construction.
    let mut out = vec![s0];
    let mut c = s0;
    while s1 - c > ROUNDING {
        c = (c + table.reach(c, s1 - c, guess, h, STEP_TOL_M).max(1e-3)).min(s1);
        out.push(c);
        if out.len() > MAX_PHOTOS_PER_LINE {
            return Err(too_many());
        }
    }
    Ok(out)
}

/// Photos added to a line, one at a time, before its spreading gives up for
/// the longest steps from the start.
const MAX_RETRIES: usize = 4;

/// Places the footprint centres of one line: the end centres `edge` of arc
/// length in from the line's ends, and those between spread evenly at the
/// longest spacing whose projected front overlap ([`projected`]) is `h`.
pub fn place(
    surface: &Surface,
    line: &ScanLine,
    params: &PlanParams,
) -> Result<LineCentres, PlanError> {
    place_counted(surface, line, params, &AtomicUsize::new(0))
}

/// [`place`], adding the line's tangent-plane photo count to `guessed` first
/// and refusing once the plan's would pass [`super::MAX_PHOTOS`]: projecting
/// costs a few dozen surface evaluations a photo, too much to spend on a plan
/// that will be refused (a spike in a DEM makes lines of huge arc length).
pub fn place_counted(
    surface: &Surface,
    line: &ScanLine,
    params: &PlanParams,
    guessed: &AtomicUsize,
) -> Result<LineCentres, PlanError> {
    let curve = TerrainCurve::new(surface, *line)?;
    let arc = curve.arc_length();
    let l = params.footprint_length();
    let h = params.overlap.front;
    let edge = 0.5 * l * (1.0 - params.spacing.edge_margin());
    let step = l * (1.0 - h);
    // The fast first guess also bounds the count before any projection.
    let guess = centre_positions(arc, l, h, edge);
    if guess.is_empty() {
        return Err(PlanError::Param {
            param: super::Param::Distance,
            msg: format!(
                "more than {MAX_PHOTOS_PER_LINE} photos on one line; increase the distance"
            ),
        });
    }
    let n = guess.len();
    if guessed.fetch_add(n, Ordering::Relaxed) + n > super::MAX_PHOTOS {
        return Err(PlanError::Param {
            param: super::Param::Distance,
            msg: format!(
                "more than {} photos over the terrain's surface; increase the distance or lower the overlaps (or check the DEM for spikes)",
                super::MAX_PHOTOS
            ),
        });
    }
    let mut table = EdgeTable::new(&curve, params);
    let positions = if guess.len() <= 1 {
        guess
    } else if guess.len() == 2 && arc - 2.0 * edge < 0.5 * step {
        // Two photos half a step apart: keep them unless their projected
        // overlap is short of h, then bring them together to where it is not.
        let mid = 0.5 * arc;
        table.fill(guess[0], guess[1], 1)?;
        if table.overlap(guess[0], guess[1]) >= h {
            guess
        } else {
            let r = table.reach(guess[0], guess[1] - guess[0], step, h, STEP_TOL_M);
            vec![mid - 0.5 * r, mid + 0.5 * r]
        }
    } else {
        let (s0, s1) = (edge, arc - edge);
        let cell = (surface.xs[1] - surface.xs[0]).min(surface.ys[1] - surface.ys[0]);
        let dt = TABLE_STEP_CELLS * cell;
        let m = ((s1 - s0) / dt).ceil().max(1.0) as usize;
        table.fill(s0, s1, m)?;
        spread(&table, s0, s1, step, h)?
    };
    let mut centres = Vec::with_capacity(positions.len());
    let mut piece = 0;
    for s in positions {
        let (p, k) = curve.at_arc(s, piece)?;
        piece = k;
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
        projected::tests::flat(20, 10.0, |x, _| slope * x)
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
        let tau = c.tau_at_arc(want / 2.0);
        assert!((tau - 70.0).abs() < 1e-8, "{tau}");
    }

    #[test]
    fn speed_polynomial_integrates_like_gauss_legendre() {
        let f = [1.0, 1.3, 0.9, 2.0, 1.1, 1.7, 1.2];
        let gl: f64 = GL.iter().zip(&f).map(|((_, w), f)| w * f).sum();
        let poly: f64 = (0..GL_N)
            .map(|k| INTERP[k].iter().zip(&f).map(|(m, f)| m * f).sum::<f64>() / (k + 1) as f64)
            .sum();
        // Equal up to the rounding of the 7 × 7 Vandermonde inverse.
        assert!((gl - poly).abs() < 1e-11, "{gl} vs {poly}");
        assert!((GL.iter().map(|(_, w)| w).sum::<f64>() - 1.0).abs() < 1e-15);
    }

    /// Arc length from the line's start to each of `taus` (increasing), by
    /// 3-point Gauss–Legendre on steps of 1 cm: a reference that knows
    /// nothing of knots or pieces.
    fn fine_arc(s: &Surface, line: &ScanLine, taus: &[f64]) -> Vec<f64> {
        let t = line.direction();
        let speed = |tau: f64| {
            let g = s
                .at_xy(line.a[0] + tau * t[0], line.a[1] + tau * t[1])
                .unwrap()
                .gradient();
            (1.0 + (g[0] * t[0] + g[1] * t[1]).powi(2)).sqrt()
        };
        let gl3 = [
            (0.112_701_665_379_258_3, 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.887_298_334_620_741_7, 5.0 / 18.0),
        ];
        let (mut acc, mut pos) = (0.0, 0.0);
        let mut out = Vec::with_capacity(taus.len());
        for &tau in taus {
            while pos < tau {
                let b = (pos + 0.01).min(tau);
                let h = b - pos;
                acc += h * gl3.iter().map(|(x, w)| w * speed(pos + x * h)).sum::<f64>();
                pos = b;
            }
            out.push(acc);
        }
        out
    }

    #[test]
    fn arc_length_matches_a_fine_reference_on_rough_terrain() {
        // Slopes up to about 1.5 (56°) on a 10 m grid: the worst line is off by
        // about 7.5e-7 m (the bench's SRTM tile: 1e-7 m).
        let n = 40;
        let xs: Vec<f64> = (0..n).map(|i| 1000.0 + i as f64 * 10.0).collect();
        let ys: Vec<f64> = (0..n).map(|j| 5000.0 + j as f64 * 10.0).collect();
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64 * 10.0, j as f64 * 10.0);
                z[i * n + j] = 40.0 * (x / 23.0).sin() * (y / 31.0).cos() + 0.3 * x;
            }
        }
        let s = Surface::from_control(xs, ys, z, [3, 3]).unwrap();
        let lines = [
            ([1005.0, 5101.0], [1385.0, 5101.0]), // along x, into the clamped end spans
            ([1100.0, 5012.0], [1100.0, 5377.0]), // along y
            ([1020.0, 5030.0], [1370.0, 5350.0]), // diagonal
            ([1350.0, 5040.0], [1030.0, 5090.0]), // shallow, backwards in x
        ];
        for (a, b) in lines {
            let line = ScanLine { a, b, offset: 0.0 };
            let c = TerrainCurve::new(&s, line).unwrap();
            let targets: Vec<f64> = (0..200)
                .map(|k| k as f64 * c.arc_length() / 199.0)
                .collect();
            let taus: Vec<f64> = targets.iter().map(|&t| c.tau_at_arc(t)).collect();
            assert!(taus.windows(2).all(|w| w[1] > w[0]));
            let reference = fine_arc(&s, &line, &taus);
            let worst = targets
                .iter()
                .zip(&reference)
                .map(|(t, r)| (t - r).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-6, "line {a:?}–{b:?}: arc error {worst:e} m");
        }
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
        // Evenly spread.
        let gaps: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.iter().all(|g| (g - gaps[0]).abs() < 1e-9), "{gaps:?}");
        // A usable length under half a step: two photos half a step apart.
        let t = centre_positions(17.0, 15.0, 0.356, 7.5);
        assert_eq!(t.len(), 2);
        assert!((t[1] - t[0] - 0.5 * step).abs() < 1e-9 && (t[0] + t[1] - 17.0).abs() < 1e-9);
        // A margin pulls the end centres in.
        let m = centre_positions(100.0, 15.0, 0.356, 7.0);
        assert!((m[0] - 7.0).abs() < 1e-12 && (m.last().unwrap() - 93.0).abs() < 1e-12);
    }

    #[test]
    fn projected_spacing_keeps_the_overlap_in_a_bowl_and_is_exact_on_a_plane() {
        let params = PlanParams::default();
        let step = params.footprint_length() * (1.0 - params.overlap.front);
        let line = ScanLine {
            a: [20.0, 95.0],
            b: [170.0, 95.0],
            offset: 0.0,
        };
        // A plane: the tangent-plane step is exact, and the spacing even.
        let lc = place(&plane(0.3), &line, &params).unwrap();
        let gaps: Vec<f64> = lc.centres.windows(2).map(|w| w[1].s - w[0].s).collect();
        let even = gaps[0];
        assert!(even <= step + 1e-9 && even > 0.9 * step, "{gaps:?}");
        assert!(gaps.iter().all(|g| (g - even).abs() < 1e-6), "{gaps:?}");
        // A bowl (radius of curvature about 60 m): every pair's overlap,
        // recomputed with exact footprints, is h within the interpolation's
        // error, and no gap is under half a step.
        let bowl = projected::tests::flat(20, 10.0, |x, y| {
            let (x, y) = (x - 95.0, y - 95.0);
            (x * x + y * y) / 120.0
        });
        let lc = place(&bowl, &line, &params).unwrap();
        let frame = projected::LineFrame::new(line.a, [1.0, 0.0]);
        let e: Vec<Edges> = lc
            .centres
            .iter()
            .map(|c| {
                let p = bowl.at_xy(c.point.x, c.point.y).unwrap();
                projected::edges(&bowl, &p, &params.camera, params.distance_m, &frame)
            })
            .collect();
        let h = params.overlap.front;
        for (k, w) in e.windows(2).enumerate() {
            let o = projected::overlap(&w[0], &w[1]);
            assert!(o >= h - 2e-3, "pair {k}: overlap {o}");
            let gap = lc.centres[k + 1].s - lc.centres[k].s;
            assert!(gap >= 0.5 * step, "pair {k}: gap {gap}");
        }
        // The bowl needs more photos than the tangent-plane count.
        let tangent = centre_positions(lc.arc_length, 15.0, h, 6.75).len();
        assert!(
            lc.centres.len() > tangent,
            "{} vs {tangent}",
            lc.centres.len()
        );
    }
}
