//! `terracover view [DEM] [--area FILE]` (and `terracover` alone): the
//! interactive viewer window. With no display it fails with exit code 1 and
//! points to `terracover render` and `terracover plan`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use terracover::app::{window, ViewerState};
use terracover::scene::SceneOptions;

use super::{load_area, load_dem, BadInput, PlanArgs};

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
    let params = cmd.plan.params()?;
    let surface = cmd.plan.surface_options()?;
    let dem = load_dem(dem_path.as_deref())?;
    let area = load_area(cmd.plan.area.as_deref(), &dem)?;
    let state =
        ViewerState::new(dem, area, surface, params, SceneOptions::default()).map_err(BadInput)?;
    window::run(state)?;
    Ok(())
}
