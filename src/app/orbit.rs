//! The viewer's orbit camera: a target, a distance and two angles, moved by
//! the mouse and keys; kept out of the window so tests can drive it.

use egui::Vec2;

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
        let v = [0, 1, 2].map(|k| c.eye[k] - c.target[k]);
        let d = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
        Orbit {
            target: c.target,
            distance: d,
            azimuth_deg: v[0].atan2(v[1]).to_degrees(),
            elevation_deg: (v[2] / d).clamp(-1.0, 1.0).asin().to_degrees().min(89.5),
        }
    }

    pub fn camera(&self) -> ViewCamera {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.clamp(-10.0, 89.5).to_radians(),
        );
        let towards = [az.sin() * el.cos(), az.cos() * el.cos(), el.sin()];
        ViewCamera {
            eye: [0, 1, 2].map(|k| self.target[k] + towards[k] * self.distance),
            target: self.target,
            up: [0.0, 0.0, 1.0],
            fov_y_deg: DEFAULT_FOV_Y_DEG,
        }
    }

    /// Camera right and up axes.
    fn axes(&self) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let c = self.camera();
        let f = norm([0, 1, 2].map(|k| c.target[k] - c.eye[k]));
        let r = norm(cross(f, [0.0, 0.0, 1.0]));
        (f, r, cross(r, f))
    }

    /// Moves the target by a drag of `d` pixels in a view `h` pixels high.
    pub fn pan(&mut self, d: Vec2, h: f32) {
        let (_, r, u) = self.axes();
        let m = 2.0 * self.distance * (0.5 * DEFAULT_FOV_Y_DEG.to_radians()).tan() / h.max(1.0);
        for (k, t) in self.target.iter_mut().enumerate() {
            *t += (-d.x * r[k] + d.y * u[k]) * m;
        }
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
            for (t, q) in self.target.iter_mut().zip(p) {
                *t += (q - *t) * s;
            }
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
        let d = norm([0, 1, 2].map(|k| f[k] + r[k] * x * t * a + u[k] * y * t));
        (c.eye, d)
    }
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f32; 3]) -> [f32; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 {
        a.map(|v| v / n)
    } else {
        a
    }
}
