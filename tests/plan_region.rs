//! Plans over a region with holes and two parts on the bundled real DEM
//! (issue 17). The region is written by shapely (a 16-gon lake inside, a
//! plot 4 m from the boundary, a second field to the east) as a CSV of
//! blocks; the plan, the analysis and shapely's union of the photos'
//! footprints are checked against it.

mod common;
mod peers;

use std::path::PathBuf;
use std::process::Command;

use terracover::analysis::{self, AnalysisOptions, ClearanceOptions, CoverageOptions};
use terracover::geo::{area_file, Region};
use terracover::plan::pinhole as projection;
use terracover::plan::{self, terrain::planning_crs, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

fn py(py: &PathBuf, script: &str, args: &[&std::path::Path]) -> String {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Writes the region's CSV (blocks: outer A, lake, plot, outer B) and prints
/// the area of A − holes, of B, and of the whole region.
const MAKE_REGION: &str = r#"
import sys
from shapely.geometry import Polygon, Point, box
from shapely.geometry.polygon import orient
from shapely import affinity
a = Polygon([(382518.66,3804232.83),(382728.66,3804217.83),(382743.66,3804362.83),(382543.66,3804382.83)])
lake = Point(382625.0, 3804305.0).buffer(22.0, quad_segs=4)
# A plot 4 m inside the slanted south edge, 12 m deep.
(x0, y0), (x1, y1) = (382518.66,3804232.83), (382728.66,3804217.83)
dx, dy = x1 - x0, y1 - y0
L = (dx*dx + dy*dy) ** 0.5
tx, ty, nx, ny = dx/L, dy/L, -dy/L, dx/L
p = lambda t, d: (x0 + t*dx + d*nx, y0 + t*dy + d*ny)
plot = Polygon([p(0.55, 4.0), p(0.85, 4.0), p(0.85, 16.0), p(0.55, 16.0)])
b = affinity.rotate(box(382860.0, 3804240.0, 383000.0, 3804370.0), 15.0)
region = a.difference(lake).difference(plot).union(b)
assert region.geom_type == 'MultiPolygon' and len(region.geoms) == 2
with open(sys.argv[1], 'w') as f:
    f.write('x,y\n')
    for ring in (orient(a).exterior, orient(lake).exterior, orient(plot).exterior, orient(b).exterior):
        for x, y in list(ring.coords)[:-1]:
            f.write(f'{x!r},{y!r}\n')
        f.write('\n')
print(a.difference(lake).difference(plot).area, b.area, region.area,
      a.exterior.distance(plot.exterior))
"#;

/// Reads the region's CSV and the photos' footprints (tangent-plane quads,
/// xy), and prints: the area of region − union(footprints), the area, and
/// the share of a 1 m grid of the region seen by fewer than `argv[3]` photos.
const CHECK_COVER: &str = r#"
import sys, json
import numpy as np
from shapely.geometry import Polygon, MultiPolygon
from shapely.ops import unary_union
from shapely import prepared, points, contains
blocks, cur = [], []
for line in open(sys.argv[1]).read().splitlines()[1:]:
    if not line.strip():
        if cur: blocks.append(cur); cur = []
        continue
    cur.append(tuple(map(float, line.split(','))))
if cur: blocks.append(cur)
a, lake, plot, b = (Polygon(r) for r in blocks)
region = MultiPolygon([Polygon(a.exterior.coords, [lake.exterior.coords, plot.exterior.coords]), b])
quads = [Polygon(q) for q in json.load(open(sys.argv[2]))]
union = unary_union(quads)
left = region.difference(union)
need = int(sys.argv[3])
x0, y0, x1, y1 = region.bounds
xs, ys = np.meshgrid(np.arange(x0 + 0.5, x1, 1.0), np.arange(y0 + 0.5, y1, 1.0))
pts = points(xs.ravel(), ys.ravel())
pts = pts[contains(region, pts)]
count = np.zeros(len(pts), dtype=int)
for q in quads:
    count += contains(q, pts)
print(left.area, region.area, float((count < need).mean()), int(count.min()), len(pts))
"#;

fn opts(cell: f64) -> AnalysisOptions {
    AnalysisOptions {
        coverage: CoverageOptions {
            cell_m: Some(cell),
            ..Default::default()
        },
        clearance: ClearanceOptions::default(),
    }
}

#[test]
fn region_with_holes_and_two_parts_on_the_real_dem() {
    let Some(py_bin) = peers::python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("region.csv");
    let made = py(&py_bin, MAKE_REGION, &[&csv]);
    let f: Vec<f64> = made
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    let (area_a, area_b, area_all, plot_gap) = (f[0], f[1], f[2], f[3]);
    assert!((plot_gap - 4.0).abs() < 1e-6, "{plot_gap}");

    let dem = terracover::assets::dem().unwrap();
    let region = area_file::read_region(&csv, &planning_crs(&dem)).unwrap();
    assert_eq!(region.parts.len(), 2);
    assert_eq!(region.parts[0].holes.len(), 2);
    assert!((region.parts[0].area() - area_a).abs() < 1e-6 * area_a);
    assert!((region.parts[1].area() - area_b).abs() < 1e-6 * area_b);
    assert!((region.area() - area_all).abs() < 1e-6 * area_all);

    let t = Terrain::build_region(&dem, region.clone(), SurfaceOptions::default()).unwrap();
    // The cells tile the region and none reaches into a hole.
    let sum: f64 = t.cells.iter().map(|c| c.area()).sum();
    assert!(
        (sum - area_all).abs() < 1e-6 * area_all,
        "{sum} vs {area_all}"
    );
    for c in &t.cells {
        for h in &region.parts[0].holes {
            assert!(!h.contains(c.centroid()), "cell {:?} in a hole", c.pts);
        }
    }
    let params = PlanParams::default();
    let mut p = plan::run(&t, &params).unwrap();
    common::check_all(&p, &t);
    {
        // For the report: the same outer rings without holes.
        let plain = Region::new(
            region
                .parts
                .iter()
                .map(|q| terracover::geo::Part {
                    outer: q.outer.clone(),
                    holes: vec![],
                })
                .collect(),
        )
        .unwrap();
        let t0 = Terrain::build_region(&dem, plain, SurfaceOptions::default()).unwrap();
        let p0 = plan::run(&t0, &params).unwrap();
        eprintln!(
            "with holes: {} cells planned ({} around the holes), {} photos, {:.0} m path; without: {} cells, {} photos, {:.0} m",
            p.cells.len(),
            t.cells.len(),
            p.waypoints.len(),
            p.stats.path_length_m,
            t0.cells.len(),
            p0.waypoints.len(),
            p0.stats.path_length_m
        );
    }

    // No line is laid only to cover a hole: each line has a photo whose
    // footprint reaches the region (its centre in it, or nearer to its
    // boundary than half the footprint's shorter side; the outermost lines
    // of a cell lie past its edge so their swaths reach the edge).
    let reach = 0.5 * p.params.footprint_width_m.min(p.params.footprint_length_m);
    let lines = p.waypoints.iter().map(|w| w.line).max().unwrap() + 1;
    let mut over_holes = 0;
    for l in 0..lines {
        let on: Vec<[f64; 2]> = p
            .waypoints
            .iter()
            .filter(|w| w.line == l)
            .map(|w| [w.footprint[0], w.footprint[1]])
            .collect();
        let near = |q: [f64; 2]| {
            region.contains(q)
                || region
                    .rings()
                    .map(|r| r.distance_to_boundary(q))
                    .fold(f64::INFINITY, f64::min)
                    < reach
        };
        assert!(
            on.iter().any(|&q| near(q)),
            "line {l} does not reach the region"
        );
        over_holes += usize::from(
            on.iter()
                .any(|&q| region.parts[0].holes.iter().any(|h| h.contains(q))),
        );
    }
    eprintln!("{over_holes} of {lines} lines have photos centred over a hole");
    // Both parts are flown, one after the other: the photos switch part once.
    let part_of = |w: &plan::Waypoint| {
        let cell = terracover::geo::Polygon::new(p.cells[w.cell].polygon.clone()).unwrap();
        usize::from(!region.parts[0].outer.contains(cell.centroid()))
    };
    let switches = p
        .waypoints
        .windows(2)
        .filter(|w| part_of(&w[0]) != part_of(&w[1]))
        .count();
    assert_eq!(
        switches, 1,
        "the path goes between the parts {switches} times"
    );

    // The plan kept, and the plan around the holes (the sweep's cells,
    // whose seams run through the lake's extreme vertices), each measured.
    check_cover(&py_bin, dir.path(), &csv, &t, &mut p, area_all, "kept");
    let mut around = plan::run_around_holes(&t, &params).unwrap();
    assert_eq!(around.cells.len(), t.cells.len());
    assert!(p.stats.flight_time_s <= around.stats.flight_time_s);
    check_cover(
        &py_bin,
        dir.path(),
        &csv,
        &t,
        &mut around,
        area_all,
        "around",
    );

    // The plan JSON carries the holes and the second part; it reads back
    // to the same region.
    let json = serde_json::to_string(&p).unwrap();
    let back = Plan::from_json(&json, "test").unwrap();
    assert_eq!(back.area_holes.len(), 2);
    assert_eq!(back.area_parts.len(), 1);
    assert_eq!(back.region().unwrap(), region);
}

#[test]
fn hole_free_plan_json_has_no_region_fields() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area.clone(), SurfaceOptions::default()).unwrap();
    let via_region =
        Terrain::build_region(&dem, Region::single(area), SurfaceOptions::default()).unwrap();
    assert_eq!(t.cells, via_region.cells);
    let p = plan::run(&t, &PlanParams::default()).unwrap();
    let json = serde_json::to_string(&p).unwrap();
    for key in ["area_holes", "area_parts", "area_removed"] {
        assert!(!json.contains(key), "{key} in a hole-free plan");
    }
    assert_eq!(p, plan::run(&via_region, &PlanParams::default()).unwrap());
}

#[test]
fn subtracted_zone_across_the_boundary_is_not_covered() {
    // A 20 m wide strip across the bundled area (a road under a no-fly
    // zone): the area inside it is not in the analysis' mask, and the rest
    // is still covered by min_views photos.
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let b = area.bbox();
    let ym = 0.5 * (b[1] + b[3]);
    let road = terracover::geo::Polygon::new(vec![
        [b[0] - 20.0, ym - 10.0],
        [b[2] + 20.0, ym - 10.0],
        [b[2] + 20.0, ym + 10.0],
        [b[0] - 20.0, ym + 10.0],
    ])
    .unwrap();
    let region = Region::single(area.clone()).subtract(&[road]).unwrap();
    assert_eq!(region.removed.len(), 1);
    assert!(region.area() < area.area() - 0.9 * 20.0 * (b[2] - b[0]) * 0.8);
    let t = Terrain::build_region(&dem, region.clone(), SurfaceOptions::default()).unwrap();
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    assert_eq!(p.area_removed.len(), 1);
    let a = analysis::analyze(&t, &mut p, &opts(2.0)).unwrap();
    let inside_m2 = a.report.cells as f64 * 4.0;
    assert!(
        (inside_m2 - region.area()).abs() < 0.03 * region.area(),
        "{inside_m2} vs {}",
        region.area()
    );
    assert!(a.report.checks.coverage);
    assert!(a.report.views_per_point.min as u32 >= PlanParams::default().min_views);
}

#[test]
fn large_lake_no_line_wholly_over_it() {
    // A lake filling most of the bundled area (its rim 15 to 20 m wide):
    // whichever way is shorter (around the lake or over it), no line lies
    // wholly over the lake, and the rim is seen by min_views photos.
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let c = area.centroid();
    let lake: Vec<[f64; 2]> = area
        .pts
        .iter()
        .map(|q| [c[0] + 0.8 * (q[0] - c[0]), c[1] + 0.8 * (q[1] - c[1])])
        .collect();
    let lake = terracover::geo::Polygon::new(lake).unwrap();
    let region = Region::new(vec![terracover::geo::Part {
        outer: area,
        holes: vec![lake.clone()],
    }])
    .unwrap();
    let t = Terrain::build_region(&dem, region.clone(), SurfaceOptions::default()).unwrap();
    let params = PlanParams::default();
    let mut p = plan::run(&t, &params).unwrap();
    common::check_all(&p, &t);
    let deep = 0.5
        * p.params
            .footprint_width_m
            .hypot(p.params.footprint_length_m);
    let lines = p.waypoints.iter().map(|w| w.line).max().unwrap() + 1;
    for l in 0..lines {
        assert!(
            p.waypoints.iter().filter(|w| w.line == l).any(|w| {
                let q = [w.footprint[0], w.footprint[1]];
                !(lake.contains(q) && lake.distance_to_boundary(q) > deep)
            }),
            "line {l} lies wholly over the lake"
        );
    }
    let a = analysis::analyze(&t, &mut p, &opts(1.0)).unwrap();
    let inside_m2 = a.report.cells as f64 * a.report.cell_m * a.report.cell_m;
    assert!((inside_m2 - region.area()).abs() < 0.03 * region.area());
    assert!(a.report.checks.coverage, "{:?}", a.report.uncovered);
    assert!(a.report.views_per_point.min as u32 >= params.min_views);
    // Flown over instead: the outer ring's cells, lines from rim to rim
    // (as many as without the lake), the rim seen by min_views photos.
    let plain = Terrain::build(
        &dem,
        region.parts[0].outer.clone(),
        SurfaceOptions::default(),
    )
    .unwrap();
    let full = plan::run(&plain, &params).unwrap();
    let mut over = plan::run_over_holes(&t, &params).unwrap();
    assert_eq!(over.cells.len(), plain.cells.len());
    assert_eq!(over.stats.lines, full.stats.lines);
    // run keeps the shorter of the two.
    assert!(p.stats.flight_time_s <= over.stats.flight_time_s);
    let a = analysis::analyze(&t, &mut over, &opts(1.0)).unwrap();
    assert!(a.report.checks.coverage, "{:?}", a.report.uncovered);
    assert!(a.report.views_per_point.min as u32 >= params.min_views);
    eprintln!(
        "over the lake: {} of {} lines, {} photos, {:.0} s",
        over.stats.lines,
        full.stats.lines,
        over.waypoints.len(),
        over.stats.flight_time_s
    );
    eprintln!(
        "large lake (footprint {:.1} × {:.1} m): {} cells planned ({} around, {} over), {} photos, {} lines, {:.0} s",
        p.params.footprint_width_m,
        p.params.footprint_length_m,
        p.cells.len(),
        t.cells.len(),
        t.fly_over_cells.len(),
        p.waypoints.len(),
        lines,
        p.stats.flight_time_s
    );
}

#[test]
fn scene_draws_the_hole_and_part_outlines() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let c = area.centroid();
    let hole = terracover::geo::Polygon::new(vec![
        [c[0] - 20.0, c[1] - 15.0],
        [c[0] + 20.0, c[1] - 15.0],
        [c[0] + 5.0, c[1] + 15.0],
    ])
    .unwrap();
    let b = area.bbox();
    let far = terracover::geo::Polygon::new(vec![
        [b[2] + 100.0, b[1]],
        [b[2] + 200.0, b[1]],
        [b[2] + 150.0, b[1] + 90.0],
    ])
    .unwrap();
    let region = Region::new(vec![
        terracover::geo::Part {
            outer: area.clone(),
            holes: vec![hole.clone()],
        },
        terracover::geo::Part {
            outer: far.clone(),
            holes: vec![],
        },
    ])
    .unwrap();
    let t = Terrain::build_region(&dem, region, SurfaceOptions::default()).unwrap();
    let p = plan::run(&t, &PlanParams::default()).unwrap();
    let s = terracover::scene::build(&p, &t, &Default::default());
    let ends: Vec<[f64; 3]> = s
        .segments_of(terracover::scene::LayerId::Polygon)
        .iter()
        .flat_map(|g| [s.to_world(g.a), s.to_world(g.b)])
        .collect();
    for v in hole.pts.iter().chain(&far.pts).chain(&area.pts) {
        let d = ends
            .iter()
            .map(|e| (e[0] - v[0]).hypot(e[1] - v[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1.0, "vertex {v:?} drawn {d} m away");
    }
    // Segments drawn only along the rings: every one ends near a ring.
    for e in &ends {
        let d = [&area, &hole, &far]
            .iter()
            .map(|r| r.distance_to_boundary([e[0], e[1]]))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1.0, "a segment end {d} m off every ring");
    }
}

/// The analysis (on the region less its holes) and shapely's union of the
/// photos' footprints both find every point of it seen by min_views photos.
fn check_cover(
    py_bin: &PathBuf,
    dir: &std::path::Path,
    csv: &std::path::Path,
    t: &Terrain,
    p: &mut Plan,
    area_all: f64,
    what: &str,
) {
    // The analysis measures on the region less its holes.
    let a = analysis::analyze(t, p, &opts(1.0)).unwrap();
    let r = a.report.clone();
    let inside_m2 = r.cells as f64 * r.cell_m * r.cell_m;
    assert!(
        (inside_m2 - area_all).abs() < 0.02 * area_all,
        "analysis area {inside_m2} vs region {area_all}"
    );
    assert!(r.checks.coverage, "{:?}", r.uncovered);
    assert!(
        r.views_per_point.min as u32 >= p.params.min_views,
        "min views {} < {}",
        r.views_per_point.min,
        p.params.min_views
    );

    // Independently: shapely's union of the photos' footprints covers the
    // region less its holes, each point by min_views photos.
    let quads: Vec<Vec<[f64; 2]>> = p
        .waypoints
        .iter()
        .map(|w| {
            projection::footprint_corners(&p.params.camera, w, p.params.distance_m)
                .iter()
                .map(|c| [c[0], c[1]])
                .collect()
        })
        .collect();
    let qpath = dir.join("quads.json");
    std::fs::write(&qpath, serde_json::to_string(&quads).unwrap()).unwrap();
    let need = p.params.min_views.to_string();
    let out = Command::new(py_bin)
        .arg("-c")
        .arg(CHECK_COVER)
        .arg(csv)
        .arg(&qpath)
        .arg(&need)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    eprintln!(
        "{what}: shapely: region − union, region area, share < {need} views, min count, samples: {}; analysis min views {}",
        text.trim(),
        r.views_per_point.min
    );
    let g: Vec<f64> = text
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    assert!((g[1] - area_all).abs() < 1e-6 * area_all);
    assert!(
        g[0] < 1e-6 * area_all,
        "{} m² of the region outside every footprint",
        g[0]
    );
    assert!(
        g[3] >= p.params.min_views as f64,
        "a point seen by {} footprints",
        g[3]
    );
}
