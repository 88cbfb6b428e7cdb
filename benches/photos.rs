//! Synthetic photos (`terracover photos`): 100 photos of the bundled plan at
//! 1000 px, drawn, read back and PNG-encoded (in memory; the disk is left
//! out), with one renderer and one mesh upload for all. Goal: < 10 s on
//! llvmpipe (issue 12). Prints where the time went once before measuring.
//!
//! XDG_RUNTIME_DIR=$(mktemp -d) cargo bench --bench photos

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use terracover::colmap::Pinhole;
use terracover::photos::{self, PhotoRenderer};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::render::{BackendChoice, TerrainColour};

const PHOTOS: usize = 100;
const WIDTH: u32 = 1000;

fn photos_bench(c: &mut Criterion) {
    let dem = terracover::assets::dem().expect("bundled DEM");
    let area = terracover::assets::area(&plan::terrain::planning_crs(&dem)).expect("area");
    let terrain = Terrain::build(&dem, area, Default::default()).expect("terrain");
    let mut plan = plan::run(&terrain, &PlanParams::default()).expect("plan");
    plan.waypoints.truncate(PHOTOS);
    let t = std::time::Instant::now();
    let (scene, mesh) = photos::photo_scene(&plan, &terrain);
    let scene_s = t.elapsed().as_secs_f64();
    let pin = Pinhole::for_photo(&plan.params.camera, WIDTH);
    let pr = PhotoRenderer::new(BackendChoice::Gl, &scene, pin, TerrainColour::Texture)
        .expect("llvmpipe");
    let run = || {
        pr.render_all(
            &scene,
            &plan,
            |_| {},
            |_, png| {
                black_box(png.len());
                Ok(())
            },
        )
        .expect("photos")
    };
    let t = run();
    eprintln!(
        "photos: {} at {}×{} on {}; mesh {} vertices ({:.2} m cells, {:.1} mm from the surface), scene {:.0} ms; \
         total {:.2} s: draw {:.2} s, readback {:.2} s on the main thread, PNG {:.2} s beside",
        t.photos,
        pin.width,
        pin.height,
        pr.gpu.describe(),
        mesh.vertices,
        mesh.cell_m,
        mesh.max_error_m * 1e3,
        scene_s * 1e3,
        t.total_s,
        t.draw_s,
        t.readback_s,
        t.encode_s
    );
    let mut g = c.benchmark_group("photos");
    g.sample_size(10);
    g.bench_function("100 photos at 1000 px (draw, readback, PNG)", |b| {
        b.iter(|| black_box(run()))
    });
    g.finish();
}

criterion_group!(benches, photos_bench);
criterion_main!(benches);
