//! Frame time of a scene, headless: median of N frames at W×H, for the 3D
//! pass alone (submit + wait) and with the readback to RGBA, from several
//! cameras of an orbit (the iso preset, a low oblique one, a close-up), with
//! the process CPU time per frame next to the wall time (llvmpipe's threads
//! are in the process).
//!
//! Usage: render_bench [WIDTH HEIGHT FRAMES BACKEND] [--dem FILE --area FILE]
//!        [--plan FILE] [--distance M] [--mesh N] [--lod PX] [--terrain-only]
//!        [--png DIR] [--hide LABEL,...] [--point-gap PX] [--scale S]; prints one JSON line (and with
//!        --png writes each view as DIR/<view>.png).
//! Without --dem the bundled scene; with it, the GeoTIFF read over the area's
//! window and the surface fitted on the DEM's own cell (no --dem-resolution:
//! a 3.2 km square of a 1 m DEM is 10⁷ cells), planned with the defaults at
//! --distance, or the plan JSON of --plan (its region; made by `terracover
//! plan --out`) drawn on that terrain. --lod PX draws the terrain's level
//! of detail as the viewer window does (`Renderer::terrain_lod_px`; 0,
//! the default, the whole mesh); --terrain-only hides every other layer,
//! --hide the layers of those labels (as the display panel names them),
//! --point-gap PX thins the photos' points as the window does
//! (`Renderer::point_gap_px`); --scale S renders at S × WIDTH × HEIGHT with
//! `Renderer::pixel_scale` S, as the window does while the view moves (0.5).

use std::path::PathBuf;
use std::time::Instant;

use terracover::headless::{CameraSpec, Headless, HeadlessOptions};
use terracover::plan::{self, Plan, PlanParams, Terrain};
use terracover::render::{BackendChoice, RenderTarget, ViewCamera, ViewPreset};
use terracover::scene::{self, SceneOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// User + system CPU seconds of this process so far.
fn cpu_s() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

#[derive(Default)]
struct Args {
    pos: Vec<String>,
    dem: Option<PathBuf>,
    area: Option<PathBuf>,
    plan: Option<PathBuf>,
    distance: Option<f64>,
    mesh: Option<usize>,
    lod_px: f32,
    terrain_only: bool,
    png: Option<PathBuf>,
    hide: Vec<String>,
    point_gap_px: f32,
    scale: Option<f32>,
}

fn args() -> Result<Args, Box<dyn std::error::Error>> {
    let mut a = Args::default();
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        let mut val = || it.next().ok_or(format!("{s}: needs a value"));
        match s.as_str() {
            "--dem" => a.dem = Some(val()?.into()),
            "--area" => a.area = Some(val()?.into()),
            "--plan" => a.plan = Some(val()?.into()),
            "--distance" => a.distance = Some(val()?.parse()?),
            "--mesh" => a.mesh = Some(val()?.parse()?),
            "--lod" => a.lod_px = val()?.parse()?,
            "--point-gap" => a.point_gap_px = val()?.parse()?,
            "--scale" => a.scale = Some(val()?.parse()?),
            "--terrain-only" => a.terrain_only = true,
            "--png" => a.png = Some(val()?.into()),
            "--hide" => a.hide = val()?.split(',').map(str::to_string).collect(),
            _ => a.pos.push(s),
        }
    }
    Ok(a)
}

/// The terrain of `dem` read over the window of `region` (as `terracover
/// plan` reads a GeoTIFF), on the DEM's own cell.
fn terrain_of(
    dem: &std::path::Path,
    region: impl FnOnce(
        &terracover::geo::Crs,
    ) -> Result<terracover::geo::Region, Box<dyn std::error::Error>>,
) -> Result<Terrain, Box<dyn std::error::Error>> {
    let grid = terracover::dem::read_grid(dem)?.ok_or("--dem: a GeoTIFF or ASC grid")?;
    let region = region(&grid.crs)?;
    let range =
        plan::terrain::read_window_for(&grid, region.bbox()).ok_or("area not on the DEM")?;
    let d = terracover::dem::load_window(dem, range)?;
    Ok(Terrain::build_region(&d, region, Default::default())?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = args()?;
    let w: u32 = a.pos.first().map_or(Ok(1920), |s| s.parse())?;
    let h: u32 = a.pos.get(1).map_or(Ok(1080), |s| s.parse())?;
    let n: usize = a.pos.get(2).map_or(Ok(10), |s| s.parse())?;
    let backend = a
        .pos
        .get(3)
        .and_then(|s| BackendChoice::parse(s))
        .unwrap_or_default();

    let t = Instant::now();
    let (terrain, plan) = match (&a.dem, &a.plan) {
        (None, _) => {
            let dem = terracover::assets::dem()?;
            let area = terracover::assets::area(&plan::terrain::planning_crs(&dem))?;
            let terrain = Terrain::build(&dem, area, Default::default())?;
            (terrain, None)
        }
        (Some(dem), Some(p)) => {
            let text = std::fs::read_to_string(p)?;
            let plan = Plan::from_json(&text, &p.display().to_string())?;
            let region = plan.region()?;
            (terrain_of(dem, |_| Ok(region))?, Some(plan))
        }
        (Some(dem), None) => {
            let area = a.area.as_deref().ok_or("--dem needs --area")?;
            let terrain = terrain_of(dem, |crs| {
                Ok(terracover::geo::area_file::read_region(area, crs)?)
            })?;
            (terrain, None)
        }
    };
    let t_terrain = t.elapsed().as_secs_f64();
    let cells = terrain.surface.z.len();
    let t = Instant::now();
    let plan = match plan {
        Some(p) => p,
        None => {
            let mut params = PlanParams::default();
            if let Some(d) = a.distance {
                params.distance_m = d;
            }
            plan::run(&terrain, &params)?
        }
    };
    let t_plan = t.elapsed().as_secs_f64();
    let mut sopts = SceneOptions::default();
    if let Some(m) = a.mesh {
        sopts.mesh_resolution = m;
    }
    if a.terrain_only {
        sopts.visible = scene::Visibility::only(&[scene::LayerId::Terrain]);
    }
    for name in &a.hide {
        let l = scene::LAYERS
            .iter()
            .find(|l| l.label == name.as_str())
            .ok_or(format!("--hide: no layer {name:?}"))?;
        sopts.visible[l.id] = false;
    }
    let t = Instant::now();
    let scene = scene::build(&plan, &terrain, &sopts);
    let t_scene = t.elapsed().as_secs_f64();
    // A re-plan on the same terrain: the mesh comes from the cache (the
    // planner thread's work per slider step, beside plan::run).
    let t = Instant::now();
    let _ = scene::build_with_mesh(&plan, &terrain, &sopts, scene.terrain.clone());
    let t_scene_cached = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut hl = Headless::new(backend, false)?;
    let t_device = t.elapsed().as_secs_f64();
    // The view is W × H; the target S times that while the view moves.
    let (view_w, view_h) = (w, h);
    let s = a.scale.unwrap_or(1.0);
    let (w, h) = (
        ((w as f32 * s).round() as u32).max(1),
        ((h as f32 * s).round() as u32).max(1),
    );
    hl.renderer.pixel_scale = s;
    let target = RenderTarget::new(&hl.gpu.device, w, h)?;
    hl.renderer.terrain_lod_px = a.lod_px;
    hl.renderer.point_gap_px = a.point_gap_px;
    let t = Instant::now();
    hl.renderer.prepare(&scene);
    let t_prepare = t.elapsed().as_secs_f64();
    let aspect = w as f32 / h as f32;
    // An orbit: the iso preset; from the same side low over the ground (12°);
    // a close-up (a tenth of the distance) on the area's centre.
    let iso = ViewCamera::preset(ViewPreset::Iso, &scene, aspect);
    let around = |el_deg: f32, scale: f32| {
        let t = glam::Vec3::from(iso.target);
        let d = (glam::Vec3::from(iso.eye) - t).length() * scale;
        let (az, el) = (200f32.to_radians(), el_deg.to_radians());
        let towards = glam::Vec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin());
        ViewCamera {
            eye: (t + towards * d).to_array(),
            ..iso
        }
    };
    let views = [
        ("iso", iso),
        ("low", around(12.0, 0.8)),
        ("close", around(35.0, 0.1)),
    ];
    let wait = |hl: &Headless| {
        hl.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
    };
    let t = Instant::now();
    let lod = scene::TerrainLod::build(&scene.terrain);
    let t_lod = t.elapsed().as_secs_f64();
    let mut per_view = Vec::new();
    for (name, cam) in &views {
        // The terrain triangles drawn: as the renderer picks them.
        let drawn_triangles = if a.lod_px > 0.0 {
            let m = hl.renderer.matrices(cam, w, h);
            let v = scene::LodView {
                eye: cam.eye,
                clip_from_world: m.clip_from_world,
                px_per_m_at_1m: 0.5 * h as f32 / (0.5 * cam.fov_y_deg.to_radians()).tan(),
                target_px: a.lod_px,
            };
            let r = lod.ranges(&lod.levels(&v));
            r.iter().map(|r| r.len()).sum::<usize>() / 3
        } else {
            scene.terrain.indices.len() / 3
        };
        // Warm-up: shader compilation and first-use allocations.
        hl.renderer.render(&target, cam);
        wait(&hl)?;
        let mut frame = Vec::new();
        let c0 = cpu_s();
        for _ in 0..n {
            let t = Instant::now();
            hl.renderer.render(&target, cam);
            wait(&hl)?;
            frame.push(t.elapsed().as_secs_f64());
        }
        let cpu_ms = (cpu_s() - c0) / n as f64 * 1e3;
        let mut with_readback = Vec::new();
        for _ in 0..n.div_ceil(2) {
            let t = Instant::now();
            hl.renderer.render(&target, cam);
            let _ = target.read_rgba(&hl.gpu.device, &hl.gpu.queue)?;
            with_readback.push(t.elapsed().as_secs_f64());
        }
        if let Some(dir) = &a.png {
            hl.renderer.render(&target, cam);
            let rgba = target.read_rgba(&hl.gpu.device, &hl.gpu.queue)?;
            let img = terracover::headless::Image {
                width: w,
                height: h,
                rgba,
            };
            terracover::headless::write_png(&dir.join(format!("{name}.png")), &img)?;
        }
        let drawn = hl.renderer.drawn_frustums(cam, w, h).len();
        per_view.push(format!(
            "\"{name}\": {{\"frame_ms\": {:.2}, \"frame_cpu_ms\": {cpu_ms:.2}, \"frame_readback_ms\": {:.2}, \"frustums_drawn\": {drawn}, \"terrain_triangles\": {drawn_triangles}}}",
            median(frame) * 1e3,
            median(with_readback) * 1e3,
        ));
    }
    let t = Instant::now();
    let opts = HeadlessOptions {
        width: w,
        height: h,
        camera: CameraSpec::Preset(ViewPreset::Iso),
        scene: sopts,
        ..Default::default()
    };
    let _ = hl.render(&plan, &scene, &opts)?;
    let t_full = t.elapsed().as_secs_f64();
    println!(
        "{{\"adapter\": {:?}, \"width\": {w}, \"height\": {h}, \"view\": [{view_w}, {view_h}], \"scale\": {s}, \"frames\": {n}, \"surface_cells\": {cells}, \"triangles\": {}, \"waypoints\": {}, \"frustums_built\": {}, \"point_spacing_m\": {:.2}, \"terrain_s\": {t_terrain:.4}, \"plan_s\": {t_plan:.4}, \"scene_s\": {t_scene:.4}, \"scene_cached_mesh_s\": {t_scene_cached:.4}, \"device_s\": {t_device:.4}, \"prepare_s\": {t_prepare:.4}, \"lod_build_s\": {t_lod:.4}, {}, \"full_render_ms\": {:.2}}}",
        hl.gpu.describe(),
        scene.terrain.indices.len() / 3,
        plan.waypoints.len(),
        scene.frustum_groups.len(),
        scene.point_spacing_m,
        per_view.join(", "),
        t_full * 1e3
    );
    Ok(())
}
