//! `terracover view [DEM] [--area FILE]` (and `terracover` alone): the
//! interactive viewer window. With no display it fails with exit code 1 and
//! points to `terracover render` and `terracover plan`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use terracover::app::{state::ObstacleSource, window, ViewerState};
use terracover::scene::SceneOptions;

use super::{load_dem_region_file, BadInput, PlanArgs};

#[derive(Args, Debug)]
pub struct ViewCmd {
    /// DEM file to open (same as --dem); the bundled one if absent.
    #[arg(value_name = "DEM")]
    pub file: Option<PathBuf>,
    #[command(flatten)]
    pub plan: PlanArgs,
}

pub fn run(cmd: &ViewCmd) -> Result<()> {
    // Say so before any file work when there is nowhere to show a window.
    if !window::display_available() {
        return Err(window::WindowError::NoDisplay.into());
    }
    let dem_path = match (&cmd.file, &cmd.plan.dem) {
        (Some(_), Some(_)) => {
            return Err(BadInput("give the DEM once: as an argument or with --dem".into()).into())
        }
        (a, b) => a.clone().or(b.clone()),
    };
    if cmd
        .plan
        .dem_resolution
        .as_deref()
        .is_some_and(|r| r != "native")
    {
        return Err(BadInput(
            "--dem-resolution: the viewer fits the surface on the DEM's own cell; use it with `terracover plan` (and export/render its plan)".into(),
        )
        .into());
    }
    let params = cmd.plan.params()?;
    let surface = cmd.plan.surface_options()?;
    // Holes and several parts as `terracover plan --area` reads them; the
    // DEM only over the area's window (a grid) or near it (points).
    let (dem, region, file) = load_dem_region_file(dem_path.as_deref(), cmd.plan.area.as_deref())?;
    let mut state = ViewerState::new_region(dem, region, surface, params, SceneOptions::default())
        .map_err(|e| BadInput(e.to_string()))?
        .with_dem_file(file);
    if let Some(p) = &cmd.plan.obstacles {
        // A grid is read over each terrain's window, as `plan --obstacles` reads it.
        let crs = terracover::plan::terrain::planning_crs(&state.dem);
        let dsm = ObstacleSource::open(p, &crs)
            .map_err(|e| anyhow::Error::new(e).context("--obstacles"))?;
        if !state.use_obstacles(Some(dsm)) {
            return Err(BadInput(state.error.clone().unwrap_or_default()).into());
        }
    }
    // The zones re-plan through the same path as `terracover plan --no-fly`.
    if !state.set_no_fly_margin(cmd.plan.no_fly_margin) {
        return Err(BadInput(state.error.clone().unwrap_or_default()).into());
    }
    if let Some(p) = &cmd.plan.no_fly {
        if !state.load_zones(p) {
            return Err(BadInput(state.error.clone().unwrap_or_default()).into());
        }
        // A zone over home or cutting a photo off: say so before the window.
        if let Some(e) = &state.plan_error {
            return Err(BadInput(format!("--no-fly: {e}")).into());
        }
    }
    window::run(state).map_err(readable)?;
    Ok(())
}

/// The window error as a person reads it: winit's messages carry the path of
/// its own source file ("os error at /root/.cargo/…/mod.rs:788: Failed to
/// open connection to X server"), which says nothing to a user; this drops it
/// and says which display did not answer and what to do instead.
fn readable(e: window::WindowError) -> anyhow::Error {
    let window::WindowError::Eframe(msg) = &e else {
        return e.into();
    };
    let cause = strip_source_paths(msg);
    let display = ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .find_map(|v| {
            std::env::var(v)
                .ok()
                .filter(|s| !s.is_empty())
                .map(|s| format!("{v}={s}"))
        })
        .unwrap_or_else(|| "the display".into());
    anyhow::anyhow!(
        "the viewer window cannot open on {display}: {cause}; is the display server running and reachable? Without one, render a PNG with `terracover render -o view.png` (add --ui for the panels)"
    )
}

/// `msg` without " at /some/path.rs:123:"-style source locations.
fn strip_source_paths(msg: &str) -> String {
    let mut out = String::new();
    let mut rest = msg;
    while let Some(i) = rest.find(" at /") {
        let tail = &rest[i + 4..];
        // The location ends at the ".rs:LINE:" (or ".rs:LINE") after the path.
        let Some(rs) = tail.find(".rs:") else { break };
        let digits = tail[rs + 4..]
            .bytes()
            .take_while(u8::is_ascii_digit)
            .count();
        if digits == 0 || tail[..rs].contains(' ') {
            out.push_str(&rest[..i + 4]);
            rest = tail;
            continue;
        }
        out.push_str(&rest[..i]);
        let mut end = rs + 4 + digits;
        if tail[end..].starts_with(':') {
            end += 1;
        }
        rest = &tail[end..];
        if !out.ends_with(':') && !rest.starts_with(':') {
            out.push(':');
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn source_paths_are_dropped() {
        let m = "winit EventLoopError: os error at /root/.cargo/registry/src/x/winit-0.30.13/src/platform_impl/linux/mod.rs:788: Failed to open connection to X server";
        assert_eq!(
            super::strip_source_paths(m),
            "winit EventLoopError: os error: Failed to open connection to X server"
        );
        assert_eq!(super::strip_source_paths("plain text"), "plain text");
        assert_eq!(
            super::strip_source_paths("look at /tmp/file please"),
            "look at /tmp/file please"
        );
    }
}
