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
use terracover::photos::{self, PhotoRenderer};
use terracover::render::{BackendChoice, TerrainColour};

use super::values::BackendArg;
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
    /// Drape this orthophoto (an 8-bit RGB GeoTIFF in any CRS the DEM readers
    /// take; reprojected into the plan's) instead of the procedural texture;
    /// the procedural texture shows where it does not reach.
    #[arg(long, value_name = "ORTHO.TIF")]
    pub texture: Option<PathBuf>,
    /// Graphics backend: auto (a GPU first), gl (EGL; Mesa llvmpipe) or vulkan (lavapipe).
    #[arg(long, value_enum, default_value = "auto", value_name = "API")]
    pub backend: BackendArg,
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
        let backend = BackendChoice::from(cmd.backend);
        let mut pr = PhotoRenderer::new(backend, &scene, pinhole, TerrainColour::Texture)?;
        let mut texture_note = "procedural ground texture".to_string();
        if let Some(path) = &cmd.texture {
            let ortho = terracover::dem::geotiff::read_rgb(path)
                .with_context(|| format!("--texture {}", path.display()))?;
            let tex =
                photos::ortho_texture(&ortho, terrain.crs(), mesh.region).with_context(|| {
                    format!(
                        "--texture {}: reprojecting into {}",
                        path.display(),
                        terrain.crs()
                    )
                })?;
            if tex.covered < 0.01 {
                return Err(BadInput(format!(
                    "--texture {}: the orthophoto does not reach the photos' ground \
                     ({:.0}–{:.0} E, {:.0}–{:.0} N in {}); give one over the plan's area",
                    path.display(),
                    mesh.region[0],
                    mesh.region[2],
                    mesh.region[1],
                    mesh.region[3],
                    terrain.crs()
                ))
                .into());
            }
            texture_note = format!(
                "orthophoto {} as {}×{} texels of {:.3} m, covering {:.1} % of the photos' ground",
                path.display(),
                tex.width,
                tex.height,
                tex.size_m[0] / tex.width as f64,
                tex.covered * 100.0
            );
            pr.set_ground_texture(&scene, &tex);
        }
        let n = plan.waypoints.len();
        let mut bar = Progress::new(n);
        // Each file plainly: the folder is renamed into place only once complete.
        let t = pr.render_all(
            &scene,
            &plan,
            |k| bar.set(k),
            |name, png| std::fs::write(staging.join(name), png),
        )?;
        bar.finish();
        colmap::write_model(&staging, &pinhole, &plan.waypoints)
            .with_context(|| format!("writing the COLMAP model into {}", staging.display()))?;
        Ok(format!(
            "wrote     {n} photos {}×{} and the COLMAP model (fx = fy = {:.2} px) to {}\n\
             mesh      {} vertices, {:.3} m cells over {:.0}×{:.0} m, within {:.1} mm of the surface\n\
             timing    {:.2} s for the photos ({:.0} ms each: draw {:.0} ms, readback {:.0} ms; PNG {:.0} ms and write {:.0} ms beside), {:.2} s in all\n\
             texture   {}\n\
             adapter   {}; most background {:.2} % of a photo",
            pinhole.width,
            pinhole.height,
            pinhole.fx,
            cmd.out.display(),
            mesh.vertices,
            mesh.cell_m,
            mesh.region[2] - mesh.region[0],
            mesh.region[3] - mesh.region[1],
            mesh.max_error_m * 1e3,
            t.total_s,
            t.total_s * 1e3 / n as f64,
            t.draw_s * 1e3 / n as f64,
            t.readback_s * 1e3 / n as f64,
            t.encode_s * 1e3 / n as f64,
            t.write_s * 1e3 / n as f64,
            t0.elapsed().as_secs_f64(),
            texture_note,
            pr.gpu.describe(),
            t.worst_background * 100.0,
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
    sync_filesystem(staging);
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

/// Flushes the photos to disk before the folder is renamed into place: one
/// syncfs for the folder's filesystem instead of an fsync per photo.
fn sync_filesystem(dir: &Path) {
    #[cfg(unix)]
    if let Ok(f) = std::fs::File::open(dir) {
        use std::os::fd::AsRawFd;
        // SAFETY: the descriptor is open for the duration of the call.
        unsafe {
            libc::syncfs(f.as_raw_fd());
        }
    }
    #[cfg(not(unix))]
    let _ = dir;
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
