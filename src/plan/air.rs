//! Air points by the paper's eq. (7): O = C + d·n, with n the unit surface
//! normal at the footprint centre C. The camera at O, looking along −n, sees C
//! at exactly the distance d: the constant-resolution constraint.

use super::footprints::Centre;

/// The air point of a footprint centre at distance `d` along its normal.
pub fn lift(c: &Centre, d: f64) -> [f64; 3] {
    [
        c.point[0] + d * c.normal[0],
        c.point[1] + d * c.normal[1],
        c.point[2] + d * c.normal[2],
    ]
}
