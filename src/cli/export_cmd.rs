//! `terracover export`: the mission as .waypoints, .plan, KML, GeoJSON or CSV.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use terracover::mission::export::{export, Format};
use terracover::mission::{self, MissionError};

use super::mission_args::{self, MissionArgs};
use super::values::FormatArg;
use super::PlanArgs;

#[derive(Args, Debug)]
pub struct ExportCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub mission: MissionArgs,
    /// Output format: waypoints (QGC WPL 110), plan (QGroundControl), kml, geojson, csv.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub format: FormatArg,
    /// Output file (split missions get -part1, -part2 … before the extension).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: PathBuf,
}

pub fn run(cmd: &ExportCmd) -> Result<()> {
    let loaded = mission_args::load(&cmd.mission, &cmd.plan)?;
    let plan = &loaded.plan;
    let format = cmd.format.0;
    // A plan on a local DEM has no lat/lon: only CSV (x, y) can be written.
    if !mission::export::has_latlon(plan) && format == Format::Csv {
        let w = mission::export::xy_csv(plan, &cmd.out)?;
        println!(
            "altitudes AMSL ({}); no lat/lon: the plan's CRS is {}",
            plan.altitude.vertical_datum, plan.crs
        );
        println!(
            "{} waypoints written to {} (x, y only)",
            w.files[0].1,
            cmd.out.display()
        );
        return Ok(());
    }
    if !mission::export::has_latlon(plan) {
        return Err(MissionError::NoLatLon {
            what: format!("--format {}", format.name()),
            crs: plan.crs.label(),
        }
        .into());
    }
    let home = mission_args::home(&cmd.mission, &loaded)?;
    let mut opt = cmd.mission.options(home)?;
    let height = |x: f64, y: f64| loaded.terrain.as_ref().and_then(|t| t.ground_at(x, y));
    if loaded.terrain.is_some() {
        opt.terrain = Some(&height);
    }
    mission_args::terrain_options(&loaded, &mut opt);
    // Errors name the file (`writing PATH`) or the option at fault.
    let stage = terracover::progress::Stage::new("export", 0);
    let written = export(plan, format, &cmd.out, opt).map_err(mission_args::flagged)?;
    drop(stage);
    println!("plan             {}", loaded.source);
    if let Some(m) = &written.mission {
        print!("{}", mission_args::describe(m));
    }
    let unit = if format.is_viewing() {
        "waypoints"
    } else {
        "items"
    };
    for (path, n) in &written.files {
        println!("{n} {unit} written to {}", path.display());
    }
    if format == Format::Waypoints {
        if let Some(m) = &written.mission {
            println!("note: QGC WPL has no field for the frame or datum; the items carry frame {} and altitudes in the datum above", m.frame.mav_frame());
        }
    }
    Ok(())
}
