//! The view camera: presets that frame the survey area, or an explicit eye,
//! target and field of view; and the matrices, named `a_from_b` (glam's
//! column-major `Mat4`, as WGSL reads them). Right-handed, z up, depth 0
//! (near) to 1 (far), as wgpu's clip space.

use glam::{Mat4, Vec3, Vec4};

use crate::plan::camera::Camera;
use crate::plan::gimbal::camera_frame;
use crate::plan::Waypoint;
use crate::scene::{Bounds, Scene};

/// Named views that frame the whole survey area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewPreset {
    /// Oblique from the south-south-west, 35° above the horizon.
    #[default]
    Iso,
    /// Straight down, north up.
    Top,
    /// From the north (looking south), 30° above the horizon; and so on.
    North,
    East,
    South,
    West,
}

impl ViewPreset {
    pub const ALL: [ViewPreset; 6] = [
        ViewPreset::Iso,
        ViewPreset::Top,
        ViewPreset::North,
        ViewPreset::East,
        ViewPreset::South,
        ViewPreset::West,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ViewPreset::Iso => "iso",
            ViewPreset::Top => "top",
            ViewPreset::North => "north",
            ViewPreset::East => "east",
            ViewPreset::South => "south",
            ViewPreset::West => "west",
        }
    }

    /// Azimuth of the eye seen from the target (degrees clockwise from north)
    /// and its elevation above the horizon.
    fn angles(self) -> (f32, f32) {
        match self {
            ViewPreset::Iso => (200.0, 35.0),
            ViewPreset::Top => (180.0, 90.0),
            ViewPreset::North => (0.0, 30.0),
            ViewPreset::East => (90.0, 30.0),
            ViewPreset::South => (180.0, 30.0),
            ViewPreset::West => (270.0, 30.0),
        }
    }
}

/// A perspective camera in the scene's local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewCamera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    /// World up hint; north for a top view.
    pub up: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// The matrices of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matrices {
    pub view_from_world: Mat4,
    pub clip_from_view: Mat4,
    pub clip_from_world: Mat4,
    pub near: f32,
    pub far: f32,
}

/// The default vertical field of view of the presets.
pub const DEFAULT_FOV_Y_DEG: f32 = 35.0;

impl ViewCamera {
    /// The preset view of `scene` that frames its survey area (polygon, centres
    /// and air points) with a 20 % margin (room for the overlay) at `aspect` = width / height.
    pub fn preset(preset: ViewPreset, scene: &Scene, aspect: f32) -> ViewCamera {
        let b = if scene.area_bounds.is_empty() {
            scene.bounds
        } else {
            scene.area_bounds
        };
        Self::framing(preset, &b, aspect, DEFAULT_FOV_Y_DEG)
    }

    /// The view from `preset`'s direction that fits box `b`.
    pub fn framing(preset: ViewPreset, b: &Bounds, aspect: f32, fov_y_deg: f32) -> ViewCamera {
        let (az, el) = preset.angles();
        let (az, el) = (az.to_radians(), el.to_radians());
        let towards_eye = [az.sin() * el.cos(), az.cos() * el.cos(), el.sin()];
        let up = if preset == ViewPreset::Top {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let target = Vec3::from(b.centre());
        let towards_eye = Vec3::from(towards_eye);
        let f = -towards_eye;
        let r = f.cross(Vec3::from(up)).normalize_or_zero();
        let u = r.cross(f);
        let margin = 1.2;
        let tan_v = (0.5 * fov_y_deg.to_radians()).tan() / margin;
        let tan_h = tan_v * aspect.max(1e-3);
        let mut d: f32 = 1.0;
        for c in b.corners() {
            let q = Vec3::from(c) - target;
            let depth = q.dot(f);
            d = d
                .max(q.dot(r).abs() / tan_h - depth)
                .max(q.dot(u).abs() / tan_v - depth);
        }
        // Keep the eye outside the box for near-plane safety.
        for c in b.corners() {
            d = d.max((Vec3::from(c) - target).dot(-f) * 1.05);
        }
        ViewCamera {
            eye: (target + towards_eye * d).to_array(),
            target: target.to_array(),
            up,
            fov_y_deg,
        }
    }

    /// The view through photo `wp`'s camera: the eye at its air point, looking along the
    /// optical axis that (heading, pitch, roll) give ([`camera_frame`], as the analysis'
    /// pinhole uses), with the image's up as up and the camera's vertical field of view.
    /// Render it at the aspect [`photo_aspect`] gives for the plan's pinhole exactly.
    pub fn through_photo(scene: &Scene, wp: &Waypoint, camera: &Camera) -> ViewCamera {
        let f = camera_frame(wp.heading_deg, wp.gimbal_pitch_deg, wp.gimbal_roll_deg);
        let eye = scene.to_local(wp.air);
        let axis = f.axis.as_vec3();
        ViewCamera {
            eye,
            target: (Vec3::from(eye) + axis).to_array(),
            up: f.up.as_vec3().to_array(),
            fov_y_deg: (2.0 * camera.half_fov_tan()[1].atan()).to_degrees() as f32,
        }
    }

    /// The matrices, with near and far fitted around `bounds`.
    pub fn matrices(&self, aspect: f32, bounds: &Bounds) -> Matrices {
        let (eye, target) = (Vec3::from(self.eye), Vec3::from(self.target));
        let f = (target - eye).normalize_or_zero();
        // An up along the view direction has no right: fall back to north.
        let up = Vec3::from(self.up);
        let up = if f.cross(up).length_squared() < 1e-12 {
            Vec3::Y
        } else {
            up
        };
        let view_from_world = glam::camera::rh::view::look_at_mat4(eye, target, up);
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        for c in bounds.corners() {
            let z = (Vec3::from(c) - eye).dot(f);
            lo = lo.min(z);
            hi = hi.max(z);
        }
        let far = (hi * 1.05).max(1.0);
        // Depth32Float holds far/near = 1e4 with room to spare.
        let near = (lo * 0.9).max(far * 1e-4);
        // Right-handed view space into wgpu's clip space (depth 0..1, y up):
        // DirectX's convention.
        let clip_from_view = glam::camera::rh::proj::directx::perspective(
            self.fov_y_deg.to_radians(),
            aspect,
            near,
            far,
        );
        Matrices {
            view_from_world,
            clip_from_view,
            clip_from_world: clip_from_view * view_from_world,
            near,
            far,
        }
    }
}

impl Matrices {
    /// Pixel coordinates (x right, y down) of local point `p` in a `w × h`
    /// image, with its depth in [0, 1]; None behind the eye.
    pub fn project(&self, p: [f32; 3], w: u32, h: u32) -> Option<[f32; 3]> {
        let c = self.clip_from_world * Vec4::new(p[0], p[1], p[2], 1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let (x, y, z) = (c.x / c.w, c.y / c.w, c.z / c.w);
        Some([(x * 0.5 + 0.5) * w as f32, (0.5 - y * 0.5) * h as f32, z])
    }
}

/// The width / height of `camera`'s image: the sensor's (the image rows run along track).
pub fn photo_aspect(camera: &Camera) -> f32 {
    let [tx, ty] = camera.half_fov_tan();
    (tx / ty) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_centre_and_box_fits() {
        let b = Bounds {
            min: [-100.0, -50.0, 0.0],
            max: [100.0, 50.0, 30.0],
        };
        for p in ViewPreset::ALL {
            let cam = ViewCamera::framing(p, &b, 4.0 / 3.0, 35.0);
            let m = cam.matrices(4.0 / 3.0, &b);
            let c = m.project(cam.target, 320, 240).unwrap();
            assert!(
                (c[0] - 160.0).abs() < 0.01 && (c[1] - 120.0).abs() < 0.01,
                "{p:?} {c:?}"
            );
            for k in b.corners() {
                let q = m.project(k, 320, 240).unwrap();
                assert!(
                    q[0] >= 0.0 && q[0] <= 320.0 && q[1] >= 0.0 && q[1] <= 240.0,
                    "{p:?} {q:?}"
                );
                assert!(q[2] > 0.0 && q[2] < 1.0, "{p:?} depth {}", q[2]);
            }
        }
    }

    #[test]
    fn top_view_has_north_up() {
        let b = Bounds {
            min: [-10.0, -10.0, 0.0],
            max: [10.0, 10.0, 1.0],
        };
        let cam = ViewCamera::framing(ViewPreset::Top, &b, 1.0, 35.0);
        let m = cam.matrices(1.0, &b);
        let n = m.project([0.0, 5.0, 0.5], 100, 100).unwrap();
        let e = m.project([5.0, 0.0, 0.5], 100, 100).unwrap();
        assert!(n[1] < 50.0, "north is up: {n:?}");
        assert!(e[0] > 50.0, "east is right: {e:?}");
    }
}
