//! Criterion benches: surface evaluation (points + normals) and whole plans.
//!
//! cargo bench --bench plan
//! The side-by-side comparison with scipy is scripts/bench-vs-scipy.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use terracover::geo::Polygon;
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const TILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/data/dem/srtm_bigtujunga30m_utm11.tif"
);

fn surface_eval(c: &mut Criterion) {
    let dem = terracover::assets::dem().expect("bundled DEM");
    let s =
        terracover::plan::terrain::surface_of(&dem, SurfaceOptions::default()).expect("surface");
    let dom = s.domain_xy();
    let mut st = 1u64;
    let mut next = move || {
        st = st
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (st >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<(f64, f64)> = (0..10_000).map(|_| (next(), next())).collect();
    let mut g = c.benchmark_group("surface");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("point+normal at (u,v)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &(u, v) in &pts {
                let p = s.eval(u, v);
                acc += p.p[2] + p.normal()[2];
            }
            black_box(acc)
        })
    });
    g.bench_function("point+normal at (x,y)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &(u, v) in &pts {
                let x = dom[0] + u * (dom[2] - dom[0]);
                let y = dom[1] + v * (dom[3] - dom[1]);
                if let Some(p) = s.at_xy(x, y) {
                    acc += p.p[2] + p.normal()[2];
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

fn square(cx: f64, cy: f64, half: f64) -> Polygon {
    Polygon::new(vec![
        [cx - half, cy - half],
        [cx + half, cy - half],
        [cx + half, cy + half],
        [cx - half, cy + half],
    ])
    .expect("square")
}

fn whole_plans(c: &mut Criterion) {
    let params = PlanParams::default();
    let dem = terracover::assets::dem().expect("bundled DEM");
    let area = terracover::assets::area(&dem.crs).expect("bundled area");
    let terrain = Terrain::build(&dem, area.clone(), SurfaceOptions::default()).expect("terrain");
    let mut g = c.benchmark_group("plan");
    g.sample_size(20);
    g.bench_function("bundled area, plan::run", |b| {
        b.iter(|| black_box(plan::run(&terrain, &params).expect("plan")))
    });
    g.bench_function("bundled area, plan::run, 1 thread", |b| {
        b.iter(|| black_box(plan::run_with_threads(&terrain, &params, 1).expect("plan")))
    });
    g.bench_function("bundled area, terrain + plan", |b| {
        b.iter(|| {
            let t = Terrain::build(&dem, area.clone(), SurfaceOptions::default()).expect("terrain");
            black_box(plan::run(&t, &params).expect("plan"))
        })
    });
    if let Ok(tile) = terracover::dem::load(std::path::Path::new(TILE)) {
        // 1 km² in the middle of the full Big Tujunga tile, at d = 15 m and at d = 50 m.
        let b = tile.bounds();
        let sq = square(0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]), 500.0);
        let t = Terrain::build(&tile, sq.clone(), SurfaceOptions::default()).expect("terrain");
        g.bench_function("1 km² of the full tile, plan::run, d=15", |bn| {
            bn.iter(|| black_box(plan::run(&t, &params).expect("plan")))
        });
        g.bench_function("1 km² of the full tile, plan::run, d=15, 1 thread", |bn| {
            bn.iter(|| black_box(plan::run_with_threads(&t, &params, 1).expect("plan")))
        });
        let mut p50 = params.clone();
        p50.distance_m = 50.0;
        g.bench_function("1 km² of the full tile, plan::run, d=50", |bn| {
            bn.iter(|| black_box(plan::run(&t, &p50).expect("plan")))
        });
        g.bench_function("1 km² of the full tile, plan::run, d=50, 1 thread", |bn| {
            bn.iter(|| black_box(plan::run_with_threads(&t, &p50, 1).expect("plan")))
        });
        g.bench_function("1 km² of the full tile, terrain + plan, d=15", |bn| {
            bn.iter(|| {
                let t =
                    Terrain::build(&tile, sq.clone(), SurfaceOptions::default()).expect("terrain");
                black_box(plan::run(&t, &params).expect("plan"))
            })
        });
    } else {
        eprintln!("skipping the full-tile benches: {TILE} not found");
    }
    // Issue 17: the bundled area with a 16-gon lake (35 m radius): the sweep
    // around it and both plans (around and over the lake).
    let c = area.centroid();
    let lake = Polygon::new(
        (0..16)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                [c[0] + 35.0 * a.cos(), c[1] + 35.0 * a.sin()]
            })
            .collect(),
    )
    .expect("lake");
    let region = terracover::geo::Region::new(vec![terracover::geo::Part {
        outer: area.clone(),
        holes: vec![lake],
    }])
    .expect("region");
    g.bench_function("bundled area with a lake, cells around it", |b| {
        b.iter(|| black_box(region.cells()))
    });
    let t =
        Terrain::build_region(&dem, region.clone(), SurfaceOptions::default()).expect("terrain");
    g.bench_function("bundled area with a lake, plan::run", |b| {
        b.iter(|| black_box(plan::run(&t, &params).expect("plan")))
    });
    g.finish();
}

criterion_group!(benches, surface_eval, whole_plans);
criterion_main!(benches);
