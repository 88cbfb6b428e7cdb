//! The no-fly check of a plan, measured on the path as flown: every straight
//! segment the clearance check walks (takeoff, lines, turns, transits, vias,
//! return), and the vertical climb and descent at home, is intersected with
//! every zone in 3D ([`zone_geom::segment_enters`]: the plan-view part of the
//! segment inside the outline, at the altitudes of that part, against the
//! zone's band). A segment that enters a zone fails the plan as a clearance
//! failure does: it is not written and not exported.
//!
//! Also: the part of the area under zones that reach the photos' altitudes is
//! not coverable; those grid cells are left out of the coverage statistics
//! and their area is reported.

use serde::{Deserialize, Serialize};

use super::clearance::{ClearanceReport, SegmentKind};
use super::CoverageGrid;
use crate::geo::zone_geom;
use crate::plan::{no_fly as plan_nf, Plan};

/// One segment that enters a zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneViolation {
    pub zone: String,
    /// The segment's kind; None for the vertical climb/descent at home.
    pub kind: Option<SegmentKind>,
    pub from: Option<usize>,
    pub to: Option<usize>,
    /// A point of the segment inside the zone.
    pub at: [f64; 3],
}

/// The no-fly part of the analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct NoFlyReport {
    pub zones: usize,
    /// Zones whose band reaches the altitudes the plan flies at.
    pub reaching_flown_altitudes: usize,
    /// Segments tested (the clearance check's, plus the climb and descent at home).
    pub segments_checked: usize,
    pub violations: Vec<ZoneViolation>,
    /// The smallest plan-view distance from a segment to a zone whose band
    /// the segment's altitudes reach (None: no segment reaches any band).
    pub min_distance_m: Option<f64>,
    /// The margin the plan was made to keep (`--no-fly-margin`), if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_m: Option<f64>,
    /// Area of the survey area under zones that reach the photos'
    /// altitudes, measured on the coverage grid: not coverable.
    pub not_coverable_m2: f64,
    /// `--min-views` of the plan, and the area outside the zones (and inside
    /// the survey area) that fewer photos than that see, m², with its share
    /// of that area: what the zone pass ([`crate::plan::zone_pass`]) is to
    /// bring to 0, and what no tilt in the gimbal's range reaches when not.
    #[serde(default)]
    pub min_views: u32,
    #[serde(default)]
    pub short_of_min_views_m2: f64,
    #[serde(default)]
    pub seen_by_min_views: f64,
    /// Up to 10 centres of such cells.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub short_examples: Vec<[f64; 2]>,
    pub ok: bool,
}

impl NoFlyReport {
    /// A note when the path comes nearer a zone than the plan's margin
    /// (not a failure: the zone itself is not entered).
    pub fn margin_note(&self) -> Option<String> {
        match (self.min_distance_m, self.margin_m) {
            (Some(d), Some(m)) if d < m - 0.01 => Some(format!(
                "the path comes {d:.1} m from a no-fly zone, nearer than the plan's --no-fly-margin {m} m (it does not enter it)"
            )),
            _ => None,
        }
    }

    /// One line per violation, for messages.
    pub fn failures(&self) -> Vec<String> {
        self.violations
            .iter()
            .map(|v| {
                let f =
                    |i: Option<usize>| i.map_or("home".to_string(), |i| format!("waypoint {i}"));
                let kind = v
                    .kind
                    .map_or("vertical climb/descent at home".to_string(), |k| {
                        format!("{k:?} segment").to_lowercase()
                    });
                format!(
                    "{kind} {} → {} enters the no-fly zone {:?} at ({:.1}, {:.1}, {:.1})",
                    f(v.from),
                    f(v.to),
                    v.zone,
                    v.at[0],
                    v.at[1],
                    v.at[2]
                )
            })
            .collect()
    }
}

/// Leaves the grid cells under zones that reach the photos' altitudes out of
/// `grid.inside` and returns their area, m².
pub fn mask(grid: &mut CoverageGrid, plan: &Plan) -> f64 {
    if plan.no_fly.is_empty() {
        return 0.0;
    }
    let block = plan_nf::blocking(&plan.no_fly, plan_nf::flown_range(plan), 0.0);
    let g = grid.geom;
    let mut n = 0usize;
    for k in 0..g.len() {
        if !grid.inside[k] {
            continue;
        }
        let c = g.centre(k % g.cols, k / g.cols);
        if block
            .iter()
            .any(|&i| zone_geom::contains(&plan.no_fly[i].ring, c))
        {
            grid.inside[k] = false;
            n += 1;
        }
    }
    n as f64 * g.cell_m * g.cell_m
}

/// A segment to test: kind (None: at home), from, to, start, end.
type Seg = (
    Option<SegmentKind>,
    Option<usize>,
    Option<usize>,
    [f64; 3],
    [f64; 3],
);

/// Checks every segment of the path in `clearance` against the plan's zones.
pub fn check(plan: &Plan, clearance: &ClearanceReport, not_coverable_m2: f64) -> NoFlyReport {
    let zones = &plan.no_fly;
    let mut segs: Vec<Seg> = Vec::with_capacity(clearance.segments.len() + 2);
    let h = clearance.home;
    if let (Some(first), true) = (clearance.segments.first(), h[2].is_finite()) {
        segs.push((None, None, Some(0), h, first.start));
    }
    for s in &clearance.segments {
        segs.push((Some(s.kind), s.from, s.to, s.start, s.end));
    }
    if let (Some(last), true) = (clearance.segments.last(), h[2].is_finite()) {
        segs.push((None, last.from, None, last.end, h));
    }
    let mut violations = Vec::new();
    let mut min_d: Option<f64> = None;
    for &(kind, from, to, a, b) in &segs {
        for z in zones {
            if let Some(at) = zone_geom::segment_enters(z, a, b) {
                violations.push(ZoneViolation {
                    zone: z.name.clone(),
                    kind,
                    from,
                    to,
                    at,
                });
            }
            if zone_geom::band_reaches(z, a[2].min(b[2]), a[2].max(b[2]), 0.0) {
                let d = zone_geom::seg_ring_dist(&z.ring, [a[0], a[1]], [b[0], b[1]]);
                min_d = Some(min_d.map_or(d, |m: f64| m.min(d)));
            }
        }
    }
    let reaching = plan_nf::blocking(zones, plan_nf::flown_range(plan), 0.0).len();
    NoFlyReport {
        zones: zones.len(),
        reaching_flown_altitudes: reaching,
        segments_checked: segs.len(),
        ok: violations.is_empty(),
        violations,
        min_distance_m: min_d,
        margin_m: plan.no_fly_margin_m,
        not_coverable_m2,
        min_views: plan.params.min_views,
        short_of_min_views_m2: 0.0,
        seen_by_min_views: 0.0,
        short_examples: Vec::new(),
    }
}
