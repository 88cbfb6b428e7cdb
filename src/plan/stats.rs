//! Summary figures of a plan.

use glam::DVec3;

use super::path::Leg;
use super::{Flight, Plan, PlanError, PlanParams, Stats, Waypoint};

/// Path length at cruise speed plus the hover at every photo.
fn flight_time_s(path_length_m: f64, photos: usize, flight: &Flight) -> f64 {
    path_length_m / flight.speed_m_s + flight.hover_s * photos as f64
}

/// Gives `plan` new flight parameters: they change the schedule, not the
/// geometry, so nothing is re-planned (the viewer's speed and hover sliders).
pub fn reschedule(plan: &mut Plan, flight: Flight) -> Result<(), PlanError> {
    let mut p = plan.params();
    p.flight = flight;
    p.validate()?;
    plan.params.speed_m_s = flight.speed_m_s;
    plan.params.hover_s = flight.hover_s;
    plan.stats.flight_time_s = flight_time_s(plan.stats.path_length_m, plan.stats.photos, &flight);
    Ok(())
}

/// Lines, waypoints, photos, the 3D path length through the air points
/// (transits included), turns between legs, and the estimated flight time:
/// path length at cruise speed plus the hover at every photo.
pub fn compute(waypoints: &[Waypoint], legs: &[Leg], params: &PlanParams, area_m2: f64) -> Stats {
    let path_length_m: f64 = waypoints
        .windows(2)
        .map(|w| DVec3::from(w[1].air).distance(w[0].air.into()))
        .sum();
    let agl = waypoints.iter().map(|w| w.agl_m).filter(|a| a.is_finite());
    let (min_agl_m, max_agl_m) = agl.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
        (lo.min(a), hi.max(a))
    });
    Stats {
        lines: legs.len(),
        waypoints: waypoints.len(),
        photos: waypoints.len(),
        path_length_m,
        turns: legs.len().saturating_sub(1),
        flight_time_s: flight_time_s(path_length_m, waypoints.len(), &params.flight),
        min_agl_m: if min_agl_m.is_finite() {
            min_agl_m
        } else {
            0.0
        },
        max_agl_m: if max_agl_m.is_finite() {
            max_agl_m
        } else {
            0.0
        },
        area_m2,
        added_by_rules: None,
    }
}
