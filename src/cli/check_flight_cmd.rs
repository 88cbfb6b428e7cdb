//! `terracover check-flight`: the flight's dataflash log against its plan,
//! per photo (taken, position, altitude, mount and heading errors), the
//! coverage the logged poses achieved, and the plan of the photos to reshoot.
//!
//! Exit status: 0 when every photo was taken within tolerance; 1 when one was
//! missed or out of tolerance (after writing the report and the reshoot
//! plan); 2 on bad input (an unreadable plan or log, a bad flag).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;

use terracover::analysis::{self, CoverageReport};
use terracover::flightlog::{self, check};

use super::analyze_cmd::{terrain_of, CheckArgs};
use super::BadInput;

#[derive(Args, Debug)]
pub struct CheckFlightCmd {
    /// The plan that was flown (terracover plan -o).
    #[arg(long = "plan", value_name = "FILE")]
    pub plan: PathBuf,
    /// The flight's ArduPilot dataflash log (.BIN).
    #[arg(long = "log", value_name = "FILE")]
    pub log: PathBuf,
    /// Write the report JSON here ("-" for stdout).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write a plan of the photos missed or out of tolerance here (none is
    /// written when there are none); export or upload it as any plan.
    #[arg(long, value_name = "FILE")]
    pub reshoot: Option<PathBuf>,
    /// Largest horizontal distance of a trigger from its air point, metres.
    #[arg(long, default_value_t = 0.5, value_name = "M")]
    pub tol_position: f64,
    /// Largest altitude error, metres.
    #[arg(long, default_value_t = 0.5, value_name = "M")]
    pub tol_altitude: f64,
    /// Largest gimbal pitch or roll error, degrees.
    #[arg(long, default_value_t = 1.0, value_name = "DEG")]
    pub tol_mount: f64,
    /// Largest heading error, degrees.
    #[arg(long, default_value_t = 3.0, value_name = "DEG")]
    pub tol_heading: f64,
    /// A trigger further than this from every remaining air point is not a photo of the plan, metres.
    #[arg(long, default_value_t = 5.0, value_name = "M")]
    pub match_radius: f64,
    #[command(flatten)]
    pub checks: CheckArgs,
}

#[derive(Serialize)]
struct Report<'a> {
    format: &'static str,
    version: u32,
    plan: String,
    log: String,
    ok: bool,
    #[serde(flatten)]
    check: &'a check::FlightCheck,
    /// The analysis of the photos taken at their logged poses.
    achieved_coverage: Option<CoverageReport>,
    /// The analysis of the plan as planned.
    planned_coverage: Option<CoverageReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reshoot: Option<ReshootInfo>,
}

#[derive(Serialize)]
struct ReshootInfo {
    path: String,
    /// Indices in the original plan, in the order of the reshoot mission.
    photos: Vec<usize>,
    /// Via points inserted so the reshoot path clears the terrain.
    via_points: usize,
    safe: bool,
}

fn read_plan(p: &Path) -> Result<analysis::PlanFile> {
    let text = std::fs::read_to_string(p)
        .map_err(|e| BadInput(format!("cannot read plan {}: {e}", p.display())))?;
    Ok(analysis::PlanFile::from_json(
        &text,
        &p.display().to_string(),
    )?)
}

fn write_json<T: Serialize>(path: &Path, v: &T, what: &str) -> Result<()> {
    let json =
        serde_json::to_string_pretty(v).with_context(|| format!("serialising the {what}"))?;
    terracover::atomic::write(path, format!("{json}\n").as_bytes())
        .with_context(|| format!("writing the {what} to {}", path.display()))
}

fn seen(r: &Option<CoverageReport>, k: &str) -> String {
    r.as_ref()
        .and_then(|r| r.seen_by_at_least.get(k))
        .map_or("—".into(), |f| format!("{:.1} %", f * 100.0))
}

/// The flag of a [`check::Tolerances`] field.
fn tol_flag(param: &str) -> &str {
    match param {
        "position_m" => "--tol-position",
        "altitude_m" => "--tol-altitude",
        "mount_deg" => "--tol-mount",
        "heading_deg" => "--tol-heading",
        "match_radius_m" => "--match-radius",
        other => other,
    }
}

pub fn run(cmd: &CheckFlightCmd) -> Result<()> {
    let opts = cmd.checks.options()?;
    let tol = check::Tolerances {
        position_m: cmd.tol_position,
        altitude_m: cmd.tol_altitude,
        mount_deg: cmd.tol_mount,
        heading_deg: cmd.tol_heading,
        match_radius_m: cmd.match_radius,
    };
    tol.validate().map_err(|e| match e {
        check::CheckError::Tolerance { param, msg } => {
            BadInput(format!("{}: {msg}", tol_flag(param)))
        }
        e => BadInput(e.to_string()),
    })?;
    let file = read_plan(&cmd.plan)?;
    let plan = file.plan.clone();
    let log = flightlog::read(&cmd.log).map_err(|e| BadInput(e.to_string()))?;
    let (fc, mut flown) = check::compare(&plan, &log, &tol).map_err(|e| match e {
        check::CheckError::Input(m) => BadInput(m).into(),
        e => anyhow::Error::from(e),
    })?;
    let terrain = terrain_of(&file)?;
    // Coverage only: the path between logged poses is not a path to fly, so
    // no via points are inserted into it.
    let mut cov_opts = opts;
    cov_opts.clearance.insert = false;
    let achieved_coverage = if flown.waypoints.is_empty() {
        None
    } else {
        Some(analysis::analyze(&terrain, &mut flown, &cov_opts)?.report)
    };
    let mut planned = plan.clone();
    let planned_coverage = Some(analysis::analyze(&terrain, &mut planned, &cov_opts)?.report);

    let mut reshoot_info = None;
    if let Some(path) = &cmd.reshoot {
        match check::reshoot(&plan, &fc) {
            Some(mut rp) => {
                // The reshoot's path joins photos that were not neighbours:
                // it is checked against the terrain, with via points where low.
                let mut o = opts;
                o.clearance.insert = true;
                let a = analysis::analyze(&terrain, &mut rp, &o)?;
                let file = analysis::PlanFile::new(rp.clone(), Some(a.report.clone()));
                write_json(path, &file, "reshoot plan")?;
                println!(
                    "reshoot plan: {} photo(s), {} via point(s), written to {}",
                    rp.waypoints.len(),
                    rp.via.len(),
                    path.display()
                );
                reshoot_info = Some(ReshootInfo {
                    path: path.display().to_string(),
                    photos: fc.reshoot_indices(),
                    via_points: rp.via.len(),
                    safe: a.report.safe(),
                });
            }
            None => {
                // A stale reshoot plan from an earlier check must not be flown.
                if path.exists() {
                    std::fs::remove_file(path)
                        .with_context(|| format!("removing the old {}", path.display()))?;
                }
                println!("nothing to reshoot; no reshoot plan written");
            }
        }
    }
    let report = Report {
        format: "terracover-flight-check",
        version: 1,
        plan: cmd.plan.display().to_string(),
        log: cmd.log.display().to_string(),
        ok: fc.ok(),
        check: &fc,
        achieved_coverage,
        planned_coverage,
        reshoot: reshoot_info,
    };
    let to_stdout = cmd.out.as_deref() == Some(Path::new("-"));
    match cmd.out.as_deref() {
        Some(_) if to_stdout => {
            let json = serde_json::to_string_pretty(&report).context("serialising the report")?;
            println!("{json}");
        }
        Some(p) => {
            write_json(p, &report, "report")?;
            println!("report written to {}", p.display());
        }
        None => {}
    }
    let mut s = fc.summary();
    s += &format!(
        "coverage (seen by ≥1 / ≥2 photos): planned {} / {}, achieved {} / {}\n",
        seen(&report.planned_coverage, "1"),
        seen(&report.planned_coverage, "2"),
        seen(&report.achieved_coverage, "1"),
        seen(&report.achieved_coverage, "2"),
    );
    if to_stdout {
        eprint!("{s}");
    } else {
        print!("{s}");
    }
    if let Some(r) = &report.reshoot {
        if !r.safe {
            bail!(
                "the reshoot plan {} does not pass the clearance/AGL check even with via points; do not fly it as is",
                r.path
            );
        }
    }
    if !fc.ok() {
        bail!(
            "{} photo(s) missed and {} out of tolerance{}",
            fc.missed,
            fc.out_of_tolerance,
            if cmd.reshoot.is_some() {
                ""
            } else {
                " (write a plan of them with --reshoot FILE)"
            }
        );
    }
    Ok(())
}
