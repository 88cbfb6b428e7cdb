//! Per-line spacing from the swaths projected onto the terrain, and lines
//! enough for every point to be seen by N photos (issue 10, items 3 and 5).
//!
//! Offsets are across the lines in the cell's scan frame; along-line
//! positions are sampled on one grid per cell (every half DEM cell), so neighbouring lines are
//! compared at the same places. At each sample a line's swath is
//! `[L(s), R(s)]`, the offsets where its side edge rays meet the terrain
//! ([`super::swath::edges`]). Lines are laid one by one, each at the largest
//! step from the last that keeps, at every sample both lines reach:
//!
//! - (A) side overlap: the share of each of the two footprints that lies in
//!   the strip both see, `[L_{j+1}, R_j]`, is at least v, which the analysis
//!   measures as each photo's fraction shared with the neighbouring strip.
//!   On flat ground this is `R_j − L_{j+1} ≥ v·W`; where the ground falls
//!   away on one side the footprint is a trapezoid (longer where the camera
//!   sees deeper, [`super::swath::Edges::share`]) and the share is its area's;
//!   where an image corner may look over a crest the share is measured with
//!   the analysis' pinhole after the line is solved, and the line moved
//!   closer until it holds ([`super::side_check`]);
//! - (B) k-fold cover: `L_{j+1} ≤ R_{j+1−k} − μ`, so that with swaths sorted
//!   by offset every point lies in k swaths (a point past `R_{j−k+1}` but short
//!   of `R_{j+1}` is inside lines j−k+2 … j+1). μ is the edge margin
//!   (`edge_margin · w/2`) against what the samples miss.
//!
//! The first k lines all reach past the low side of the cell (`L ≤ lo − μ`):
//! the k-th is placed first at the largest such offset and k−1 more below it
//! by (A), each still reaching `REACH_LO · w` past the low side with its high
//! edge (else the line after the k-th cannot keep (B) with the lowest).
//! Lines are added until the k-th last reaches past the far side
//! (`R ≥ hi + μ`) everywhere. With k = 1 this is the old layout (first band
//! inside the edge by the margin, last reaching the far side), with the
//! spacing now set per line by the terrain under it instead of the cell's
//! steepest cross slope.
//!
//! A line reaches along as far as its band meets the cell: the band is the
//! whole nominal footprint width w with k ≥ 2 (every swath must count where
//! it lies), w·(1 − margin) with k = 1 (as before), and the line's ends are
//! pushed out by [`ViewsSplit::end_extension`] when its end photos must also
//! be seen more than once, plus the edge margin (`edge_margin · l/2`) with
//! k ≥ 2, so that the end photos' footprints reach past the cell's edge.

use super::direction::ScanDirection;
use super::lines::{band_extent, paper_line_count, Lines, ScanLine};
use super::side_check::{Cam, Pinhole, SHARE_MARGIN, SHARP_DEPTH};
use super::swath::{edges, EdgeModel, Edges};
use super::{PlanError, PlanParams};
use crate::geo::Polygon;
use crate::surface::Surface;

/// How N views per point are shared between lines and photos along a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewsSplit {
    /// Swaths over every point: k = ⌈N / m⌉, with m = ⌊1/(1−h)⌋ the photos of
    /// one line over every point in the line's interior.
    pub lines: usize,
    /// How far each line's ends are pushed out so that its end photos give
    /// ⌈N/k⌉ views too: (⌈N/k⌉ − 1)·l(1−h) (0 when one photo per line will do).
    pub end_extension: f64,
}

impl ViewsSplit {
    pub fn new(min_views: u32, front: f64, l: f64) -> ViewsSplit {
        let per_line_interior = ((1.0 / (1.0 - front)) + 1e-9).floor().max(1.0) as usize;
        let n = (min_views.max(1)) as usize;
        let k = n.div_ceil(per_line_interior);
        let per_line = n.div_ceil(k);
        ViewsSplit {
            lines: k,
            end_extension: (per_line - 1) as f64 * l * (1.0 - front),
        }
    }
}

/// One laid (or tried) line: its offset, planar extent along, and swath
/// edges at samples `s0 ..`.
#[derive(Debug, Clone)]
struct Cand {
    o: f64,
    t0: f64,
    t1: f64,
    s0: usize,
    lr: Vec<Edges>,
    /// Whether the photo at each sample bends ([`Pinhole::bends`]), found
    /// when first asked (a line is checked against both neighbours).
    bent: std::cell::RefCell<Vec<Option<bool>>>,
}

impl Cand {
    fn at(&self, s: usize) -> Option<Edges> {
        s.checked_sub(self.s0).and_then(|i| self.lr.get(i)).copied()
    }

    fn samples(&self) -> impl Iterator<Item = (usize, Edges)> + '_ {
        self.lr.iter().enumerate().map(|(i, &e)| (self.s0 + i, e))
    }

    fn min_r(&self) -> f64 {
        self.lr.iter().map(|e| e.hi).fold(f64::INFINITY, f64::min)
    }
}

/// The cell's layout state.
struct Layout<'a> {
    poly: &'a Polygon,
    dir: &'a ScanDirection,
    surface: &'a Surface,
    model: EdgeModel,
    /// Half-width of the band that sets a line's extent.
    band: f64,
    ext: f64,
    ta: f64,
    step: f64,
    ns: usize,
    w: f64,
    /// The analysis' pinhole for the samples the swath model may misjudge
    /// ([`super::side_check`]); None with a turned (pitch-only) footprint,
    /// whose frame it does not model.
    pin: Option<Pinhole>,
}

impl Layout<'_> {
    /// The line at offset `o`, or None where its band misses the cell.
    fn eval(&self, o: f64) -> Result<Option<Cand>, PlanError> {
        let Some((t0, t1)) = band_extent(self.poly, self.dir, o - self.band, o + self.band) else {
            return Ok(None);
        };
        let (t0, t1) = (t0 - self.ext, t1 + self.ext);
        let idx = |t: f64| (t - self.ta) / self.step;
        let lo = idx(t0).ceil().max(0.0);
        let hi = idx(t1).floor().min(self.ns as f64);
        let (s0, s1) = if lo <= hi {
            (lo as usize, hi as usize)
        } else {
            // A line shorter than a sample step: its nearest sample.
            let m = idx(0.5 * (t0 + t1)).round().clamp(0.0, self.ns as f64) as usize;
            (m, m)
        };
        let mut lr = Vec::with_capacity(s1 - s0 + 1);
        for s in s0..=s1 {
            let t = self.ta + s as f64 * self.step;
            let e = edges(self.surface, self.dir, &self.model, t, o).ok_or_else(|| {
                let p = self.dir.point(t, o);
                PlanError::Geometry(format!(
                    "scan line point ({:.2}, {:.2}) is outside the terrain surface; the footprint is too large for the DEM around the area (reduce --distance or use a larger DEM)",
                    p[0], p[1]
                ))
            })?;
            lr.push(e);
        }
        let bent = std::cell::RefCell::new(vec![None; lr.len()]);
        Ok(Some(Cand {
            o,
            t0,
            t1,
            s0,
            lr,
            bent,
        }))
    }

    /// Moves a line along `sign` (±1 in offset) from `o0` within `range` to
    /// where `slack` (≥ 0: the constraints hold with that much to spare, in
    /// metres of offset) is just non-negative. The flag is false when no
    /// tried offset met the constraints (the least bad one is returned).
    fn solve(
        &self,
        o0: f64,
        sign: f64,
        range: (f64, f64),
        slack: impl Fn(&Cand) -> Option<f64>,
    ) -> Result<Option<(Cand, bool)>, PlanError> {
        let tol = 0.01 * self.w;
        let clamp = |o: f64| o.clamp(range.0, range.1);
        let mut o = clamp(o0);
        let mut best: Option<(Cand, f64)> = None; // feasible, farthest along sign
        let mut least_bad: Option<(Cand, f64)> = None;
        let mut prev: Option<(f64, f64)> = None;
        for _ in 0..10 {
            let Some(c) = self.eval(o)? else {
                // Past the cell: come back towards the start of the range.
                if sign > 0.0 {
                    if o <= range.0 {
                        break;
                    }
                    o = clamp(0.5 * (o + range.0));
                } else {
                    if o >= range.1 {
                        break;
                    }
                    o = clamp(0.5 * (o + range.1));
                }
                continue;
            };
            // No sample in common: nothing constrains it but the range.
            let raw = slack(&c).unwrap_or(f64::INFINITY);
            // A micrometre's rounding is no violation (flat ground is exact).
            let g = if raw > -1e-6 { raw.max(0.0) } else { raw };
            if g >= 0.0 {
                if best.as_ref().is_none_or(|(b, _)| sign * (c.o - b.o) > 0.0) {
                    best = Some((c.clone(), g));
                }
                let at_end = if sign > 0.0 {
                    o >= range.1
                } else {
                    o <= range.0
                };
                if g <= tol || at_end {
                    break;
                }
            } else if least_bad.as_ref().is_none_or(|(_, b)| g > *b) {
                least_bad = Some((c.clone(), g));
            }
            // Aim at half the tolerance: a unit slope first (an edge moves
            // with its line), the secant once two tries are known.
            let aim = g.min(1e3 * self.w) - 0.5 * tol;
            let mut next = o + sign * aim;
            if let Some((po, pg)) = prev {
                let slope = (g - pg) / (o - po);
                if slope.is_finite() && (-3.0..=-0.3).contains(&(sign * slope)) {
                    next = o - (g - 0.5 * tol) / slope;
                }
            }
            if g < 0.0 && sign * (next - o) > -1e-6 {
                next = o - sign * (tol - g); // always back off when infeasible
            }
            prev = Some((o, g));
            let next = clamp(next);
            if (next - o).abs() < 1e-9 {
                break;
            }
            o = next;
        }
        Ok(match (best, least_bad) {
            (Some((c, _)), _) => Some((c, true)),
            (None, Some((c, _))) => Some((c, false)),
            (None, None) => None,
        })
    }
}

/// How much longer than l(1 − h) a step along a line may be, for the band a
/// row of turned (pitch-only) footprints covers: measured on the test cases
/// (tests/plan_gimbal.rs), where 1.0 left single-view cells on a steep area.
const TURNED_STEP_MARGIN: f64 = 1.1;

/// The pinhole check ([`super::side_check`]) looks only at samples whose
/// model share is within this of v (its misses seen were up to 0.1), and
/// moves a line at most this many times.
const PIN_NEAR_BINDING: f64 = 0.15;
const PIN_STEPS: usize = 4;
/// How far (in w) the lines below the anchor reach past the cell's low side
/// with their high edges: twice the least step between lines, so that the
/// line after the anchor can keep (B) with the lowest of them.
const REACH_LO: f64 = 0.1;

/// Lays the lines of `poly` (a convex cell, grown across its seams) in the
/// frame `dir` (the cell's own, so the lines keep its direction).
pub fn lay(
    poly: &Polygon,
    dir: &ScanDirection,
    params: &PlanParams,
    surface: &Surface,
    split: ViewsSplit,
) -> Result<Lines, PlanError> {
    lay_streamed(poly, dir, params, surface, split, &mut |_| {})
}

/// [`lay`], handing each line to `emit` as soon as it is final, in the
/// order of the result (so that its photos can be placed on another thread
/// while the next lines are laid).
pub fn lay_streamed(
    poly: &Polygon,
    dir: &ScanDirection,
    params: &PlanParams,
    surface: &Surface,
    split: ViewsSplit,
    emit: &mut dyn FnMut(ScanLine),
) -> Result<Lines, PlanError> {
    let line_of = |c: &Cand| ScanLine {
        a: dir.point(c.t0, c.o),
        b: dir.point(c.t1, c.o),
        offset: c.o,
    };
    let w = params.footprint_width();
    let l = params.footprint_length();
    let v = params.overlap.side;
    let margin = params.spacing.edge_margin();
    let mu = 0.5 * w * margin;
    let k = split.lines.max(1);
    let (mut lo, mut hi, mut ta, mut tb) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &p in &poly.pts {
        lo = lo.min(dir.offset(p));
        hi = hi.max(dir.offset(p));
        ta = ta.min(dir.along(p));
        tb = tb.max(dir.along(p));
    }
    if hi - lo <= 0.0 || (hi - lo).is_nan() {
        return Err(PlanError::Geometry(
            "a cell of the survey area has zero width".into(),
        ));
    }
    // With k ≥ 2 every swath must count up to the cell's edge, so the line
    // ends go the edge margin past it too (the end photo's footprint on
    // curved ground can fall short of the tangent-plane l/2).
    let ext = split.end_extension + if k >= 2 { 0.5 * l * margin } else { 0.0 };
    let (ta, tb) = (ta - ext, tb + ext);
    let cell = (surface.xs[1] - surface.xs[0]).min(surface.ys[1] - surface.ys[0]);
    // Half a DEM cell: the surface's pieces are a cell long, so the swath
    // edges change no faster; but no finer than a twentieth of the footprint
    // length (a fine DEM under a large footprint).
    let target = 0.5 * cell.max(0.1 * l);
    let ns = ((tb - ta) / target).ceil().clamp(1.0, 1e7) as usize;
    let lay = Layout {
        poly,
        dir,
        surface,
        model: EdgeModel::new(
            params.distance_m,
            params.camera.half_fov_tan()[0],
            &params.gimbal,
            w,
            l,
            // The along-line placement may stretch a step past l(1 − h)
            // where the projected footprint grows (ground falling away);
            // a turned footprint's band must hold for those steps too.
            TURNED_STEP_MARGIN * l * (1.0 - params.overlap.front),
        ),
        band: if k >= 2 {
            0.5 * w
        } else {
            0.5 * w * (1.0 - margin)
        },
        ext,
        ta,
        step: (tb - ta) / ns as f64,
        ns,
        w,
        pin: (params.gimbal.mode != super::gimbal::GimbalMode::PitchOnly).then(|| Pinhole {
            d: params.distance_m,
            tan: params.camera.half_fov_tan(),
            w,
            march: 0.5 * cell,
            // The cameras sit within d of the lines, the cells they test
            // within a footprint or two of them; rays leaving this box are
            // marched sample by sample.
            slope: {
                let b = poly.bbox();
                let g = 2.0 * (w + l + params.distance_m);
                let bb = [b[0] - g, b[1] - g, b[2] + g, b[3] + g];
                Some((bb, surface.slope_bound(bb)))
            },
        }),
    };
    // (A) between a lower and an upper line, over the samples both reach:
    // each footprint's share in the strip both see, in metres of offset.
    let side = |lower: &Cand, upper: &Cand| -> Option<f64> {
        let mut g: Option<f64> = None;
        for (s, el) in lower.samples() {
            if let Some(eu) = upper.at(s) {
                let share = el.share(eu.lo, el.hi).min(eu.share(eu.lo, el.hi));
                let x = (share - v) * el.width().max(eu.width());
                g = Some(g.map_or(x, |g| g.min(x)));
            }
        }
        g
    };
    // Where an edge's depth is far from d the model may be wrong over a
    // crest: the samples near binding are measured with the pinhole, once a
    // line is solved on the model (so that it costs nothing on gentle
    // ground and little elsewhere).
    let d = params.distance_m;
    let sharp = |e: &Edges| {
        (e.depth_lo / d - 1.0).abs() > SHARP_DEPTH || (e.depth_hi / d - 1.0).abs() > SHARP_DEPTH
    };
    // Interior samples of both (an end photo past the neighbour's end is
    // excepted by the analysis).
    let inner = |c: &Cand, s: usize| s > c.s0 && s + 1 < c.s0 + c.lr.len();
    let pin_slack = |lower: &Cand, upper: &Cand| -> Option<f64> {
        let pin = lay.pin?;
        let checked: Vec<usize> = lower
            .samples()
            .filter(|&(s, el)| {
                inner(lower, s)
                    && inner(upper, s)
                    && upper.at(s).is_some_and(|eu| {
                        let share = el.share(eu.lo, el.hi).min(eu.share(eu.lo, el.hi));
                        (sharp(&el) || sharp(&eu)) && share - v < PIN_NEAR_BINDING
                    })
            })
            .map(|(s, _)| s)
            .collect();
        if checked.is_empty() {
            return None;
        }
        let cams = |c: &Cand| -> Vec<(usize, Cam)> {
            c.samples()
                .filter_map(|(s, _)| {
                    pin.cam(surface, dir, lay.ta + s as f64 * lay.step, c.o)
                        .map(|k| (s, k))
                })
                .collect()
        };
        let (cl, cu) = (cams(lower), cams(upper));
        let reach = (1.5 * l / lay.step).ceil() as usize;
        let mut g: Option<f64> = None;
        for s in checked {
            for (line, mine, others) in [(lower, &cl, &cu), (upper, &cu, &cl)] {
                let Some((_, cam)) = mine.iter().find(|x| x.0 == s) else {
                    continue;
                };
                // Only where a side column bends along is the model in doubt.
                let i = s - line.s0;
                let known = line.bent.borrow()[i];
                let bent = known.unwrap_or_else(|| {
                    let e = line.lr[i];
                    let mid = if pin.right_is_high(dir, cam) {
                        [e.depth_lo, e.depth_hi]
                    } else {
                        [e.depth_hi, e.depth_lo]
                    };
                    let b = pin.bends(surface, cam, mid);
                    line.bent.borrow_mut()[i] = Some(b);
                    b
                });
                if !bent {
                    continue;
                }
                let near: Vec<Cam> = others
                    .iter()
                    .filter(|x| x.0.abs_diff(s) <= reach)
                    .map(|x| x.1)
                    .collect();
                if let Some(f) = pin.shared(surface, dir, cam, &near) {
                    let x = (f - v - SHARE_MARGIN) * w;
                    g = Some(g.map_or(x, |g| g.min(x)));
                }
            }
        }
        g
    };
    // A solved line moved towards `fixed` (sign: +1 when it lies above it)
    // until the pinhole's share holds, a few steps of its deficit at most.
    let hold = |mut c: Cand, fixed: &Cand, sign: f64| -> Result<Cand, PlanError> {
        let tol = 0.01 * w;
        for _ in 0..PIN_STEPS {
            let g = if sign > 0.0 {
                pin_slack(fixed, &c)
            } else {
                pin_slack(&c, fixed)
            };
            let Some(g) = g.filter(|g| *g < 0.0) else {
                break;
            };
            let o = c.o + sign * (g - 0.5 * tol);
            if sign * (o - fixed.o) < 0.05 * w {
                break;
            }
            match lay.eval(o)? {
                Some(n) => c = n,
                None => break,
            }
        }
        Ok(c)
    };
    // (B) the upper line starts before the older one ends.
    let cover = |older: &Cand, upper: &Cand| -> Option<f64> {
        let mut g: Option<f64> = None;
        for (s, eu) in upper.samples() {
            if let Some(eo) = older.at(s) {
                let x = eo.hi - mu - eu.lo;
                g = Some(g.map_or(x, |g| g.min(x)));
            }
        }
        g
    };
    let mut unmet = 0;
    // The k-th line: its whole swath's low edge past the cell's low side.
    let anchor_slack = |c: &Cand| {
        Some(
            c.lr.iter()
                .map(|e| lo - mu - e.lo)
                .fold(f64::INFINITY, f64::min),
        )
    };
    let a0 = lo - mu + 0.5 * w;
    let Some((anchor, ok)) = lay.solve(a0, 1.0, (lo - mu - w, a0), anchor_slack)? else {
        return Err(PlanError::Geometry(
            "no scan line meets a cell of the survey area".into(),
        ));
    };
    unmet += usize::from(!ok);
    // k − 1 lines below it, each as far down as (A) allows while its high
    // edge still reaches REACH_LO · w past the low side: the k-th view of the
    // points there comes from these lines, and the line after the anchor,
    // at least 0.05·w above it, can meet (B) against the lowest of them only
    // if that one reaches past `lo` by more than that step (a flank whose
    // outer line looked past the edge left cells seen by k − 1; issue 10).
    let reach = |c: &Cand| c.min_r() - (lo + REACH_LO * w);
    let mut below: Vec<Cand> = Vec::new();
    for _ in 1..k {
        let p = below.last().unwrap_or(&anchor);
        let pred = p
            .samples()
            .map(|(_, e)| e.lo - (e.hi - p.o) + v * e.width())
            .fold(f64::NEG_INFINITY, f64::max);
        let pred = if pred.is_finite() {
            pred
        } else {
            p.o - (1.0 - v) * w
        };
        let range = (p.o - w, p.o - 0.05 * w);
        let slack = |c: &Cand| side(c, p).map(|a| a.min(reach(c)));
        let Some((c, ok)) = lay.solve(pred, -1.0, range, slack)? else {
            break;
        };
        let c = hold(c, p, -1.0)?;
        unmet += usize::from(!ok);
        below.push(c);
    }
    let mut placed: Vec<Cand> = below.into_iter().rev().collect();
    placed.push(anchor);
    placed.iter().for_each(|c| emit(line_of(c)));
    loop {
        let n = placed.len();
        if n >= k && placed[n - k].min_r() >= hi + mu {
            break;
        }
        if n > 100_000 {
            return Err(PlanError::Param {
                param: super::Param::Distance,
                msg: format!(
                    "more than 100000 scan lines for a {:.0} m wide cell with a {w:.2} m footprint; increase the distance",
                    hi - lo
                ),
            });
        }
        let p = &placed[n - 1];
        let q = &placed[n.saturating_sub(k)];
        let mut pred = f64::INFINITY;
        for (s, e) in p.samples() {
            let hl = p.o - e.lo;
            pred = pred.min(e.hi + hl - v * e.width());
            if let Some(eq) = q.at(s) {
                pred = pred.min(eq.hi + hl - mu);
            }
        }
        if !pred.is_finite() {
            pred = p.o + (1.0 - v) * w;
        }
        let range = (p.o + 0.05 * w, p.o + w);
        let slack = |c: &Cand| match (side(p, c), cover(q, c)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let Some((c, ok)) = lay.solve(pred, 1.0, range, slack)? else {
            break;
        };
        let c = hold(c, p, 1.0)?;
        unmet += usize::from(!ok);
        emit(line_of(&c));
        placed.push(c);
    }
    let gaps: Vec<f64> = placed.windows(2).map(|p| p[1].o - p[0].o).collect();
    let (smin, smax) = gaps
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &g| {
            (a.min(g), b.max(g))
        });
    let mean = if gaps.is_empty() {
        0.0
    } else {
        gaps.iter().sum::<f64>() / gaps.len() as f64
    };
    let kappa = placed
        .iter()
        .flat_map(|c| c.lr.iter().map(|e| e.width() / w))
        .fold(1.0f64, f64::min);
    let n = placed.len();
    let n1 = paper_line_count(hi - lo, w, params.overlap.side);
    Ok(Lines {
        lines: placed.iter().map(line_of).collect(),
        n1_paper: n1,
        extra_lines: n.saturating_sub(n1),
        cross_slope_factor: kappa,
        spacing: mean,
        spacing_min: if smin.is_finite() { smin } else { 0.0 },
        spacing_max: if smax.is_finite() { smax } else { 0.0 },
        views_lines: k,
        unmet,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::direction;

    #[test]
    fn views_split_shares_n_between_lines_and_photos() {
        // h = 0.356: one photo of a line over a point, so N lines.
        assert_eq!(ViewsSplit::new(2, 0.356, 15.0).lines, 2);
        assert_eq!(ViewsSplit::new(3, 0.356, 15.0).lines, 3);
        assert_eq!(ViewsSplit::new(1, 0.356, 15.0).end_extension, 0.0);
        // h = 0.7: three photos of a line over an interior point; N = 2 takes
        // one line whose ends are pushed out by one photo step.
        let s = ViewsSplit::new(2, 0.7, 10.0);
        assert_eq!(s.lines, 1);
        assert!((s.end_extension - 3.0).abs() < 1e-12);
    }

    fn surface(f: impl Fn(f64, f64) -> f64) -> Surface {
        crate::plan::projected::tests::flat(60, 5.0, f)
    }

    fn lay_on(s: &Surface, k: u32) -> Lines {
        let rect = Polygon::new(vec![[60., 60.], [240., 60.], [240., 180.], [60., 180.]]).unwrap();
        let dir = direction::optimal(&rect);
        let p = PlanParams::default();
        let split = ViewsSplit::new(k, p.overlap.front, p.footprint_length());
        lay(&rect, &dir, &p, s, split).unwrap()
    }

    #[test]
    fn flat_ground_spaces_lines_at_w_times_one_minus_v() {
        let l = lay_on(&surface(|_, _| 100.0), 1);
        let w = 22.5;
        // (A) binds: s = w(1 − v).
        let want = w * (1.0 - 0.5);
        assert!((l.spacing_min - want).abs() < 1e-9, "{}", l.spacing_min);
        assert!((l.spacing_max - want).abs() < 1e-9, "{}", l.spacing_max);
        // The first band sits the margin inside the low edge; the last reaches the far side.
        let first = l.lines[0].offset;
        assert!((first - 0.45 * w).abs() < 0.02 * w, "{first}");
        let last = l.lines.last().unwrap().offset;
        assert!(last + 0.5 * w >= 120.0 && last - 0.5 * w < 120.0, "{last}");
        assert_eq!(l.unmet, 0);
    }

    #[test]
    fn two_views_put_the_outer_lines_on_the_edges() {
        let one = lay_on(&surface(|_, _| 100.0), 1);
        let two = lay_on(&surface(|_, _| 100.0), 2);
        let w = 22.5;
        // k = 2: the first two swaths both reach past the low edge.
        assert!(two.lines[1].offset - 0.5 * w <= -0.05 * w + 0.02 * w);
        assert!(two.lines[0].offset < two.lines[1].offset);
        assert!(two.lines.len() > one.lines.len());
        assert_eq!(two.views_lines, 2);
    }

    #[test]
    fn lines_come_closer_where_the_cross_slope_is_steep() {
        // Steep (slope 1) across the lines in the south half, flat in the north.
        let s = surface(|_, y| if y < 120.0 { y } else { 120.0 });
        let l = lay_on(&s, 1);
        let flat = lay_on(&surface(|_, _| 0.0), 1);
        assert!(
            l.spacing_min < 0.8 * flat.spacing_min,
            "{} vs {}",
            l.spacing_min,
            flat.spacing_min
        );
        assert!(l.spacing_max > 0.95 * flat.spacing_min, "{}", l.spacing_max);
    }
}
