//! Frame time of the bundled scene, headless: median of N frames at W×H, for
//! the 3D pass alone (submit + wait) and with the readback to RGBA.
//! Usage: render_bench [WIDTH HEIGHT FRAMES BACKEND]; prints one JSON line.

use std::time::Instant;

use terracover::headless::{CameraSpec, Headless, HeadlessOptions};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::render::{BackendChoice, RenderTarget, ViewCamera, ViewPreset};
use terracover::scene::{self, SceneOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let w: u32 = a.first().map_or(Ok(1920), |s| s.parse())?;
    let h: u32 = a.get(1).map_or(Ok(1080), |s| s.parse())?;
    let n: usize = a.get(2).map_or(Ok(10), |s| s.parse())?;
    let backend = a
        .get(3)
        .and_then(|s| BackendChoice::parse(s))
        .unwrap_or_default();

    let t = Instant::now();
    let dem = terracover::assets::dem()?;
    let area = terracover::assets::area(&plan::terrain::planning_crs(&dem))?;
    let terrain = Terrain::build(&dem, area, Default::default())?;
    let plan = plan::run(&terrain, &PlanParams::default())?;
    let t_plan = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let sopts = SceneOptions::default();
    let scene = scene::build(&plan, &terrain, &sopts);
    let t_scene = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut hl = Headless::new(backend, false)?;
    let t_device = t.elapsed().as_secs_f64();
    let target = RenderTarget::new(&hl.gpu.device, w, h)?;
    hl.renderer.prepare(&scene);
    let cam = ViewCamera::preset(ViewPreset::Iso, &scene, w as f32 / h as f32);
    let wait = |hl: &Headless| {
        hl.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
    };
    // Warm-up: shader compilation and first-use allocations.
    hl.renderer.render(&target, &cam);
    wait(&hl)?;
    let mut frame = Vec::new();
    let mut with_readback = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        hl.renderer.render(&target, &cam);
        wait(&hl)?;
        frame.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        hl.renderer.render(&target, &cam);
        let _ = target.read_rgba(&hl.gpu.device, &hl.gpu.queue)?;
        with_readback.push(t.elapsed().as_secs_f64());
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
        "{{\"adapter\": {:?}, \"width\": {w}, \"height\": {h}, \"frames\": {n}, \"triangles\": {}, \"waypoints\": {}, \"plan_s\": {t_plan:.4}, \"scene_s\": {t_scene:.4}, \"device_s\": {t_device:.4}, \"frame_ms\": {:.2}, \"frame_readback_ms\": {:.2}, \"full_render_ms\": {:.2}}}",
        hl.gpu.describe(),
        scene.terrain.indices.len() / 3,
        plan.waypoints.len(),
        median(frame) * 1e3,
        median(with_readback) * 1e3,
        t_full * 1e3
    );
    Ok(())
}
