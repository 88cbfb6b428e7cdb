//! Air points by the paper's eq. (7): O = C + d·n, with n the unit surface
//! normal at the footprint centre C. The camera at O, looking along −n, sees C
//! at exactly the distance d: the constant-resolution constraint.

use glam::DVec3;

use super::footprints::Centre;

/// The air point of a footprint centre at distance `d` along its normal.
pub fn lift(c: &Centre, d: f64) -> DVec3 {
    c.point + d * c.normal
}
