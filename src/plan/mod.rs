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
pub mod dem_file;
pub mod direction;
pub mod ends;
pub mod footprints;
pub mod gimbal;
pub mod lines;
pub mod model;
pub mod no_fly;
pub mod obstacles;
pub mod par;
pub mod params;
pub mod path;
pub mod per_line;
pub mod pinhole;
pub mod projected;
pub mod rules;
pub mod seams;
pub mod side_check;
pub mod stats;
pub mod swath;
pub mod terrain;
pub mod zone_pass;

use std::sync::atomic::{AtomicUsize, Ordering};

pub use camera::Camera;
pub use model::{
    AltitudeInfo, AreaPart, CellPlan, DemInfo, ParamsOut, Plan, Stats, SurfaceInfo, ViaPoint,
    Waypoint, PLAN_FORMAT,
};
pub use params::{
    Direction, Flight, Overlap, Param, PlanParams, Spacing, DEFAULT_MIN_VIEWS, MAX_MIN_VIEWS,
};
pub use terrain::Terrain;

use crate::geo::{GeoError, Polygon};
use crate::surface::SurfaceError;

/// Errors from planning. Messages name the parameter or the place.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A parameter out of range; the front end names its control (the CLI,
    /// the flag: `cli::error_text`).
    #[error("{param}: {msg}")]
    Param { param: Param, msg: String },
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

/// The most photos a plan may have: far beyond any one survey (a mission of
/// this many waypoints would take days), it bounds time and memory.
pub const MAX_PHOTOS: usize = 200_000;

/// Below this many photos (estimated) a plan takes about a millisecond, and
/// starting threads would cost more than it saves.
const PARALLEL_MIN_PHOTOS: f64 = 2000.0;

/// Plans the whole area: every stage of the method in turn, the per-line and
/// per-photo work spread over [`par::default_threads`].
///
/// The plan has no analysis: [`crate::analysis::analyze`] checks it (and
/// inserts clearance via points), [`crate::analysis::PlanFile`] writes both.
///
/// # Errors
/// [`PlanError::Param`] naming the parameter ([`Param`]) when `params` are
/// out of range or would take more than [`MAX_PHOTOS`] photos;
/// [`PlanError::Geometry`] when the area yields no waypoints (smaller than a
/// footprint) or a stage finds no geometry; [`PlanError::Geo`] from the
/// area's cells or the WGS 84 positions.
///
/// # Examples
/// ```
/// use terracover::dem::Dem;
/// use terracover::geo::Polygon;
/// use terracover::plan::{self, PlanParams, Terrain};
/// use terracover::surface::SurfaceOptions;
///
/// // A slope rising 10 % to the east, 5 m posts, and a 60 m × 40 m area on it.
/// let dem = Dem::from_fn(41, 41, 5.0, |x, _| 100.0 + 0.1 * x)?;
/// let area = Polygon::new(vec![[70.0, 80.0], [130.0, 80.0], [130.0, 120.0], [70.0, 120.0]])?;
/// let terrain = Terrain::build(&dem, area, SurfaceOptions::default())?;
/// let plan = plan::run(&terrain, &PlanParams::default())?;
/// assert!(plan.stats.photos > 0);
/// // Every air point is d above its footprint, along the normal.
/// let d = plan.params.distance_m;
/// for w in &plan.waypoints {
///     let lift: f64 = (0..3).map(|k| (w.air[k] - w.footprint[k]).powi(2)).sum();
///     assert!((lift.sqrt() - d).abs() < 1e-9);
/// }
/// // Parameters out of range name the parameter.
/// let bad = PlanParams { distance_m: -1.0, ..PlanParams::default() };
/// let e = plan::run(&terrain, &bad).unwrap_err();
/// assert!(matches!(e, plan::PlanError::Param { param: plan::Param::Distance, .. }));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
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
            param: Param::Distance,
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
            param: Param::Distance,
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
