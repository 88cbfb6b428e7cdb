//! Scan lines across a convex cell: the paper's eq. (3)–(4), made to cover the
//! far side and the corners. [`lay`] uses them as they are with the paper's
//! spacing; the default (terrain-corrected) spacing lays each line by its
//! projected swath instead ([`super::per_line`]). [`lay_one_factor`] keeps the
//! older terrain-corrected layout (one cross-slope factor per cell) to compare.
//!
//! Lines are parallel to the optimal edge, at offsets `w/2 + (i−1)·w(1−v)`.
//! The paper's count `n1` (eq. 3) can leave an uncovered strip at the far side:
//! we lay `max(n1, n_cover)` lines, where `n_cover` is the least count whose
//! last swath reaches `od`, and report the difference as `extra_lines`.
//!
//! Each line reaches as far as its swath band (the strip of width `w` around
//! it) meets the cell, not just as far as the line itself is inside the cell;
//! otherwise the corners of a cell whose edges are slanted to the lines would
//! be left out.

use glam::DVec2;

use super::direction::ScanDirection;
use super::{PlanError, PlanParams, Spacing};
use crate::geo::Polygon;
use crate::surface::Surface;

/// One planar scan line, from `a` to `b` along +t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanLine {
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// Offset across the lines from the base edge.
    pub offset: f64,
}

impl ScanLine {
    pub fn length(&self) -> f64 {
        (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1])
    }

    /// The unit direction a → b (NaN for a line of no length).
    pub fn direction(&self) -> DVec2 {
        (DVec2::from(self.b) - DVec2::from(self.a)) / self.length()
    }
}

/// The lines of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Lines {
    pub lines: Vec<ScanLine>,
    /// The paper's n1 (eq. 3).
    pub n1_paper: usize,
    /// Lines added beyond n1 so the swaths reach the far side.
    pub extra_lines: usize,
    /// κ: the smallest plan-view width of the footprint over the cell as a
    /// fraction of w (see [`Spacing`]).
    pub cross_slope_factor: f64,
    /// Line spacing in plan, metres: the mean over the cell's lines.
    pub spacing: f64,
    /// The smallest and largest spacing between neighbouring lines.
    pub spacing_min: f64,
    pub spacing_max: f64,
    /// Lines whose swaths must cover every point of the cell (the `k` of
    /// [`ViewsSplit`]; 1 with the one-factor spacing).
    pub views_lines: usize,
    /// Lines whose placement could not meet every constraint at every sample
    /// (terrain too rough for the footprint); the analysis shows where.
    pub unmet: usize,
}

/// The paper's eq. (3): with Δd = od − w/2 and s = w(1−v),
/// n1 = ⌊Δd/s⌋, plus one when Δd mod s > w/2.
pub fn paper_line_count(od: f64, w: f64, v: f64) -> usize {
    let dd = od - w / 2.0;
    if dd <= 0.0 {
        return 0;
    }
    let s = w * (1.0 - v);
    let q = (dd / s).floor();
    let r = dd - q * s;
    (q.clamp(0.0, 1e12) as usize).saturating_add(usize::from(r > w / 2.0))
}

/// The least count of lines at spacing `s` whose bands of half-width `b`,
/// the first centred at `b`, cover `[0, od]`.
pub fn covering_count(od: f64, b: f64, s: f64) -> usize {
    if od <= 2.0 * b {
        return 1;
    }
    // Last band edge: b + (n−1)s + b ≥ od. The epsilon keeps an exact fit
    // from gaining a line through rounding.
    // Saturating: a degenerate spacing gives a huge count that `lay` refuses.
    (((od - 2.0 * b) / s - 1e-9).ceil().clamp(0.0, 1e12) as usize).saturating_add(1)
}

/// [`covering_count`] for the paper's flat spacing: bands of w, spacing w(1−v).
pub fn covering_line_count(od: f64, w: f64, v: f64) -> usize {
    covering_count(od, w / 2.0, w * (1.0 - v))
}

/// κ over a cell: the smallest plan-view length of a unit tangent vector
/// pointing across the lines, `1/√(1 + (∇z·m)²)`, sampled at half the DEM
/// cell inside the cell (and at its vertices).
pub fn cross_slope_factor(cell: &Polygon, dir: &ScanDirection, surface: &Surface) -> f64 {
    let cellsize = (surface.xs[1] - surface.xs[0]).min(surface.ys[1] - surface.ys[0]);
    let step = 0.5 * cellsize;
    let b = cell.bbox();
    let mut kappa: f64 = 1.0;
    let mut visit = |x: f64, y: f64| {
        if let Some(sp) = surface.at_xy(x, y) {
            let g = sp.gradient();
            let gm = g[0] * dir.m[0] + g[1] * dir.m[1];
            kappa = kappa.min(1.0 / (1.0 + gm * gm).sqrt());
        }
    };
    for p in &cell.pts {
        visit(p[0], p[1]);
    }
    let nx = ((b[2] - b[0]) / step).ceil() as usize;
    let ny = ((b[3] - b[1]) / step).ceil() as usize;
    for j in 0..=ny {
        for i in 0..=nx {
            let q = [b[0] + i as f64 * step, b[1] + j as f64 * step];
            if cell.contains(q) {
                visit(q[0], q[1]);
            }
        }
    }
    kappa
}

/// Lays the scan lines of `poly` (a cell, grown across its seams) in the
/// frame `dir` of the cell: the paper's spacing exactly with
/// [`Spacing::Paper`]; otherwise per line from the projected swaths, with
/// lines enough for `params.min_views` ([`super::per_line`]).
pub fn lay(
    poly: &Polygon,
    dir: &ScanDirection,
    params: &PlanParams,
    surface: &Surface,
) -> Result<Lines, PlanError> {
    lay_streamed(poly, dir, params, surface, &mut |_| {})
}

/// [`lay`], handing each line to `emit` once it is final, in order.
pub fn lay_streamed(
    poly: &Polygon,
    dir: &ScanDirection,
    params: &PlanParams,
    surface: &Surface,
    emit: &mut dyn FnMut(ScanLine),
) -> Result<Lines, PlanError> {
    match params.spacing {
        Spacing::Paper => {
            let l = lay_one_factor(poly, dir, params, surface)?;
            l.lines.iter().for_each(|&x| emit(x));
            Ok(l)
        }
        Spacing::TerrainCorrected { .. } => {
            let split = super::per_line::ViewsSplit::new(
                params.min_views,
                params.overlap.front,
                params.footprint_length(),
            );
            super::per_line::lay_streamed(poly, dir, params, surface, split, emit)
        }
    }
}

/// Lays the scan lines of `cell` in the frame `dir` with one spacing for
/// the whole cell: the paper's (κ = 1), or the steepest cross slope's κ (the
/// terrain-corrected spacing before per-line spacing; kept to compare with).
pub fn lay_one_factor(
    cell: &Polygon,
    dir: &ScanDirection,
    params: &PlanParams,
    surface: &Surface,
) -> Result<Lines, PlanError> {
    let w = params.footprint_width();
    let v = params.overlap.side;
    let od = dir.width;
    if od.is_nan() || od <= 0.0 {
        return Err(PlanError::Geometry(
            "a cell of the survey area has zero width".into(),
        ));
    }
    let kappa = match params.spacing {
        Spacing::Paper => 1.0,
        Spacing::TerrainCorrected { .. } => cross_slope_factor(cell, dir, surface),
    };
    let w_plan = kappa * w;
    let s = w_plan * (1.0 - v);
    // Half the band each line covers, less the safety margin.
    let b = 0.5 * w_plan * (1.0 - params.spacing.edge_margin());
    let n1 = paper_line_count(od, w, v);
    let n = n1.max(covering_count(od, b, s));
    // A bound on work: this many lines means a footprint far too small for the area.
    if n > 100_000 {
        return Err(PlanError::Param {
            param: super::Param::Distance,
            msg: format!(
                "{n} scan lines for a {od:.0} m wide area with a {w:.2} m footprint; increase the distance"
            ),
        });
    }
    let mut lines = Vec::with_capacity(n);
    for i in 0..n {
        let o = b + i as f64 * s;
        if let Some((t0, t1)) = band_extent(cell, dir, o - b, o + b) {
            lines.push(ScanLine {
                a: dir.point(t0, o),
                b: dir.point(t1, o),
                offset: o,
            });
        }
    }
    Ok(Lines {
        lines,
        n1_paper: n1,
        extra_lines: n - n1,
        cross_slope_factor: kappa,
        spacing: s,
        spacing_min: s,
        spacing_max: s,
        views_lines: 1,
        unmet: 0,
    })
}

/// The range along t of the part of a convex `cell` between offsets `lo` and `hi`.
pub fn band_extent(cell: &Polygon, dir: &ScanDirection, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let n = cell.pts.len();
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut take = |t: f64| {
        t0 = t0.min(t);
        t1 = t1.max(t);
    };
    for i in 0..n {
        let (p, q) = (cell.pts[i], cell.pts[(i + 1) % n]);
        let (op, oq) = (dir.offset(p), dir.offset(q));
        let (ap, aq) = (dir.along(p), dir.along(q));
        if op >= lo && op <= hi {
            take(ap);
        }
        // Where the edge crosses a band boundary.
        for bound in [lo, hi] {
            if (op - bound) * (oq - bound) < 0.0 {
                let f = (bound - op) / (oq - op);
                take(ap + f * (aq - ap));
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::direction;

    #[test]
    fn paper_count_can_leave_a_strip_and_we_cover_it() {
        // od = 100, w = 20, v = 0.5: s = 10, Δd = 90, n1 = 9; the 9th band ends
        // at 10 + 80 + 10 = 100: just covered.
        assert_eq!(paper_line_count(100.0, 20.0, 0.5), 9);
        assert_eq!(covering_line_count(100.0, 20.0, 0.5), 9);
        // od = 104: Δd = 94, 94 mod 10 = 4 ≤ 10, n1 = 9, but the last band ends at 100.
        assert_eq!(paper_line_count(104.0, 20.0, 0.5), 9);
        assert_eq!(covering_line_count(104.0, 20.0, 0.5), 10);
    }

    #[test]
    fn thin_cell_gets_one_line() {
        assert_eq!(paper_line_count(5.0, 20.0, 0.5), 0);
        assert_eq!(covering_line_count(5.0, 20.0, 0.5), 1);
    }

    #[test]
    fn slanted_edges_extend_lines_to_the_band() {
        // A triangle: the band of the first line is wider than the line's chord.
        let tri = Polygon::new(vec![[0., 0.], [100., 0.], [50., 80.]]).unwrap();
        let d = direction::optimal(&tri);
        let o = 10.0;
        let (t0, t1) = band_extent(&tri, &d, o - 10.0, o + 10.0).unwrap();
        // The band [0, 20] reaches the whole base edge, wider than the chord at o = 10.
        assert!(t0.abs() < 1e-9 && (t1 - 100.0).abs() < 1e-9, "({t0}, {t1})");
    }
}
