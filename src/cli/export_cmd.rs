//! `terracover export`: the mission as .waypoints, .plan, KML, GeoJSON or CSV.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use terracover::mission::{self, MissionError};

use super::mission_args::{self, MissionArgs};
use super::PlanArgs;

#[derive(Args, Debug)]
pub struct ExportCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub mission: MissionArgs,
    /// Output format: waypoints (QGC WPL 110), plan (QGroundControl), kml, geojson, csv.
    #[arg(long, value_parser = ["waypoints", "plan", "kml", "geojson", "csv"], value_name = "FORMAT")]
    pub format: String,
    /// Output file (split missions get -part1, -part2 … before the extension).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: PathBuf,
}

/// `name.ext` → `name-partN.ext`.
pub fn part_path(p: &Path, n: usize) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}-part{n}.{}", e.to_string_lossy()),
        None => format!("{stem}-part{n}"),
    };
    p.with_file_name(name)
}

fn write(path: &Path, text: &str) -> Result<()> {
    terracover::atomic::write(path, text.as_bytes())
        .with_context(|| format!("-o {}: writing the {} file", path.display(), "mission"))
}

pub fn run(cmd: &ExportCmd) -> Result<()> {
    let loaded = mission_args::load(&cmd.mission, &cmd.plan)?;
    let plan = &loaded.plan;
    let fmt = cmd.format.as_str();
    // A plan on a local DEM has no lat/lon: only CSV (x, y) can be written.
    let no_ll = plan
        .waypoints
        .iter()
        .any(|w| w.lat.is_none() || w.lon.is_none());
    if no_ll {
        if fmt == "csv" {
            write(&cmd.out, &mission::csv::write(plan, None))?;
            println!(
                "altitudes AMSL ({}); no lat/lon: the plan's CRS is {}",
                plan.altitude.vertical_datum, plan.crs
            );
            println!(
                "{} waypoints written to {} (x, y only)",
                plan.waypoints.len(),
                cmd.out.display()
            );
            return Ok(());
        }
        return Err(MissionError::NoLatLon {
            what: format!("--format {fmt}"),
            crs: plan.crs.label(),
        }
        .into());
    }
    let home = mission_args::home(&cmd.mission, &loaded)?;
    let mut opt = cmd.mission.options(home)?;
    let height = |x: f64, y: f64| {
        loaded
            .terrain
            .as_ref()
            .and_then(|t| t.surface.height_at(x, y))
    };
    if loaded.terrain.is_some() {
        opt.terrain = Some(&height);
    }
    if matches!(fmt, "kml" | "geojson" | "csv") {
        // Viewing formats hold the photo waypoints, not autopilot items: no limit applies.
        opt.max_items = u16::MAX as usize;
        opt.max_flight_s = None;
    }
    let m = mission::build(plan, &opt)?;
    println!("plan             {}", loaded.source);
    print!("{}", mission_args::describe(&m));
    let many = m.parts.len() > 1;
    match fmt {
        "kml" | "geojson" | "csv" => {
            let text = match fmt {
                "kml" => mission::kml::write(plan, &m)?,
                "geojson" => mission::geojson::write(plan, &m)?,
                _ => mission::csv::write(plan, Some(&m)),
            };
            write(&cmd.out, &text)?;
            println!(
                "{} waypoints written to {}",
                plan.waypoints.len(),
                cmd.out.display()
            );
        }
        _ => {
            for (i, part) in m.parts.iter().enumerate() {
                let path = if many {
                    part_path(&cmd.out, i + 1)
                } else {
                    cmd.out.clone()
                };
                let text = if fmt == "waypoints" {
                    mission::wpl::write(&part.items)
                } else {
                    let label = format!("{}/{}", i + 1, m.parts.len());
                    mission::qgc::write(&m, part, plan.params.speed_m_s, &label)
                };
                write(&path, &text)?;
                println!("{} items written to {}", part.items.len(), path.display());
            }
            if fmt == "waypoints" {
                println!("note: QGC WPL has no field for the frame or datum; the items carry frame {} and altitudes in the datum above", m.frame.mav_frame());
            }
        }
    }
    Ok(())
}
