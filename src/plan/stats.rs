//! Summary figures of a plan.

use super::path::Leg;
use super::{PlanParams, Stats, Waypoint};

/// Lines, waypoints, photos, the 3D path length through the air points
/// (transits included), turns between legs, and the estimated flight time:
/// path length at cruise speed plus the hover at every photo.
pub fn compute(waypoints: &[Waypoint], legs: &[Leg], params: &PlanParams, area_m2: f64) -> Stats {
    let path_length_m: f64 = waypoints
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].air, w[1].air);
            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
        })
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
        flight_time_s: path_length_m / params.flight.speed_m_s
            + params.flight.hover_s * waypoints.len() as f64,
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
    }
}
