//! `terracover photos`: render every planned photo of a plan file headless,
//! as the plan's pinhole exactly, and write the planned cameras beside them as
//! a COLMAP text model (docs/colmap.md).
//!
//! Output is atomic as a folder: everything is written into a hidden folder
//! beside DIR, which is then renamed into place; an earlier `photos` output
//! at DIR is replaced only once the new one is complete.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use terracover::colmap::{self, Pinhole, MAX_WIDTH, MIN_WIDTH};
use terracover::headless::{self, Image};
use terracover::photos::{self, PhotoRenderer};
use terracover::render::{BackendChoice, RenderError, TerrainColour, ViewCamera};

use super::BadInput;

#[derive(Args, Debug)]
pub struct PhotosCmd {
    /// The plan JSON (from `plan -o`); its DEM is read again (or --dem).
    #[arg(long = "plan", value_name = "FILE")]
    pub plan_file: PathBuf,
    /// The DEM, when the plan's path does not reach it any more.
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// The folder to write (photo_NNNN.png, cameras.txt, images.txt, points3D.txt).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: PathBuf,
    /// Image width in pixels; the height follows from the camera's aspect.
    #[arg(long, default_value_t = 1000, value_name = "PX")]
    pub width: u32,
    /// Graphics backend: auto (a GPU first), gl (EGL; Mesa llvmpipe) or vulkan (lavapipe).
    #[arg(long, default_value = "auto", value_parser = ["auto", "gl", "vulkan"], value_name = "API")]
    pub backend: String,
}

pub fn run(cmd: &PhotosCmd) -> Result<()> {
    let t0 = Instant::now();
    if !(MIN_WIDTH..=MAX_WIDTH).contains(&cmd.width) {
        return Err(BadInput(format!(
            "--width: must be between {MIN_WIDTH} and {MAX_WIDTH} pixels, got {}",
            cmd.width
        ))
        .into());
    }
    if !cmd.plan_file.is_file() {
        return Err(BadInput(format!(
            "--plan {}: no such file; write one with `terracover plan -o plan.json`",
            cmd.plan_file.display()
        ))
        .into());
    }
    let staging = prepare_out(&cmd.out)?;
    let result = (|| -> Result<String> {
        let (plan, terrain) =
            super::render_cmd::plan_file_and_terrain(&cmd.plan_file, cmd.dem.as_deref(), None)?;
        if plan.waypoints.is_empty() {
            return Err(BadInput(format!(
                "--plan {}: the plan has no photos",
                cmd.plan_file.display()
            ))
            .into());
        }
        let pinhole = Pinhole::for_photo(&plan.params.camera, cmd.width);
        let (scene, mesh) = photos::photo_scene(&plan, &terrain);
        let backend = BackendChoice::parse(&cmd.backend).unwrap_or_default();
        let pr = PhotoRenderer::new(backend, &scene, pinhole, TerrainColour::Texture)?;
        let n = plan.waypoints.len();
        let mut bar = Progress::new(n);
        let mut worst_background: f64 = 0.0;
        let t_render = Instant::now();
        // PNGs are encoded and written on a second thread while the next photo renders.
        let (tx, rx) = std::sync::mpsc::sync_channel::<(PathBuf, Image)>(2);
        let writer = std::thread::spawn(move || -> Result<(), RenderError> {
            for (path, img) in rx {
                headless::write_png(&path, &img)?;
            }
            Ok(())
        });
        for (k, wp) in plan.waypoints.iter().enumerate() {
            let cam = ViewCamera::through_photo(&scene, wp, &plan.params.camera);
            let rgba = pr.render(&cam)?;
            worst_background = worst_background.max(photos::background_share(&rgba));
            let img = Image {
                width: pinhole.width,
                height: pinhole.height,
                rgba,
            };
            if tx
                .send((staging.join(colmap::image_name(wp.index)), img))
                .is_err()
            {
                break;
            }
            bar.set(k + 1);
        }
        drop(tx);
        writer
            .join()
            .map_err(|_| anyhow::anyhow!("the PNG writer thread panicked"))??;
        bar.finish();
        let render_s = t_render.elapsed().as_secs_f64();
        colmap::write_model(&staging, &pinhole, &plan.waypoints)
            .with_context(|| format!("writing the COLMAP model into {}", staging.display()))?;
        Ok(format!(
            "wrote     {n} photos {}×{} and the COLMAP model (fx = fy = {:.2} px) to {}\n\
             mesh      {} vertices, {:.3} m cells over {:.0}×{:.0} m, within {:.1} mm of the surface\n\
             timing    {:.2} s rendering ({:.0} ms a photo), {:.2} s in all; most background {:.2} % of a photo ({})",
            pinhole.width,
            pinhole.height,
            pinhole.fx,
            cmd.out.display(),
            mesh.vertices,
            mesh.cell_m,
            mesh.region[2] - mesh.region[0],
            mesh.region[3] - mesh.region[1],
            mesh.max_error_m * 1e3,
            render_s,
            render_s * 1e3 / n as f64,
            t0.elapsed().as_secs_f64(),
            worst_background * 100.0,
            pr.gpu.describe(),
        ))
    })();
    match result {
        Ok(summary) => {
            commit_out(&staging, &cmd.out)?;
            println!("{summary}");
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            Err(e)
        }
    }
}

/// Checks that `out` can be written and makes the hidden staging folder beside it.
fn prepare_out(out: &Path) -> Result<PathBuf> {
    let bad = |why: String| BadInput(format!("-o {}: {why}", out.display()));
    if out.exists() {
        if !out.is_dir() {
            return Err(bad("exists and is not a folder".into()).into());
        }
        let mut entries = std::fs::read_dir(out)
            .map_err(|e| bad(format!("cannot be read ({e})")))?
            .filter_map(|e| e.ok());
        let empty = entries.next().is_none();
        if !empty && !out.join("images.txt").is_file() {
            return Err(bad(
                "exists and is not empty nor an earlier `photos` output; choose a new folder"
                    .into(),
            )
            .into());
        }
    }
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| bad("is not a folder name".into()))?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(bad(format!(
            "its parent folder {} does not exist",
            parent.display()
        ))
        .into());
    }
    let staging = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir(&staging)
        .map_err(|e| bad(format!("cannot write in {} ({e})", parent.display())))?;
    Ok(staging)
}

/// Renames the complete `staging` folder to `out`, replacing an earlier output.
fn commit_out(staging: &Path, out: &Path) -> Result<()> {
    let old = staging.with_extension("old");
    let had_old = out.exists();
    if had_old {
        std::fs::rename(out, &old)
            .with_context(|| format!("moving the earlier {} aside", out.display()))?;
    }
    if let Err(e) = std::fs::rename(staging, out) {
        if had_old {
            let _ = std::fs::rename(&old, out);
        }
        return Err(e)
            .with_context(|| format!("renaming {} to {}", staging.display(), out.display()));
    }
    if had_old {
        let _ = std::fs::remove_dir_all(&old);
    }
    Ok(())
}

/// A progress bar on stderr when it is a terminal; silent otherwise.
struct Progress {
    total: usize,
    on: bool,
    start: Instant,
}

impl Progress {
    fn new(total: usize) -> Progress {
        Progress {
            total,
            on: std::io::stderr().is_terminal(),
            start: Instant::now(),
        }
    }

    fn set(&mut self, done: usize) {
        if !self.on {
            return;
        }
        let width = 30;
        let filled = done * width / self.total.max(1);
        let el = self.start.elapsed().as_secs_f64();
        let eta = if done > 0 {
            el * (self.total - done) as f64 / done as f64
        } else {
            0.0
        };
        let mut e = std::io::stderr();
        let _ = write!(
            e,
            "\rphotos [{}{}] {done}/{} {:.0} s left ",
            "#".repeat(filled),
            " ".repeat(width - filled),
            self.total,
            eta
        );
        let _ = e.flush();
    }

    fn finish(&mut self) {
        if self.on {
            eprintln!();
        }
    }
}
