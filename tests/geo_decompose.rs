//! Convex decomposition: cells are convex and tile the polygon exactly.

use proptest::prelude::*;
use terracover::geo::decompose::{convex_cells, BestOf, Decomposer, ExtensionCuts, HertelMehlhorn};
use terracover::geo::Polygon;

fn poly(v: &[[f64; 2]]) -> Polygon {
    Polygon::new(v.to_vec()).unwrap()
}

/// Checks the tiling: every cell is CCW and convex with its vertices in the
/// polygon, the areas add up, and sample points away from all boundaries lie
/// in exactly one cell if inside the polygon and in none if outside.
fn assert_tiles(p: &Polygon, cells: &[Polygon], samples: usize) {
    assert!(!cells.is_empty());
    let sum: f64 = cells.iter().map(|c| c.area()).sum();
    assert!(
        (sum - p.area()).abs() <= 1e-9 * p.area(),
        "areas {sum} vs {}",
        p.area()
    );
    for c in cells {
        assert!(c.signed_area() > 0.0, "cell not CCW: {c:?}");
        assert!(c.is_convex(), "cell not convex: {c:?}");
        for v in &c.pts {
            // Polygon vertices, or cut points on the boundary or inside.
            assert!(p.contains(*v), "cell vertex {v:?} is outside the polygon");
        }
    }
    let [x0, y0, x1, y1] = p.bbox();
    let eps = 1e-7 * (x1 - x0).max(y1 - y0);
    let k = (samples as f64).sqrt().ceil() as usize;
    for i in 0..k {
        for j in 0..k {
            // Irrational-ish offsets keep samples off grid-aligned edges.
            let q = [
                x0 + (x1 - x0) * (i as f64 + 0.5137) / k as f64,
                y0 + (y1 - y0) * (j as f64 + 0.4271) / k as f64,
            ];
            if p.distance_to_boundary(q) < eps
                || cells.iter().any(|c| c.distance_to_boundary(q) < eps)
            {
                continue;
            }
            let n = cells.iter().filter(|c| c.contains(q)).count();
            let want = usize::from(p.contains(q));
            assert_eq!(n, want, "point {q:?} in {n} cells, inside = {want}");
        }
    }
}

#[test]
fn convex_input_is_its_own_cell() {
    let p = poly(&[[0.0, 0.0], [4.0, 0.0], [5.0, 3.0], [2.0, 5.0], [-1.0, 3.0]]);
    let cells = convex_cells(&p);
    assert_eq!(cells, vec![p.clone()]);
    // Collinear vertices on a convex ring are kept as given.
    let q = poly(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]);
    assert_eq!(convex_cells(&q), vec![q]);
}

#[test]
fn l_shape_gives_two_cells() {
    let p = poly(&[
        [0.0, 0.0],
        [20.0, 0.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ]);
    let cells = convex_cells(&p);
    assert_eq!(cells.len(), 2, "{cells:?}");
    assert_tiles(&p, &cells, 2500);
}

#[test]
fn u_shape_gives_three_cells() {
    let p = poly(&[
        [0.0, 0.0],
        [30.0, 0.0],
        [30.0, 20.0],
        [20.0, 20.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ]);
    let cells = convex_cells(&p);
    assert!(cells.len() <= 3, "{} cells: {cells:?}", cells.len());
    assert_tiles(&p, &cells, 2500);
}

#[test]
fn comb_and_utm_coordinates() {
    // A comb with 5 teeth, at UTM-sized coordinates: 5 reflex vertices pairs.
    let (ox, oy) = (388_000.0, 3_795_000.0);
    let mut v = vec![[ox, oy]];
    for t in 0..5 {
        let x = ox + t as f64 * 20.0;
        v.push([x + 10.0, oy]);
        v.push([x + 10.0, oy + 5.0]);
        v.push([x + 20.0, oy + 5.0]);
        v.push([x + 20.0, oy]);
    }
    v.push([ox + 110.0, oy]);
    v.push([ox + 110.0, oy + 50.0]);
    v.push([ox, oy + 50.0]);
    // The teeth point down: the gaps are notches in the bottom edge.
    let p = poly(&v);
    let r = p.reflex_vertices().len();
    let cells = convex_cells(&p);
    assert!(
        cells.len() <= 2 * r + 1,
        "{} cells for {r} reflex",
        cells.len()
    );
    assert_tiles(&p, &cells, 4000);
}

#[test]
fn straight_vertices_in_a_non_convex_ring() {
    // L-shape with extra points along its edges.
    let p = poly(&[
        [0.0, 0.0],
        [10.0, 0.0],
        [20.0, 0.0],
        [20.0, 10.0],
        [15.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
        [0.0, 10.0],
    ]);
    let cells = convex_cells(&p);
    assert_eq!(cells.len(), 2, "{cells:?}");
    let sum: f64 = cells.iter().map(|c| c.area()).sum();
    assert!((sum - 300.0).abs() < 1e-9);
    for c in &cells {
        assert!(c.is_convex());
    }
}

#[test]
fn notch_hm_needs_three_cuts_need_two() {
    let p = poly(&[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 1.0], [0.0, 4.0]]);
    // Vertex diagonals only: three pieces.
    let hm = HertelMehlhorn.decompose(&p);
    assert_eq!(hm.len(), 3);
    assert_tiles(&p, &hm, 900);
    // An extension cut through the notch: two.
    let cuts = ExtensionCuts.decompose(&p);
    assert_eq!(cuts.len(), 2);
    assert_tiles(&p, &cuts, 900);
    assert_eq!(BestOf.decompose(&p), convex_cells(&p));
    assert_eq!(convex_cells(&p), cuts);
}

/// Whether a cell is an axis-aligned rectangle (up to straight vertices).
fn is_rect(c: &Polygon) -> bool {
    let [x0, y0, x1, y1] = c.bbox();
    (c.area() - (x1 - x0) * (y1 - y0)).abs() < 1e-9 * c.area()
}

#[test]
fn orthogonal_areas_give_rectangles() {
    let l = poly(&[
        [0.0, 0.0],
        [20.0, 0.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ]);
    let cells = convex_cells(&l);
    assert_eq!(cells.len(), 2);
    assert!(cells.iter().all(is_rect), "{cells:?}");
    let u = poly(&[
        [0.0, 0.0],
        [30.0, 0.0],
        [30.0, 20.0],
        [20.0, 20.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ]);
    let cells = convex_cells(&u);
    assert_eq!(cells.len(), 3);
    assert!(cells.iter().all(is_rect), "{cells:?}");
    assert_tiles(&u, &cells, 2500);
}

#[test]
fn many_vertices_is_fast_enough() {
    // A 400-vertex star: decomposition must not be cubic-slow.
    let n = 400;
    let v: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let r = if i % 2 == 0 {
                100.0
            } else {
                60.0 + (i % 7) as f64
            };
            [r * t.cos(), r * t.sin()]
        })
        .collect();
    let p = poly(&v);
    let t0 = std::time::Instant::now();
    let cells = convex_cells(&p);
    assert!(t0.elapsed().as_secs_f64() < 5.0);
    assert!(cells.len() <= 2 * p.reflex_vertices().len() + 1);
    assert_tiles(&p, &cells, 2500);
}

/// A random star-shaped (hence simple, usually non-convex) polygon.
fn star() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (4usize..30, -1e4f64..1e4, -1e4f64..1e4).prop_flat_map(|(n, cx, cy)| {
        (
            prop::collection::vec(0.0f64..0.45, n),
            prop::collection::vec(0.2f64..10.0, n),
        )
            .prop_map(move |(jit, rad)| {
                (0..n)
                    .map(|i| {
                        let t = std::f64::consts::TAU * (i as f64 + jit[i]) / n as f64;
                        [cx + rad[i] * t.cos(), cy + rad[i] * t.sin()]
                    })
                    .collect()
            })
    })
}

/// A random orthogonal-ish "skyline": a histogram polygon with flat roofs.
fn skyline() -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec(1u32..10, 2..12).prop_map(|h| {
        let mut v = vec![[0.0, 0.0], [h.len() as f64, 0.0]];
        for (i, &y) in h.iter().enumerate().rev() {
            v.push([(i + 1) as f64, y as f64]);
            v.push([i as f64, y as f64]);
        }
        v
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_stars_tile_exactly(pts in star()) {
        let p = Polygon::new(pts).unwrap();
        let r = p.reflex_vertices().len();
        let hm = HertelMehlhorn.decompose(&p);
        prop_assert!(hm.len() <= 2 * r + 1);
        assert_tiles(&p, &hm, 400);
        let cuts = ExtensionCuts.decompose(&p);
        assert_tiles(&p, &cuts, 400);
        let best = convex_cells(&p);
        prop_assert!(best.len() <= hm.len());
        assert_tiles(&p, &best, 400);
    }

    #[test]
    fn random_skylines_tile_exactly(pts in skyline()) {
        let p = Polygon::new(pts).unwrap();
        let r = p.reflex_vertices().len();
        let cuts = ExtensionCuts.decompose(&p);
        // Orthogonal rings never need the fallback: at most r + 1 cells.
        prop_assert!(cuts.len() <= r + 1, "{} cells, {} reflex", cuts.len(), r);
        assert_tiles(&p, &cuts, 400);
        assert_tiles(&p, &HertelMehlhorn.decompose(&p), 400);
        assert_tiles(&p, &convex_cells(&p), 400);
    }
}
