//! End-to-end plans on real DEMs from ../shared/data: every invariant, and
//! coverage of the whole area by the photos (pinhole projection of the
//! terrain, sampled over the polygon).

mod common;

use std::path::Path;

use common::*;
use terracover::geo::{area_file, Crs, Polygon};
use terracover::plan::{self, terrain::planning_crs, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn shared(name: &str) -> std::path::PathBuf {
    Path::new(SHARED).join(name)
}

#[test]
fn bundled_dem_paper_parameters() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    check_all(&plan, &t);
    check_gimbal_range(&plan);
    assert!(
        plan.warnings.iter().all(|w| !w.contains("gimbal")),
        "{:?}",
        plan.warnings
    );
    // The slopes face both ways: some photos are taken facing backwards.
    assert!(plan.waypoints.iter().any(|w| w.heading_deg != w.course_deg));
    assert_eq!(plan.crs, Crs::Epsg(32611));
    assert!(plan
        .waypoints
        .iter()
        .all(|w| w.lat.is_some() && w.lon.is_some()));
    let (f, missed) = coverage_fraction(&plan, &t, 2.0);
    assert_eq!(f, 1.0, "missed {:?}", &missed[..missed.len().min(5)]);
    // The paper's 269 air points came from a similar area; ours is 3·10⁴ m².
    assert!(
        plan.stats.waypoints > 150 && plan.stats.waypoints < 1000,
        "{}",
        plan.stats.waypoints
    );
}

#[test]
fn full_big_tujunga_tile_one_square_km() {
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let area = poly(&[
        [cx - 500.0, cy - 500.0],
        [cx + 500.0, cy - 480.0],
        [cx + 520.0, cy + 500.0],
        [cx - 480.0, cy + 520.0],
    ]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams {
        distance_m: 50.0,
        ..PlanParams::default()
    };
    let plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    let (f, missed) = coverage_fraction(&plan, &t, 10.0);
    assert_eq!(f, 1.0, "missed {:?}", &missed[..missed.len().min(5)]);
}

/// Arc length of the terrain curve of `line` from its start to each of `taus`
/// (increasing), by 3-point Gauss–Legendre on 2 cm steps: a reference that
/// knows nothing of the planner's knot pieces.
fn fine_arc(
    s: &terracover::surface::Surface,
    line: &plan::lines::ScanLine,
    taus: &[f64],
) -> Vec<f64> {
    let len = line.length();
    let t = [(line.b[0] - line.a[0]) / len, (line.b[1] - line.a[1]) / len];
    let speed = |tau: f64| {
        let g = s
            .at_xy(line.a[0] + tau * t[0], line.a[1] + tau * t[1])
            .unwrap()
            .gradient();
        (1.0 + (g[0] * t[0] + g[1] * t[1]).powi(2)).sqrt()
    };
    let gl3 = [
        (0.112_701_665_379_258_3, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.887_298_334_620_741_7, 5.0 / 18.0),
    ];
    let (mut acc, mut pos) = (0.0, 0.0);
    let mut out = Vec::with_capacity(taus.len());
    for &tau in taus {
        while pos < tau {
            let b = (pos + 0.02).min(tau);
            let h = b - pos;
            acc += h * gl3.iter().map(|(x, w)| w * speed(pos + x * h)).sum::<f64>();
            pos = b;
        }
        out.push(acc);
    }
    out
}

#[test]
fn footprint_centres_sit_at_their_arc_length() {
    // The bench's case: 1 km² in the middle of the full tile, d = 15 and 50 m.
    // Every centre's arc length from its line's start, integrated finely, must
    // equal the arc length it was placed at (measured: 1e-7 m; the earlier
    // cell/4 tabulation with a Newton step was off by up to 6e-5 m).
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let area = poly(&[
        [cx - 500.0, cy - 500.0],
        [cx + 500.0, cy - 500.0],
        [cx + 500.0, cy + 500.0],
        [cx - 500.0, cy + 500.0],
    ]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    for d in [15.0, 50.0] {
        let p = PlanParams {
            distance_m: d,
            ..PlanParams::default()
        };
        let cell = &t.cells()[0];
        let dir = plan::direction::choose(cell, p.direction).unwrap();
        let lines = plan::lines::lay(cell, &dir, &p, &t.surface).unwrap();
        for line in lines.lines.iter().step_by(9) {
            let lc = plan::footprints::place(&t.surface, line, &p).unwrap();
            let len = line.length();
            let u = [(line.b[0] - line.a[0]) / len, (line.b[1] - line.a[1]) / len];
            let mut taus: Vec<f64> = lc
                .centres
                .iter()
                .map(|c| (c.point[0] - line.a[0]) * u[0] + (c.point[1] - line.a[1]) * u[1])
                .collect();
            taus.push(len);
            let reference = fine_arc(&t.surface, line, &taus);
            for (c, r) in lc.centres.iter().zip(&reference) {
                assert!(
                    (c.s - r).abs() < 1e-6,
                    "d={d}: centre at s={} is at {r} m of arc",
                    c.s
                );
                let off = (c.point[0] - line.a[0]) * u[1] - (c.point[1] - line.a[1]) * u[0];
                // A few ulps of a UTM northing (4e-10 m).
                assert!(off.abs() < 1e-8, "d={d}: centre {off} m off its line");
            }
            let total = reference[reference.len() - 1];
            assert!(
                (lc.arc_length - total).abs() < 1e-6,
                "d={d}: arc {} vs {total}",
                lc.arc_length
            );
        }
    }
}

#[test]
fn plan_is_the_same_on_any_thread_count() {
    // 1 km² at d = 15 m: about 12 000 photos, enough to be split over threads.
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let area = poly(&[
        [cx - 500.0, cy - 500.0],
        [cx + 500.0, cy - 500.0],
        [cx + 500.0, cy + 500.0],
        [cx - 500.0, cy + 500.0],
    ]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let one = plan::run_with_threads(&t, &p, 1).unwrap();
    assert!(one.waypoints.len() > 10_000);
    for threads in [2, 3, 8] {
        assert!(
            plan::run_with_threads(&t, &p, threads).unwrap() == one,
            "{threads} threads"
        );
    }
}

#[test]
fn geographic_dem_is_planned_in_utm() {
    let path = shared("pysheds_dem.tif");
    let dem = terracover::dem::load(&path).unwrap();
    assert!(dem.crs.is_geographic());
    let crs = planning_crs(&dem);
    assert_eq!(crs, Crs::Epsg(32614), "the tile lies in UTM zone 14N");
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("area.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[-97.335,32.668],[-97.331,32.668],[-97.330,32.671],[-97.334,32.6715],[-97.335,32.668]]]}"#,
    )
    .unwrap();
    let area = area_file::read_area(&gj, &crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    // Every distance is metric: the resampled grid's cell is near 3″ ≈ 90 m.
    assert!(t.dem.dx > 60.0 && t.dem.dx < 100.0, "cell {}", t.dem.dx);
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    check_all(&plan, &t);
    assert_eq!(plan.crs, Crs::Epsg(32614));
    let w = &plan.waypoints[0];
    let (lat, lon) = (w.lat.unwrap(), w.lon.unwrap());
    assert!(
        (lat - 32.67).abs() < 0.01 && (lon + 97.333).abs() < 0.01,
        "{lat} {lon}"
    );
    let (f, _) = coverage_fraction(&plan, &t, 3.0);
    assert_eq!(f, 1.0);
}

#[test]
fn non_convex_area_on_a_real_gully() {
    // landlab's West Bijou gully: 3 m ESRI ASCII grid, no CRS, nodata around the gully.
    let t = common::gully_l();
    let p = PlanParams {
        distance_m: 5.0,
        ..PlanParams::default()
    };
    let plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    assert_eq!(plan.cells.len(), t.cells.len());
    assert!(plan.waypoints.iter().all(|w| w.lat.is_none()));
    // Every cell is flown in one go: cell indices never return.
    let mut seen = vec![];
    for w in &plan.waypoints {
        if seen.last() != Some(&w.cell) {
            assert!(!seen.contains(&w.cell), "cell {} visited twice", w.cell);
            seen.push(w.cell);
        }
    }
    let (f, missed) = coverage_fraction(&plan, &t, 1.0);
    assert_eq!(f, 1.0, "missed {:?}", &missed[..missed.len().min(5)]);
}

#[test]
fn nodata_inside_the_area_is_named() {
    // The Hugo site has nodata around its edges; an area over the edge fails.
    let dem = terracover::dem::load(&shared("landlab_hugo_site.asc")).unwrap();
    let area = poly(&[
        [100.0, 100.0],
        [400.0, 100.0],
        [400.0, 300.0],
        [100.0, 300.0],
    ]);
    let e = Terrain::build(&dem, area, SurfaceOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nodata") && e.contains("landlab_hugo_site.asc"),
        "{e}"
    );
}

#[test]
fn minimum_width_matches_shapely() {
    let text = include_str!("fixtures/geo/width_refs.json");
    let refs: serde_json::Value = serde_json::from_str(text).unwrap();
    for p in refs["polygons"].as_array().unwrap() {
        let pts: Vec<[f64; 2]> = p["vertices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()])
            .collect();
        let poly = Polygon::new(pts).unwrap();
        let want = p["width"].as_f64().unwrap();
        let got = terracover::plan::direction::optimal(&poly).width;
        assert!(
            (got - want).abs() <= 1e-9 * want.max(1.0),
            "{}: {got} vs shapely {want}",
            p["name"]
        );
    }
}
