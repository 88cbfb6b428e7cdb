//! The method of the paper, one stage per module, no GPU:
//!
//! ```text
//! terrain (DEM → surface) → direction (Alg. 1) → lines (eq. 3–4)
//!   → footprints (eq. 5–6, arc length) → air (eq. 7) → gimbal (eq. 8–9)
//!   → path (back-and-forth) → stats
//! ```
//!
//! [`run`] chains the stages; each is also public on its own.

pub mod air;
pub mod camera;
pub mod direction;
pub mod ends;
pub mod footprints;
pub mod gimbal;
pub mod lines;
pub mod no_fly;
pub mod obstacles;
pub mod par;
pub mod path;
pub mod per_line;
pub mod projected;
pub mod rules;
pub mod seams;
pub mod side_check;
pub mod stats;
pub mod swath;
pub mod terrain;
pub mod zone_pass;

use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

pub use camera::Camera;
pub use terrain::Terrain;

use crate::geo::{Crs, GeoError, Polygon};
use crate::surface::SurfaceError;

/// Errors from planning. Messages name the field or the place.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("{field}: {msg}")]
    Param { field: &'static str, msg: String },
    #[error(transparent)]
    Geo(#[from] GeoError),
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    #[error("the survey area is not inside the DEM {dem}: {msg}")]
    OutsideDem { dem: String, msg: String },
    #[error("the DEM {dem} has nodata under the survey area at {count} node(s), e.g. (column, row) of the file and (x, y): {examples}; choose an area over valid data or fill the DEM's holes")]
    NodataInArea {
        dem: String,
        count: usize,
        examples: String,
    },
    #[error("{0}")]
    Geometry(String),
    #[error("obstacle surface (--obstacles) {dsm}: {msg}")]
    Obstacles { dsm: String, msg: String },
}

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
    /// overlap (see [`seams`]). Terrain-corrected spacing only.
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

/// Plans written before `--min-views` were made with one view per point and
/// no seam overlap.
fn one() -> u32 {
    1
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
    /// Checks ranges, naming the command-line flag of each bad value.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.camera.validate()?;
        for (field, v) in [
            ("--front-overlap", self.overlap.front),
            ("--side-overlap", self.overlap.side),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(PlanError::Param {
                    field,
                    msg: format!("overlap must be in [0, 1), got {v}"),
                });
            }
        }
        if !(self.distance_m.is_finite() && self.distance_m > 0.0) {
            return Err(PlanError::Param {
                field: "--distance",
                msg: format!(
                    "must be a positive number of metres, got {}",
                    self.distance_m
                ),
            });
        }
        if !(self.flight.speed_m_s.is_finite() && self.flight.speed_m_s > 0.0) {
            return Err(PlanError::Param {
                field: "--speed",
                msg: format!("must be positive, got {}", self.flight.speed_m_s),
            });
        }
        if !(self.flight.hover_s.is_finite() && self.flight.hover_s >= 0.0) {
            return Err(PlanError::Param {
                field: "--hover",
                msg: format!("must be ≥ 0 s, got {}", self.flight.hover_s),
            });
        }
        let m = self.spacing.edge_margin();
        if !(m.is_finite() && (0.0..0.5).contains(&m)) {
            return Err(PlanError::Param {
                field: "--edge-margin",
                msg: format!("must be in [0, 0.5), got {m}"),
            });
        }
        if !(1..=MAX_MIN_VIEWS).contains(&self.min_views) {
            return Err(PlanError::Param {
                field: "--min-views",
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
                field: "--gimbal-pitch",
                msg: format!(
                    "range [{}, {}] must be ordered and reach straight down (−90°)",
                    g.pitch_min_deg, g.pitch_max_deg
                ),
            });
        }
        if !(g.roll_max_deg.is_finite() && g.roll_max_deg >= 0.0) {
            return Err(PlanError::Param {
                field: "--gimbal-roll",
                msg: format!("must be ≥ 0°, got {}", g.roll_max_deg),
            });
        }
        if let Direction::Bearing(b) = self.direction {
            if !b.is_finite() {
                return Err(PlanError::Param {
                    field: "--bearing",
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
    /// Non-photo waypoints inserted for terrain clearance, in flight order
    /// (see [`crate::analysis::ViaPoint`]); mission export must fly them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub via: Vec<crate::analysis::ViaPoint>,
    /// The analysis of the plan on the terrain (`terracover plan` fills it;
    /// [`run`] does not, to stay fast).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<crate::analysis::CoverageReport>,
    /// No-fly zones the plan was made around (issue 17); exported as fences.
    /// Absent from the JSON when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub no_fly: Vec<crate::geo::zone::NoFlyZone>,
    /// The distance the plan keeps from its zones (`--no-fly-margin`),
    /// for the legs mission export routes; absent without zones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_fly_margin_m: Option<f64>,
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

/// The most photos a plan may have: far beyond any one survey (a mission of
/// this many waypoints would take days), it bounds time and memory.
pub const MAX_PHOTOS: usize = 200_000;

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

/// Below this many photos (estimated) a plan takes about a millisecond, and
/// starting threads would cost more than it saves.
const PARALLEL_MIN_PHOTOS: f64 = 2000.0;

/// Plans the whole area: every stage of the method in turn, the per-line and
/// per-photo work spread over [`par::default_threads`].
pub fn run(terrain: &Terrain, params: &PlanParams) -> Result<Plan, PlanError> {
    run_with_threads(terrain, params, par::default_threads())
}

/// [`run`] on at most `threads` threads (1: all on the calling thread). The
/// plan is the same on any number.
pub fn run_with_threads(
    terrain: &Terrain,
    params: &PlanParams,
    threads: usize,
) -> Result<Plan, PlanError> {
    if terrain.fly_over_cells.is_empty() {
        return run_cells(terrain, params, threads, &terrain.cells);
    }
    // Holes may be flown over (a lake): planned both around them (the
    // sweep's cells) and over them (the outer rings' cells, whose lines
    // cross the hole from rim to rim, so none lies wholly over it), the
    // shorter flight is kept. Around a small hole takes many cells (each of
    // its vertices is reflex for the area), over a large one many photos of
    // nothing.
    let around = run_cells(terrain, params, threads, &terrain.cells);
    let over = run_cells(terrain, params, threads, &terrain.fly_over_cells);
    match (around, over) {
        (Ok(a), Ok(o)) => Ok(if o.stats.flight_time_s < a.stats.flight_time_s {
            o
        } else {
            a
        }),
        (Ok(p), Err(_)) | (Err(_), Ok(p)) => Ok(p),
        (Err(e), Err(_)) => Err(e),
    }
}

/// The plan flying over the holes (cells of the outer rings), which [`run`]
/// keeps when it is the shorter; for comparison. Without holes, the same as
/// [`run`].
pub fn run_over_holes(terrain: &Terrain, params: &PlanParams) -> Result<Plan, PlanError> {
    if terrain.fly_over_cells.is_empty() {
        return run(terrain, params);
    }
    run_cells(
        terrain,
        params,
        par::default_threads(),
        &terrain.fly_over_cells,
    )
}

/// The plan around the holes (the sweep's cells), which [`run`] keeps when
/// it is the shorter; for comparison. Without holes, the same as [`run`].
pub fn run_around_holes(terrain: &Terrain, params: &PlanParams) -> Result<Plan, PlanError> {
    run_cells(terrain, params, par::default_threads(), &terrain.cells)
}

/// Plans `cells` (which may span holes, to fly over them).
fn run_cells(
    terrain: &Terrain,
    params: &PlanParams,
    threads: usize,
    cells: &[Polygon],
) -> Result<Plan, PlanError> {
    params.validate()?;
    // Refuse absurd plans before spending time on them: the photo count on flat
    // ground is the area over the area each photo adds.
    let per_photo = params.footprint_width()
        * (1.0 - params.overlap.side)
        * params.footprint_length()
        * (1.0 - params.overlap.front);
    let region = &terrain.region;
    let area_m2 = region.area();
    let estimate = area_m2 / per_photo;
    if estimate.is_nan() || estimate > MAX_PHOTOS as f64 {
        return Err(PlanError::Param {
            field: "--distance",
            msg: format!(
                "about {estimate:.0} photos for {:.0} m² with a {:.2} × {:.2} m footprint (limit {MAX_PHOTOS}); increase the distance or lower the overlaps",
                area_m2,
                params.footprint_width(),
                params.footprint_length()
            ),
        });
    }
    let threads = if estimate < PARALLEL_MIN_PHOTOS {
        1
    } else {
        threads
    };
    let grown = seams::covered_cells(cells, params);
    // The lines are laid one after another on this thread; the other
    // threads place the photos of those laid so far meanwhile.
    let (photos, guessed) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let (laid, placed) = par::pipeline(
        threads,
        |emit| -> Result<Vec<_>, PlanError> {
            let mut laid = Vec::with_capacity(cells.len());
            for (cell, poly) in cells.iter().zip(&grown) {
                let dir = direction::choose(cell, params.direction)?;
                let lines = lines::lay_streamed(poly, &dir, params, &terrain.surface, emit)?;
                laid.push((dir, lines));
            }
            Ok(laid)
        },
        |line| place_line(&terrain.surface, &line, params, &photos, &guessed),
    );
    let mut laid = laid?;
    let mut placed = placed.into_iter().collect::<Result<Vec<_>, _>>()?;
    if let Spacing::TerrainCorrected { .. } = params.spacing {
        let mut all: Vec<lines::ScanLine> = laid
            .iter()
            .flat_map(|(_, l)| l.lines.iter().copied())
            .collect();
        let rings: Vec<&Polygon> = region.rings().collect();
        if ends::extend(&rings, &terrain.surface, params, &mut all, &mut placed) > 0 {
            let mut all = all.into_iter();
            for (_, l) in &mut laid {
                for line in &mut l.lines {
                    *line = all.next().unwrap_or(*line);
                }
            }
        }
    }
    let mut placed = placed.into_iter();
    let swaths: Vec<_> = laid
        .into_iter()
        .map(|(dir, lines)| {
            let centres: Vec<_> = placed.by_ref().take(lines.lines.len()).collect();
            (dir, lines, centres)
        })
        .collect();
    let photos = swaths
        .iter()
        .flat_map(|sw| &sw.2)
        .map(|lc| lc.centres.len())
        .sum();
    let ordered = path::order(&swaths);
    let mut waypoints = Vec::with_capacity(photos);
    let mut warnings = Vec::new();
    let (mut reversed, mut pitch_out, mut roll_out) = (false, 0usize, 0usize);
    for leg in &ordered {
        let centres = &swaths[leg.cell].2[leg.line_in_cell];
        for c in leg.take(centres) {
            let air = air::lift(c, params.distance_m).to_array();
            let aim = gimbal::aim(c.normal, leg.heading_deg, reversed, &params.gimbal)?;
            reversed = aim.reversed;
            let g = aim.gimbal;
            pitch_out += usize::from(!params.gimbal.pitch_ok(&g));
            roll_out += usize::from(!params.gimbal.roll_ok(&g));
            waypoints.push(Waypoint {
                cell: leg.cell,
                line: leg.global_line,
                index: waypoints.len(),
                footprint: c.point.to_array(),
                normal: c.normal.to_array(),
                air,
                course_deg: leg.heading_deg,
                heading_deg: aim.heading_deg,
                gimbal_pitch_deg: g.pitch_deg,
                gimbal_roll_deg: g.roll_deg,
                optical_axis: g.optical_axis.to_array(),
                lat: None,
                lon: None,
                alt_amsl_m: air[2],
                agl_m: f64::NAN, // set by `locate`
            });
        }
    }
    let gr = &params.gimbal;
    if pitch_out > 0 {
        warnings.push(format!(
            "{pitch_out} photo(s) need a gimbal pitch outside [{}°, {}°] whichever way the vehicle faces",
            gr.pitch_min_deg, gr.pitch_max_deg
        ));
    }
    if roll_out > 0 {
        warnings.push(format!(
            "{roll_out} photo(s) need a gimbal roll beyond ±{}°; the camera will not reach the normal there (check --gimbal-roll)",
            gr.roll_max_deg
        ));
    }
    if waypoints.is_empty() {
        return Err(PlanError::Geometry(
            "the plan has no waypoints; the area may be smaller than one footprint".into(),
        ));
    }
    par::for_chunks_mut(&mut waypoints, threads, |chunk| locate(terrain, chunk))
        .into_iter()
        .collect::<Result<(), _>>()?;
    if waypoints.iter().any(|w| !w.agl_m.is_finite()) {
        warnings.push(
            "some air points lie outside the DEM horizontally; their AGL is unknown".to_string(),
        );
    }
    let mut cell_plans = Vec::with_capacity(swaths.len());
    for ((cell, poly), (dir, lines, centres)) in cells.iter().zip(&grown).zip(&swaths) {
        cell_plans.push(CellPlan {
            polygon: cell.pts.clone(),
            scan_edge: dir.edge,
            opposite_vertex: dir.opposite_vertex,
            width_m: dir.width,
            line_bearing_deg: dir.line_bearing_deg(),
            lines: lines.lines.len(),
            extra_lines: lines.extra_lines,
            cross_slope_factor: lines.cross_slope_factor,
            line_spacing_m: lines.spacing,
            line_spacing_min_m: lines.spacing_min,
            line_spacing_max_m: lines.spacing_max,
            views_lines: lines.views_lines,
            covered_polygon: if poly == cell {
                Vec::new()
            } else {
                poly.pts.clone()
            },
            photos: centres.iter().map(|c| c.centres.len()).sum(),
            added_photos: None,
        });
        if lines.unmet > 0 {
            warnings.push(format!(
                "cell {}: {} scan line(s) could not keep the side overlap or the {} view(s) per point at every sample (the terrain changes too fast across the footprint); see the analysis",
                cell_plans.len() - 1,
                lines.unmet,
                params.min_views
            ));
        }
        if lines.extra_lines > 0 {
            warnings.push(format!(
                "cell {}: {} line(s) beyond the paper's n1 = {}, so the swaths reach the far side{}",
                cell_plans.len() - 1,
                lines.extra_lines,
                lines.n1_paper,
                match params.spacing {
                    Spacing::Paper => String::new(),
                    Spacing::TerrainCorrected { edge_margin } => format!(
                        " (per-line spacing from the projected swaths, plan width down to {:.0} % of w, {:.0} % edge margin, {} swath(s) over every point for --min-views {})",
                        lines.cross_slope_factor * 100.0,
                        edge_margin * 100.0,
                        lines.views_lines,
                        params.min_views
                    ),
                }
            ));
        }
    }
    let stats = stats::compute(&waypoints, &ordered, params, area_m2);
    Ok(Plan {
        format: PLAN_FORMAT.to_string(),
        version: 1,
        crs: terrain.crs().clone(),
        dem: terrain.dem_info.clone(),
        surface: SurfaceInfo {
            kind: "bspline".into(),
            degree: terrain.surface.options.degree,
            mode: terrain.surface.options.mode,
        },
        altitude: AltitudeInfo {
            frame: "AMSL".into(),
            vertical_datum: terrain.vertical_datum.clone(),
        },
        params: ParamsOut {
            front_overlap: params.overlap.front,
            side_overlap: params.overlap.side,
            distance_m: params.distance_m,
            camera: params.camera.clone(),
            footprint_width_m: params.footprint_width(),
            footprint_length_m: params.footprint_length(),
            gsd_cm: params.camera.gsd_cm(params.distance_m),
            speed_m_s: params.flight.speed_m_s,
            hover_s: params.flight.hover_s,
            direction: params.direction,
            spacing: params.spacing,
            gimbal: params.gimbal,
            min_views: params.min_views,
            seam_overlap: params.seam_overlap,
        },
        area: terrain.area.pts.clone(),
        area_holes: region.parts[0]
            .holes
            .iter()
            .map(|h| h.pts.clone())
            .collect(),
        area_parts: region.parts[1..]
            .iter()
            .map(|p| AreaPart {
                area: p.outer.pts.clone(),
                holes: p.holes.iter().map(|h| h.pts.clone()).collect(),
            })
            .collect(),
        area_removed: region.removed.iter().map(|r| r.pts.clone()).collect(),
        cells: cell_plans,
        waypoints,
        stats,
        warnings,
        via: Vec::new(),
        coverage: None,
        no_fly: Vec::new(),
        no_fly_margin_m: None,
    })
}

/// The centres of one line, refusing more than [`MAX_PHOTOS`] in all (the
/// counts shared by every line of the plan).
fn place_line(
    surface: &crate::surface::Surface,
    line: &lines::ScanLine,
    params: &PlanParams,
    photos: &AtomicUsize,
    guessed: &AtomicUsize,
) -> Result<footprints::LineCentres, PlanError> {
    let lc = footprints::place_counted(surface, line, params, guessed)?;
    // Arc length, not plan area, sets the count: steep terrain (or a
    // corrupt spike in the DEM) can make it far larger than estimated.
    let n = lc.centres.len();
    if photos.fetch_add(n, Ordering::Relaxed) + n > MAX_PHOTOS {
        return Err(PlanError::Param {
            field: "--distance",
            msg: format!(
                "more than {MAX_PHOTOS} photos over the terrain's surface; increase the distance or lower the overlaps (or check the DEM for spikes)"
            ),
        });
    }
    Ok(lc)
}

/// Height above the terrain and WGS 84 position of each air point.
fn locate(terrain: &Terrain, waypoints: &mut [Waypoint]) -> Result<(), PlanError> {
    for w in waypoints.iter_mut() {
        w.agl_m = terrain
            .surface
            .height_at(w.air[0], w.air[1])
            .map_or(f64::NAN, |h| w.air[2] - h);
    }
    terrain.add_lonlat(waypoints)
}

/// Re-exported for callers that only need the polygon type.
pub type Area = Polygon;
