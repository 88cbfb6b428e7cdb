//! The viewer's orbit camera: a target, a distance and two angles, moved by
//! the mouse and keys; kept out of the window so tests can drive it.

use egui::Vec2;
use glam::Vec3;

use crate::render::camera::{ViewCamera, ViewPreset, DEFAULT_FOV_Y_DEG};
use crate::scene::Scene;

/// An orbit camera around a target point, local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    pub target: [f32; 3],
    pub distance: f32,
    /// Of the eye seen from the target, degrees clockwise from north.
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
}

impl Orbit {
    /// The orbit that reproduces `preset`'s framing of `scene`.
    pub fn preset(preset: ViewPreset, scene: &Scene, aspect: f32) -> Orbit {
        Orbit::from_camera(&ViewCamera::preset(preset, scene, aspect))
    }

    pub fn from_camera(c: &ViewCamera) -> Orbit {
        let v = Vec3::from(c.eye) - Vec3::from(c.target);
        let d = v.length().max(1e-3);
        Orbit {
            target: c.target,
            distance: d,
            azimuth_deg: v.x.atan2(v.y).to_degrees(),
            elevation_deg: (v.z / d).clamp(-1.0, 1.0).asin().to_degrees().min(89.5),
        }
    }

    pub fn camera(&self) -> ViewCamera {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.clamp(-10.0, 89.5).to_radians(),
        );
        let towards = Vec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin());
        ViewCamera {
            eye: (Vec3::from(self.target) + towards * self.distance).to_array(),
            target: self.target,
            up: [0.0, 0.0, 1.0],
            fov_y_deg: DEFAULT_FOV_Y_DEG,
        }
    }

    /// Camera forward, right and up axes.
    fn axes(&self) -> (Vec3, Vec3, Vec3) {
        let c = self.camera();
        let f = (Vec3::from(c.target) - Vec3::from(c.eye)).normalize_or_zero();
        let r = f.cross(Vec3::Z).normalize_or_zero();
        (f, r, r.cross(f))
    }

    /// Moves the target by a drag of `d` pixels in a view `h` pixels high.
    pub fn pan(&mut self, d: Vec2, h: f32) {
        let (_, r, u) = self.axes();
        let m = 2.0 * self.distance * (0.5 * DEFAULT_FOV_Y_DEG.to_radians()).tan() / h.max(1.0);
        self.target = (Vec3::from(self.target) + (-d.x * r + d.y * u) * m).to_array();
    }

    pub fn rotate(&mut self, d_az: f32, d_el: f32) {
        self.azimuth_deg = (self.azimuth_deg + d_az).rem_euclid(360.0);
        self.elevation_deg = (self.elevation_deg + d_el).clamp(-10.0, 89.5);
    }

    /// Zooms by `factor` (< 1 closer) towards local point `at`.
    pub fn zoom(&mut self, factor: f32, at: Option<[f32; 3]>) {
        let f = factor.clamp(0.2, 5.0);
        let new = (self.distance * f).clamp(1.0, 1e6);
        let s = 1.0 - new / self.distance;
        if let Some(p) = at {
            let t = Vec3::from(self.target);
            self.target = (t + (Vec3::from(p) - t) * s).to_array();
        }
        self.distance = new;
    }

    /// The ray (origin, unit direction) through pixel `p` of a `w × h` view.
    pub fn ray(&self, p: Vec2, w: f32, h: f32) -> ([f32; 3], [f32; 3]) {
        let c = self.camera();
        let (f, r, u) = self.axes();
        let t = (0.5 * c.fov_y_deg.to_radians()).tan();
        let x = (p.x / w.max(1.0)) * 2.0 - 1.0;
        let y = 1.0 - (p.y / h.max(1.0)) * 2.0;
        let a = w / h.max(1.0);
        let d = (f + r * (x * t * a) + u * (y * t)).normalize_or_zero();
        (c.eye, d.to_array())
    }
}
