//! Predicting the reconstruction: the share of the area seen by at least 3
//! photos, and overlaps that would raise it (docs/analysis.md).
//!
//! A point seen by two photos can be triangulated, but structure-from-motion
//! keeps a point only when it is matched in several views; on three plans
//! rendered and reconstructed with COLMAP the share of 0.75 m cells holding
//! sparse points (55 / 96 / 74 %) followed the share seen by ≥ 3 photos
//! (47 / 95 / 72 %) within a few percent (issue 10).

use serde::{Deserialize, Serialize};

/// Views a point needs to count as reconstructed.
pub const RECONSTRUCTION_VIEWS: &str = "3";
/// Under this predicted share, the plan is warned about.
pub const RECONSTRUCTION_WARN: f64 = 0.90;
/// Kept on top of the measured shortfall when suggesting overlaps.
const MARGIN: f64 = 0.02;
const GRID: f64 = 0.05;

/// Overlaps that would give every point ≥ 3 views on the model below.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuggestedOverlaps {
    pub front: f64,
    pub side: f64,
    /// Photos relative to the current overlaps (flat-ground count ratio).
    pub photo_factor: f64,
}

/// Smallest views along (across) the track on flat ground at overlap `o`:
/// a point is seen by ⌊1 / (1 − o)⌋ or one more consecutive photos (lines).
fn min_views(o: f64) -> u32 {
    if o >= 1.0 {
        return u32::MAX;
    }
    (1.0 / (1.0 - o) + 1e-9).floor().max(0.0) as u32
}

/// The cheapest overlaps (on a 0.05 grid, each at least the planned one) for
/// which the flat-ground minimum views `⌊1/(1−h_e)⌋·⌊1/(1−v_e)⌋` reach 3, with
/// `h_e`, `v_e` the candidates less the plan's measured shortfall (planned −
/// achieved minimum) and a 0.02 margin; cost is the photo count, which goes as
/// `1 / ((1−h)(1−v))`. None when no candidate up to 0.9 / 0.85 does.
pub fn suggest(
    planned_front: f64,
    planned_side: f64,
    achieved_front_min: f64,
    achieved_side_min: f64,
) -> Option<SuggestedOverlaps> {
    let short = |p: f64, a: f64| if a.is_finite() { (p - a).max(0.0) } else { 0.0 };
    let (sf, ss) = (
        short(planned_front, achieved_front_min),
        short(planned_side, achieved_side_min),
    );
    let up = |x: f64| (x / GRID - 1e-9).ceil() * GRID;
    let cost = |h: f64, v: f64| 1.0 / ((1.0 - h) * (1.0 - v));
    let mut best: Option<(f64, f64, f64)> = None;
    let mut h = up(planned_front);
    while h <= 0.9 + 1e-9 {
        let mut v = up(planned_side);
        while v <= 0.85 + 1e-9 {
            let views = min_views(h - sf - MARGIN) * min_views(v - ss - MARGIN);
            if views >= 3 && best.is_none_or(|(c, ..)| cost(h, v) < c - 1e-12) {
                best = Some((cost(h, v), h, v));
            }
            v += GRID;
        }
        h += GRID;
    }
    best.map(|(c, h, v)| SuggestedOverlaps {
        front: (h * 100.0).round() / 100.0,
        side: (v * 100.0).round() / 100.0,
        photo_factor: c / cost(planned_front, planned_side),
    })
}

/// The warning for a predicted share under [`RECONSTRUCTION_WARN`].
pub fn warning(estimate: f64, s: Option<&SuggestedOverlaps>) -> Option<String> {
    if estimate >= RECONSTRUCTION_WARN {
        return None;
    }
    let fix = match s {
        Some(s) => format!(
            "raise the overlaps, e.g. --front-overlap {:.2} --side-overlap {:.2} (about {:.1}× the photos)",
            s.front, s.side, s.photo_factor
        ),
        None => "raise --front-overlap and --side-overlap".to_string(),
    };
    Some(format!(
        "reconstruction estimate {:.1} %: only that share of the area is seen by ≥ 3 photos, which a structure-from-motion model needs (under {:.0} %); {fix}",
        estimate * 100.0,
        RECONSTRUCTION_WARN * 100.0
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_ground_views_follow_the_overlap() {
        assert_eq!(min_views(0.0), 1);
        assert_eq!(min_views(0.5), 2);
        assert_eq!(min_views(0.6), 2);
        assert_eq!(min_views(2.0 / 3.0), 3);
        assert_eq!(min_views(0.75), 4);
    }

    #[test]
    fn suggestion_reaches_three_views_with_the_shortfall() {
        // The paper's overlaps, with the bundled plan's measured minima.
        let s = suggest(0.356, 0.5, 0.299, 0.479).unwrap();
        assert!(s.front >= 0.356 && s.side >= 0.5);
        let views = min_views(s.front - 0.057 - MARGIN) * min_views(s.side - 0.021 - MARGIN);
        assert!(views >= 3, "{s:?}");
        // A plan that already has 4 views per point on flat ground is left as it is.
        let same = suggest(0.6, 0.6, 0.6, 0.6).unwrap();
        assert_eq!((same.front, same.side), (0.6, 0.6));
        assert!((same.photo_factor - 1.0).abs() < 1e-9);
    }
}
