//! The planner's inputs: the parameters of [`super::run`] and their
//! validation, which names the parameter ([`Param`]); the CLI maps it to its flag.

use serde::{Deserialize, Serialize};

use super::{camera, gimbal, Camera, PlanError};

/// A parameter of the planner, as [`PlanError::Param`] names it. Its
/// [`Display`](std::fmt::Display) is the field's path in [`PlanParams`]; a
/// front end names its own control instead (the CLI: its flag, `--distance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    FrontOverlap,
    SideOverlap,
    Distance,
    Speed,
    Hover,
    EdgeMargin,
    MinViews,
    GimbalPitch,
    GimbalRoll,
    Bearing,
    /// The camera preset's name.
    Camera,
    SensorWidth,
    SensorHeight,
    FocalLength,
    ImageSize,
    /// The no-fly zones themselves.
    NoFly,
    NoFlyMargin,
}

impl Param {
    /// The field's path in [`PlanParams`] (the zones are the plan's).
    pub fn name(self) -> &'static str {
        match self {
            Param::FrontOverlap => "overlap.front",
            Param::SideOverlap => "overlap.side",
            Param::Distance => "distance_m",
            Param::Speed => "flight.speed_m_s",
            Param::Hover => "flight.hover_s",
            Param::EdgeMargin => "spacing.edge_margin",
            Param::MinViews => "min_views",
            Param::GimbalPitch => "gimbal.pitch_min_deg/pitch_max_deg",
            Param::GimbalRoll => "gimbal.roll_max_deg",
            Param::Bearing => "direction.bearing",
            Param::Camera => "camera",
            Param::SensorWidth => "camera.sensor_width_mm",
            Param::SensorHeight => "camera.sensor_height_mm",
            Param::FocalLength => "camera.focal_length_mm",
            Param::ImageSize => "camera.image_width_px/image_height_px",
            Param::NoFly => "no_fly",
            Param::NoFlyMargin => "no_fly_margin_m",
        }
    }
}

impl std::fmt::Display for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Default minimum clearance above the terrain, metres. Here, below the
/// planner's no-fly routing and the analysis' clearance check, which both use it.
pub const DEFAULT_MIN_CLEARANCE_M: f64 = 5.0;
/// Default maximum height above ground (a common legal limit: 120 m in the
/// EU's open category and 400 ft in the US).
pub const DEFAULT_MAX_AGL_M: f64 = 120.0;

/// Overlaps as fractions in [0, 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Overlap {
    /// Front overlap h, along the track.
    pub front: f64,
    /// Side overlap v, across the tracks.
    pub side: f64,
}

/// Flight parameters: they change the schedule, not the geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Flight {
    /// Cruise speed, m/s.
    pub speed_m_s: f64,
    /// Hover time at each photo waypoint, s.
    pub hover_s: f64,
}

/// How the scan direction is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// Algorithm 1: the edge of minimum width.
    #[default]
    Optimal,
    /// A fixed line bearing, degrees clockwise from grid north.
    Bearing(f64),
}

/// How scan lines are spaced across the terrain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Spacing {
    /// Exactly the paper's eq. (3)–(4) on the flat footprint width w, with
    /// lines added only where the paper's count leaves the far side uncovered.
    Paper,
    /// The footprint's width in plan view shrinks to w·cos α on a slope of α
    /// across the lines. This mode uses the cell's smallest plan width κ·w for
    /// the spacing and the outer bands, so the side overlap is at least v
    /// everywhere, and keeps `edge_margin` of the footprint inside the area's
    /// edges against terrain curvature.
    TerrainCorrected {
        /// Fraction of the footprint kept as a safety margin at the edges.
        edge_margin: f64,
    },
}

impl Default for Spacing {
    fn default() -> Self {
        Spacing::TerrainCorrected { edge_margin: 0.1 }
    }
}

impl Spacing {
    pub fn edge_margin(self) -> f64 {
        match self {
            Spacing::Paper => 0.0,
            Spacing::TerrainCorrected { edge_margin } => edge_margin,
        }
    }
}

/// Every input of the planner except the terrain and the area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanParams {
    pub camera: Camera,
    pub overlap: Overlap,
    /// Camera-to-ground distance d along the normal, metres.
    pub distance_m: f64,
    pub flight: Flight,
    pub direction: Direction,
    #[serde(default)]
    pub spacing: Spacing,
    #[serde(default)]
    pub gimbal: gimbal::GimbalRange,
    /// Every point of the area is to be seen by at least this many photos
    /// (`--min-views`; 1: the old layout). Terrain-corrected spacing only.
    #[serde(default = "default_min_views")]
    pub min_views: u32,
    /// Neighbouring cells' photos overlap across their seams by the side
    /// overlap (see [`super::seams`]). Terrain-corrected spacing only.
    #[serde(default = "yes")]
    pub seam_overlap: bool,
}

/// The default of `--min-views`: a point seen twice can be triangulated.
pub const DEFAULT_MIN_VIEWS: u32 = 2;

/// The most views per point `--min-views` accepts.
pub const MAX_MIN_VIEWS: u32 = 8;

fn default_min_views() -> u32 {
    DEFAULT_MIN_VIEWS
}

fn yes() -> bool {
    true
}

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            camera: Camera::preset(camera::DEFAULT_CAMERA).expect("default preset exists"),
            overlap: Overlap {
                front: 0.356,
                side: 0.5,
            },
            distance_m: 15.0,
            flight: Flight {
                speed_m_s: 5.0,
                hover_s: 1.0,
            },
            direction: Direction::Optimal,
            spacing: Spacing::default(),
            gimbal: gimbal::GimbalRange::default(),
            min_views: DEFAULT_MIN_VIEWS,
            seam_overlap: true,
        }
    }
}

impl PlanParams {
    /// Checks ranges, naming the parameter ([`Param`]) of each bad value.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.camera.validate()?;
        for (param, v) in [
            (Param::FrontOverlap, self.overlap.front),
            (Param::SideOverlap, self.overlap.side),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(PlanError::Param {
                    param,
                    msg: format!("overlap must be in [0, 1), got {v}"),
                });
            }
        }
        if !(self.distance_m.is_finite() && self.distance_m > 0.0) {
            return Err(PlanError::Param {
                param: Param::Distance,
                msg: format!(
                    "must be a positive number of metres, got {}",
                    self.distance_m
                ),
            });
        }
        if !(self.flight.speed_m_s.is_finite() && self.flight.speed_m_s > 0.0) {
            return Err(PlanError::Param {
                param: Param::Speed,
                msg: format!("must be positive, got {}", self.flight.speed_m_s),
            });
        }
        if !(self.flight.hover_s.is_finite() && self.flight.hover_s >= 0.0) {
            return Err(PlanError::Param {
                param: Param::Hover,
                msg: format!("must be ≥ 0 s, got {}", self.flight.hover_s),
            });
        }
        let m = self.spacing.edge_margin();
        if !(m.is_finite() && (0.0..0.5).contains(&m)) {
            return Err(PlanError::Param {
                param: Param::EdgeMargin,
                msg: format!("must be in [0, 0.5), got {m}"),
            });
        }
        if !(1..=MAX_MIN_VIEWS).contains(&self.min_views) {
            return Err(PlanError::Param {
                param: Param::MinViews,
                msg: format!(
                    "must be between 1 and {MAX_MIN_VIEWS}, got {}",
                    self.min_views
                ),
            });
        }
        let g = &self.gimbal;
        if !(g.pitch_min_deg.is_finite()
            && g.pitch_max_deg.is_finite()
            && g.pitch_min_deg < g.pitch_max_deg
            && g.pitch_min_deg <= -90.0)
        {
            return Err(PlanError::Param {
                param: Param::GimbalPitch,
                msg: format!(
                    "range [{}, {}] must be ordered and reach straight down (−90°)",
                    g.pitch_min_deg, g.pitch_max_deg
                ),
            });
        }
        if !(g.roll_max_deg.is_finite() && g.roll_max_deg >= 0.0) {
            return Err(PlanError::Param {
                param: Param::GimbalRoll,
                msg: format!("must be ≥ 0°, got {}", g.roll_max_deg),
            });
        }
        if let Direction::Bearing(b) = self.direction {
            if !b.is_finite() {
                return Err(PlanError::Param {
                    param: Param::Bearing,
                    msg: "must be a finite angle in degrees".into(),
                });
            }
        }
        Ok(())
    }

    /// Cross-track footprint width w.
    pub fn footprint_width(&self) -> f64 {
        self.camera.footprint_width(self.distance_m)
    }

    /// Along-track footprint length l.
    pub fn footprint_length(&self) -> f64 {
        self.camera.footprint_length(self.distance_m)
    }
}
