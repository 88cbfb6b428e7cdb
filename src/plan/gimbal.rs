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
//!
//! A pitch-only gimbal ([`GimbalMode::PitchOnly`], most camera drones) has
//! φ = 0: the vehicle's heading turns the tilt into the pitch plane instead
//! (the heading is the azimuth of −n's horizontal projection), which rotates
//! the footprint against the line by [`footprint_rotation`].

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use super::PlanError;

/// Which axes the gimbal can command (docs/conventions.md says which
/// gimbals fit which mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GimbalMode {
    /// Pitch and roll (a 3-axis gimbal under MAVLink control): the vehicle
    /// faces its course and the gimbal takes up the whole tilt.
    #[default]
    PitchRoll,
    /// Pitch only (roll is held level by the gimbal): each photo's heading
    /// turns the tilt into the pitch plane, roll is 0.
    PitchOnly,
}

impl GimbalMode {
    /// The name used on the command line and in the plan JSON.
    pub fn name(self) -> &'static str {
        match self {
            GimbalMode::PitchRoll => "pitch-roll",
            GimbalMode::PitchOnly => "pitch-only",
        }
    }
}

/// Below this tilt of the normal from the vertical, a pitch-only photo keeps
/// the course and looks straight down: the heading of so small a tilt is
/// noise of the surface fit, and following it would yaw the vehicle about at
/// random on flat ground. The optical axis is then off −n by at most this.
pub const FLAT_TILT_DEG: f64 = 0.5;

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
    /// Whether roll can be commanded at all (old plan files: pitch-roll).
    #[serde(default)]
    pub mode: GimbalMode,
}

impl Default for GimbalRange {
    fn default() -> Self {
        GimbalRange {
            pitch_min_deg: -90.0,
            pitch_max_deg: 30.0,
            roll_max_deg: 45.0,
            mode: GimbalMode::PitchRoll,
        }
    }
}

impl GimbalRange {
    /// Whether the pitch is within range (a hair of slack for rounding at nadir).
    pub fn pitch_ok(&self, g: &Gimbal) -> bool {
        g.pitch_deg >= self.pitch_min_deg - 1e-9 && g.pitch_deg <= self.pitch_max_deg + 1e-9
    }

    pub fn roll_ok(&self, g: &Gimbal) -> bool {
        let max = match self.mode {
            GimbalMode::PitchRoll => self.roll_max_deg,
            GimbalMode::PitchOnly => 0.0,
        };
        g.roll_deg.abs() <= max + 1e-9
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
/// Pitch-roll: the vehicle faces its course, as the paper has it, unless the
/// gimbal would then have to pitch past its range (the slope's normal tilts
/// backwards): then it faces backwards. `prefer_reversed` keeps the previous
/// photo's choice when both work, so the vehicle does not yaw back and forth
/// on a ridge.
///
/// Pitch-only: see [`aim_pitch_only`]; `reversed` then means the vehicle faces
/// away from where the camera looks (a gimbal that tilts past nadir).
pub fn aim(
    normal: DVec3,
    course_deg: f64,
    prefer_reversed: bool,
    range: &GimbalRange,
) -> Result<Aim, PlanError> {
    let a = camera_axis(normal)?;
    if range.mode == GimbalMode::PitchOnly {
        return Ok(aim_pitch_only(a, course_deg, prefer_reversed, range));
    }
    let axes = body_axes(course_deg);
    // Facing backwards turns the forward and right axes around.
    let back_axes = DMat3::from_cols(-axes.x_axis, -axes.y_axis, axes.z_axis);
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

/// The heading that puts the unit downward axis `a` in the pitch plane: the
/// azimuth of its horizontal projection (the camera looks ahead, pitch
/// −90° + tilt) or the reverse (it looks back past nadir, pitch −90° − tilt),
/// whichever is in range, the previous photo's choice first. Below
/// [`FLAT_TILT_DEG`] the vehicle keeps its course (or its reverse, as before)
/// and looks straight down.
fn aim_pitch_only(a: DVec3, course_deg: f64, prefer_reversed: bool, range: &GimbalRange) -> Aim {
    let tilt = a.x.hypot(a.y).atan2(-a.z).to_degrees();
    let level = |heading_deg: f64, g: Gimbal| {
        // The pitch plane holds `a` up to rounding: roll is exactly 0 and the
        // axis is rebuilt from the angles that will be commanded.
        let axis = camera_frame(heading_deg, g.pitch_deg, 0.0).axis;
        Gimbal {
            pitch_deg: g.pitch_deg,
            roll_deg: 0.0,
            optical_axis: axis,
        }
    };
    if tilt < FLAT_TILT_DEG {
        let h = if prefer_reversed {
            (course_deg + 180.0).rem_euclid(360.0)
        } else {
            course_deg
        };
        let g = Gimbal {
            pitch_deg: -90.0,
            roll_deg: 0.0,
            optical_axis: camera_frame(h, -90.0, 0.0).axis,
        };
        return Aim {
            heading_deg: h,
            gimbal: g,
            reversed: prefer_reversed,
        };
    }
    let towards = a.x.atan2(a.y).to_degrees().rem_euclid(360.0);
    let away = (towards + 180.0).rem_euclid(360.0);
    let (first, second) = if prefer_reversed {
        ((away, true), (towards, false))
    } else {
        ((towards, false), (away, true))
    };
    let g1 = level(first.0, solve_in(a, &body_axes(first.0)));
    let pick = if range.pitch_ok(&g1) {
        (first, g1)
    } else {
        let g2 = level(second.0, solve_in(a, &body_axes(second.0)));
        if range.pitch_ok(&g2) {
            (second, g2)
        } else {
            (first, g1)
        }
    };
    Aim {
        heading_deg: pick.0 .0,
        gimbal: pick.1,
        reversed: pick.0 .1,
    }
}

/// How far the footprint is turned against the line, degrees in (−90°, 90°]:
/// the plan-view angle from the course to the image's up direction (the
/// footprint length l), clockwise, modulo 180° (a rectangle turned half way
/// round is itself). 0 for a pitch-roll gimbal on flat ground; in pitch-only
/// mode the azimuth up the slope minus the course. The band a row of such
/// footprints covers is [`covered_band`].
pub fn footprint_rotation(
    normal: DVec3,
    course_deg: f64,
    range: &GimbalRange,
) -> Result<f64, PlanError> {
    let aim = aim(normal, course_deg, false, range)?;
    let g = aim.gimbal;
    let f = camera_frame(aim.heading_deg, g.pitch_deg, g.roll_deg);
    // At nadir the image's up is the heading; tilted, its plan projection is
    // still the direction of the footprint's length.
    let up_az = f.up.x.atan2(f.up.y).to_degrees();
    Ok(half_turn(up_az - course_deg))
}

/// An angle folded into (−90°, 90°].
fn half_turn(deg: f64) -> f64 {
    let d = deg.rem_euclid(180.0);
    if d > 90.0 {
        d - 180.0
    } else {
        d
    }
}

/// The width across the line of the band that a row of `width` × `length`
/// footprints turned by `rotation_deg`, centred every `step` metres along the
/// line, covers without a gap: the widest band in which every chord of the
/// turned footprint along the line is at least `step` long (the chords of
/// neighbouring photos then meet). At 0° it is
/// `width`; at 90°, `length`; 0 where even the centre chord is shorter than
/// `step`. Spacing lines by `(1 − v)` times the smallest band of a cell's
/// photos keeps the side overlap v of the bands on turned footprints.
pub fn covered_band(width: f64, length: f64, rotation_deg: f64, step: f64) -> f64 {
    let (s, c) = rotation_deg.to_radians().sin_cos();
    let (s, c) = (s.abs(), c.abs());
    // The chord at cross offset y is the overlap of two slabs, x·c + y·s
    // within ±l/2 and y·c − x·s within ±w/2: concave and even in y, so it
    // shrinks with |y| and the band's edge is found by bisection.
    let chord = |y: f64| {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut slab = |k: f64, centre: f64, half: f64| {
            if k > 1e-12 {
                lo = lo.max((centre - half) / k);
                hi = hi.min((centre + half) / k);
            } else if centre.abs() > half {
                hi = f64::NEG_INFINITY;
            }
        };
        slab(c, -y * s, 0.5 * length);
        slab(s, y * c, 0.5 * width);
        (hi - lo).max(0.0)
    };
    if chord(0.0) < step {
        return 0.0;
    }
    let (mut inside, mut outside) = (0.0, 0.5 * (width * c + length * s) + 1e-9);
    for _ in 0..64 {
        let mid = 0.5 * (inside + outside);
        if chord(mid) >= step {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    2.0 * inside
}

/// The angle between two directions in degrees: how far an optical axis is
/// off where it should look. atan2 of |a × b| and a · b rather than
/// `DVec3::angle_between`'s acos, which loses half the digits near 0.
pub fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// Gimbal angles and the optical axis they produce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gimbal {
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// The optical axis rebuilt from (heading, pitch, roll), world ENU.
    pub optical_axis: DVec3,
}

/// The camera's frame in world ENU coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    /// Where the camera looks.
    pub axis: DVec3,
    /// The image's +x (right) direction.
    pub right: DVec3,
    /// The image's up direction (towards the top row).
    pub up: DVec3,
}

impl CameraFrame {
    /// The pinhole: the depth along the axis of the ray `r` from the camera
    /// centre, and its image coordinates (x right, y up) normalised by the
    /// half-field tangents `tan`, ±1 at the image's edges; None behind the
    /// camera. The analysis, the pinhole model and the end check share it.
    #[inline]
    pub fn image(&self, r: DVec3, tan: [f64; 2]) -> Option<(f64, DVec2)> {
        let depth = r.dot(self.axis);
        if depth <= 0.0 {
            return None;
        }
        let q = DVec2::new(
            r.dot(self.right) / depth / tan[0],
            r.dot(self.up) / depth / tan[1],
        );
        Some((depth, q))
    }
}

/// The body frame of a vehicle at heading ψ: its columns are the forward,
/// right and down unit vectors in world ENU, so `axes * v` takes a body
/// vector to the world and `axes.transpose_mul_vec3(w)` back.
pub fn body_axes(heading_deg: f64) -> DMat3 {
    let (s, c) = heading_deg.to_radians().sin_cos();
    DMat3::from_cols(
        DVec3::new(s, c, 0.0),
        DVec3::new(c, -s, 0.0),
        DVec3::new(0.0, 0.0, -1.0),
    )
}

/// The camera frame for (heading, pitch, roll) in degrees.
pub fn camera_frame(heading_deg: f64, pitch_deg: f64, roll_deg: f64) -> CameraFrame {
    let pitch = pitch_deg.to_radians().sin_cos();
    let roll = roll_deg.to_radians().sin_cos();
    frame_in(&body_axes(heading_deg), pitch, roll)
}

/// The camera frame in the body `axes`, from (sin, cos) of pitch and of roll.
fn frame_in(axes: &DMat3, (st, ct): (f64, f64), (sf, cf): (f64, f64)) -> CameraFrame {
    // R = Rx(φ)·Ry(θ) in forward–right–down; columns are the camera's x
    // (optical axis), y (image right) and z (image down). Built from the
    // sines and cosines rather than as a DQuat so that `solve_in` can reuse
    // the components' ratios without trigonometry.
    let axis = DVec3::new(ct, sf * st, -cf * st);
    let right = DVec3::new(0.0, cf, sf);
    let down = DVec3::new(st, -sf * ct, cf * ct);
    CameraFrame {
        axis: *axes * axis,
        right: *axes * right,
        up: *axes * -down,
    }
}

/// Pitch and roll that make the optical axis equal −normal at heading ψ.
pub fn solve(normal: DVec3, heading_deg: f64) -> Result<Gimbal, PlanError> {
    Ok(solve_in(camera_axis(normal)?, &body_axes(heading_deg)))
}

/// −normal as a unit vector, which must point down.
fn camera_axis(normal: DVec3) -> Result<DVec3, PlanError> {
    let a = -normal / normal.length();
    if !a.is_finite() || a.z >= 0.0 {
        return Err(PlanError::Geometry(format!(
            "surface normal {:?} does not point up; the terrain model is degenerate here",
            normal.to_array()
        )));
    }
    Ok(a)
}

/// Pitch and roll that make the optical axis the downward unit `a`, in the
/// vehicle's body `axes`.
fn solve_in(a: DVec3, axes: &DMat3) -> Gimbal {
    // `a` in the body frame: forward, right and down components.
    let DVec3 {
        x: af,
        y: ar,
        z: ad,
    } = axes.transpose_mul_vec3(a);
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

    #[test]
    fn backward_tilt_turns_the_vehicle_around() {
        // The normal tilts towards the north (the ground falls away to the
        // north); flying north, −n points back, so the camera must look back.
        let n = DVec3::new(0.0, 0.4, 1.0).normalize();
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
        let a = aim(DVec3::new(0.0, -0.4, 1.0).normalize(), 0.0, false, &r).unwrap();
        assert!(!a.reversed && a.heading_deg == 0.0);
        // Flat ground keeps whichever way the vehicle already faces.
        assert!(aim(DVec3::Z, 0.0, true, &r).unwrap().reversed);
    }

    #[test]
    fn flat_ground_is_straight_down() {
        let g = solve(DVec3::Z, 37.0).unwrap();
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
        let c = f.right.cross(f.up);
        assert!((c.dot(f.axis) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn positive_roll_swings_a_nadir_camera_left() {
        let f = camera_frame(0.0, -90.0, 10.0); // heading north: left is west (−x)
        assert!(f.axis[0] < 0.0, "{:?}", f.axis);
    }

    #[test]
    fn axis_equals_minus_normal_for_tilted_normals() {
        for &(nx, ny) in &[(0.3, 0.1), (-0.5, 0.4), (0.0, -0.7), (0.6, 0.6)] {
            let n = DVec3::new(nx, ny, 1.0).normalize();
            for h in [0.0, 45.0, 135.0, 200.0, 359.0] {
                let g = solve(n, h).unwrap();
                let ang = angle_deg(g.optical_axis, -n);
                assert!(ang < 1e-9, "n={n:?} h={h} ang={ang}");
                // The angles alone, through the trigonometric path, give it too.
                let f = camera_frame(h, g.pitch_deg, g.roll_deg);
                let ang = angle_deg(f.axis, -n);
                assert!(ang < 1e-9, "n={n:?} h={h} from the angles: {ang}");
            }
        }
    }

    fn pitch_only() -> GimbalRange {
        GimbalRange {
            mode: GimbalMode::PitchOnly,
            ..GimbalRange::default()
        }
    }

    #[test]
    fn pitch_only_keeps_roll_zero_and_the_axis_on_minus_n() {
        let r = pitch_only();
        let mut n_tilted = 0;
        for &(nx, ny) in &[
            (0.3, 0.1),
            (-0.5, 0.4),
            (0.0, -0.7),
            (0.6, 0.6),
            (-0.02, 0.01),
        ] {
            let n = DVec3::new(nx, ny, 1.0).normalize();
            let tilt = angle_deg(n, DVec3::Z);
            for course in [0.0, 45.0, 135.0, 200.0, 359.0] {
                for prev in [false, true] {
                    let a = aim(n, course, prev, &r).unwrap();
                    assert_eq!(a.gimbal.roll_deg, 0.0);
                    assert!(r.pitch_ok(&a.gimbal) && r.roll_ok(&a.gimbal), "{a:?}");
                    // The axis rebuilt from what is commanded.
                    let f = camera_frame(a.heading_deg, a.gimbal.pitch_deg, 0.0);
                    let err = angle_deg(f.axis, -n);
                    assert!(err < 0.01, "n={n:?} course={course} err={err}°");
                    // The default range cannot look back past nadir: the
                    // camera looks ahead, pitch = −90° + tilt.
                    assert!(!a.reversed && (a.gimbal.pitch_deg - (tilt - 90.0)).abs() < 1e-9);
                    // The heading is the azimuth of −n, whatever the course.
                    let az = (-n[0]).atan2(-n[1]).to_degrees().rem_euclid(360.0);
                    assert!(
                        (a.heading_deg - az).abs() < 1e-9,
                        "{} vs {az}",
                        a.heading_deg
                    );
                    n_tilted += 1;
                }
            }
        }
        assert_eq!(n_tilted, 50);
    }

    #[test]
    fn pitch_only_flat_ground_keeps_the_course() {
        let r = pitch_only();
        // 0.3° of tilt: below the threshold, the course and nadir.
        let t = 0.3f64.to_radians();
        let n = DVec3::new(t.sin() * 0.6, t.sin() * 0.8, t.cos());
        let a = aim(n, 123.0, false, &r).unwrap();
        assert_eq!(
            (a.heading_deg, a.gimbal.pitch_deg, a.gimbal.roll_deg),
            (123.0, -90.0, 0.0)
        );
        let err = angle_deg(a.gimbal.optical_axis, -n);
        assert!(err <= FLAT_TILT_DEG && err > 0.29, "{err}");
        // Facing backwards before, it keeps facing backwards.
        let a = aim(n, 123.0, true, &r).unwrap();
        assert!(a.reversed && (a.heading_deg - 303.0).abs() < 1e-12);
        assert!(footprint_rotation(n, 123.0, &r).unwrap().abs() < 1e-9);
    }

    #[test]
    fn pitch_only_looks_back_past_nadir_only_where_the_gimbal_can() {
        // A gimbal that tilts to −120°: the previous choice (looking back)
        // is kept while it is in range, so the vehicle does not yaw 180°.
        let r = GimbalRange {
            pitch_min_deg: -120.0,
            ..pitch_only()
        };
        let n = DVec3::new(0.0, 0.3, 1.0).normalize(); // −n looks south
        let a = aim(n, 90.0, true, &r).unwrap();
        assert!(a.reversed && a.heading_deg.abs() < 1e-9, "{a:?}");
        assert!(a.gimbal.pitch_deg < -90.0);
        let err = angle_deg(a.gimbal.optical_axis, -n);
        assert!(err < 0.01, "{err}");
        // Too steep for −120°: it turns to face where the camera looks.
        let steep = DVec3::new(0.0, 1.0, 1.0).normalize();
        let a = aim(steep, 90.0, true, &r).unwrap();
        assert!(!a.reversed && (a.heading_deg - 180.0).abs() < 1e-9, "{a:?}");
        // The default gimbal stops at −90°: looking back is never chosen.
        assert!(!aim(n, 90.0, true, &pitch_only()).unwrap().reversed);
    }

    #[test]
    fn footprint_rotation_follows_the_heading() {
        // A slope rising to the east, flown north: pitch-only faces east.
        let n = DVec3::new(-0.3, 0.0, 1.0).normalize();
        let r = footprint_rotation(n, 0.0, &pitch_only()).unwrap();
        assert!((r - 90.0).abs() < 1e-9, "{r}");
        // Flown at 60°, the footprint turns by 30°.
        let r = footprint_rotation(n, 60.0, &pitch_only()).unwrap();
        assert!((r - 30.0).abs() < 1e-9, "{r}");
        // Pitch-roll keeps it along the course, up to the roll's skew.
        let r = footprint_rotation(n, 0.0, &GimbalRange::default()).unwrap();
        assert!(r.abs() < 1e-9, "{r}");
    }

    /// The longest chord along x of the w × l rectangle turned by `deg`, at
    /// cross offset y, by sampling.
    fn chord(w: f64, l: f64, deg: f64, y: f64) -> f64 {
        let (s, c) = f64::to_radians(deg).sin_cos();
        let n = 40_000;
        let span = w + l;
        let inside = (0..=n)
            .filter(|&i| {
                let x = -span + 2.0 * span * i as f64 / n as f64;
                (x * c + y * s).abs() <= 0.5 * l && (-x * s + y * c).abs() <= 0.5 * w
            })
            .count();
        inside as f64 * 2.0 * span / n as f64
    }

    #[test]
    fn covered_band_is_where_every_chord_is_a_step_long() {
        let (w, l, step) = (22.5, 15.0, 9.66);
        assert!((covered_band(w, l, 0.0, step) - w).abs() < 1e-9);
        assert!((covered_band(w, l, 90.0, step) - l).abs() < 1e-9);
        assert_eq!(covered_band(w, l, 0.0, 15.5), 0.0);
        for deg in [-70.0, -45.0, 10.0, 30.0, 45.0, 60.0, 80.0] {
            let b = covered_band(w, l, deg, step);
            assert!(b > 0.3 * w && b < w + l, "{deg}: {b}");
            // Inside the band the chord is at least a step; just outside,
            // at least at one edge, it is shorter.
            for f in [0.0, 0.5, 0.99] {
                for sign in [-1.0, 1.0] {
                    let ch = chord(w, l, deg, sign * f * 0.5 * b);
                    assert!(ch >= step - 0.01, "{deg}° at {f}: chord {ch}");
                }
            }
            let out = chord(w, l, deg, 0.5 * b + 0.2).min(chord(w, l, deg, -0.5 * b - 0.2));
            assert!(out < step, "{deg}°: chord {out} beyond the band");
        }
    }
}
