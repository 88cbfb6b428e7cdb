//! `terracover analyze`: measure a plan on the terrain (coverage, overlaps,
//! GSD, clearance, AGL, folding), write the report and the maps.
//!
//! Exit status: 1 when a safety check fails (a segment below the minimum
//! clearance, or above the maximum AGL), after writing every requested output
//! so the failure can be inspected; coverage gaps and folding are warnings
//! (exit 0): they cost image quality, not the aircraft.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use terracover::analysis::{self, raster, AnalysisOptions, ClearanceOptions, OverlayKind};
use terracover::plan::{self, Plan, Terrain};
use terracover::plot::map::{MapInput, MapKind};
use terracover::surface::SurfaceOptions;

use super::{BadInput, PlanArgs, H_SAFETY};

/// The flag of an analysis option the core's messages name by its field.
fn flag_of(param: &str) -> &str {
    match param {
        "cell_m" => "--cell",
        other => other,
    }
}

/// An analysis option error with the option's flag in place of its field name
/// (`cell_m: …` becomes `--cell: …`); any other error as it is.
pub fn name_flag(e: anyhow::Error) -> anyhow::Error {
    match e.downcast_ref::<analysis::AnalysisError>() {
        // Only the outermost error: a context around it keeps its text.
        Some(analysis::AnalysisError::Option { param, msg }) if e.chain().count() == 1 => {
            anyhow::anyhow!("{}: {msg}", flag_of(param))
        }
        _ => e,
    }
}

/// The analysis flags shared by `plan` and `analyze`.
#[derive(Args, Debug, Clone)]
pub struct CheckArgs {
    /// Coverage grid cell size, metres (default: a tenth of the footprint's smaller side).
    #[arg(long, value_name = "M")]
    pub cell: Option<f64>,
    /// Minimum clearance above the terrain along the whole path, metres.
    #[arg(help_heading = H_SAFETY, long, default_value_t = analysis::clearance::DEFAULT_MIN_CLEARANCE_M, value_name = "M")]
    pub min_clearance: f64,
    /// Maximum height above ground anywhere on the path, metres (a common legal limit).
    #[arg(help_heading = H_SAFETY, long, default_value_t = analysis::clearance::DEFAULT_MAX_AGL_M, value_name = "M")]
    pub max_agl: f64,
    /// Do not insert via waypoints: refuse a plan with a segment too low or
    /// too high instead (by default vias are inserted above the terrain where a
    /// segment is too low, and the takeoff and return legs follow the terrain
    /// where a level leg would break --max-agl).
    #[arg(help_heading = H_SAFETY, long, conflicts_with = "insert_waypoints")]
    pub no_insert_waypoints: bool,
    /// Accepted for old scripts and ignored: insertion is the default.
    #[arg(long, hide = true)]
    pub insert_waypoints: bool,
}

impl Default for CheckArgs {
    fn default() -> Self {
        CheckArgs {
            cell: None,
            min_clearance: analysis::clearance::DEFAULT_MIN_CLEARANCE_M,
            max_agl: analysis::clearance::DEFAULT_MAX_AGL_M,
            no_insert_waypoints: false,
            insert_waypoints: false,
        }
    }
}

impl CheckArgs {
    /// The analysis options, validated (each message names its flag).
    pub fn options(&self) -> Result<AnalysisOptions> {
        if let Some(c) = self.cell {
            if !(c.is_finite() && c > 0.0) {
                return Err(BadInput(format!(
                    "--cell: must be a positive number of metres, got {c}"
                ))
                .into());
            }
        }
        check_limits(self.min_clearance, self.max_agl)?;
        Ok(AnalysisOptions {
            coverage: analysis::CoverageOptions {
                cell_m: self.cell,
                ..Default::default()
            },
            clearance: ClearanceOptions {
                min_m: self.min_clearance,
                max_agl_m: self.max_agl,
                insert: !self.no_insert_waypoints,
                home: None,
            },
        })
    }
}

#[derive(Args, Debug)]
pub struct AnalyzeCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    /// Analyse this plan JSON (its DEM is reloaded from the plan's dem.path)
    /// instead of planning from the flags.
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: Option<PathBuf>,
    #[command(flatten)]
    pub checks: CheckArgs,
    /// Overlap count as a Float32 GeoTIFF in the planning CRS.
    #[arg(long, value_name = "FILE")]
    pub overlap_tif: Option<PathBuf>,
    /// Best-photo GSD (cm/px) as a Float32 GeoTIFF.
    #[arg(long, value_name = "FILE")]
    pub gsd_tif: Option<PathBuf>,
    /// Overlap count as a map PNG (title, colour bar, north arrow, scale bar, coordinates).
    #[arg(long, value_name = "FILE")]
    pub overlap_png: Option<PathBuf>,
    /// Best-photo GSD as a map PNG.
    #[arg(long, value_name = "FILE")]
    pub gsd_png: Option<PathBuf>,
    /// The most frontal view angle to the terrain normal as a map PNG.
    #[arg(long, value_name = "FILE")]
    pub view_angle_png: Option<PathBuf>,
    /// The elevation and clearance profile along the flown path as a PNG.
    #[arg(long, value_name = "FILE")]
    pub profile_png: Option<PathBuf>,
    /// Also split the profile's mission parts by flight time, as export
    /// --battery-min does (the parts over the item limit, as export --split
    /// writes them, are always marked).
    #[arg(long, value_name = "MIN", requires = "profile_png")]
    pub battery_min: Option<f64>,
    /// Write the report JSON here ("-" for stdout).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write the plan with its "coverage" (and any inserted via points) here.
    #[arg(long, value_name = "FILE")]
    pub write_plan: Option<PathBuf>,
}

/// The terrain a plan file was made on: its DEM reloaded, its area (already
/// in the planning CRS), its surface options.
/// Validates `--min-clearance` and `--max-agl` (shared by analyze and the
/// mission commands).
pub fn check_limits(min_clearance: f64, max_agl: f64) -> Result<()> {
    if !(min_clearance.is_finite() && min_clearance >= 0.0) {
        return Err(BadInput(format!(
            "--min-clearance: must be ≥ 0 m, got {min_clearance}"
        ))
        .into());
    }
    if !(max_agl.is_finite() && max_agl > min_clearance) {
        return Err(BadInput(format!(
            "--max-agl: must exceed --min-clearance ({min_clearance} m), got {max_agl}"
        ))
        .into());
    }
    Ok(())
}

pub fn terrain_of(file: &analysis::PlanFile) -> Result<Terrain> {
    terrain_of_with(file, None)
}

/// As [`terrain_of`], with the obstacle surface `obstacles` (`--obstacles`),
/// or else the one the plan was analysed with (its clearance report names it).
pub fn terrain_of_with(file: &analysis::PlanFile, obstacles: Option<&Path>) -> Result<Terrain> {
    let plan = &file.plan;
    let recorded = file
        .coverage
        .as_ref()
        .and_then(|c| c.clearance.obstacles.as_ref())
        .map(|o| PathBuf::from(&o.dsm.path));
    let terrain = terrain_without_obstacles(plan)?;
    match (obstacles, recorded) {
        (Some(p), _) => super::with_obstacles(terrain, Some(p)),
        (None, Some(p)) => super::with_obstacles(terrain, Some(&p)).with_context(|| {
            format!(
                "reloading the plan's obstacle surface {} (paths are relative to where the plan was made)",
                p.display()
            )
        }),
        (None, None) => Ok(terrain),
    }
}

/// The plan's terrain without its obstacles: its DEM (the same window of
/// it), region, surface options and surface cell.
pub(super) fn terrain_without_obstacles(plan: &Plan) -> Result<Terrain> {
    let region = plan.region()?;
    let dem = if plan.dem.path.starts_with("bundled:") {
        terracover::assets::dem()?
    } else {
        super::reload_plan_dem(&plan.dem, region.bbox()).with_context(|| {
            format!(
                "reloading the plan's DEM {} (paths are relative to where the plan was made)",
                plan.dem.path
            )
        })?
    };
    let opts = SurfaceOptions {
        degree: plan.surface.degree,
        mode: plan.surface.mode,
    };
    let cell = plan.dem.surface_cell_m.map(|c| c[0].max(c[1]));
    Ok(Terrain::build_region_with_cell(&dem, region, opts, cell)?)
}

pub fn run(cmd: &AnalyzeCmd) -> Result<()> {
    let opts = cmd.checks.options()?;
    let (terrain, mut plan) = match &cmd.plan_file {
        Some(p) => {
            if cmd.plan.dem.is_some() || cmd.plan.area.is_some() || cmd.plan.no_fly.is_some() {
                return Err(BadInput(
                    "--plan: give either a plan file or --dem/--area/--no-fly, not both (a plan file keeps the zones it was made around)".into(),
                )
                .into());
            }
            let text = std::fs::read_to_string(p)
                .map_err(|e| BadInput(format!("cannot read plan {}: {e}", p.display())))?;
            let file = analysis::PlanFile::from_json(&text, &p.display().to_string())?;
            (
                terrain_of_with(&file, cmd.plan.obstacles_path())?,
                file.plan,
            )
        }
        None => {
            let params = cmd.plan.params()?;
            let terrain = cmd.plan.terrain()?;
            let mut plan = cmd.plan.make_plan(&terrain, &params)?;
            plan::rules::added_by_rules(&terrain, &params, &mut plan)?;
            (terrain, plan)
        }
    };
    let t0 = std::time::Instant::now();
    let a = analysis::analyze(&terrain, &mut plan, &opts)?;
    let elapsed = t0.elapsed();
    let crs = plan.crs.clone();
    for (path, kind) in [
        (&cmd.overlap_tif, OverlayKind::Overlap),
        (&cmd.gsd_tif, OverlayKind::Gsd),
    ] {
        let Some(path) = path else { continue };
        let (geom, values) = raster::overlay_values(&a.grid, kind);
        raster::write_geotiff(path, &geom, &values, &crs)?;
        println!("wrote {}", path.display());
    }
    let map_input = MapInput {
        grid: &a.grid,
        area: &terrain.area,
        cells: &terrain.cells,
        crs: &crs,
        subtitle: format!(
            "{} photos, d = {:.1} m, overlap {:.2}/{:.2} planned; {:.2} m cells; {}",
            plan.waypoints.len(),
            plan.params.distance_m,
            plan.params.front_overlap,
            plan.params.side_overlap,
            a.grid.geom.cell_m,
            plan.dem.path
        ),
    };
    for (path, kind) in [
        (&cmd.overlap_png, MapKind::Overlap),
        (&cmd.gsd_png, MapKind::Gsd),
        (&cmd.view_angle_png, MapKind::ViewAngle),
    ] {
        let Some(path) = path else { continue };
        terracover::plot::map::write_png(path, kind, &map_input, 1100)?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &cmd.profile_png {
        let parts = part_starts(&plan, &terrain, cmd.battery_min)?;
        let prof = analysis::profile::profile(&terrain, &plan, &a.report.clearance, &parts);
        terracover::plot::profile::write_png(
            path,
            &prof,
            &plan.altitude.vertical_datum,
            1400,
            620,
        )?;
        println!("wrote {}", path.display());
    }
    let json = serde_json::to_string_pretty(&a.report).context("serialising the report")?;
    match cmd.out.as_deref() {
        Some(p) if p == Path::new("-") => println!("{json}"),
        Some(p) => {
            terracover::atomic::write(p, format!("{json}\n").as_bytes())
                .with_context(|| format!("writing the report to {}", p.display()))?;
            println!("report written to {}", p.display());
        }
        None => {}
    }
    if let Some(p) = &cmd.write_plan {
        let file = analysis::PlanFile::new(plan.clone(), Some(a.report.clone()));
        let json = serde_json::to_string_pretty(&file).context("serialising the plan")?;
        terracover::atomic::write(p, format!("{json}\n").as_bytes())
            .with_context(|| format!("writing the plan to {}", p.display()))?;
        println!("plan written to {}", p.display());
    }
    let summary = a.report.summary();
    if cmd.out.as_deref() == Some(Path::new("-")) {
        eprint!("{summary}");
    } else {
        print!("{summary}");
    }
    eprintln!(
        "analysed {} photos on a {:.2} m grid of {} cells ({} inside the area) in {:.0} ms",
        plan.waypoints.len(),
        a.grid.geom.cell_m,
        a.grid.geom.len(),
        a.grid.inside.iter().filter(|&&i| i).count(),
        elapsed.as_secs_f64() * 1e3
    );
    fail_if_unsafe(&a.report)
}

/// The first photo of each mission part, split as `export --split` splits
/// it (over the default item limit; with `battery_min`, also so each part
/// flies at most that many minutes; home under the first photo), so the
/// profile's part boundaries are the exported files'. `[0]` for a plan with
/// no latitude/longitude when no battery limit is asked for.
fn part_starts(plan: &Plan, terrain: &Terrain, battery_min: Option<f64>) -> Result<Vec<usize>> {
    if let Some(min) = battery_min {
        if !(min.is_finite() && min > 0.0) {
            return Err(BadInput(format!(
                "--battery-min: must be a positive number of minutes, got {min}"
            ))
            .into());
        }
    }
    if !terracover::mission::export::has_latlon(plan) {
        if battery_min.is_none() {
            return Ok(vec![0]);
        }
        return Err(BadInput(format!(
            "--battery-min: the mission is split on latitude/longitude, which a plan in {} has not",
            plan.crs
        ))
        .into());
    }
    match terracover::mission::parts::export_parts(terrain, plan, battery_min.map(|m| m * 60.0)) {
        Ok(parts) => Ok(parts),
        // The profile does not need the mission; only the split asked for does.
        Err(e) if battery_min.is_none() => {
            let e = super::mission_args::flagged(e);
            eprintln!(
                "warning: the profile marks no mission parts: the mission cannot be built ({e})"
            );
            Ok(vec![0])
        }
        Err(e) => Err(super::mission_args::flagged(e)),
    }
}

/// The loud failure of a plan that must not be flown.
pub fn fail_if_unsafe(r: &analysis::CoverageReport) -> Result<()> {
    if r.safe() {
        return Ok(());
    }
    let mut failures = r.clearance.failures();
    failures.extend(r.no_fly.iter().flat_map(|n| n.failures()));
    bail!(
        "the plan is not safe to fly:\n  {}\n{}",
        failures.join("\n  "),
        r.clearance.advice().join("\n")
    )
}
