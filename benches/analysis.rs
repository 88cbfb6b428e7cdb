//! Criterion benches of the analysis (coverage with occlusion, overlaps,
//! clearance, folding): the goal is under 1 s, so it can run after each
//! slider drag has settled.
//!
//! cargo bench --bench analysis

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use terracover::analysis::{self, AnalysisOptions};
use terracover::geo::Polygon;
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const TILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/data/dem/srtm_bigtujunga30m_utm11.tif"
);

fn bench_one(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    t: &Terrain,
    p: &PlanParams,
    opts: &AnalysisOptions,
) {
    let plan = plan::run(t, p).expect("plan");
    let a = analysis::analyze(t, &mut plan.clone(), &AnalysisOptions::default()).expect("analysis");
    eprintln!(
        "{name}: {} photos, {} grid cells of {:.2} m, seen by ≥1 {:.4}",
        plan.waypoints.len(),
        a.grid.geom.len(),
        a.grid.geom.cell_m,
        a.report.seen_by_at_least["1"]
    );
    g.bench_function(name, |b| {
        b.iter(|| {
            let mut pl = plan.clone();
            black_box(analysis::analyze(t, &mut pl, opts).expect("analysis"))
        })
    });
}

fn analysis_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    let params = PlanParams::default();
    let dem = terracover::assets::dem().expect("bundled DEM");
    let area = terracover::assets::area(&dem.crs).expect("bundled area");
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).expect("terrain");
    let auto = AnalysisOptions::default();
    // The coverage grid's per-photo work on the calling thread only.
    let mut one = auto;
    one.coverage.threads = 1;
    bench_one(&mut g, "bundled area (3·10⁴ m²), d=15", &t, &params, &auto);
    if let Ok(tile) = terracover::dem::load(std::path::Path::new(TILE)) {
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
        let p50 = PlanParams {
            distance_m: 50.0,
            ..params.clone()
        };
        bench_one(&mut g, "1 km² of the full tile, d=50", &t, &p50, &auto);
        bench_one(&mut g, "1 km² of the full tile, d=15", &t, &params, &auto);
        bench_one(
            &mut g,
            "1 km² of the full tile, d=15, 1 thread",
            &t,
            &params,
            &one,
        );
    } else {
        eprintln!("skipping the full-tile benches: {TILE} not found");
    }
    g.finish();
}

criterion_group!(benches, analysis_benches);
criterion_main!(benches);
