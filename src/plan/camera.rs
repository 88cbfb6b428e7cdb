//! Camera intrinsics, presets, and the image footprint on the ground.

use serde::{Deserialize, Serialize};

use super::PlanError;

/// The image's corners and edge midpoints, (x right, y up) each in ±1: the
/// rays along which a footprint's extent is cast.
pub const RIM: [(f64, f64); 8] = [
    (-1.0, -1.0),
    (0.0, -1.0),
    (1.0, -1.0),
    (1.0, 0.0),
    (1.0, 1.0),
    (0.0, 1.0),
    (-1.0, 1.0),
    (-1.0, 0.0),
];

/// A frame camera (pinhole). The image's width is laid across the track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub name: String,
    pub sensor_width_mm: f64,
    pub sensor_height_mm: f64,
    pub focal_length_mm: f64,
    pub image_width_px: u32,
    pub image_height_px: u32,
}

/// Named presets. Sources: manufacturers' specification pages (DJI Phantom 4
/// Pro: 1" 13.2×8.8 mm, 8.8 mm, 5472×3648; Mavic 3 Enterprise: 4/3" 17.3×13.0 mm,
/// 12.29 mm, 5280×3956; Sony α6000 APS-C 23.5×15.6 mm, 6000×4000, with a 16 mm
/// lens). Sensor sizes are the active areas used by Pix4D's camera database.
pub const PRESETS: &[(&str, f64, f64, f64, u32, u32)] = &[
    ("phantom4pro", 13.2, 8.8, 8.8, 5472, 3648),
    ("mavic3e", 17.3, 13.0, 12.29, 5280, 3956),
    ("a6000-16mm", 23.5, 15.6, 16.0, 6000, 4000),
];

/// The default preset.
pub const DEFAULT_CAMERA: &str = "phantom4pro";

impl Camera {
    /// A named preset, or an error listing the known names.
    pub fn preset(name: &str) -> Result<Camera, PlanError> {
        PRESETS
            .iter()
            .find(|p| p.0.eq_ignore_ascii_case(name))
            .map(|&(n, sw, sh, f, iw, ih)| Camera {
                name: n.to_string(),
                sensor_width_mm: sw,
                sensor_height_mm: sh,
                focal_length_mm: f,
                image_width_px: iw,
                image_height_px: ih,
            })
            .ok_or_else(|| PlanError::Param {
                param: super::Param::Camera,
                msg: format!(
                    "unknown camera {name:?}; known: {}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                ),
            })
    }

    /// Checks that every field is finite and positive.
    pub fn validate(&self) -> Result<(), PlanError> {
        for (param, v) in [
            (super::Param::SensorWidth, self.sensor_width_mm),
            (super::Param::SensorHeight, self.sensor_height_mm),
            (super::Param::FocalLength, self.focal_length_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlanError::Param {
                    param,
                    msg: format!("must be a positive number of millimetres, got {v}"),
                });
            }
        }
        if self.image_width_px == 0 || self.image_height_px == 0 {
            return Err(PlanError::Param {
                param: super::Param::ImageSize,
                msg: "image size must be positive".into(),
            });
        }
        Ok(())
    }

    /// Cross-track footprint width at distance d: w = d·sensor_w/f.
    pub fn footprint_width(&self, d: f64) -> f64 {
        d * self.sensor_width_mm / self.focal_length_mm
    }

    /// Along-track footprint length at distance d: l = d·sensor_h/f.
    pub fn footprint_length(&self, d: f64) -> f64 {
        d * self.sensor_height_mm / self.focal_length_mm
    }

    /// Ground sampling distance in cm/pixel at distance d (the coarser axis).
    pub fn gsd_cm(&self, d: f64) -> f64 {
        let gx = self.footprint_width(d) / self.image_width_px as f64;
        let gy = self.footprint_length(d) / self.image_height_px as f64;
        gx.max(gy) * 100.0
    }

    /// The distance giving a GSD of `gsd_cm`.
    pub fn distance_for_gsd(&self, gsd_cm: f64) -> f64 {
        gsd_cm / self.gsd_cm(1.0)
    }

    /// Half field-of-view tangents (across, along).
    pub fn half_fov_tan(&self) -> [f64; 2] {
        [
            0.5 * self.sensor_width_mm / self.focal_length_mm,
            0.5 * self.sensor_height_mm / self.focal_length_mm,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phantom_footprint_and_gsd() {
        let c = Camera::preset("phantom4pro").unwrap();
        // 15 m: w = 15·13.2/8.8 = 22.5 m, l = 15 m; GSD = 22.5/5472 m = 0.411 cm.
        assert!((c.footprint_width(15.0) - 22.5).abs() < 1e-12);
        assert!((c.footprint_length(15.0) - 15.0).abs() < 1e-12);
        assert!((c.gsd_cm(15.0) - 2250.0 / 5472.0).abs() < 1e-12);
        assert!((c.distance_for_gsd(c.gsd_cm(42.0)) - 42.0).abs() < 1e-9);
    }

    #[test]
    fn unknown_preset_names_the_parameter() {
        let e = Camera::preset("nope").unwrap_err().to_string();
        assert!(
            e.starts_with("camera: ") && e.contains("phantom4pro"),
            "{e}"
        );
    }
}
