//! The analysis (coverage, overlaps, GSD, clearance, folding) on terrain whose
//! answers are known by hand.

mod common;
mod peers;

use common::*;
use terracover::analysis::{self, AnalysisOptions, ClearanceOptions, CoverageOptions};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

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
fn flat_ground_overlap_count_and_overlaps_are_analytic() {
    // h = v = 0.5: along the track every point lies in exactly 2 footprints,
    // across in exactly 2, so away from the edges every cell is seen by 4
    // photos; achieved front and side overlaps are 1 − step/l and 1 − s/w.
    // A 0.4 m cell puts no cell centre on a footprint boundary. The lines are
    // 201 m long, so that photos spread evenly between centres 6.75 m in from
    // the ends are exactly l(1 − h) = 7.5 m apart.
    let dem = synthetic_dem(40, 40, 10.0, |_, _| 100.0);
    let area = poly(&[[50.0, 50.0], [251.0, 50.0], [251.0, 150.0], [50.0, 150.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut p = PlanParams::default();
    p.overlap.front = 0.5;
    p.overlap.side = 0.5;
    // One view per point: the layout these hand counts are for (N = 2 puts
    // the outer lines on the edges, see tests/plan_views.rs).
    p.min_views = 1;
    let mut plan = plan::run(&t, &p).unwrap();
    let cell = 0.4;
    let a = analysis::analyze(&t, &mut plan, &opts(cell)).unwrap();
    let (w, l) = (p.footprint_width(), p.footprint_length());
    let s = plan.cells[0].line_spacing_m;
    assert!((s - 0.5 * w).abs() < 1e-9, "spacing {s}");
    // Interior: one footprint in from every edge of the area.
    let g = &a.grid;
    let mut counts = Vec::new();
    for r in 0..g.geom.rows {
        for c in 0..g.geom.cols {
            let q = g.geom.centre(c, r);
            if q[0] > 50.0 + w && q[0] < 250.0 - w && q[1] > 50.0 + w && q[1] < 150.0 - w {
                counts.push(g.count[r * g.geom.cols + c]);
            }
        }
    }
    let fours = counts.iter().filter(|&&n| n == 4).count();
    assert_eq!(
        fours,
        counts.len(),
        "interior counts other than 4: {:?}",
        counts
            .iter()
            .filter(|&&n| n != 4)
            .take(10)
            .collect::<Vec<_>>()
    );
    let r = &a.report;
    assert_eq!(r.seen_by_at_least["1"], 1.0);
    // Front: median over pairs is h up to one cell of the footprint length
    // (the last step of each line is shorter, so the minimum is ≥ h).
    assert!(
        (r.front_overlap.median - 0.5).abs() <= cell / l + 1e-9,
        "front median {}",
        r.front_overlap.median
    );
    assert!(r.front_overlap.min >= 0.5 - cell / l - 1e-9);
    // Side: every photo with a next line, 1 − s/w up to one cell of w.
    assert!(
        (r.side_overlap.median - (1.0 - s / w)).abs() <= cell / w + 1e-9,
        "side median {}",
        r.side_overlap.median
    );
    assert!((r.side_overlap.min - (1.0 - s / w)).abs() <= cell / w + 1e-9);
    // A camera facing flat ground: the pinhole GSD is d·pitch/f everywhere.
    let planned = p.camera.gsd_cm(p.distance_m);
    assert!(
        (r.gsd_cm.min - planned).abs() < 1e-4 * planned,
        "{:?}",
        r.gsd_cm
    );
    assert!(
        (r.gsd_cm.max - planned).abs() < 1e-4 * planned,
        "{:?}",
        r.gsd_cm
    );
    assert!(r.safe() && r.checks.no_fold, "{}", r.summary());
    assert!((r.min_clearance_m - p.distance_m).abs() < 1e-6);
}

#[test]
fn uniform_slope_matches_hand_computed_footprints() {
    // z = 0.5 x (26.6°). Lines run along x; each camera looks along −n from d,
    // so its image of the plane is the w × l rectangle of the tangent plane:
    // in plan, w across (y) and l·cos α along (x), around the centre.
    let slope: f64 = 0.5;
    let dem = synthetic_dem(50, 30, 10.0, |x, _| 500.0 + slope * x);
    let area = poly(&[[60.0, 60.0], [400.0, 60.0], [400.0, 200.0], [60.0, 200.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    let cell = 0.3;
    let a = analysis::analyze(&t, &mut plan, &opts(cell)).unwrap();
    let (w, l) = (p.footprint_width(), p.footprint_length());
    let cos_a = 1.0 / (1.0 + slope * slope).sqrt();
    let g = &a.grid;
    let k = plan.waypoints.len() / 2;
    let wp = &plan.waypoints[k];
    let seen: std::collections::HashSet<u32> = g.seen[k].iter().copied().collect();
    let (hx, hy) = (0.5 * l * cos_a, 0.5 * w);
    let (mut inside_missed, mut outside_seen, mut n_in) = (0, 0, 0);
    for r in 0..g.geom.rows {
        for c in 0..g.geom.cols {
            let q = g.geom.centre(c, r);
            let (dx, dy) = (
                (q[0] - wp.footprint[0]).abs(),
                (q[1] - wp.footprint[1]).abs(),
            );
            let idx = (r * g.geom.cols + c) as u32;
            if dx < 0.98 * hx && dy < 0.98 * hy {
                n_in += 1;
                if !seen.contains(&idx) {
                    inside_missed += 1;
                }
            } else if (dx > 1.02 * hx || dy > 1.02 * hy) && seen.contains(&idx) {
                outside_seen += 1;
            }
        }
    }
    assert!(n_in > 1000);
    assert_eq!((inside_missed, outside_seen), (0, 0));
    let area_seen = g.seen[k].len() as f64 * cell * cell;
    let hand = w * l * cos_a;
    assert!(
        (area_seen / hand - 1.0).abs() < 0.03,
        "seen {area_seen} m² vs {hand}"
    );
    // The image plane is parallel to the slope: uniform GSD, at the planned value.
    let planned = p.camera.gsd_cm(p.distance_m);
    let r = &a.report;
    assert!((r.gsd_cm.ratio - 1.0).abs() < 1e-3, "{:?}", r.gsd_cm);
    assert!((r.gsd_cm.mean - planned).abs() < 1e-3 * planned);
    assert_eq!(r.seen_by_at_least["1"], 1.0);
    // The most frontal view of any cell is within the image's half diagonal
    // (the area's corners are seen only near a photo's corner).
    let [tx, ty] = p.camera.half_fov_tan();
    let half_diag = tx.hypot(ty).atan().to_degrees();
    assert!(
        r.view_angle_deg.max <= half_diag + 1e-3,
        "{:?}",
        r.view_angle_deg
    );
    assert!(r.view_angle_deg.mean < 20.0, "{:?}", r.view_angle_deg);
}

#[test]
fn realistic_terrain_is_fully_covered_with_occlusion() {
    let dem = synthetic_dem(45, 45, 10.0, |x, y| {
        300.0 + 0.2 * x + 25.0 * (x / 70.0).sin() * (y / 90.0).cos()
    });
    let area = poly(&[[80.0, 60.0], [330.0, 90.0], [300.0, 320.0], [90.0, 300.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut plan, &AnalysisOptions::default()).unwrap();
    let r = &a.report;
    assert_eq!(r.seen_by_at_least["1"], 1.0, "{}", r.summary());
    assert!(r.seen_by_at_least["2"] > 0.9);
    assert!(r.safe(), "{}", r.summary());
    // The JSON has the promised shape.
    let v = serde_json::to_value(r).unwrap();
    for k in ["1", "2", "3", "4"] {
        let f = v["seen_by_at_least"][k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f));
    }
    for k in ["min", "mean", "max"] {
        assert!(v["gsd_cm"][k].as_f64().unwrap() > 0.0);
    }
    assert!(v["min_clearance_m"].as_f64().unwrap() > 5.0);
}

/// The bundled Big Tujunga crop (EPSG:32611) with the paper's parameters.
#[test]
fn bundled_dem_with_paper_parameters_is_fully_covered() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&terracover::geo::Crs::Epsg(32611)).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    assert_eq!(
        (p.overlap.front, p.overlap.side, p.distance_m),
        (0.356, 0.5, 15.0)
    );
    let mut plan = plan::run(&t, &p).unwrap();
    let a = analysis::analyze(&t, &mut plan, &AnalysisOptions::default()).unwrap();
    let r = &a.report;
    println!("{}", r.summary());
    assert_eq!(r.seen_by_at_least["1"], 1.0, "{}", r.summary());
    assert!(r.safe());
    assert!(r.front_overlap.median > 0.3 && r.side_overlap.median > 0.4);
}

#[test]
fn ridge_cut_by_a_segment_fails_and_an_inserted_via_fixes_it() {
    // A knife-edge ridge across the lines (flanks at 76°): the chord between
    // the air points on either side passes within d·cos α ≈ 3.6 m of the crest.
    let dem = synthetic_dem(120, 60, 2.0, |x, _| {
        300.0 + (60.0 - 4.0 * (x - 120.0).abs()).max(0.0)
    });
    let area = poly(&[[40.0, 40.0], [200.0, 40.0], [200.0, 80.0], [40.0, 80.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    // h = 0.1: photos placed by their projected footprints (plan::projected)
    // leave a chord across the crest (with h = 0 they straddle it closer).
    let mut p = PlanParams::default();
    p.overlap.front = 0.1;
    let mut plan = plan::run(&t, &p).unwrap();
    let mut o = opts(0.5);
    // Insertion is the default: off, the cut segment fails the plan.
    o.clearance.insert = false;
    let a = analysis::analyze(&t, &mut plan.clone(), &o).unwrap();
    let r = &a.report;
    println!("{}", r.summary());
    assert!(!r.checks.clearance, "{}", r.summary());
    assert!(r.min_clearance_m < 5.0);
    let low = &r.clearance.segments[r.clearance.too_low[0]];
    assert_eq!(low.kind, analysis::clearance::SegmentKind::Line);
    assert!((low.worst_at[0] - 120.0).abs() < 10.0, "{:?}", low.worst_at);
    // With insertion, via points above the crest make every segment clear.
    o.clearance.insert = true;
    let fixed = analysis::analyze(&t, &mut plan, &o).unwrap();
    assert!(fixed.report.checks.clearance, "{}", fixed.report.summary());
    assert!(!plan.via.is_empty());
    assert_eq!(plan.via.len(), fixed.report.clearance.inserted.len());
    for v in &plan.via {
        assert!((v.position[0] - 120.0).abs() < 10.0, "{v:?}");
        assert!(v.agl_m >= 5.0);
    }
    // Re-checking the plan with its vias (no insertion) passes, and the JSON
    // round trip keeps them.
    o.clearance.insert = false;
    let json = serde_json::to_string(&plan).unwrap();
    let mut back = terracover::plan::Plan::from_json(&json, "mem").unwrap();
    assert_eq!(back.via.len(), plan.via.len());
    for (b, v) in back.via.iter().zip(&plan.via) {
        assert_eq!(b.after_index, v.after_index);
        assert!((0..3).all(|i| (b.position[i] - v.position[i]).abs() < 1e-9));
    }
    let again = analysis::analyze(&t, &mut back, &o).unwrap();
    assert!(again.report.safe(), "{}", again.report.summary());
}

#[test]
fn altitude_above_ground_limit_is_checked() {
    let dem = synthetic_dem(40, 40, 10.0, |_, _| 100.0);
    let area = poly(&[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let mut o = opts(1.0);
    o.clearance.max_agl_m = 10.0;
    let a = analysis::analyze(&t, &mut plan, &o).unwrap();
    assert!(!a.report.checks.agl && !a.report.safe());
    assert!(a.report.warnings.iter().any(|w| w.contains("above ground")));
}

#[test]
fn narrow_valley_folds_the_offset_and_is_reported() {
    // A Gaussian valley 15 m deep, σ = 10 m: the bottom's radius of curvature
    // is σ²/(2·15) ≈ 3.3 m (more after the surface's smoothing), far below d.
    let valley = |s: f64| move |x: f64, _y: f64| 300.0 - 15.0 * (-((x - 120.0) / s).powi(2)).exp();
    let area = poly(&[[40.0, 40.0], [200.0, 40.0], [200.0, 80.0], [40.0, 80.0]]);
    let dem = synthetic_dem(120, 60, 2.0, valley(10.0));
    let t = Terrain::build(&dem, area.clone(), SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut plan, &opts(0.5)).unwrap();
    let f = &a.report.fold;
    println!("{}", a.report.summary());
    assert!(f.folds() && !a.report.checks.no_fold);
    assert!(f.min_concave_radius_m.unwrap() < 15.0);
    assert!(!f.curvature_waypoints.is_empty());
    for &k in &f.affected_waypoints {
        let x = plan.waypoints[k].footprint[0];
        assert!((x - 120.0).abs() < 25.0, "waypoint {k} at x = {x}");
    }
    assert!(f
        .suggestion
        .as_deref()
        .unwrap()
        .contains("lower the distance"));
    // A wide valley (radius ≈ σ²/(2·depth) = 180 m) does not fold.
    let dem = synthetic_dem(120, 60, 2.0, |x, _| {
        300.0 - 10.0 * (-((x - 120.0) / 60.0).powi(2)).exp()
    });
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut plan, &opts(0.5)).unwrap();
    assert!(!a.report.fold.folds(), "{:?}", a.report.fold);
}

#[test]
fn geotiff_round_trips_through_our_reader() {
    let dem = synthetic_dem(40, 40, 10.0, |x, y| 100.0 + 0.1 * x + 0.05 * y);
    let area = poly(&[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut plan, &opts(2.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for crs in [
        terracover::geo::Crs::Local,
        terracover::geo::Crs::Epsg(32611),
    ] {
        let path = dir.path().join("overlap.tif");
        let (geom, vals) = analysis::overlay_values(&a.grid, analysis::OverlayKind::Overlap);
        analysis::raster::write_geotiff(&path, &geom, &vals, &crs).unwrap();
        let back = terracover::dem::load(&path).unwrap();
        assert_eq!(back.crs, crs);
        assert_eq!((back.cols, back.rows), (geom.cols, geom.rows));
        // Pixel-is-area: the first node is the north-west cell's centre.
        assert!((back.x0 - (geom.x_min + 0.5 * geom.cell_m)).abs() < 1e-9);
        assert!((back.y0 - (geom.y_max - 0.5 * geom.cell_m)).abs() < 1e-9);
        for (b, v) in back.z.iter().zip(&vals) {
            if v.is_finite() {
                assert_eq!(*b, *v as f64);
            } else {
                assert!(b.is_nan(), "nodata read back as {b}");
            }
        }
    }
    // The PNG map of a local-frame plan (no true north to state).
    let png = dir.path().join("gsd.png");
    let inp = terracover::plot::map::MapInput {
        grid: &a.grid,
        area: &t.area,
        cells: &t.cells,
        crs: &terracover::geo::Crs::Local,
        subtitle: String::new(),
    };
    terracover::plot::map::write_png(&png, terracover::plot::map::MapKind::Gsd, &inp, 800).unwrap();
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn geotiff_reads_in_rasterio() {
    let Some(py) = peers::python() else { return };
    let dem = synthetic_dem(40, 40, 10.0, |_, _| 100.0);
    let area = poly(&[[50.0, 50.0], [250.0, 50.0], [250.0, 150.0], [50.0, 150.0]]);
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut plan = plan::run(&t, &PlanParams::default()).unwrap();
    let a = analysis::analyze(&t, &mut plan, &opts(2.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gsd.tif");
    let (geom, vals) = analysis::overlay_values(&a.grid, analysis::OverlayKind::Gsd);
    analysis::raster::write_geotiff(&path, &geom, &vals, &terracover::geo::Crs::Epsg(32611))
        .unwrap();
    let script = r#"
import sys, rasterio, numpy as np
with rasterio.open(sys.argv[1]) as d:
    a = d.read(1, masked=True)
    t = d.transform
    print(d.crs.to_epsg(), d.width, d.height, d.nodata, t.a, t.c, t.f, d.tags().get('AREA_OR_POINT'),
          float(a.min()), float(a.max()), int(a.count()))
"#;
    let out = std::process::Command::new(py)
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(f[0], "32611");
    assert_eq!(f[1].parse::<usize>().unwrap(), geom.cols);
    assert_eq!(f[2].parse::<usize>().unwrap(), geom.rows);
    assert_eq!(
        f[3].parse::<f64>().unwrap(),
        analysis::raster::NODATA as f64
    );
    assert!((f[4].parse::<f64>().unwrap() - geom.cell_m).abs() < 1e-9);
    assert!((f[5].parse::<f64>().unwrap() - geom.x_min).abs() < 1e-6);
    assert!((f[6].parse::<f64>().unwrap() - geom.y_max).abs() < 1e-6);
    assert_eq!(f[7], "Area");
    let finite: Vec<f32> = vals.iter().copied().filter(|v| v.is_finite()).collect();
    let lo = finite.iter().copied().fold(f32::INFINITY, f32::min);
    assert!((f[8].parse::<f64>().unwrap() - lo as f64).abs() < 1e-5);
    assert_eq!(f[10].parse::<usize>().unwrap(), finite.len());
}

/// The per-photo work is split over threads; the grid must not depend on how.
#[test]
fn coverage_is_the_same_on_any_thread_count() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    let grid = |threads| {
        let o = CoverageOptions {
            threads,
            ..Default::default()
        };
        terracover::analysis::coverage::compute(&t, &plan, &o).unwrap()
    };
    // Bit for bit (NaN marks unseen cells, and NaN != NaN).
    let bits = |g: &terracover::analysis::coverage::CoverageGrid| {
        (
            g.inside.clone(),
            g.count.clone(),
            g.seen.clone(),
            g.z.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            g.gsd_cm.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            g.view_angle_deg
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
        )
    };
    let one = grid(1);
    assert!(one.count.iter().any(|&c| c >= 4));
    for threads in [2, 3, 8] {
        assert!(
            bits(&grid(threads)) == bits(&one),
            "{threads} threads differ from one"
        );
    }
}

/// The summary says how far coarse cells can be trusted for the overlaps: the default 1.5 m
/// cell on the bundled plan (d = 15 m, a 15 m footprint side) spans 0.1 of a footprint and
/// gets the caveat with the cell that would measure to 0.02; a 0.3 m cell gets none.
#[test]
fn summary_gives_the_overlaps_resolution_when_cells_are_coarse() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&terracover::geo::Crs::Epsg(32611)).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let side = p
        .camera
        .footprint_width(p.distance_m)
        .min(p.camera.footprint_length(p.distance_m));
    let mut plan = plan::run(&t, &p).unwrap();
    let coarse = analysis::analyze(&t, &mut plan, &opts(1.5)).unwrap().report;
    assert!((coarse.overlap_resolution - 1.5 / side).abs() < 1e-12);
    let text = coarse.summary();
    let want = format!("cells of {:.2} m or less", 0.02 * side);
    assert!(
        text.contains("overlaps are good to about ±0.10") && text.contains(&want),
        "{text}"
    );
    let fine = analysis::analyze(&t, &mut plan, &opts(0.3)).unwrap().report;
    assert!(fine.overlap_resolution <= analysis::OVERLAP_RESOLUTION_GOAL + 1e-12);
    assert!(
        !fine.summary().contains("good to about"),
        "{}",
        fine.summary()
    );
}
