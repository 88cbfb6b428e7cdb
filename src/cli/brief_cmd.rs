//! `terracover brief --plan plan.json -o brief.html`: the field briefing page
//! (terracover::brief), with the plan analysed again on its DEM so every
//! figure and picture on the page is measured, not copied from the plan.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use terracover::analysis::{self, profile};
use terracover::brief::{self, BriefInput, Picture};
use terracover::mission::{self, Mission};
use terracover::plan::{Plan, Terrain};
use terracover::plot::map::{self, MapInput, MapKind};

use super::analyze_cmd::{terrain_of, CheckArgs};
use super::mission_args::flagged;
use super::BadInput;

#[derive(Args, Debug)]
pub struct BriefCmd {
    /// The plan JSON to brief (from `plan -o` or `analyze --write-plan`).
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: PathBuf,
    /// The HTML page to write.
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: PathBuf,
    #[command(flatten)]
    pub checks: CheckArgs,
    /// Split the mission so each part flies at most this many minutes (as
    /// `export --battery-min`).
    #[arg(long, value_name = "MIN")]
    pub battery_min: Option<f64>,
    /// Embed this PNG as the 3D view (e.g. from `terracover render`) instead
    /// of rendering one.
    #[arg(long, value_name = "FILE")]
    pub view_png: Option<PathBuf>,
    /// Leave the 3D view out (no rendering).
    #[arg(long, conflicts_with = "view_png")]
    pub no_3d: bool,
}

pub fn run(cmd: &BriefCmd) -> Result<()> {
    let opts = cmd.checks.options()?;
    let p = &cmd.plan_file;
    let text =
        std::fs::read_to_string(p).map_err(|e| BadInput(format!("--plan {}: {e}", p.display())))?;
    let file = analysis::PlanFile::from_json(&text, &p.display().to_string())?;
    let terrain = terrain_of(&file)?;
    let mut plan = file.plan;
    let vias_in_file = plan.via.len();
    let a = analysis::analyze(&terrain, &mut plan, &opts)?;
    let (mission, mut note) = build_mission(&plan, &terrain, cmd.battery_min)?;
    if plan.via.len() != vias_in_file {
        let extra = format!(
            "the analysis inserted {} via point(s) that {} lacks: export and upload from `terracover analyze --plan {} --write-plan PLAN` so the aircraft flies them",
            plan.via.len().saturating_sub(vias_in_file),
            p.display(),
            p.display()
        );
        note = Some(note.map_or(extra.clone(), |n| format!("{n}; {extra}")));
    }
    let mut pictures = Vec::new();
    if let Some(view) = three_d(cmd, &plan, &terrain)? {
        pictures.push(view);
    }
    let crs = plan.crs.clone();
    let inp = MapInput {
        grid: &a.grid,
        area: &terrain.area,
        cells: &terrain.cells,
        crs: &crs,
        subtitle: format!(
            "{} photos, d = {:.1} m; {:.2} m cells",
            plan.waypoints.len(),
            plan.params.distance_m,
            a.grid.geom.cell_m
        ),
    };
    for (kind, title, caption) in [
        (
            MapKind::Overlap,
            "Coverage map",
            "photos that see each point of the area; red: seen by none",
        ),
        (
            MapKind::Gsd,
            "GSD map",
            "ground sampling distance of the best photo at each point",
        ),
    ] {
        pictures.push(Picture {
            title: title.into(),
            png: map::png_bytes(title, kind, &inp, 1000)?,
            caption: caption.into(),
        });
    }
    let parts: Vec<usize> = mission.as_ref().map_or(vec![0], |m| {
        m.parts.iter().map(|p| p.waypoints[0]).collect()
    });
    let prof = profile::profile(&terrain, &plan, &a.report.clearance, &parts);
    pictures.push(Picture {
        title: "Elevation and clearance profile".into(),
        png: terracover::plot::profile::png_bytes(
            "the profile",
            &prof,
            &plan.altitude.vertical_datum,
            1400,
            620,
        )?,
        caption: "along the flown path: ground, flight altitude, minimum-clearance band, AGL limit, photos, vias, battery parts".into(),
    });
    let page = brief::html(&BriefInput {
        plan: &plan,
        source: p.display().to_string(),
        report: &a.report,
        mission: mission.as_ref(),
        mission_note: note,
        pictures,
    });
    terracover::atomic::write(&cmd.out, page.as_bytes())
        .with_context(|| format!("writing the briefing to {}", cmd.out.display()))?;
    println!(
        "briefing written to {} ({} KiB, {} parts)",
        cmd.out.display(),
        page.len() / 1024,
        mission.as_ref().map_or(0, |m| m.parts.len())
    );
    super::analyze_cmd::fail_if_unsafe(&a.report)
}

/// The mission as export builds it by default (home under the first photo,
/// AMSL), split by flight time when asked; None with the reason when the plan
/// has no latitude/longitude.
fn build_mission(
    plan: &Plan,
    terrain: &Terrain,
    battery_min: Option<f64>,
) -> Result<(Option<Mission>, Option<String>)> {
    if !mission::export::has_latlon(plan) {
        return Ok((
            None,
            Some(format!(
                "no mission: the plan's CRS {} has no latitude/longitude",
                plan.crs
            )),
        ));
    }
    if let Some(m) = battery_min {
        if !(m.is_finite() && m > 0.0) {
            return Err(BadInput(format!(
                "--battery-min: must be a positive number of minutes, got {m}"
            ))
            .into());
        }
    }
    let home = mission::items::home_below_first(plan).map_err(flagged)?;
    let mut opt = mission::items::MissionOptions::new(home);
    let height = |x: f64, y: f64| terrain.ground_at(x, y);
    opt.terrain = Some(&height);
    opt.terrain_step_m = terrain.clearance_step();
    opt.split = true;
    opt.max_flight_s = battery_min.map(|m| m * 60.0);
    let m = mission::items::build(plan, &opt).map_err(flagged)?;
    Ok((Some(m), None))
}

/// The 3D view: the given PNG, or one rendered headless (gpu builds), or none.
fn three_d(cmd: &BriefCmd, plan: &Plan, terrain: &Terrain) -> Result<Option<Picture>> {
    if cmd.no_3d {
        return Ok(None);
    }
    if let Some(path) = &cmd.view_png {
        let png = std::fs::read(path)
            .map_err(|e| BadInput(format!("--view-png {}: {e}", path.display())))?;
        return Ok(Some(view_picture(png, &format!("from {}", path.display()))));
    }
    render_view(plan, terrain)
}

fn view_picture(png: Vec<u8>, how: &str) -> Picture {
    Picture {
        title: "3D view".into(),
        png,
        caption: format!("the terrain, path, photos and footprints ({how})"),
    }
}

#[cfg(feature = "gpu")]
fn render_view(plan: &Plan, terrain: &Terrain) -> Result<Option<Picture>> {
    use terracover::headless::{self, Headless, HeadlessOptions};
    let scene = terracover::scene::build(plan, terrain, &Default::default());
    let mut hl = Headless::new(terracover::render::BackendChoice::default(), false)?;
    let shot = hl.render(plan, &scene, &HeadlessOptions::default())?;
    let png = headless::encode_png(&shot.image)?;
    Ok(Some(view_picture(png, "rendered headless")))
}

#[cfg(not(feature = "gpu"))]
fn render_view(_plan: &Plan, _terrain: &Terrain) -> Result<Option<Picture>> {
    eprintln!(
        "note: this build has no renderer (feature gpu): the page has no 3D view; pass --view-png"
    );
    Ok(None)
}
