//! What the coverage rules cost: the plan again without each rule, and the
//! difference in photos, lines and flight time (issue 10, items 4–5).
//!
//! "Added by min views" is this plan against the same plan with
//! `--min-views 1`; "added by seams" against the same plan without the seam
//! overlap. It re-plans twice, so [`super::run`] does not call it (planning
//! stays fast while sliders move); `terracover plan` does.

use serde::{Deserialize, Serialize};

use super::{Plan, PlanError, PlanParams, Terrain};

/// What one rule adds to the whole plan (negative: it saves).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct RuleCost {
    pub photos: i64,
    pub lines: i64,
    pub flight_time_s: f64,
}

/// Per rule, what it adds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct AddedByRules {
    pub min_views: RuleCost,
    pub seams: RuleCost,
}

/// Photos a rule adds to one cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct AddedPhotos {
    pub min_views: i64,
    pub seams: i64,
}

/// Re-plans `plan` (made from `terrain` with `params`) without each rule
/// that is on, and records the differences in `plan.stats.added_by_rules`
/// and each cell's `added_photos`. A rule that is off adds nothing.
pub fn added_by_rules(
    terrain: &Terrain,
    params: &PlanParams,
    plan: &mut Plan,
) -> Result<(), PlanError> {
    let mut total = AddedByRules::default();
    let mut per_cell = vec![AddedPhotos::default(); plan.cells.len()];
    let diff = |other: &Plan, per_cell: &mut Vec<AddedPhotos>, seams: bool| {
        for (k, c) in plan.cells.iter().enumerate() {
            let theirs = other.cells.get(k).map_or(0, |o| o.photos) as i64;
            let d = c.photos as i64 - theirs;
            if seams {
                per_cell[k].seams = d;
            } else {
                per_cell[k].min_views = d;
            }
        }
        RuleCost {
            photos: plan.stats.photos as i64 - other.stats.photos as i64,
            lines: plan.stats.lines as i64 - other.stats.lines as i64,
            flight_time_s: plan.stats.flight_time_s - other.stats.flight_time_s,
        }
    };
    // The two counterfactual plans are independent: planned side by side.
    let without_min_views = (params.min_views > 1).then(|| PlanParams {
        min_views: 1,
        ..params.clone()
    });
    let without_seams = (params.seam_overlap && plan.cells.len() > 1).then(|| PlanParams {
        seam_overlap: false,
        ..params.clone()
    });
    let (a, b) = std::thread::scope(|s| {
        let a = without_min_views
            .as_ref()
            .map(|p| s.spawn(move || super::run(terrain, p)));
        let b = without_seams.as_ref().map(|p| super::run(terrain, p));
        (a.map(|h| h.join()), b)
    });
    if let Some(r) = a {
        let other = match r {
            Ok(planned) => planned?,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        total.min_views = diff(&other, &mut per_cell, false);
    }
    if let Some(r) = b {
        total.seams = diff(&r?, &mut per_cell, true);
    }
    plan.stats.added_by_rules = Some(total);
    for (c, a) in plan.cells.iter_mut().zip(per_cell) {
        c.added_photos = Some(a);
    }
    Ok(())
}
