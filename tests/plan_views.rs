//! Lines across each cell, as measured by the analysis on real DEMs (issue 10,
//! items 3–5): side overlap ≥ v − 0.01 at every photo a neighbouring line
//! covers, overlap across the seams of a non-convex area, and every point of
//! the area seen by at least N photos.
//!
//! Cells: 0.5 m on footprints of 22.5 × 15 m (d = 15 m), so one cell is
//! 0.022 of w: the side-overlap tolerance of 0.01 is then about half a cell,
//! which is why the side overlap is measured here at 0.25 m where it is asserted
//! against v − 0.01 (0.011 of w per cell).

mod common;

use std::path::Path;

use common::*;
use terracover::analysis::{self, AnalysisOptions, CoverageOptions, CoverageReport};
use terracover::geo::{area_file, Polygon};
use terracover::plan::{self, terrain::planning_crs, Plan, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn shared(name: &str) -> std::path::PathBuf {
    Path::new(SHARED).join(name)
}

fn analyse(t: &Terrain, plan: &mut Plan, cell: f64) -> CoverageReport {
    let opts = AnalysisOptions {
        coverage: CoverageOptions {
            cell_m: Some(cell),
            ..Default::default()
        },
        ..Default::default()
    };
    let a = analysis::analyze(t, plan, &opts).unwrap();
    let g = &a.grid;
    let thin: Vec<([f64; 2], u16)> = (0..g.geom.len())
        .filter(|&k| g.inside[k] && g.count[k] < plan.params.min_views as u16)
        .take(5)
        .map(|k| (g.geom.centre(k % g.geom.cols, k / g.geom.cols), g.count[k]))
        .collect();
    if !thin.is_empty() {
        eprintln!("cells under {} views: {thin:?}", plan.params.min_views);
    }
    eprintln!(
        "{} photos, {} lines; side min {:.3} median {:.3} ({} counted, {} excepted); seams {:?}; seen by ≥ {:?}",
        plan.stats.photos,
        plan.stats.lines,
        a.report.side_overlap.min,
        a.report.side_overlap.median,
        a.report.side_overlap.pairs,
        a.report.side_overlap.excepted,
        a.report.seam_overlap,
        a.report.seen_by_at_least
    );
    a.report
}

/// The side overlap and view assertions of every case.
fn check(r: &CoverageReport, v: f64, n: u32) {
    assert!(
        r.side_overlap.min >= v - 0.01,
        "side overlap min {} < v − 0.01 = {} ({} photos counted)",
        r.side_overlap.min,
        v - 0.01,
        r.side_overlap.pairs
    );
    assert!(r.side_overlap.pairs > 0);
    let seen = r.seen_by_at_least[&n.to_string()];
    assert_eq!(
        seen, 1.0,
        "seen by ≥ {n}: {seen}; uncovered {:?}",
        r.uncovered
    );
}

#[test]
fn bundled_area_side_overlap_and_two_views() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
}

#[test]
fn bundled_area_three_views() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams {
        min_views: 3,
        ..PlanParams::default()
    };
    let mut plan = plan::run(&t, &p).unwrap();
    assert!(plan.cells.iter().all(|c| c.views_lines == 3));
    let r = analyse(&t, &mut plan, 0.5);
    let seen = r.seen_by_at_least["3"];
    assert_eq!(
        seen, 1.0,
        "seen by ≥ 3: {seen}; uncovered {:?}",
        r.uncovered
    );
}

#[test]
fn one_view_restores_the_old_layout_and_two_cost_photos() {
    // N = 1: the first band the edge margin inside the area, as before; the
    // boundary strip is then seen by one line only.
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let one = PlanParams {
        min_views: 1,
        ..PlanParams::default()
    };
    let mut p1 = plan::run(&t, &one).unwrap();
    let r1 = analyse(&t, &mut p1, 0.5);
    assert_eq!(r1.seen_by_at_least["1"], 1.0);
    assert!(r1.seen_by_at_least["2"] < 1.0);
    let p = PlanParams::default();
    let mut p2 = plan::run(&t, &p).unwrap();
    plan::rules::added_by_rules(&t, &p, &mut p2).unwrap();
    let added = p2.stats.added_by_rules.unwrap();
    assert_eq!(
        added.min_views.photos,
        p2.stats.photos as i64 - p1.stats.photos as i64
    );
    assert!(added.min_views.photos > 0 && added.min_views.flight_time_s > 0.0);
    assert_eq!(added.seams.photos, 0, "a convex area has no seams");
    eprintln!(
        "bundled: N=1 {} photos {:.1} min, N=2 {} photos {:.1} min",
        p1.stats.photos,
        p1.stats.flight_time_s / 60.0,
        p2.stats.photos,
        p2.stats.flight_time_s / 60.0
    );
}

/// An L of about 3·10⁴ m² over the steep middle of the Big Tujunga tile.
fn tujunga_l() -> Terrain {
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (x, y) = (0.5 * (b[0] + b[2]) - 100.0, 0.5 * (b[1] + b[3]) - 100.0);
    let l = Polygon::new(vec![
        [x, y],
        [x + 200.0, y],
        [x + 200.0, y + 80.0],
        [x + 80.0, y + 80.0],
        [x + 80.0, y + 200.0],
        [x, y + 200.0],
    ])
    .unwrap();
    let t = Terrain::build(&dem, l, SurfaceOptions::default()).unwrap();
    assert!(t.cells.len() >= 2);
    t
}

#[test]
fn non_convex_mountain_area_overlaps_across_its_seams() {
    let t = tujunga_l();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    check_all(&plan, &t);
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
    let s = &r.seam_overlap;
    assert!(s.seams >= 1 && s.samples > 0, "{s:?}");
    let min = s.min.unwrap();
    assert!(
        min >= p.overlap.side,
        "seam overlap {min} < v at {:?}",
        s.worst_at
    );
    // Without the seam rule the two cells' photos share a narrower strip.
    let off = PlanParams {
        seam_overlap: false,
        ..PlanParams::default()
    };
    let mut plain = plan::run(&t, &off).unwrap();
    let r0 = analyse(&t, &mut plain, 0.5);
    assert!(r0.seam_overlap.min.unwrap() < min, "{:?}", r0.seam_overlap);
}

#[test]
fn lines_that_end_on_a_seam_are_carried_across_it() {
    // North–south lines in both cells of the L: each cell's lines end on the
    // seam (y = y0 + 80), so without the rule the cells share only the
    // strip their end photos' margins reach.
    let t = tujunga_l();
    let bearing = PlanParams {
        direction: plan::Direction::Bearing(0.0),
        ..PlanParams::default()
    };
    let mut with = plan::run(&t, &bearing).unwrap();
    let r = analyse(&t, &mut with, 0.25);
    check(&r, bearing.overlap.side, 2);
    let min = r.seam_overlap.min.unwrap();
    assert!(min >= bearing.overlap.side, "seam overlap {min}");
    let off = PlanParams {
        seam_overlap: false,
        ..bearing.clone()
    };
    let mut plain = plan::run(&t, &off).unwrap();
    let r0 = analyse(&t, &mut plain, 0.25);
    let min0 = r0.seam_overlap.min.unwrap();
    assert!(min0 < bearing.overlap.side, "without the rule: {min0}");
    plan::rules::added_by_rules(&t, &bearing, &mut with).unwrap();
    let added = with.stats.added_by_rules.unwrap();
    assert_eq!(
        added.seams.photos,
        with.stats.photos as i64 - plain.stats.photos as i64
    );
    assert!(added.seams.photos > 0);
    let per_cell: i64 = with
        .cells
        .iter()
        .map(|c| c.added_photos.unwrap().seams)
        .sum();
    assert_eq!(per_cell, added.seams.photos);
}

#[test]
fn non_convex_gully_without_crs() {
    // landlab's West Bijou gully: 3 m grid, no CRS; the L of tests/plan_real.rs.
    let t = common::gully_l();
    let p = PlanParams {
        distance_m: 5.0,
        ..PlanParams::default()
    };
    let mut plan = plan::run(&t, &p).unwrap();
    assert!(plan.waypoints.iter().all(|w| w.lat.is_none()));
    // w = 7.5 m: a 0.1 m cell is 0.013 of w.
    let r = analyse(&t, &mut plan, 0.1);
    check(&r, p.overlap.side, 2);
    let min = r.seam_overlap.min.unwrap();
    assert!(min >= p.overlap.side, "seam overlap {min}");
}

#[test]
fn geographic_dem_two_views() {
    let path = shared("pysheds_dem.tif");
    let dem = terracover::dem::load(&path).unwrap();
    assert!(dem.crs.is_geographic());
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("area.geojson");
    std::fs::write(
        &gj,
        r#"{"type":"Polygon","coordinates":[[[-97.3340,32.6690],[-97.3324,32.6690],[-97.3322,32.6703],[-97.3338,32.6705],[-97.3340,32.6690]]]}"#,
    )
    .unwrap();
    let area = area_file::read_area(&gj, &planning_crs(&dem)).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let p = PlanParams::default();
    let mut plan = plan::run(&t, &p).unwrap();
    let r = analyse(&t, &mut plan, 0.25);
    check(&r, p.overlap.side, 2);
}

/// Photos on the lines `lay` gives for each cell of `t`.
fn photos_on(t: &Terrain, p: &PlanParams, one_factor: bool) -> (usize, usize) {
    let (mut photos, mut lines) = (0, 0);
    for cell in t.cells() {
        let dir = plan::direction::choose(cell, p.direction).unwrap();
        let l = if one_factor {
            plan::lines::lay_one_factor(cell, &dir, p, &t.surface).unwrap()
        } else {
            plan::lines::lay(cell, &dir, p, &t.surface).unwrap()
        };
        lines += l.lines.len();
        for line in &l.lines {
            photos += plan::footprints::place(&t.surface, line, p)
                .unwrap()
                .centres
                .len();
        }
    }
    (photos, lines)
}

#[test]
fn per_line_spacing_saves_photos_against_one_factor_per_cell() {
    // N = 1 (the old coverage rule) so only the spacing differs: the old
    // terrain-corrected spacing took the cell's steepest cross slope for all
    // its lines. On 1 km² of the Big Tujunga tile (d = 50 m) and the bundled
    // area (d = 15 m).
    let dem = terracover::dem::load(&shared("srtm_bigtujunga30m_utm11.tif")).unwrap();
    let b = dem.bounds();
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let sq = Polygon::new(vec![
        [cx - 500.0, cy - 500.0],
        [cx + 500.0, cy - 500.0],
        [cx + 500.0, cy + 500.0],
        [cx - 500.0, cy + 500.0],
    ])
    .unwrap();
    let tile = Terrain::build(&dem, sq, SurfaceOptions::default()).unwrap();
    let bdem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&bdem.crs).unwrap();
    let bundled = Terrain::build(&bdem, area, SurfaceOptions::default()).unwrap();
    for (name, t, d) in [("tile 1 km²", &tile, 50.0), ("bundled", &bundled, 15.0)] {
        let p = PlanParams {
            distance_m: d,
            min_views: 1,
            ..PlanParams::default()
        };
        let (old, old_lines) = photos_on(t, &p, true);
        let (new, new_lines) = photos_on(t, &p, false);
        eprintln!(
            "{name}: one factor per cell {old} photos / {old_lines} lines, per line {new} / {new_lines}: {:+.1} %",
            100.0 * (new as f64 - old as f64) / old as f64
        );
        assert!(new < old, "{name}: {new} ≥ {old}");
    }
}

mod synthetic {
    use super::*;
    use proptest::prelude::*;

    /// Slopes, ridges and bowls on a 10 m grid, 450 m square.
    fn terrain(kind: u8, a: f64, tilt: f64) -> terracover::dem::Dem {
        synthetic_dem(45, 45, 10.0, move |x, y| {
            let (dx, dy) = (x - 220.0, y - 220.0);
            300.0
                + match kind {
                    0 => tilt * x + 0.5 * a * y / 100.0,
                    1 => a * (-(dy / 40.0).powi(2)).exp() + tilt * x,
                    _ => a * (dx * dx + dy * dy) / 100.0f64.powi(2),
                }
        })
    }

    /// A rectangle, or an L cut from it, turned by `rot` about its centre.
    fn area(wx: f64, wy: f64, rot: f64, l: bool) -> Polygon {
        let mut pts = if l {
            vec![
                [0.0, 0.0],
                [wx, 0.0],
                [wx, 0.45 * wy],
                [0.45 * wx, 0.45 * wy],
                [0.45 * wx, wy],
                [0.0, wy],
            ]
        } else {
            vec![[0.0, 0.0], [wx, 0.0], [wx, wy], [0.0, wy]]
        };
        let (s, c) = rot.sin_cos();
        for p in &mut pts {
            let (x, y) = (p[0] - 0.5 * wx, p[1] - 0.5 * wy);
            *p = [220.0 + c * x - s * y, 220.0 + s * x + c * y];
        }
        Polygon::new(pts).unwrap()
    }

    /// A case of the generator below: (kind, a, tilt) of the terrain, (wx,
    /// wy, rot, l) of the area, N.
    #[allow(clippy::too_many_arguments)]
    fn case(
        kind: u8,
        a: f64,
        tilt: f64,
        wx: f64,
        wy: f64,
        rot: f64,
        l: bool,
        n: u32,
    ) -> CoverageReport {
        let t = Terrain::build(
            &terrain(kind, a, tilt),
            area(wx, wy, rot, l),
            SurfaceOptions::default(),
        )
        .unwrap();
        let p = PlanParams {
            min_views: n,
            ..PlanParams::default()
        };
        let mut plan = plan::run(&t, &p).unwrap();
        check_all(&plan, &t);
        analyse(&t, &mut plan, 0.25)
    }

    #[test]
    fn corners_of_steep_planes_are_seen_by_three_photos() {
        // Found by random runs: with --min-views 3 one or a few 0.25 m cells
        // at a corner of the area were seen by 2 photos (0.99985 of the area
        // on the 25° plane, 0.99999 on the 18° one) until the line ends were
        // pushed out where the boundary's samples are seen by fewer than N
        // (plan::ends).
        for (a, tilt, wx, wy, rot, l) in [
            (
                24.0,
                0.45,
                71.18267866774113,
                50.52895453518665,
                3.163071216059146,
                true,
            ), // 25°
            (
                11.311709363223773,
                0.3150162077124128,
                75.4535306630405,
                60.833022713737975,
                0.8599761893709552,
                false,
            ), // 18°
        ] {
            let r = case(0, a, tilt, wx, wy, rot, l, 3);
            check(&r, 0.5, 3);
        }
    }

    #[test]
    fn a_corner_at_a_ridge_is_seen_with_one_view() {
        // Found by random runs: --min-views 1 on a ridge (slopes to 39°) left
        // two 0.25 m cells at the area's corner unseen until plan::ends.
        let r = case(
            1,
            38.448083844185014,
            0.4065758219926131,
            73.63732556930084,
            60.65517860226957,
            0.44294777459705625,
            true,
            1,
        );
        assert_eq!(r.seen_by_at_least["1"], 1.0, "uncovered {:?}", r.uncovered);
    }

    #[test]
    fn sharp_crests_crossed_obliquely_keep_the_side_overlap() {
        // Found by random runs (PROPTEST_RNG_SEED=11 / 777, 40 cases): on a
        // Gaussian ridge 35–40 m high and 40 m wide, photos on the flank whose
        // image corners look over the crest shared 0.483 (N = 3) / 0.404
        // (N = 1) of what they see with the neighbouring line, until the
        // samples where the swath model's edge depths are far from d were
        // checked with the pinhole (plan::side_check).
        for (a, tilt, wx, wy, rot, l, n) in [
            (
                36.198485166889206,
                0.0,
                60.0,
                50.0,
                2.223757155071937,
                false,
                3,
            ),
            (
                39.57859829595067,
                0.0,
                60.0,
                50.0,
                2.65960815496169,
                false,
                1,
            ),
        ] {
            let r = case(1, a, tilt, wx, wy, rot, l, n);
            check(&r, 0.5, n);
        }
    }

    #[test]
    fn a_ridge_corner_of_an_l_is_seen_by_three_photos() {
        // Found by random runs (PROPTEST_RNG_SEED=11, 40 cases): on a 39.7 m
        // ridge under an L-shaped area, two 0.25 m cells on the edge along
        // the lines were seen by 2 photos (0.99996 seen by ≥ 3): the outer
        // line below the anchor ended short of the edge, until those lines
        // had to reach past it (plan::per_line, REACH_LO).
        let r = case(
            1,
            39.66143831541169,
            -0.29819161754964013,
            60.0,
            68.1721944095912,
            3.1328046326501444,
            true,
            3,
        );
        check(&r, 0.5, 3);
    }

    proptest! {
        // A fixed sample in CI (reproducible); random exploration found the
        // crest and ridge-corner cases above; PROPTEST_RNG_SEED /
        // PROPTEST_CASES replace the sample.
        #![proptest_config(proptest_config(8))]

        #[test]
        fn side_overlap_seams_and_views_hold_on_synthetic_terrain(
            kind in 0u8..3, a in 5.0f64..40.0, tilt in -0.5f64..0.5,
            wx in 60.0f64..110.0, wy in 50.0f64..90.0, rot in 0.0f64..3.2, l in any::<bool>(),
            n in 1u32..4,
        ) {
            let t = Terrain::build(&terrain(kind, a, tilt), area(wx, wy, rot, l), SurfaceOptions::default()).unwrap();
            let p = PlanParams { min_views: n, ..PlanParams::default() };
            let mut plan = plan::run(&t, &p).unwrap();
            check_all(&plan, &t);
            let r = analyse(&t, &mut plan, 0.25);
            prop_assert!(r.side_overlap.min >= p.overlap.side - 0.01, "side {}", r.side_overlap.min);
            let seen = r.seen_by_at_least[&n.min(4).to_string()];
            prop_assert!(seen == 1.0, "seen by ≥ {n}: {seen}");
            if plan.cells.len() > 1 {
                let m = r.seam_overlap.min;
                prop_assert!(m.is_some_and(|m| m >= p.overlap.side), "seams {:?}", r.seam_overlap);
            }
        }
    }
}

#[test]
fn min_views_is_checked_and_old_plans_load_with_one_view() {
    for n in [0, plan::MAX_MIN_VIEWS + 1] {
        let p = PlanParams {
            min_views: n,
            ..PlanParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.starts_with("min_views: "), "{e}");
    }
    // A plan written before --min-views: no min_views, no seam_overlap.
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let plan = plan::run(&t, &PlanParams::default()).unwrap();
    assert_eq!(plan.params().min_views, 2);
    let mut json: serde_json::Value = serde_json::to_value(&plan).unwrap();
    let params = json["params"].as_object_mut().unwrap();
    params.remove("min_views").unwrap();
    params.remove("seam_overlap").unwrap();
    let old = Plan::from_json(&json.to_string(), "old.json").unwrap();
    assert_eq!(old.params().min_views, 1);
    assert!(!old.params().seam_overlap);
}
