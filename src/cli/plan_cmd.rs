//! `terracover plan`: plan a survey, print the summary, write the plan JSON.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use terracover::analysis::PlanFile;
use terracover::plan;
use terracover::progress::Stage;

use super::{analyze_cmd, CheckArgs, PlanArgs};

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct PlanCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    #[command(flatten)]
    pub checks: CheckArgs,
    /// Write the plan JSON here ("-" for stdout).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(cmd: &PlanCmd) -> Result<()> {
    let params = cmd.plan.params()?;
    let terrain = cmd.plan.terrain()?;
    let opts = cmd.checks.options()?;
    let mut plan = cmd.plan.make_plan(&terrain, &params)?;
    {
        let _stage = Stage::new("rules", 0);
        plan::rules::added_by_rules(&terrain, &params, &mut plan)?;
    }
    // The analysis goes into the JSON as "coverage"; an unsafe plan is not written.
    let stage = Stage::new("analysis", 0);
    let a = terracover::analysis::analyze(&terrain, &mut plan, &opts)?;
    drop(stage);
    let plan = PlanFile::new(plan, Some(a.report));
    if let Some(c) = &plan.coverage {
        if !c.safe() {
            eprint!("{}", summary(&plan));
            analyze_cmd::fail_if_unsafe(c)?;
        }
    }
    let _write = Stage::new("write plan", 0);
    let json = serde_json::to_string_pretty(&plan).context("serialising the plan")?;
    match cmd.out.as_deref() {
        Some(p) if p == Path::new("-") => {
            let mut out = std::io::stdout().lock();
            out.write_all(json.as_bytes())?;
            out.write_all(b"\n")?;
            eprint!("{}", summary(&plan));
        }
        Some(p) => {
            terracover::atomic::write(p, format!("{json}\n").as_bytes())
                .with_context(|| format!("writing the plan to {}", p.display()))?;
            print!("{}", summary(&plan));
            println!("plan written to {}", p.display());
        }
        None => print!("{}", summary(&plan)),
    }
    Ok(())
}

/// The human summary of a plan.
pub fn summary(file: &PlanFile) -> String {
    use std::fmt::Write as _;
    let plan = &file.plan;
    let p = &plan.params;
    let s = &plan.stats;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "DEM       {} ({}, {}×{} samples)",
        plan.dem.path, plan.dem.crs, plan.dem.size[0], plan.dem.size[1]
    );
    if let Some([c0, r0, cols, rows]) = plan.dem.window {
        let _ = writeln!(
            o,
            "DEM read  window of {cols}×{rows} samples from column {c0}, row {r0} \
             (the area's box + {:.0} m margin), cell {:.2}×{:.2} m",
            terracover::plan::terrain::MARGIN_M,
            plan.dem.cell_m[0],
            plan.dem.cell_m[1]
        );
    }
    if let Some([sx, sy]) = plan.dem.surface_cell_m {
        let _ = writeln!(
            o,
            "surface   fitted on a {sx:.2}×{sy:.2} m grid: the {:.2} m DEM block-averaged \
             (--dem-resolution: by default a tenth of the footprint's smaller side; `native` keeps \
             the DEM's cell); clearance checked against the full DEM",
            plan.dem.cell_m[0].max(plan.dem.cell_m[1])
        );
    }
    let _ = writeln!(
        o,
        "planning  {} (metres); altitudes {} ({})",
        plan.crs, plan.altitude.frame, plan.altitude.vertical_datum
    );
    let _ = writeln!(
        o,
        "surface   B-spline degree {}×{}, {}",
        plan.surface.degree[0],
        plan.surface.degree[1],
        plan.surface.mode.label()
    );
    let _ = writeln!(
        o,
        "camera    {} {}×{} mm, f {} mm, {}×{} px",
        p.camera.name,
        p.camera.sensor_width_mm,
        p.camera.sensor_height_mm,
        p.camera.focal_length_mm,
        p.camera.image_width_px,
        p.camera.image_height_px
    );
    let _ = writeln!(
        o,
        "photo     d = {:.2} m, footprint {:.2} × {:.2} m, GSD {:.3} cm/px, overlap front {:.3} side {:.3}",
        p.distance_m, p.footprint_width_m, p.footprint_length_m, p.gsd_cm, p.front_overlap, p.side_overlap
    );
    let _ = writeln!(
        o,
        "area      {:.0} m², {} convex cell(s) planned one by one",
        s.area_m2,
        plan.cells.len()
    );
    for (i, c) in plan.cells.iter().enumerate() {
        let _ = writeln!(
            o,
            "  cell {i}: width {:.1} m, lines at bearing {:.1}°, {} line(s) {:.2}–{:.2} m apart (mean {:.2}){}",
            c.width_m,
            c.line_bearing_deg,
            c.lines,
            c.line_spacing_min_m,
            c.line_spacing_max_m,
            c.line_spacing_m,
            if c.extra_lines > 0 {
                format!(" ({} beyond the paper's n1)", c.extra_lines)
            } else {
                String::new()
            }
        );
    }
    let _ = writeln!(
        o,
        "path      {} lines, {} waypoints/photos, {} turns, {:.0} m, about {:.0} min at {} m/s",
        s.lines,
        s.waypoints,
        s.turns,
        s.path_length_m,
        s.flight_time_s / 60.0,
        p.speed_m_s
    );
    if let Some(r) = &s.added_by_rules {
        let _ = writeln!(
            o,
            "rules     --min-views {}: {:+} photos, {:+} lines, {:+.1} min; seam overlap: {:+} photos, {:+.1} min",
            p.min_views,
            r.min_views.photos,
            r.min_views.lines,
            r.min_views.flight_time_s / 60.0,
            r.seams.photos,
            r.seams.flight_time_s / 60.0
        );
    }
    let _ = writeln!(
        o,
        "height    {:.1}–{:.1} m above the terrain below each air point",
        s.min_agl_m, s.max_agl_m
    );
    for w in &plan.warnings {
        let _ = writeln!(o, "warning   {w}");
    }
    if let Some(c) = &file.coverage {
        o.push_str(&c.summary());
    }
    o
}
