//! The pinhole model of one photo: which terrain points fall inside its image.
//! The planner (front overlap, the zone passes) and the analysis (coverage)
//! share it, so it lives here, below both.

use glam::{DVec2, DVec3};

use super::gimbal::camera_frame;
use super::{Camera, Waypoint};

/// Image coordinates of world point `p` seen from waypoint `w`, normalised to
/// [−1, 1] across (x, right) and along (y, up) the image, or None behind the camera.
pub fn project(camera: &Camera, w: &Waypoint, p: DVec3) -> Option<DVec2> {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    f.image(p - DVec3::from(w.air), camera.half_fov_tan())
        .map(|(_, q)| q)
}

/// Whether `p` is inside the image of the photo taken at `w` (no occlusion test).
pub fn sees(camera: &Camera, w: &Waypoint, p: DVec3) -> bool {
    project(camera, w, p).is_some_and(|q| q.x.abs() <= 1.0 && q.y.abs() <= 1.0)
}

/// The four corners of the image footprint on the tangent plane at the
/// footprint centre (front-right, front-left, back-left, back-right).
pub fn footprint_corners(camera: &Camera, w: &Waypoint, distance_m: f64) -> [DVec3; 4] {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    let [tx, ty] = camera.half_fov_tan();
    let (hw, hl) = (distance_m * tx, distance_m * ty);
    let c = DVec3::from(w.footprint);
    let at = |a: f64, b: f64| c + a * f.right + b * f.up;
    [at(hw, hl), at(-hw, hl), at(-hw, -hl), at(hw, -hl)]
}
