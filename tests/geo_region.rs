//! Regions with holes and several parts (issue 17): validation, the sweep
//! decomposition into convex cells around the holes, and `subtract`.

mod common;

use terracover::geo::{Part, Polygon, Region};

fn poly(p: &[[f64; 2]]) -> Polygon {
    Polygon::new(p.to_vec()).unwrap()
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon {
    poly(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
}

fn region(outer: Polygon, holes: Vec<Polygon>) -> Region {
    Region::new(vec![Part { outer, holes }]).unwrap()
}

/// The cells tile the region: convex, their areas add up to the region's,
/// and a grid of sample points is inside exactly one cell when inside the
/// region (points on a cell edge are skipped), and in none otherwise.
fn check_tiling(r: &Region, cells: &[Polygon], step: f64) {
    check_convex_and_adding_up(r, cells, 1e-7);
    let [x0, y0, x1, y1] = r.bbox();
    let (mut inside, mut y) = (0usize, y0 + 0.37 * step);
    while y < y1 {
        let mut x = x0 + 0.41 * step;
        while x < x1 {
            let q = [x, y];
            let on_edge = cells.iter().any(|c| c.distance_to_boundary(q) < 1e-6)
                || r.rings().any(|c| c.distance_to_boundary(q) < 1e-6);
            if !on_edge {
                let n = cells.iter().filter(|c| c.contains(q)).count();
                let want = usize::from(r.contains(q));
                assert_eq!(n, want, "({x}, {y}) in {n} cells, region says {want}");
                inside += want;
            }
            x += step;
        }
        y += step;
    }
    assert!(inside > 0);
}

#[test]
fn square_with_a_square_hole_is_four_cells() {
    let r = region(
        rect(0.0, 0.0, 100.0, 100.0),
        vec![rect(40.0, 40.0, 60.0, 60.0)],
    );
    assert!((r.area() - 9600.0).abs() < 1e-9);
    let cells = r.cells();
    check_tiling(&r, &cells, 1.3);
    // A square annulus needs four convex pieces; the sweep finds four.
    assert_eq!(cells.len(), 4, "{cells:?}");
    assert!(!r.contains([50.0, 50.0]));
    assert!(
        r.contains([40.0, 50.0]),
        "a hole's edge belongs to the area"
    );
}

#[test]
fn hole_on_a_cell_seam() {
    // An L: its reflex vertex (60, 50) cuts the cells along x = 60 (or
    // y = 50); the hole has a vertex and an edge on both lines.
    let l = poly(&[
        [0.0, 0.0],
        [100.0, 0.0],
        [100.0, 50.0],
        [60.0, 50.0],
        [60.0, 100.0],
        [0.0, 100.0],
    ]);
    let hole = poly(&[[30.0, 30.0], [60.0, 30.0], [60.0, 50.0], [30.0, 45.0]]);
    // (60, 50) is a vertex of both: the hole touches the outer ring there.
    let e = Region::new(vec![Part {
        outer: l.clone(),
        holes: vec![hole],
    }])
    .unwrap_err();
    assert!(e.to_string().contains("hole 0"), "{e}");
    // Inside, with an edge on the seam line x = 60 and a vertex on y = 50.
    let hole = poly(&[[30.0, 20.0], [60.0, 20.0], [60.0, 40.0], [45.0, 50.0]]);
    let r = region(l, vec![hole]);
    let cells = r.cells();
    check_tiling(&r, &cells, 0.9);
    assert!(cells.len() <= 6, "{} cells", cells.len());
}

#[test]
fn hole_near_the_boundary_leaves_a_thin_strip() {
    let r = region(
        rect(0.0, 0.0, 200.0, 100.0),
        vec![poly(&[
            [20.0, 0.5],
            [180.0, 0.5],
            [150.0, 60.0],
            [50.0, 60.0],
        ])],
    );
    let cells = r.cells();
    check_tiling(&r, &cells, 0.7);
    // The 0.5 m strip under the hole is covered by a cell.
    assert!(cells.iter().any(|c| c.contains([100.0, 0.25])));
}

#[test]
fn several_holes_and_a_rotated_outer_ring() {
    let (s, c) = (0.3f64.sin(), 0.3f64.cos());
    let rot = |p: [f64; 2]| {
        [
            400_000.0 + p[0] * c - p[1] * s,
            3_800_000.0 + p[0] * s + p[1] * c,
        ]
    };
    let ring = |ps: &[[f64; 2]]| poly(&ps.iter().map(|&p| rot(p)).collect::<Vec<_>>());
    let outer = ring(&[
        [0.0, 0.0],
        [300.0, 0.0],
        [300.0, 200.0],
        [150.0, 260.0],
        [0.0, 200.0],
    ]);
    let holes = vec![
        ring(&[[30.0, 30.0], [80.0, 30.0], [80.0, 90.0], [30.0, 90.0]]),
        ring(&[[150.0, 50.0], [200.0, 80.0], [170.0, 150.0], [130.0, 110.0]]),
        ring(&[[220.0, 150.0], [260.0, 150.0], [240.0, 190.0]]),
    ];
    let r = region(outer, holes);
    let cells = r.cells();
    check_tiling(&r, &cells, 2.1);
    // Each hole adds at most a few cells.
    assert!(cells.len() <= 16, "{} cells", cells.len());
}

#[test]
fn several_parts_and_an_island() {
    let a = Part {
        outer: rect(0.0, 0.0, 100.0, 100.0),
        holes: vec![rect(20.0, 20.0, 80.0, 80.0)],
    };
    let island = Part {
        outer: rect(40.0, 40.0, 60.0, 60.0),
        holes: vec![],
    };
    let b = Part {
        outer: poly(&[[200.0, 0.0], [300.0, 0.0], [250.0, 80.0]]),
        holes: vec![],
    };
    let r = Region::new(vec![a, island, b]).unwrap();
    assert!((r.area() - (10000.0 - 3600.0 + 400.0 + 4000.0)).abs() < 1e-9);
    assert!(r.contains([50.0, 50.0]) && !r.contains([30.0, 50.0]));
    let cells = r.cells();
    check_tiling(&r, &cells, 1.7);
}

#[test]
fn bad_regions_name_the_ring() {
    let sq = rect(0.0, 0.0, 100.0, 100.0);
    let cases: Vec<(Vec<Part>, &str)> = vec![
        (
            vec![Part {
                outer: sq.clone(),
                holes: vec![rect(200.0, 0.0, 220.0, 20.0)],
            }],
            "hole 0 lies outside the outer ring",
        ),
        (
            vec![Part {
                outer: sq.clone(),
                holes: vec![rect(90.0, 10.0, 120.0, 20.0)],
            }],
            "hole 0 crosses or touches the outer ring",
        ),
        (
            vec![Part {
                outer: sq.clone(),
                holes: vec![rect(10.0, 10.0, 30.0, 30.0), rect(20.0, 20.0, 40.0, 40.0)],
            }],
            "hole 1 overlaps hole 0",
        ),
        (
            vec![Part {
                outer: sq.clone(),
                holes: vec![rect(10.0, 10.0, 50.0, 50.0), rect(20.0, 20.0, 30.0, 30.0)],
            }],
            "hole 1 overlaps hole 0",
        ),
        (
            vec![
                Part {
                    outer: sq.clone(),
                    holes: vec![],
                },
                Part {
                    outer: rect(50.0, 50.0, 150.0, 150.0),
                    holes: vec![],
                },
            ],
            "part 1 overlaps part 0",
        ),
        (
            // An island across the lake's shore, its first vertex in the lake.
            vec![
                Part {
                    outer: sq.clone(),
                    holes: vec![rect(20.0, 20.0, 60.0, 60.0)],
                },
                Part {
                    outer: rect(50.0, 30.0, 70.0, 40.0),
                    holes: vec![],
                },
            ],
            "part 1 overlaps part 0",
        ),
    ];
    for (parts, want) in cases {
        let e = Region::new(parts).unwrap_err().to_string();
        assert!(e.contains(want), "want {want:?}: {e}");
    }
}

#[test]
fn subtract_makes_holes_or_removed_areas() {
    let r = Region::single(rect(0.0, 0.0, 100.0, 100.0));
    // Inside: removed (not a hole, which may be flown over).
    let inner = r.subtract(&[rect(10.0, 10.0, 30.0, 30.0)]).unwrap();
    assert!(inner.parts[0].holes.is_empty());
    assert_eq!(inner.removed.len(), 1);
    assert!((inner.area() - 9600.0).abs() < 1e-6);
    assert!(!inner.contains([20.0, 20.0]) && inner.contains([10.0, 20.0]));
    // Across the boundary (a road): kept as removed; area from the cells.
    let road = rect(-10.0, 45.0, 110.0, 55.0);
    let cut = inner.subtract(std::slice::from_ref(&road)).unwrap();
    assert_eq!(cut.removed.len(), 2);
    assert!(
        (cut.area() - (9600.0 - 1000.0)).abs() < 1e-6,
        "{}",
        cut.area()
    );
    assert!(!cut.contains([50.0, 50.0]) && cut.contains([50.0, 60.0]));
    check_tiling(&cut, &cut.cells(), 1.1);
    // Outside: nothing changes. Over everything: an error.
    let same = r.subtract(&[rect(200.0, 0.0, 210.0, 10.0)]).unwrap();
    assert_eq!(same, r);
    let e = r.subtract(&[rect(-1.0, -1.0, 101.0, 101.0)]).unwrap_err();
    assert!(e.to_string().contains("nothing of the area is left"), "{e}");
}

#[test]
fn hole_free_areas_keep_the_old_decomposition() {
    let l = poly(&[
        [0.0, 0.0],
        [100.0, 0.0],
        [100.0, 50.0],
        [60.0, 50.0],
        [60.0, 100.0],
        [0.0, 100.0],
    ]);
    let r = Region::single(l.clone());
    assert_eq!(r.cells(), terracover::geo::decompose::convex_cells(&l));
}

mod random {
    use super::*;
    use proptest::prelude::*;

    /// A star-shaped ring around `c`: `radii` at evenly spaced angles.
    fn star(radii: &[f64], c: [f64; 2], rot: f64) -> Vec<[f64; 2]> {
        let n = radii.len();
        (0..n)
            .map(|k| {
                let a = rot + k as f64 * std::f64::consts::TAU / n as f64;
                [c[0] + radii[k] * a.cos(), c[1] + radii[k] * a.sin()]
            })
            .collect()
    }

    /// Where the holes go: far enough apart that holes of radius ≤ 15 with
    /// ±5 m of jitter never meet, and inside an outer ring of radius ≥ 60.
    const SLOTS: [[f64; 2]; 3] = [[-30.0, -20.0], [0.0, 28.0], [30.0, -20.0]];

    proptest! {
        #![proptest_config(crate::common::proptest_config(64))]
        /// Star-shaped areas with one to three star-shaped holes: the cells
        /// are convex and tile the area less the holes.
        #[test]
        fn sweep_tiles_random_regions(
            outer in proptest::collection::vec(60.0f64..100.0, 5..14),
            rot in 0.0f64..6.3,
            holes in proptest::collection::vec(
                (proptest::collection::vec(4.0f64..15.0, 3..9), -5.0f64..5.0, -5.0f64..5.0, 0.0f64..6.3),
                1..4,
            ),
        ) {
            let outer = Polygon::new(star(&outer, [0.0, 0.0], rot)).unwrap();
            let holes: Vec<Polygon> = holes
                .iter()
                .zip(SLOTS)
                .map(|((r, dx, dy, a), s)| Polygon::new(star(r, [s[0] + dx, s[1] + dy], *a)).unwrap())
                .collect();
            let r = Region::new(vec![Part { outer, holes }]).unwrap();
            check_tiling(&r, &r.cells(), 3.7);
        }
    }
}

/// The cells are convex and their areas add up to the region's, to `rel`.
fn check_convex_and_adding_up(r: &Region, cells: &[Polygon], rel: f64) {
    assert!(!cells.is_empty());
    for (i, c) in cells.iter().enumerate() {
        assert!(c.is_convex(), "cell {i} not convex: {:?}", c.pts);
    }
    let sum: f64 = cells.iter().map(Polygon::area).sum();
    let want = r.area();
    assert!(
        (sum - want).abs() <= rel * want,
        "cells {sum} vs region {want}"
    );
}

/// Found by fuzzing the shapefile reader (2026-12-24): an outer ring with a
/// sliver 383 km long and 8 mm wide, around a hole. The sweep merged
/// vertices within 10⁻⁹ of the span (0.4 mm), which moved the sliver's
/// corner and put the cells 23 m² (5 × 10⁻⁴) over the region's area.
#[test]
fn a_long_sliver_beside_a_hole_is_still_tiled_exactly() {
    let outer = poly(&[
        [1.386674531697547e-308, 3804200.0],
        [382700.0, 3804200.0001220703],
        [382700.0, 3804400.0],
        [382500.0, 3804400.0],
        [382500.0, 3804200.0075683594],
    ]);
    let hole = poly(&[
        [382550.00097656256, 3804250.0],
        [382600.0, 3804250.0],
        [382600.0, 3804300.0],
        [382550.0, 3804300.0],
        [382548.0, 3804250.0],
    ]);
    let r = Region::new(vec![
        Part {
            outer,
            holes: vec![hole],
        },
        Part {
            outer: rect(382800.0, 3804200.0, 382900.0, 3804300.0),
            holes: Vec::new(),
        },
    ])
    .unwrap();
    let cells = r.cells();
    // Sampling points as `check_tiling` does is no use over 383 km.
    check_convex_and_adding_up(&r, &cells, 1e-9);
    // The sliver's own cell keeps the ring's corner, not a merged one.
    assert!(
        cells
            .iter()
            .any(|c| c.pts.contains(&[382700.0, 3804200.0001220703])),
        "{cells:?}"
    );
}
