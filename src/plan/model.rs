//! The plan as written into the plan JSON (`terracover plan -o`): the cells,
//! the photo waypoints, the via points and the summary, and reading it back.

use serde::{Deserialize, Serialize};

use super::{gimbal, rules, Camera, Direction, Flight, Overlap, PlanError, PlanParams, Spacing};
use crate::geo::{Crs, GeoError, Polygon};

/// One convex cell of the area with its scan geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellPlan {
    pub polygon: Vec<[f64; 2]>,
    /// Vertex indices (into `polygon`) of the optimal edge.
    pub scan_edge: [usize; 2],
    /// The vertex farthest from that edge.
    pub opposite_vertex: usize,
    /// The cell's width across the lines (`od`), metres.
    pub width_m: f64,
    /// Bearing of the scan lines, degrees clockwise from grid north, [0, 180).
    pub line_bearing_deg: f64,
    /// Number of scan lines in this cell.
    pub lines: usize,
    /// Lines added beyond the paper's count n1 so the far side is covered.
    pub extra_lines: usize,
    /// The smallest plan-view width of the footprint over the cell, as a
    /// fraction of w (1 on flat ground or in the paper's spacing).
    pub cross_slope_factor: f64,
    /// Distance between neighbouring lines in plan, metres: the mean (the
    /// spacing is set line by line from the projected swaths).
    pub line_spacing_m: f64,
    /// The smallest and largest distance between neighbouring lines.
    #[serde(default)]
    pub line_spacing_min_m: f64,
    #[serde(default)]
    pub line_spacing_max_m: f64,
    /// Swaths laid over every point of the cell for `--min-views` (k).
    #[serde(default)]
    pub views_lines: usize,
    /// The polygon the lines cover: the cell grown across its seams (absent
    /// when it is the cell itself).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub covered_polygon: Vec<[f64; 2]>,
    /// Photos of this cell.
    #[serde(default)]
    pub photos: usize,
    /// Photos each rule adds to this cell ([`rules::added_by_rules`]), when
    /// computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_photos: Option<rules::AddedPhotos>,
}

/// One photo waypoint, in flight order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    pub cell: usize,
    /// Line index, counted over the whole plan.
    pub line: usize,
    /// Index in flight order.
    pub index: usize,
    /// Footprint centre C on the surface.
    pub footprint: [f64; 3],
    /// Unit upward surface normal at C.
    pub normal: [f64; 3],
    /// Air point O = C + d·n.
    pub air: [f64; 3],
    /// Direction of travel along the line, degrees clockwise from grid north.
    pub course_deg: f64,
    /// Vehicle heading, degrees clockwise from grid north, [0, 360): the
    /// course, or the course + 180° where the gimbal cannot tilt back far enough;
    /// with a pitch-only gimbal, the azimuth of the optical axis (see `gimbal::aim`).
    pub heading_deg: f64,
    /// Gimbal pitch relative to the heading, degrees (−90 = straight down).
    pub gimbal_pitch_deg: f64,
    /// Gimbal roll, degrees (positive = right side down, see docs/conventions.md).
    pub gimbal_roll_deg: f64,
    /// Optical axis rebuilt from (heading, pitch, roll): equals −normal.
    pub optical_axis: [f64; 3],
    /// WGS 84 latitude/longitude of the air point (absent without a CRS).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lon: Option<f64>,
    /// Altitude of the air point above mean sea level (the DEM's vertical datum).
    pub alt_amsl_m: f64,
    /// Height of the air point above the terrain directly below it.
    pub agl_m: f64,
}

/// Summary figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Stats {
    pub lines: usize,
    pub waypoints: usize,
    pub photos: usize,
    /// 3D length of the path through the air points, transits included.
    pub path_length_m: f64,
    pub turns: usize,
    pub flight_time_s: f64,
    pub min_agl_m: f64,
    pub max_agl_m: f64,
    pub area_m2: f64,
    /// What `--min-views` and the seam overlap cost, when computed
    /// ([`rules::added_by_rules`]; `terracover plan` does).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_by_rules: Option<rules::AddedByRules>,
}

/// Where the DEM came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemInfo {
    pub path: String,
    pub crs: Crs,
    /// [cols, rows] of the file as read.
    pub size: [usize; 2],
    /// Cell size in the planning CRS, metres.
    pub cell_m: [f64; 2],
    /// When only a window of the file was read: its nodes
    /// `[col0, row0, cols, rows]` in the file (absent: the whole file was read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<[usize; 4]>,
    /// The B-spline surface's grid when coarser than the DEM (`--dem-resolution`),
    /// metres; clearance is still measured against the DEM itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_cell_m: Option<[f64; 2]>,
}

/// The surface used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceInfo {
    pub kind: String,
    pub degree: [usize; 2],
    pub mode: crate::surface::SurfaceMode,
}

/// The altitude reference of every `alt_amsl_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AltitudeInfo {
    pub frame: String,
    pub vertical_datum: String,
}

/// The parameters as written into the plan JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamsOut {
    pub front_overlap: f64,
    pub side_overlap: f64,
    pub distance_m: f64,
    pub camera: Camera,
    pub footprint_width_m: f64,
    pub footprint_length_m: f64,
    pub gsd_cm: f64,
    pub speed_m_s: f64,
    pub hover_s: f64,
    pub direction: Direction,
    pub spacing: Spacing,
    #[serde(default)]
    pub gimbal: gimbal::GimbalRange,
    #[serde(default = "one")]
    pub min_views: u32,
    #[serde(default)]
    pub seam_overlap: bool,
}

/// A complete plan, in the JSON shape of `terracover plan -o`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub format: String,
    pub version: u32,
    /// The planning CRS (metric).
    pub crs: Crs,
    pub dem: DemInfo,
    pub surface: SurfaceInfo,
    pub altitude: AltitudeInfo,
    pub params: ParamsOut,
    /// The area's outer ring (of its first part when it has several).
    pub area: Vec<[f64; 2]>,
    /// The holes in `area` (issue 17): not to be covered, though lines may
    /// fly over them. Absent from the JSON when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub area_holes: Vec<Vec<[f64; 2]>>,
    /// The area's further parts, planned in the same flight. Absent when
    /// there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub area_parts: Vec<AreaPart>,
    /// Polygons taken out of the area that are not clean holes (e.g. no-fly
    /// zones across its boundary; [`crate::geo::Region::subtract`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub area_removed: Vec<Vec<[f64; 2]>>,
    pub cells: Vec<CellPlan>,
    pub waypoints: Vec<Waypoint>,
    pub stats: Stats,
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Non-photo waypoints inserted for terrain clearance or round no-fly
    /// zones, in flight order (see [`ViaPoint`]); mission export must fly them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub via: Vec<ViaPoint>,
    // The plan file's `"coverage"` section (the analysis of the plan) comes
    // here in the JSON: `crate::analysis::PlanFile` writes and reads it.
    /// No-fly zones the plan was made around (issue 17); exported as fences.
    /// Absent from the JSON when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub no_fly: Vec<crate::geo::zone::NoFlyZone>,
    /// The distance the plan keeps from its zones (`--no-fly-margin`),
    /// for the legs mission export routes; absent without zones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_fly_margin_m: Option<f64>,
}

/// A non-photo waypoint of the path (inserted for terrain clearance by the
/// analysis, or round no-fly zones by [`super::no_fly`]), flown
/// after photo waypoint `after_index` (None: on the takeoff leg, before photo
/// 0; the last photo's index: on the return leg). Vias with the same
/// `after_index` are flown in list order. Mission export must emit them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViaPoint {
    pub after_index: Option<usize>,
    /// Position in the planning CRS, z above mean sea level (as the photo waypoints).
    pub position: [f64; 3],
    pub agl_m: f64,
    /// WGS 84 latitude/longitude (absent without a CRS).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lon: Option<f64>,
    pub reason: String,
}

/// A further part of the area: its outer ring and holes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AreaPart {
    pub area: Vec<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub holes: Vec<Vec<[f64; 2]>>,
}

impl Plan {
    /// The survey region the plan covers, from `area` and the optional
    /// holes, parts and removed polygons (validated again).
    pub fn region(&self) -> Result<crate::geo::Region, GeoError> {
        let ring = |r: &Vec<[f64; 2]>| Polygon::new(r.clone());
        let part = |a: &Vec<[f64; 2]>, h: &[Vec<[f64; 2]>]| -> Result<_, GeoError> {
            Ok(crate::geo::Part {
                outer: ring(a)?,
                holes: h.iter().map(ring).collect::<Result<_, _>>()?,
            })
        };
        let mut parts = vec![part(&self.area, &self.area_holes)?];
        for p in &self.area_parts {
            parts.push(part(&p.area, &p.holes)?);
        }
        let mut region = crate::geo::Region::new(parts)?;
        region.removed = self
            .area_removed
            .iter()
            .map(ring)
            .collect::<Result<_, _>>()?;
        Ok(region)
    }
}

/// The format tag of plan files.
pub const PLAN_FORMAT: &str = "terracover-plan";

impl Plan {
    /// The parameters this plan was made with.
    pub fn params(&self) -> PlanParams {
        PlanParams {
            camera: self.params.camera.clone(),
            overlap: Overlap {
                front: self.params.front_overlap,
                side: self.params.side_overlap,
            },
            distance_m: self.params.distance_m,
            flight: Flight {
                speed_m_s: self.params.speed_m_s,
                hover_s: self.params.hover_s,
            },
            direction: self.params.direction,
            spacing: self.params.spacing,
            gimbal: self.params.gimbal,
            min_views: self.params.min_views,
            seam_overlap: self.params.seam_overlap,
        }
    }

    /// Parses a plan JSON, checking its format tag and version.
    pub fn from_json(text: &str, path: &str) -> Result<Plan, PlanError> {
        let plan: Plan = serde_json::from_str(text)
            .map_err(|e| PlanError::Geometry(format!("plan file {path}: {e}")))?;
        if plan.format != PLAN_FORMAT || plan.version != 1 {
            return Err(PlanError::Geometry(format!(
                "plan file {path}: format {:?} version {} is not {PLAN_FORMAT:?} version 1",
                plan.format, plan.version
            )));
        }
        Ok(plan)
    }
}
/// Plans written before `--min-views` were made with one view per point and
/// no seam overlap.
fn one() -> u32 {
    1
}
