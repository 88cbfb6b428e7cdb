//! The command line: raw flags in, validated configuration out, then dispatch.
//! Errors are printed once, at the edge, by `main`. One file per subcommand.

mod analyze_cmd;
mod brief_cmd;
mod check_flight_cmd;
mod export_cmd;
mod mission_args;
#[cfg(feature = "gpu")]
mod photos_cmd;
mod plan_cmd;
mod progress;
#[cfg(feature = "gpu")]
mod render_cmd;
mod upload_cmd;
mod values;
#[cfg(feature = "gpu")]
mod view_cmd;

pub use analyze_cmd::{AnalyzeCmd, CheckArgs};
pub use plan_cmd::PlanCmd;

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use terracover::dem::{self, Dem};
use terracover::geo;
use terracover::plan::{self, Camera, Direction, PlanParams, Terrain};
use terracover::progress::Stage;
use terracover::surface::SurfaceOptions;

#[derive(Parser, Debug)]
#[command(
    name = "terracover",
    version,
    about = "3D coverage path planning for drone photogrammetry over real terrain",
    long_about = "Plans back-and-forth photo flights over hilly terrain: a B-spline model of the DEM, \
footprint centres spaced by arc length on the surface, air points at a constant distance along \
the terrain normal, and per-waypoint gimbal pitch and roll so the camera looks along the normal."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Plan a survey and print its summary (and write the plan JSON with -o).
    Plan(PlanCmd),
    /// Measure a plan on the terrain: coverage, overlaps, GSD, clearance, AGL, folding.
    Analyze(AnalyzeCmd),
    /// Export the mission for ArduPilot/PX4 (.waypoints, .plan) or viewing (kml, geojson, csv).
    Export(export_cmd::ExportCmd),
    /// Upload the mission to a vehicle over MAVLink and verify it by read-back.
    Upload(upload_cmd::UploadCmd),
    /// Check a flight's ArduPilot log (.BIN) against its plan; write the reshoot plan.
    CheckFlight(check_flight_cmd::CheckFlightCmd),
    /// Write the field briefing page: one self-contained HTML file with the maps, the profile and the checklist.
    Brief(brief_cmd::BriefCmd),
    /// Render the plan's 3D scene to a PNG, headless (no display or GPU needed).
    #[cfg(feature = "gpu")]
    Render(render_cmd::RenderCmd),
    /// Render every planned photo (the plan's pinhole, textured terrain) and write a COLMAP model.
    #[cfg(feature = "gpu")]
    Photos(photos_cmd::PhotosCmd),
    /// Open the interactive viewer window (the default with no command).
    #[cfg(feature = "gpu")]
    View(view_cmd::ViewCmd),
}

// The help headings of the shared plan flags (`terracover plan --help`).
const H_DEM_AND_AREA: &str = "DEM and area";
const H_CAMERA: &str = "Camera";
const H_PHOTOGRAMMETRY: &str = "Photogrammetry";
const H_FLIGHT: &str = "Flight";
/// The safety flags' heading (--min-clearance, --max-agl in analyze_cmd).
pub(crate) const H_SAFETY: &str = "Safety";
const H_SURFACE: &str = "Surface";

/// The camera-to-ground distance without --distance or --gsd, metres.
pub const DEFAULT_DISTANCE_M: f64 = 15.0;

/// Flags shared by every command that makes a plan.
#[derive(Args, Debug, Clone)]
pub struct PlanArgs {
    /// DEM file (.asc, .tif, .hgt, .xyz/.csv points, .las/.laz ground points); the bundled Big Tujunga crop if absent.
    #[arg(help_heading = H_DEM_AND_AREA, long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// Survey polygon (.geojson, .kml, .shp with its .prj, .csv of x,y in the DEM's CRS); the bundled area if absent.
    #[arg(help_heading = H_DEM_AND_AREA, long, value_name = "FILE")]
    pub area: Option<PathBuf>,
    /// Obstacle surface: a DSM with trees and buildings (any DEM format, CRS and resolution).
    /// Clearance and via points count from the higher of it and the terrain (--max-agl still
    /// from the bare terrain); the camera keeps d from --dem. It must cover the flown path.
    #[arg(help_heading = H_DEM_AND_AREA, long, value_name = "FILE")]
    pub obstacles: Option<PathBuf>,
    /// No-fly zones (.geojson/.kml: lon/lat, properties floor_m/ceiling_m AMSL; .csv: x,y blocks): no flown leg enters them.
    #[arg(help_heading = H_DEM_AND_AREA, long, value_name = "FILE")]
    pub no_fly: Option<PathBuf>,
    /// Distance kept from every no-fly zone by photos and routed legs, metres.
    #[arg(help_heading = H_DEM_AND_AREA, long, value_name = "M", default_value_t = plan::no_fly::DEFAULT_MARGIN_M)]
    pub no_fly_margin: f64,
    /// Front overlap h along the track, in [0, 1).
    #[arg(help_heading = H_PHOTOGRAMMETRY, long, default_value_t = 0.356, value_name = "H")]
    pub front_overlap: f64,
    /// Side overlap v across the tracks, in [0, 1).
    #[arg(help_heading = H_PHOTOGRAMMETRY, long, default_value_t = 0.5, value_name = "V")]
    pub side_overlap: f64,
    /// Camera-to-ground distance d along the terrain normal, metres (--gsd sets it instead).
    #[arg(help_heading = H_PHOTOGRAMMETRY, long, value_name = "M", conflicts_with = "gsd", default_value_t = DEFAULT_DISTANCE_M)]
    pub distance: f64,
    /// Ground sampling distance in cm/pixel; sets the distance.
    #[arg(help_heading = H_PHOTOGRAMMETRY, long, value_name = "CM")]
    pub gsd: Option<f64>,
    /// Camera preset.
    #[arg(help_heading = H_CAMERA, long, value_enum, value_name = "NAME", default_value = plan::camera::DEFAULT_CAMERA, conflicts_with_all = ["sensor_mm", "focal_mm", "image_px"])]
    pub camera: values::CameraArg,
    /// Custom camera: sensor width and height in mm (with --focal-mm and --image-px).
    #[arg(help_heading = H_CAMERA, long, num_args = 2, value_names = ["W", "H"], requires_all = ["focal_mm", "image_px"])]
    pub sensor_mm: Option<Vec<f64>>,
    /// Custom camera: focal length in mm.
    #[arg(help_heading = H_CAMERA, long, value_name = "F", requires_all = ["sensor_mm", "image_px"])]
    pub focal_mm: Option<f64>,
    /// Custom camera: image width and height in pixels.
    #[arg(help_heading = H_CAMERA, long, num_args = 2, value_names = ["W", "H"], requires_all = ["sensor_mm", "focal_mm"])]
    pub image_px: Option<Vec<u32>>,
    /// Cruise speed, m/s.
    #[arg(help_heading = H_FLIGHT, long, default_value_t = 5.0, value_name = "M_S")]
    pub speed: f64,
    /// Hover time at each photo waypoint, seconds.
    #[arg(help_heading = H_FLIGHT, long, default_value_t = 1.0, value_name = "S")]
    pub hover: f64,
    /// Fixed line bearing in degrees clockwise from grid north (default: optimal, Algorithm 1).
    #[arg(help_heading = H_FLIGHT, long, value_name = "DEG")]
    pub bearing: Option<f64>,
    /// Line spacing: terrain (keeps the side overlap on cross slopes, default) or paper (eq. 3–4 exactly).
    #[arg(help_heading = H_FLIGHT, long, value_enum, default_value = "terrain", value_name = "MODE")]
    pub spacing: values::SpacingArg,
    /// Fraction of the footprint kept inside the area's edges against terrain curvature (terrain spacing).
    #[arg(help_heading = H_FLIGHT, long, default_value_t = 0.1, value_name = "F")]
    pub edge_margin: f64,
    /// Every point of the area seen by at least N photos (1: no more than one view is planned for; terrain spacing).
    #[arg(help_heading = H_PHOTOGRAMMETRY, long, default_value_t = plan::DEFAULT_MIN_VIEWS, value_name = "N")]
    pub min_views: u32,
    /// Gimbal pitch range in degrees (−90 = straight down).
    #[arg(help_heading = H_CAMERA, long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [-90.0, 30.0], allow_negative_numbers = true)]
    pub gimbal_pitch: Vec<f64>,
    /// Largest gimbal roll either way, degrees.
    #[arg(help_heading = H_CAMERA, long, default_value_t = 45.0, value_name = "DEG")]
    pub gimbal_roll: f64,
    /// Gimbal axes: pitch-roll (3-axis gimbal, vehicle faces its course) or pitch-only (roll 0,
    /// each photo's heading turns the tilt into the pitch plane; DJI Phantom 4 Pro, Mavic 3E).
    #[arg(help_heading = H_CAMERA, long, value_enum, hide_possible_values = true, default_value = "pitch-roll", value_name = "MODE")]
    pub gimbal: values::GimbalArg,
    /// Degree of the B-spline surface (both axes).
    #[arg(help_heading = H_SURFACE, long, default_value_t = 3, value_name = "N")]
    pub degree: usize,
    /// Surface mode: control-net (the paper's) or interpolate.
    #[arg(help_heading = H_SURFACE, long, value_enum, hide_possible_values = true, default_value = "control-net", value_name = "MODE")]
    pub surface_mode: values::SurfaceModeArg,
    /// Fit the B-spline surface on a grid of about M metres (the DEM block-averaged); `auto`
    /// (the default): a tenth of the footprint's smaller side, when the DEM is at least twice as
    /// fine; `native`: the DEM's own cell. Clearance is always checked against the full DEM.
    #[arg(help_heading = H_SURFACE, long, value_name = "M|auto|native")]
    pub dem_resolution: Option<String>,
}

/// A user-input error: exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

impl PlanArgs {
    /// The planner parameters, validated (each message names its flag).
    pub fn params(&self) -> Result<PlanParams> {
        let camera = match (&self.sensor_mm, self.focal_mm, &self.image_px) {
            (Some(s), Some(f), Some(px)) => Camera {
                name: "custom".into(),
                sensor_width_mm: s[0],
                sensor_height_mm: s[1],
                focal_length_mm: f,
                image_width_px: px[0],
                image_height_px: px[1],
            },
            _ => Camera::preset(self.camera.0)?,
        };
        camera.validate()?;
        // clap keeps --distance's default even with --gsd (defaults do not
        // conflict), so --gsd decides when given.
        let distance_m = match self.gsd {
            None => self.distance,
            Some(g) => {
                if !(g.is_finite() && g > 0.0) {
                    return Err(BadInput(format!(
                        "--gsd: must be a positive number of cm/px, got {g}"
                    ))
                    .into());
                }
                camera.distance_for_gsd(g)
            }
        };
        let p = PlanParams {
            camera,
            overlap: plan::Overlap {
                front: self.front_overlap,
                side: self.side_overlap,
            },
            distance_m,
            flight: plan::Flight {
                speed_m_s: self.speed,
                hover_s: self.hover,
            },
            direction: self.bearing.map_or(Direction::Optimal, Direction::Bearing),
            gimbal: plan::gimbal::GimbalRange {
                pitch_min_deg: self.gimbal_pitch[0],
                pitch_max_deg: self.gimbal_pitch[1],
                roll_max_deg: self.gimbal_roll,
                mode: self.gimbal.into(),
            },
            spacing: match self.spacing {
                values::SpacingArg::Paper => plan::Spacing::Paper,
                values::SpacingArg::Terrain => plan::Spacing::TerrainCorrected {
                    edge_margin: self.edge_margin,
                },
            },
            min_views: self.min_views,
            seam_overlap: true,
        };
        p.validate()?;
        Ok(p)
    }

    /// `--dem-resolution`, checked: positive, finite, at most
    /// [`plan::terrain::MAX_SURFACE_CELL_M`].
    pub fn dem_resolution(&self) -> Result<Option<f64>> {
        // auto by default: a LiDAR DEM much finer than the footprint costs
        // time and memory and moves no photo (docs/method.md).
        let text = self.dem_resolution.as_deref().unwrap_or("auto");
        let max = plan::terrain::MAX_SURFACE_CELL_M;
        if text == "native" {
            return Ok(None);
        }
        if text == "auto" {
            // The footprint's scale is what the surface serves (placement,
            // normals, footprints): a tenth of its smaller side, as the
            // coverage grid's default cell.
            let p = self.params()?;
            let side = p
                .camera
                .footprint_width(p.distance_m)
                .min(p.camera.footprint_length(p.distance_m));
            return Ok(Some((side / 10.0).min(max)));
        }
        let m: f64 = text.trim().parse().map_err(|_| {
            BadInput(format!(
                "--dem-resolution: {text:?} is not a number of metres, `auto` or `native`"
            ))
        })?;
        if !(m.is_finite() && m > 0.0 && m <= max) {
            return Err(BadInput(format!(
                "--dem-resolution: must be a positive number of metres, at most {max} \
                 (the terrain margin's fifth), got {m}"
            ))
            .into());
        }
        Ok(Some(m))
    }

    pub fn surface_options(&self) -> Result<SurfaceOptions> {
        if !(1..=terracover::surface::MAX_DEGREE).contains(&self.degree) {
            return Err(BadInput(format!(
                "--degree: must be between 1 and {}, got {}",
                terracover::surface::MAX_DEGREE,
                self.degree
            ))
            .into());
        }
        Ok(SurfaceOptions {
            degree: [self.degree, self.degree],
            mode: self.surface_mode.into(),
        })
    }

    /// Plans over `terrain`, then cuts and routes the plan around the
    /// `--no-fly` zones (if any).
    pub fn make_plan(&self, terrain: &Terrain, params: &PlanParams) -> Result<plan::Plan> {
        let _stage = Stage::new("plan", 0);
        let mut p = plan::run(terrain, params)?;
        if let Some(path) = &self.no_fly {
            let zones = geo::zone_file::read_zones(path, terrain.crs())?;
            plan::no_fly::apply(terrain, &mut p, zones, self.no_fly_margin, None)?;
        }
        Ok(p)
    }

    /// Reads the DEM and area and builds the terrain.
    pub fn terrain(&self) -> Result<Terrain> {
        let cell = self.dem_resolution()?;
        let read = Stage::new("read DEM", 0);
        let (dem, region) = load_dem_and_region(self.dem.as_deref(), self.area.as_deref())?;
        drop(read);
        let fit = Stage::new("surface", 0);
        let terrain = Terrain::build_region_with_cell(&dem, region, self.surface_options()?, cell)
            .map_err(|e| with_area_hint(e, self.area.as_deref(), &dem.crs, dem.bounds()))?;
        drop(fit);
        with_obstacles(terrain, self.obstacles.as_deref())
    }
}

/// Adds the obstacle surface at `path` (`--obstacles`), if any.
pub fn with_obstacles(terrain: Terrain, path: Option<&Path>) -> Result<Terrain> {
    let Some(p) = path else {
        return Ok(terrain);
    };
    let dsm = plan::dem_file::read_dsm_for(p, &terrain)
        .map_err(|e| anyhow::Error::new(e).context("--obstacles"))?;
    Ok(terrain.with_obstacles(&dsm)?)
}

impl PlanArgs {
    /// The obstacle surface flag, for commands that reload a plan's terrain.
    pub fn obstacles_path(&self) -> Option<&Path> {
        self.obstacles.as_deref()
    }
}

/// An area outside the DEM, with the hint that fits the area's format:
/// GeoJSON and KML are always WGS 84 (so the question is whether the DEM
/// covers the place), CSV is x, y in the DEM's CRS (so the question is the CRS).
/// The DEM's CRS is `crs` and its node bounds `bounds`.
fn with_area_hint(
    e: plan::PlanError,
    area: Option<&Path>,
    crs: &geo::Crs,
    bounds: [f64; 4],
) -> plan::PlanError {
    let plan::PlanError::OutsideDem { dem: name, msg } = e else {
        return e;
    };
    let ext = area
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let hint = match ext.as_deref() {
        Some("csv" | "txt") => format!(
            "a CSV area is x, y in the DEM's CRS ({crs}): are its coordinates in that CRS?"
        ),
        Some(_) => {
            let covers = lonlat_box(bounds, crs)
                .map(|b| format!(" (it covers lon {:.4}…{:.4}, lat {:.4}…{:.4})", b[0], b[2], b[1], b[3]))
                .unwrap_or_default();
            format!(
                "the area file is WGS 84 longitude/latitude (as GeoJSON and KML always are) and was reprojected to the DEM's CRS: is this the DEM of that place{covers}?"
            )
        }
        None => "the bundled area lies in the bundled DEM's Big Tujunga canyon: give --area for this DEM".into(),
    };
    plan::PlanError::OutsideDem {
        dem: name,
        msg: format!("{msg}; {hint}"),
    }
}

/// A box `b` in `crs` as WGS 84 [lon_min, lat_min, lon_max, lat_max] (its
/// four corners), or None for a local frame.
fn lonlat_box(b: [f64; 4], crs: &geo::Crs) -> Option<[f64; 4]> {
    let mut out = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for (x, y) in [(b[0], b[1]), (b[2], b[1]), (b[0], b[3]), (b[2], b[3])] {
        let [lon, lat] = geo::crs::to_lonlat(crs, x, y).ok()?;
        out = [
            out[0].min(lon),
            out[1].min(lat),
            out[2].max(lon),
            out[3].max(lat),
        ];
    }
    Some(out)
}

/// The DEM at `path`, or the bundled one.
pub fn load_dem(path: Option<&Path>) -> Result<Dem> {
    Ok(match path {
        Some(p) => dem::load(p)?,
        None => terracover::assets::dem()?,
    })
}

/// The DEM and the region (in the DEM's planning CRS), read as
/// [`load_dem_region_file`] reads them.
pub fn load_dem_and_region(
    dem_path: Option<&Path>,
    area_path: Option<&Path>,
) -> Result<(Dem, geo::Region)> {
    let (dem, region, _) = load_dem_region_file(dem_path, area_path)?;
    Ok((dem, region))
}

/// The DEM and the region (in the DEM's planning CRS), and the file when it
/// is read per area ([`plan::dem_file::DemFile`]): a GeoTIFF or ASC grid only
/// over the window the terrain keeps around the area, an XYZ file's points
/// or a LAS/LAZ cloud's ground points near the area fitted. Other formats, a
/// geographic DEM, or an area that is not inside a grid or the points are
/// read whole, so the errors stay as they were. The viewer keeps the file to
/// read the part each new area needs.
pub fn load_dem_region_file(
    dem_path: Option<&Path>,
    area_path: Option<&Path>,
) -> Result<(Dem, geo::Region, Option<plan::dem_file::DemFile>)> {
    let file = match dem_path {
        Some(p) => plan::dem_file::DemFile::open(p)?,
        None => None,
    };
    if let Some(f) = &file {
        if let Some((dem, region)) = area_window(f, area_path)? {
            return Ok((dem, region, file));
        }
    }
    let dem = load_dem(dem_path)?;
    let region = load_region(area_path, &dem)?;
    Ok((dem, region, file))
}

/// The part of `file` the area's terrain needs, with the region; None where
/// the area cannot be read, straddles a grid's edge or leaves an XYZ file's
/// points (the whole read then says why, in its own words); an error where
/// it misses a grid altogether.
fn area_window(
    file: &plan::dem_file::DemFile,
    area_path: Option<&Path>,
) -> Result<Option<(Dem, geo::Region)>> {
    let Ok(region) = window_region(area_path, &file.crs) else {
        return Ok(None);
    };
    let Some(grid) = &file.grid else {
        return Ok(file.points_window(region.bbox())?.map(|d| (d, region)));
    };
    // An area that misses the grid is refused from its header, in the words
    // a whole read would use: reading 10⁸ cells to say so took seconds.
    file.check_meets(region.bbox())
        .map_err(|e| with_area_hint(e, area_path, &grid.crs, grid.bounds()))?;
    match file.range_for(region.bbox()) {
        Some(range) => Ok(Some((dem::load_window(&file.path, range)?, region))),
        None => Ok(None),
    }
}

/// The DEM of a plan read the way it was when planned: the same window of a
/// GeoTIFF or ASC grid, or the same points of an XYZ file, so the terrain is
/// the plan's own.
pub fn reload_plan_dem(info: &plan::DemInfo, bbox: [f64; 4]) -> Result<Dem> {
    let p = Path::new(&info.path);
    if let Some([c0, r0, cols, rows]) = info.window {
        let range = dem::NodeRange {
            c0,
            r0,
            c1: c0 + cols,
            r1: r0 + rows,
        };
        return Ok(dem::load_window(p, range)?);
    }
    // Points and clouds: those near the area fitted again, as when planned.
    if let Some(f) = plan::dem_file::DemFile::open(p)?.filter(|f| f.grid.is_none()) {
        return Ok(f.read_for(bbox)?);
    }
    Ok(dem::load(p)?)
}

/// The region at `area_path` (holes and several parts allowed), or the
/// bundled area, in `crs`.
fn window_region(area_path: Option<&Path>, crs: &geo::Crs) -> Result<geo::Region> {
    Ok(match area_path {
        Some(a) => read_region_warned(a, crs)?,
        None => geo::Region::single(terracover::assets::area(crs)?),
    })
}

/// The region at `path`, with the reader's notes (a shapefile without a .prj
/// taken in the DEM's CRS, a missing .shx/.dbf) as warnings on stderr, each
/// once however often the file is read.
fn read_region_warned(path: &Path, crs: &geo::Crs) -> Result<geo::Region> {
    static SAID: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let (region, notes) = geo::area_file::read_region_noted(path, crs)?;
    let mut said = SAID.lock().unwrap_or_else(|e| e.into_inner());
    for n in notes {
        if !said.contains(&n) {
            eprintln!("warning: {n}");
            said.push(n);
        }
    }
    Ok(region)
}

/// The region at `path` (holes and several parts allowed), or the bundled
/// area, in `dem`'s planning CRS.
pub fn load_region(path: Option<&Path>, dem: &Dem) -> Result<geo::Region> {
    window_region(path, &plan::terrain::planning_crs(dem))
}

/// The flag that sets planner parameter `p` (the core names the parameter).
pub fn flag(p: plan::Param) -> &'static str {
    use plan::Param as P;
    match p {
        P::FrontOverlap => "--front-overlap",
        P::SideOverlap => "--side-overlap",
        P::Distance => "--distance",
        P::Speed => "--speed",
        P::Hover => "--hover",
        P::EdgeMargin => "--edge-margin",
        P::MinViews => "--min-views",
        P::GimbalPitch => "--gimbal-pitch",
        P::GimbalRoll => "--gimbal-roll",
        P::Bearing => "--bearing",
        P::Camera => "--camera",
        P::SensorWidth => "--sensor-mm (width)",
        P::SensorHeight => "--sensor-mm (height)",
        P::FocalLength => "--focal-mm",
        P::ImageSize => "--image-px",
        P::NoFly => "--no-fly",
        P::NoFlyMargin => "--no-fly-margin",
    }
}

/// The error and its causes on one line, each cause once: many library errors
/// already print their source in their own message (`cannot read DEM x: No
/// such file…`), and anyhow's `{:#}` would print it a second time. A planner
/// parameter is named by its flag.
pub fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let s = match cause.downcast_ref::<plan::PlanError>() {
            Some(plan::PlanError::Param { param, msg }) => format!("{}: {msg}", flag(*param)),
            _ => cause.to_string(),
        };
        if text.contains(&s) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&s);
    }
    text
}

/// Maps an error to the process exit code: 2 for bad input or usage, 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    let input = err.chain().any(|e| {
        e.is::<BadInput>()
            || e.is::<terracover::dem::DemError>()
            || e.is::<terracover::geo::GeoError>()
            || e.is::<terracover::plan::PlanError>()
            || e.is::<terracover::surface::SurfaceError>()
            || e.downcast_ref::<terracover::analysis::AnalysisError>()
                .is_some_and(|a| {
                    matches!(
                        a,
                        terracover::analysis::AnalysisError::Geo(
                            terracover::geo::GeoError::ObstaclesUncovered { .. }
                        )
                    )
                })
            || e.downcast_ref::<terracover::mission::MissionError>()
                .is_some_and(|m| m.is_input())
    });
    if input {
        2
    } else {
        1
    }
}

pub fn run(cli: Cli) -> Result<()> {
    // The viewer shows its own progress; bars on its terminal would be noise.
    #[cfg(feature = "gpu")]
    let viewer = matches!(cli.command, Some(Command::View(_)) | None);
    #[cfg(not(feature = "gpu"))]
    let viewer = false;
    if !viewer {
        progress::install();
    }
    let result = match cli.command {
        Some(Command::Plan(cmd)) => plan_cmd::run(&cmd),
        Some(Command::Analyze(cmd)) => analyze_cmd::run(&cmd),
        Some(Command::Export(cmd)) => export_cmd::run(&cmd),
        Some(Command::Upload(cmd)) => upload_cmd::run(&cmd),
        Some(Command::CheckFlight(cmd)) => check_flight_cmd::run(&cmd),
        Some(Command::Brief(cmd)) => brief_cmd::run(&cmd),
        #[cfg(feature = "gpu")]
        Some(Command::Render(cmd)) => render_cmd::run(&cmd),
        #[cfg(feature = "gpu")]
        Some(Command::Photos(cmd)) => photos_cmd::run(&cmd),
        #[cfg(feature = "gpu")]
        Some(Command::View(cmd)) => view_cmd::run(&cmd),
        #[cfg(feature = "gpu")]
        None => view_cmd::run(&view_cmd::ViewCmd {
            file: None,
            plan: PlanArgs::parse_from_defaults(),
        }),
        #[cfg(not(feature = "gpu"))]
        None => plan_cmd::run(&PlanCmd {
            plan: PlanArgs::parse_from_defaults(),
            checks: CheckArgs::default(),
            out: None,
        }),
    };
    result.map_err(analyze_cmd::name_flag)
}

impl PlanArgs {
    pub(crate) fn parse_from_defaults() -> PlanArgs {
        #[derive(Parser)]
        struct Wrap {
            #[command(flatten)]
            a: PlanArgs,
        }
        Wrap::parse_from(["terracover"]).a
    }
}
