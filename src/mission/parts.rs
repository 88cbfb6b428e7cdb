//! Where the parts of a split mission begin, for the profile's part marks
//! (the viewer, `analyze --profile-png`, `render --ui`): the mission's
//! business, so it sits here, above the analysis that draws them.

use super::{items, MissionError};
use crate::plan::{Plan, Terrain};

/// The first photo of each part of the mission that `export --split` writes
/// (over the default item limit, and with `max_flight_s` so each part flies at
/// most that long; home under the first photo, AMSL, legs checked on the
/// terrain): where the profile marks the part boundaries.
pub fn export_parts(
    terrain: &Terrain,
    plan: &Plan,
    max_flight_s: Option<f64>,
) -> Result<Vec<usize>, MissionError> {
    let home = items::home_below_first(plan)?;
    let mut opt = items::MissionOptions::new(home);
    let height = |x: f64, y: f64| terrain.ground_at(x, y);
    opt.terrain = Some(&height);
    opt.terrain_step_m = terrain.clearance_step();
    opt.split = true;
    opt.max_flight_s = max_flight_s;
    let m = items::build(plan, &opt)?;
    Ok(m.parts.iter().map(|p| p.waypoints[0]).collect())
}
