//! The viewer's live path, on the bundled DEM and on 1 km² of the full Big
//! Tujunga tile. Goal: < 16 ms from a change to new draw data.
//! - a geometry parameter: `plan::run` + the scene around the cached terrain
//!   mesh (what the background planner does);
//! - a flight parameter: the plan shown rescheduled;
//! - a display toggle: the layers' flags of the scene shown (`Scene::show_as`:
//!   the viewer builds every layer, so a toggle rebuilds nothing); and, as
//!   before, the scene rebuilt around the same plan (what a toggle cost until
//!   issue 14).
//!
//! cargo bench --bench viewer

use std::sync::Arc;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use terracover::app::planner::{compute, Request};
use terracover::geo::Polygon;
use terracover::plan::{PlanParams, Terrain};
use terracover::scene::{self, LayerId, MeshCache, SceneOptions};
use terracover::surface::SurfaceOptions;

const TILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/data/dem/srtm_bigtujunga30m_utm11.tif"
);

fn bench_change(c: &mut Criterion, name: &str, terrain: Terrain) {
    let mut req = Request {
        generation: 0,
        terrain: Arc::new(terrain),
        params: PlanParams::default(),
        scene: SceneOptions::default(),
        zones: Arc::new(Vec::new()),
        margin_m: terracover::plan::no_fly::DEFAULT_MARGIN_M,
    };
    // The viewer keeps the terrain mesh between plans on one terrain.
    let mut cache = MeshCache::default();
    let mut g = c.benchmark_group("viewer");
    g.sample_size(20);
    // A slider drag: the side overlap moves a little each frame.
    let mut k = 0u32;
    g.bench_function(format!("{name}: side overlap change → draw data"), |b| {
        b.iter(|| {
            k += 1;
            req.generation += 1;
            req.params.overlap.side = 0.5 + 0.01 * f64::from(k % 20);
            let out = compute(&req, |t, r| cache.get(t, r));
            black_box(out.result.expect("plan"))
        })
    });
    // A flight parameter: the viewer reschedules the plan shown.
    let shown = compute(&req, |t, r| cache.get(t, r))
        .result
        .expect("plan")
        .0;
    g.bench_function(format!("{name}: speed change → new statistics"), |b| {
        b.iter(|| {
            k += 1;
            let mut p = shown.clone();
            let f = terracover::plan::Flight {
                speed_m_s: 3.0 + f64::from(k % 10),
                hover_s: 1.0,
            };
            terracover::plan::stats::reschedule(&mut p, f).expect("reschedule");
            black_box(p)
        })
    });
    // A display toggle: the scene of the same plan, mesh from the cache.
    let mut opts = req.scene.clone();
    g.bench_function(format!("{name}: display toggle → draw data"), |b| {
        b.iter(|| {
            opts.visible[LayerId::Air] = !opts.visible[LayerId::Air];
            let mesh = cache.get(&req.terrain, opts.mesh_resolution);
            black_box(scene::build_with_mesh(&shown, &req.terrain, &opts, mesh))
        })
    });
    let mesh = cache.get(&req.terrain, opts.mesh_resolution);
    let mut built = scene::build_with_mesh(&shown, &req.terrain, &opts.building_all(), mesh);
    g.bench_function(format!("{name}: display toggle → flags"), |b| {
        b.iter(|| {
            opts.visible[LayerId::Air] = !opts.visible[LayerId::Air];
            built.show_as(&opts);
            black_box(&built);
        })
    });
    g.finish();
}

fn viewer(c: &mut Criterion) {
    let dem = terracover::assets::dem().expect("bundled DEM");
    let area = terracover::assets::area(&dem.crs).expect("bundled area");
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).expect("terrain");
    bench_change(c, "bundled", t);
    match terracover::dem::load(std::path::Path::new(TILE)) {
        Ok(tile) => {
            let b = tile.bounds();
            let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
            let sq = Polygon::new(vec![
                [cx - 500.0, cy - 500.0],
                [cx + 500.0, cy - 500.0],
                [cx + 500.0, cy + 500.0],
                [cx - 500.0, cy + 500.0],
            ])
            .expect("square");
            let t = Terrain::build(&tile, sq, SurfaceOptions::default()).expect("terrain");
            bench_change(c, "1 km² of the full tile", t);
        }
        Err(e) => eprintln!("skipping the full-tile bench: {TILE}: {e}"),
    }
}

criterion_group!(benches, viewer);
criterion_main!(benches);
