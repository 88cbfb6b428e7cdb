//! `terracover render`: plan (or load a plan) and write a PNG of its 3D
//! scene, with no display needed.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use terracover::analysis::OverlayKind;
use terracover::dem::Dem;
use terracover::geo::Region;
use terracover::headless::{self, CameraSpec, Headless, HeadlessOptions};
use terracover::plan::{Plan, Terrain};
use terracover::render::BackendChoice;
use terracover::scene::{self, LayerId, SceneOptions, Visibility};
use terracover::surface::SurfaceOptions;

use super::values::{BackendArg, OverlayArg, ViewArg};
use super::{load_dem, load_dem_and_region, BadInput, PlanArgs};

#[derive(Args, Debug)]
pub struct RenderCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    /// Render this plan JSON (from `plan -o`) instead of planning; its DEM is
    /// read again (or --dem), and the plan flags are ignored.
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: Option<PathBuf>,
    /// The PNG to write.
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: PathBuf,
    /// Image width in pixels (with --ui, the panels' share included).
    #[arg(long, default_value_t = 1280, value_name = "PX")]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_name = "PX")]
    pub height: u32,
    /// Drape a map of the analysis on the terrain: overlap (photo count) or gsd.
    #[arg(long, value_enum, value_name = "MAP")]
    pub overlay: Option<OverlayArg>,
    /// View preset framing the survey area.
    #[arg(long, value_enum, default_value = "iso", value_name = "VIEW")]
    pub view: ViewArg,
    /// Explicit camera position x,y,z in the planning CRS (with --target).
    #[arg(long, value_name = "X,Y,Z", requires = "target", value_parser = parse_xyz)]
    pub eye: Option<[f64; 3]>,
    /// Explicit camera target x,y,z in the planning CRS (with --eye).
    #[arg(long, value_name = "X,Y,Z", requires = "eye", value_parser = parse_xyz)]
    pub target: Option<[f64; 3]>,
    /// Vertical field of view of the explicit camera, degrees.
    #[arg(long, default_value_t = 35.0, value_name = "DEG")]
    pub fov: f32,
    /// Graphics backend: auto (a GPU first), gl (EGL; Mesa llvmpipe) or vulkan (lavapipe).
    #[arg(long, value_enum, default_value = "auto", value_name = "API")]
    pub backend: BackendArg,
    /// Draw the viewer's panels beside the 3D view.
    #[arg(long)]
    pub ui: bool,
    /// With --ui: the viewer's elevation and clearance profile panel below
    /// the 3D view (the plan is analysed for it).
    #[arg(long, requires = "ui")]
    pub profile: bool,
    /// With --profile: the panel's cursor at M metres flown (plan view), that
    /// path point marked in the 3D view, as hovering the panel does.
    #[arg(long, value_name = "M", requires = "profile")]
    pub profile_at: Option<f64>,
    /// Look through photo K (the waypoint index, from 0) as the viewer's
    /// camera view shows it: its frame outlined, its neighbours' frustums faded in.
    #[arg(long, value_name = "K", conflicts_with_all = ["ui", "eye"])]
    pub photo: Option<usize>,
    /// Show the tessellation of the terrain.
    #[arg(long)]
    pub wireframe: bool,
    /// Hide the camera frustums.
    #[arg(long)]
    pub no_frustums: bool,
    /// Hide the footprint outlines.
    #[arg(long)]
    pub no_footprints: bool,
    /// Hide the north arrow, scale bar, legend and caption.
    #[arg(long)]
    pub no_overlay: bool,
    /// Vertices along the longer side of the terrain mesh.
    #[arg(long, default_value_t = 256, value_name = "N")]
    pub mesh_resolution: usize,
}

fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}; expected x,y,z"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("{s:?}: expected three finite numbers x,y,z")),
    }
}

/// The plan and its terrain, planned now or read from a plan file.
fn plan_and_terrain(cmd: &RenderCmd) -> Result<(Plan, Terrain)> {
    match &cmd.plan_file {
        None => {
            let params = cmd.plan.params()?;
            let terrain = cmd.plan.terrain()?;
            let plan = cmd.plan.make_plan(&terrain, &params)?;
            Ok((plan, terrain))
        }
        Some(_) if cmd.plan.no_fly.is_some() => Err(BadInput(
            "--no-fly: give the zones when planning; a plan file keeps the zones it was made around".into(),
        )
        .into()),
        Some(path) => {
            plan_file_and_terrain(path, cmd.plan.dem.as_deref(), cmd.plan.area.as_deref())
        }
    }
}

/// A plan read from `path` and its terrain rebuilt from its DEM (or `dem`) and
/// its area (or `area`), with the plan's surface options and surface cell
/// (`--dem-resolution`), so the picture is of the ground it was planned on. A
/// grid is read only over the terrain's window, as when planning.
pub(super) fn plan_file_and_terrain(
    path: &std::path::Path,
    dem: Option<&std::path::Path>,
    area: Option<&std::path::Path>,
) -> Result<(Plan, Terrain)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the plan {}", path.display()))?;
    let plan = Plan::from_json(&text, &path.display().to_string())?;
    if dem.is_none() && area.is_none() {
        // The plan's own DEM, window and surface cell, as `analyze --plan` rebuilds them.
        let terrain = super::analyze_cmd::terrain_without_obstacles(&plan)?;
        return Ok((plan, terrain));
    }
    let dem_path = dem.map(PathBuf::from).or_else(|| {
        (!plan.dem.path.starts_with("bundled:")).then(|| PathBuf::from(&plan.dem.path))
    });
    let (dem, region) = match area {
        Some(_) => load_dem_and_region(dem_path.as_deref(), area)?,
        None => {
            let region = plan.region()?;
            (load_dem_for(dem_path.as_deref(), &region)?, region)
        }
    };
    let opts = SurfaceOptions {
        degree: plan.surface.degree,
        mode: plan.surface.mode,
    };
    let cell = plan.dem.surface_cell_m.map(|c| c[0].max(c[1]));
    let terrain = Terrain::build_region_with_cell(&dem, region, opts, cell)?;
    Ok((plan, terrain))
}

/// The DEM at `path` (or the bundled one) for a terrain over `region`, read
/// as when planning (`DemFile::read_for`): a grid's window, the points near
/// the region fitted, else whole.
fn load_dem_for(path: Option<&std::path::Path>, region: &Region) -> Result<Dem> {
    if let Some(p) = path {
        if let Some(file) = terracover::plan::dem_file::DemFile::open(p)? {
            return Ok(file.read_for(region.bbox())?);
        }
    }
    load_dem(path)
}

pub fn run(cmd: &RenderCmd) -> Result<()> {
    let t0 = Instant::now();
    if cmd.width == 0 || cmd.height == 0 || cmd.width > 16384 || cmd.height > 16384 {
        return Err(BadInput(format!(
            "--width/--height: each must be between 1 and 16384 pixels, got {}×{}",
            cmd.width, cmd.height
        ))
        .into());
    }
    if !(cmd.fov.is_finite() && cmd.fov > 1.0 && cmd.fov < 170.0) {
        return Err(BadInput(format!(
            "--fov: must be between 1 and 170 degrees, got {}",
            cmd.fov
        ))
        .into());
    }
    if !(2..=4096).contains(&cmd.mesh_resolution) {
        return Err(BadInput(format!(
            "--mesh-resolution: must be between 2 and 4096, got {}",
            cmd.mesh_resolution
        ))
        .into());
    }
    let backend = BackendChoice::from(cmd.backend);
    let view = cmd.view.0;
    let (plan, terrain) = plan_and_terrain(cmd)?;
    let mut visible = Visibility::default();
    visible[LayerId::Frustums] = !cmd.no_frustums;
    visible[LayerId::Footprints] = !cmd.no_footprints;
    let scene_opts = SceneOptions {
        mesh_resolution: cmd.mesh_resolution,
        visible,
        wireframe: cmd.wireframe,
        ..SceneOptions::default()
    };
    let mut scene = scene::build(&plan, &terrain, &scene_opts);
    if let Some(kind) = cmd.overlay.map(OverlayKind::from) {
        let mut p = plan.clone();
        let a = terracover::analysis::analyze(&terrain, &mut p, &Default::default())?;
        let (n, range) = scene::drape_coverage(&mut scene, &a.grid, kind);
        println!(
            "overlay   {} map draped: {n} analysis cells inside the area, range {:.3}–{:.3}",
            kind.name(),
            range[0],
            range[1]
        );
    }
    let t_plan = t0.elapsed();
    let photo = match cmd.photo {
        Some(k) => Some(
            terracover::app::photo_view::PhotoView::new(&plan, &terrain, &scene, k)
                .map_err(|e| BadInput(format!("--photo: {e}")))?,
        ),
        None => None,
    };
    let mut hl = Headless::new(backend, false)?;
    println!("adapter   {}", hl.gpu.describe());
    if let Some(view) = &photo {
        let frame = terracover::render::FrameOptions {
            deterministic: false,
            ..Default::default()
        };
        let img = terracover::app::photo_view::render_headless(
            &mut hl, &scene, view, cmd.width, cmd.height, frame,
        )?;
        headless::write_png(&cmd.out, &img)?;
        println!(
            "wrote     {} ({}×{}, through photo {} of {}, {} neighbours; total {:.0} ms)",
            cmd.out.display(),
            cmd.width,
            cmd.height,
            view.k,
            plan.waypoints.len(),
            view.neighbours.len(),
            t0.elapsed().as_secs_f64() * 1e3
        );
        return Ok(());
    }
    let opts = HeadlessOptions {
        width: cmd.width,
        height: cmd.height,
        camera: match (cmd.eye, cmd.target) {
            (Some(eye), Some(target)) => CameraSpec::Explicit {
                eye,
                target,
                fov_y_deg: cmd.fov,
            },
            _ => CameraSpec::Preset(view),
        },
        ui: cmd.ui,
        overlay: !cmd.no_overlay,
        frame: terracover::render::FrameOptions {
            deterministic: false,
            ..Default::default()
        },
        scene: scene_opts,
    };
    let profile = match cmd.profile {
        true => Some(headless_profile(&plan, &terrain, cmd.profile_at)?),
        false => None,
    };
    let shot = hl
        .render_with_profile(&plan, &scene, &opts, profile.as_ref())
        .map_err(|e| match e {
            terracover::render::RenderError::Size { .. } => {
                anyhow::Error::new(BadInput(e.to_string()))
            }
            e => e.into(),
        })?;
    headless::write_png(&cmd.out, &shot.image)?;
    println!(
        "wrote     {} ({}×{}, {} waypoints; plan+scene {:.0} ms, frame {:.0} ms, total {:.0} ms)",
        cmd.out.display(),
        cmd.width,
        cmd.height,
        plan.waypoints.len(),
        t_plan.as_secs_f64() * 1e3,
        shot.frame_time.as_secs_f64() * 1e3,
        t0.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

/// The profile panel's content: the plan analysed (with its clearance vias),
/// parts as `export --split` splits it, the cursor at `at` metres if given.
fn headless_profile(
    plan: &Plan,
    terrain: &Terrain,
    at: Option<f64>,
) -> Result<terracover::ui::profile::HeadlessProfile> {
    use terracover::analysis::{self, profile};
    if let Some(d) = at {
        if !d.is_finite() {
            return Err(BadInput(format!("--profile-at: not a distance: {d}")).into());
        }
    }
    let mut p = plan.clone();
    let a = analysis::analyze(terrain, &mut p, &Default::default())?;
    let parts =
        terracover::mission::parts::export_parts(terrain, &p, None).unwrap_or_else(|_| vec![0]);
    let prof = profile::profile(terrain, &p, &a.report.clearance, &parts);
    if let Some(d) = at {
        if d < 0.0 || d > prof.length_m {
            return Err(BadInput(format!(
                "--profile-at: {d} m is off the path (0 to {:.0} m flown)",
                prof.length_m
            ))
            .into());
        }
    }
    Ok(terracover::ui::profile::HeadlessProfile {
        profile: std::sync::Arc::new(prof),
        datum: plan.altitude.vertical_datum.clone(),
        cursor_m: at,
    })
}

#[cfg(test)]
mod tests {
    use std::fmt::Write as _;

    use terracover::plan::{self, PlanParams, Terrain};
    use terracover::surface::SurfaceOptions;

    /// A 1 m ESRI ASCII grid of 300 × 300 rolling posts in UTM 11N, and a
    /// 100 m square area in its middle.
    fn fine_dem(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
        let asc = dir.join("fine.asc");
        let mut text = String::from(
            "ncols 300\nnrows 300\nxllcorner 380000\nyllcorner 3800000\ncellsize 1\nNODATA_value -9999\n",
        );
        for r in 0..300 {
            for c in 0..300 {
                let (x, y) = (c as f64, r as f64);
                let z = 500.0 + 8.0 * (x / 23.0).sin() * (y / 31.0).cos() + 0.02 * x;
                write!(text, "{z:.3} ").unwrap();
            }
            text.push('\n');
        }
        std::fs::write(&asc, text).unwrap();
        let prj = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/dem/bt_aaigrid.prj"
        );
        std::fs::copy(prj, dir.join("fine.prj")).unwrap();
        let area = dir.join("area.csv");
        std::fs::write(
            &area,
            "x,y\n380100,3800100\n380200,3800100\n380200,3800200\n380100,3800200\n",
        )
        .unwrap();
        (asc, area)
    }

    #[test]
    fn a_plan_files_terrain_is_the_one_it_was_planned_on() {
        let dir = tempfile::tempdir().unwrap();
        let (asc, area) = fine_dem(dir.path());
        // As `terracover plan --dem-resolution 4` makes it: a window of the
        // grid, the surface on a 4 m block average of it.
        let (dem, region) = super::load_dem_and_region(Some(&asc), Some(&area)).unwrap();
        let planned =
            Terrain::build_region_with_cell(&dem, region, SurfaceOptions::default(), Some(4.0))
                .unwrap();
        let p = plan::run(&planned, &PlanParams::default()).unwrap();
        assert!(p.dem.window.is_some() && p.dem.surface_cell_m.is_some());
        let json = dir.path().join("plan.json");
        std::fs::write(&json, serde_json::to_string(&p).unwrap()).unwrap();

        // Its own DEM, and the DEM named again (as `--dem` does): the same
        // window and the same surface, not the native-cell fit of the file.
        for dem_arg in [None, Some(asc.as_path())] {
            let (_, t) = super::plan_file_and_terrain(&json, dem_arg, None).unwrap();
            assert_eq!(t.surface, planned.surface, "--dem {dem_arg:?}");
            assert_eq!(t.dem_info, planned.dem_info, "--dem {dem_arg:?}");
        }
        // Another area for the same plan: its own window, the plan's cell.
        let (_, t) = super::plan_file_and_terrain(&json, None, Some(&area)).unwrap();
        assert_eq!(t.dem_info.surface_cell_m, planned.dem_info.surface_cell_m);
        assert!(t.dem.window.is_some());
    }
}
