//! Gimbal pitch and roll that point the camera along −n (the paper's eq. 8–9).
//!
//! Convention (docs/conventions.md), matching ArduPilot's DO_MOUNT_CONTROL in
//! degrees: the body frame is forward–right–down at the vehicle heading ψ
//! (clockwise from grid north). The gimbal turns the camera by roll φ about the
//! forward axis, then pitch θ about the rolled right axis (the order of a
//! yaw–roll–pitch 3-axis gimbal, outer to inner), so
//!
//! ```text
//! axis_body = (cos θ, sin φ · sin θ, −cos φ · sin θ)      (forward, right, down)
//! ```
//!
//! θ = 0 looks forward, θ = −90° straight down. φ > 0 is right side down; for
//! a downward camera it swings the optical axis to the LEFT of the heading.
//!
//! The paper's eq. (8)–(9) give α = atan(n_z/n_x) and β = atan(n_z/n_y), the
//! elevation angles of the normal's projections on two vertical planes of the
//! line frame. Ours are the same tilts expressed as gimbal joint angles about
//! the vehicle's own axes, so that the rebuilt optical axis equals −n exactly
//! (for small tilts θ ≈ −α and φ ≈ −(90° − β) up to sign conventions).

use serde::{Deserialize, Serialize};

use super::PlanError;
use crate::surface::normalize;

/// The angles a gimbal can reach, degrees.
///
/// The default is a generic MAVLink-controlled 3-axis gimbal: pitch from −90°
/// (straight down) to +30°, roll ±45°. Many survey gimbals cannot tilt back
/// past nadir (DJI's Phantom 4 Pro and Mavic 3E stop at −90°; roll is not
/// controllable on them at all), so a photo that needs the camera to look
/// backwards is taken with the vehicle facing backwards instead.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GimbalRange {
    pub pitch_min_deg: f64,
    pub pitch_max_deg: f64,
    pub roll_max_deg: f64,
}

impl Default for GimbalRange {
    fn default() -> Self {
        GimbalRange {
            pitch_min_deg: -90.0,
            pitch_max_deg: 30.0,
            roll_max_deg: 45.0,
        }
    }
}

impl GimbalRange {
    /// Whether the pitch is within range (a hair of slack for rounding at nadir).
    pub fn pitch_ok(&self, g: &Gimbal) -> bool {
        g.pitch_deg >= self.pitch_min_deg - 1e-9 && g.pitch_deg <= self.pitch_max_deg + 1e-9
    }

    pub fn roll_ok(&self, g: &Gimbal) -> bool {
        g.roll_deg.abs() <= self.roll_max_deg + 1e-9
    }
}

/// The vehicle heading for one photo and the gimbal angles at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aim {
    pub heading_deg: f64,
    pub gimbal: Gimbal,
    /// The vehicle faces against its direction of travel.
    pub reversed: bool,
}

/// Aims the camera along −n for a photo on a line flown at `course_deg`.
///
/// The vehicle faces its course, as the paper has it, unless the gimbal would
/// then have to pitch past its range (the slope's normal tilts backwards): then
/// it faces backwards. `prefer_reversed` keeps the previous photo's choice when
/// both work, so the vehicle does not yaw back and forth on a ridge.
pub fn aim(
    normal: [f64; 3],
    course_deg: f64,
    prefer_reversed: bool,
    range: &GimbalRange,
) -> Result<Aim, PlanError> {
    let a = camera_axis(normal)?;
    let axes = body_axes(course_deg);
    // Facing backwards turns the forward and right axes around.
    let neg = |v: [f64; 3]| [-v[0], -v[1], -v[2]];
    let back_axes = [neg(axes[0]), neg(axes[1]), axes[2]];
    let ahead = (course_deg, false, &axes);
    let back = ((course_deg + 180.0).rem_euclid(360.0), true, &back_axes);
    let (first, second) = if prefer_reversed {
        (back, ahead)
    } else {
        (ahead, back)
    };
    let g1 = solve_in(a, first.2);
    if range.pitch_ok(&g1) {
        return Ok(Aim {
            heading_deg: first.0,
            gimbal: g1,
            reversed: first.1,
        });
    }
    let g2 = solve_in(a, second.2);
    let (h, g, r) = if range.pitch_ok(&g2) {
        (second.0, g2, second.1)
    } else {
        (first.0, g1, first.1)
    };
    Ok(Aim {
        heading_deg: h,
        gimbal: g,
        reversed: r,
    })
}

/// Gimbal angles and the optical axis they produce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gimbal {
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// The optical axis rebuilt from (heading, pitch, roll), world ENU.
    pub optical_axis: [f64; 3],
}

/// The camera's frame in world ENU coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    /// Where the camera looks.
    pub axis: [f64; 3],
    /// The image's +x (right) direction.
    pub right: [f64; 3],
    /// The image's up direction (towards the top row).
    pub up: [f64; 3],
}

/// Forward, right and down unit vectors (world ENU) of a vehicle at heading ψ.
pub fn body_axes(heading_deg: f64) -> [[f64; 3]; 3] {
    let (s, c) = heading_deg.to_radians().sin_cos();
    [[s, c, 0.0], [c, -s, 0.0], [0.0, 0.0, -1.0]]
}

fn body_to_world(axes: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = axes[0][k] * v[0] + axes[1][k] * v[1] + axes[2][k] * v[2];
    }
    out
}

/// The camera frame for (heading, pitch, roll) in degrees.
pub fn camera_frame(heading_deg: f64, pitch_deg: f64, roll_deg: f64) -> CameraFrame {
    let pitch = pitch_deg.to_radians().sin_cos();
    let roll = roll_deg.to_radians().sin_cos();
    frame_in(&body_axes(heading_deg), pitch, roll)
}

/// The camera frame in the body `axes`, from (sin, cos) of pitch and of roll.
fn frame_in(axes: &[[f64; 3]; 3], (st, ct): (f64, f64), (sf, cf): (f64, f64)) -> CameraFrame {
    // R = Rx(φ)·Ry(θ) in forward–right–down; columns are the camera's x
    // (optical axis), y (image right) and z (image down).
    let axis = [ct, sf * st, -cf * st];
    let right = [0.0, cf, sf];
    let down = [st, -sf * ct, cf * ct];
    CameraFrame {
        axis: body_to_world(axes, axis),
        right: body_to_world(axes, right),
        up: body_to_world(axes, [-down[0], -down[1], -down[2]]),
    }
}

/// Pitch and roll that make the optical axis equal −normal at heading ψ.
pub fn solve(normal: [f64; 3], heading_deg: f64) -> Result<Gimbal, PlanError> {
    Ok(solve_in(camera_axis(normal)?, &body_axes(heading_deg)))
}

/// −normal as a unit vector, which must point down.
fn camera_axis(normal: [f64; 3]) -> Result<[f64; 3], PlanError> {
    let a = normalize([-normal[0], -normal[1], -normal[2]]);
    if !a.iter().all(|c| c.is_finite()) || a[2] >= 0.0 {
        return Err(PlanError::Geometry(format!(
            "surface normal {normal:?} does not point up; the terrain model is degenerate here"
        )));
    }
    Ok(a)
}

/// Pitch and roll that make the optical axis the downward unit `a`, in the
/// vehicle's body `axes`.
fn solve_in(a: [f64; 3], axes: &[[f64; 3]; 3]) -> Gimbal {
    let comp = |k: usize| axes[k][0] * a[0] + axes[k][1] * a[1] + axes[k][2] * a[2];
    let (af, ar, ad) = (comp(0), comp(1), comp(2));
    let rho = ar.hypot(ad);
    let pitch = (-rho).atan2(af).to_degrees();
    let roll = (-ar).atan2(ad).to_degrees();
    // The sines and cosines of those two angles are the components' ratios
    // (ad > 0, so rho > 0): the frame needs no trigonometry again.
    let r = af.hypot(rho);
    let frame = frame_in(axes, (-rho / r, af / r), (-ar / rho, ad / rho));
    Gimbal {
        pitch_deg: pitch,
        roll_deg: roll,
        optical_axis: frame.axis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::{angle_deg, cross, dot};

    #[test]
    fn backward_tilt_turns_the_vehicle_around() {
        // The normal tilts towards the north (the ground falls away to the
        // north); flying north, −n points back, so the camera must look back.
        let n = normalize([0.0, 0.4, 1.0]);
        let r = GimbalRange::default();
        assert!(solve(n, 0.0).unwrap().pitch_deg < -90.0);
        let a = aim(n, 0.0, false, &r).unwrap();
        assert!(a.reversed && (a.heading_deg - 180.0).abs() < 1e-12);
        assert!(r.pitch_ok(&a.gimbal));
        // The turned-around body axes are those of the reversed heading.
        let g = solve(n, 180.0).unwrap();
        assert!((a.gimbal.pitch_deg - g.pitch_deg).abs() < 1e-12);
        assert!((a.gimbal.roll_deg - g.roll_deg).abs() < 1e-12);
        // The other way the camera looks forward and the vehicle keeps its course.
        let a = aim(normalize([0.0, -0.4, 1.0]), 0.0, false, &r).unwrap();
        assert!(!a.reversed && a.heading_deg == 0.0);
        // Flat ground keeps whichever way the vehicle already faces.
        assert!(aim([0.0, 0.0, 1.0], 0.0, true, &r).unwrap().reversed);
    }

    #[test]
    fn flat_ground_is_straight_down() {
        let g = solve([0.0, 0.0, 1.0], 37.0).unwrap();
        assert!((g.pitch_deg + 90.0).abs() < 1e-9);
        assert!(g.roll_deg.abs() < 1e-9);
        assert!((g.optical_axis[2] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn nadir_image_top_points_forward_and_right_is_right() {
        let f = camera_frame(90.0, -90.0, 0.0); // heading east
        assert!((f.up[0] - 1.0).abs() < 1e-12, "{:?}", f.up);
        assert!((f.right[1] + 1.0).abs() < 1e-12, "{:?}", f.right); // right of east = south
                                                                    // right-handed image frame: right × up = −axis (camera looks along −z_img).
        let c = cross(f.right, f.up);
        assert!((dot(c, f.axis) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn positive_roll_swings_a_nadir_camera_left() {
        let f = camera_frame(0.0, -90.0, 10.0); // heading north: left is west (−x)
        assert!(f.axis[0] < 0.0, "{:?}", f.axis);
    }

    #[test]
    fn axis_equals_minus_normal_for_tilted_normals() {
        for &(nx, ny) in &[(0.3, 0.1), (-0.5, 0.4), (0.0, -0.7), (0.6, 0.6)] {
            let n = normalize([nx, ny, 1.0]);
            for h in [0.0, 45.0, 135.0, 200.0, 359.0] {
                let g = solve(n, h).unwrap();
                let ang = angle_deg(g.optical_axis, [-n[0], -n[1], -n[2]]);
                assert!(ang < 1e-9, "n={n:?} h={h} ang={ang}");
                // The angles alone, through the trigonometric path, give it too.
                let f = camera_frame(h, g.pitch_deg, g.roll_deg);
                let ang = angle_deg(f.axis, [-n[0], -n[1], -n[2]]);
                assert!(ang < 1e-9, "n={n:?} h={h} from the angles: {ang}");
            }
        }
    }
}
