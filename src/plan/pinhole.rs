//! The pinhole model of one photo: which terrain points fall inside its image.
//! The planner (front overlap, the zone passes) and the analysis (coverage)
//! share it, so it lives here, below both.

use super::gimbal::camera_frame;
use super::{Camera, Waypoint};
use crate::surface::{dot, sub};

/// Image coordinates of world point `p` seen from waypoint `w`, normalised to
/// [−1, 1] across (x, right) and along (y, up) the image, or None behind the camera.
pub fn project(camera: &Camera, w: &Waypoint, p: [f64; 3]) -> Option<[f64; 2]> {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    let r = sub(p, w.air);
    let depth = dot(r, f.axis);
    if depth <= 0.0 {
        return None;
    }
    let [tx, ty] = camera.half_fov_tan();
    Some([dot(r, f.right) / depth / tx, dot(r, f.up) / depth / ty])
}

/// Whether `p` is inside the image of the photo taken at `w` (no occlusion test).
pub fn sees(camera: &Camera, w: &Waypoint, p: [f64; 3]) -> bool {
    project(camera, w, p).is_some_and(|[x, y]| x.abs() <= 1.0 && y.abs() <= 1.0)
}

/// The four corners of the image footprint on the tangent plane at the
/// footprint centre (front-right, front-left, back-left, back-right).
pub fn footprint_corners(camera: &Camera, w: &Waypoint, distance_m: f64) -> [[f64; 3]; 4] {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    let [tx, ty] = camera.half_fov_tan();
    let (hw, hl) = (distance_m * tx, distance_m * ty);
    let c = w.footprint;
    let at = |a: f64, b: f64| {
        [
            c[0] + a * f.right[0] + b * f.up[0],
            c[1] + a * f.right[1] + b * f.up[1],
            c[2] + a * f.right[2] + b * f.up[2],
        ]
    };
    [at(hw, hl), at(-hw, hl), at(-hw, -hl), at(hw, -hl)]
}
