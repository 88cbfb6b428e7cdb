//! Polygon validation and geometry.

use proptest::prelude::*;
use terracover::geo::{GeoError, Polygon};

fn msg(r: Result<Polygon, GeoError>) -> String {
    match r {
        Err(e @ GeoError::BadArea { .. }) => e.to_string(),
        other => panic!("expected BadArea, got {other:?}"),
    }
}

fn square() -> Vec<[f64; 2]> {
    vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
}

#[test]
fn normalises_orientation_and_duplicates() {
    let mut cw = square();
    cw.reverse();
    cw.push(cw[0]); // closing duplicate
    cw.insert(2, cw[1]); // repeated vertex
    let p = Polygon::new(cw).unwrap();
    assert_eq!(p.len(), 4);
    assert!(p.signed_area() > 0.0);
    assert_eq!(p.area(), 100.0);
    assert_eq!(p.bbox(), [0.0, 0.0, 10.0, 10.0]);
    assert_eq!(Polygon::new(square()).unwrap().pts, square());
}

#[test]
fn refuses_too_few_vertices() {
    let m = msg(Polygon::new(vec![[0.0, 0.0], [1.0, 0.0]]));
    assert!(m.contains("2 distinct vertices"), "{m}");
    let m = msg(Polygon::new(vec![
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 0.0],
        [0.0, 0.0],
    ]));
    assert!(m.contains("2 distinct vertices"), "{m}");
    assert!(Polygon::new(vec![]).is_err());
}

#[test]
fn refuses_non_finite() {
    let m = msg(Polygon::new(vec![[0.0, 0.0], [1.0, 0.0], [f64::NAN, 1.0]]));
    assert!(m.contains("vertex 2") && m.contains("non-finite"), "{m}");
    assert!(Polygon::new(vec![[0.0, 0.0], [f64::INFINITY, 0.0], [1.0, 1.0]]).is_err());
}

#[test]
fn refuses_zero_area() {
    let m = msg(Polygon::new(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]));
    assert!(m.contains("zero area"), "{m}");
    // Almost collinear, relative to the size (UTM-sized coordinates).
    let m = msg(Polygon::new(vec![
        [500000.0, 4000000.0],
        [501000.0, 4000000.0],
        [502000.0, 4000000.0 + 1e-9],
    ]));
    assert!(m.contains("zero area"), "{m}");
}

#[test]
fn refuses_bow_tie_and_names_the_edges() {
    let m = msg(Polygon::new(vec![
        [0.0, 0.0],
        [10.0, 10.0],
        [10.0, 0.0],
        [0.0, 10.0],
    ]));
    assert!(m.contains("crosses itself"), "{m}");
    assert!(m.contains("edge 0") && m.contains("edge 2"), "{m}");
}

#[test]
fn refuses_touching_and_spikes() {
    // Figure eight touching at a vertex (2, 2).
    let m = msg(Polygon::new(vec![
        [0.0, 0.0],
        [2.0, 2.0],
        [4.0, 0.0],
        [4.0, 4.0],
        [2.0, 2.0],
        [0.0, 4.0],
    ]));
    assert!(m.contains("crosses itself"), "{m}");
    // A zero-width spike out of the square.
    let m = msg(Polygon::new(vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [15.0, 0.0],
        [10.0, 0.0],
        [10.0, 10.0],
        [0.0, 10.0],
    ]));
    assert!(m.contains("spike") || m.contains("crosses"), "{m}");
    // A vertex lying on a non-adjacent edge.
    let m = msg(Polygon::new(vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 10.0],
        [5.0, 0.0],
        [0.0, 10.0],
    ]));
    assert!(m.contains("crosses itself"), "{m}");
}

#[test]
fn accepts_collinear_vertices_and_utm_coordinates() {
    let p = Polygon::new(vec![
        [0.0, 0.0],
        [5.0, 0.0],
        [10.0, 0.0],
        [10.0, 10.0],
        [0.0, 10.0],
    ])
    .unwrap();
    assert!(p.is_convex());
    let off = [388_000.0, 3_795_000.0];
    let big = Polygon::new(
        square()
            .iter()
            .map(|q| [q[0] + off[0], q[1] + off[1]])
            .collect(),
    )
    .unwrap();
    assert_eq!(big.area(), 100.0);
    let c = big.centroid();
    assert!((c[0] - off[0] - 5.0).abs() < 1e-9 && (c[1] - off[1] - 5.0).abs() < 1e-9);
}

#[test]
fn geometry_helpers() {
    // L-shape: 20×10 bar plus 10×10 on the left top; centroid by parts.
    let l = Polygon::new(vec![
        [0.0, 0.0],
        [20.0, 0.0],
        [20.0, 10.0],
        [10.0, 10.0],
        [10.0, 20.0],
        [0.0, 20.0],
    ])
    .unwrap();
    assert_eq!(l.area(), 300.0);
    let c = l.centroid();
    let want = [
        (200.0 * 10.0 + 100.0 * 5.0) / 300.0,
        (200.0 * 5.0 + 100.0 * 15.0) / 300.0,
    ];
    assert!((c[0] - want[0]).abs() < 1e-12 && (c[1] - want[1]).abs() < 1e-12);
    assert_eq!(l.edges().count(), 6);
    assert_eq!(l.perimeter(), 80.0);
    assert_eq!(l.reflex_vertices(), vec![3]);
    assert!(!l.is_convex());
    assert!((l.distance_to_boundary([5.0, 5.0]) - 5.0).abs() < 1e-12);
    assert!((l.distance_to_boundary([15.0, 15.0]) - 5.0).abs() < 1e-12);
    assert!((l.distance_to_boundary([25.0, 15.0]) - 50f64.sqrt()).abs() < 1e-12);
    assert!(l.contains([5.0, 15.0]));
    assert!(!l.contains([15.0, 15.0]));
    // Boundary points count as inside (shared cell edges).
    assert!(l.contains([0.0, 5.0]) && l.contains([20.0, 5.0]) && l.contains([10.0, 15.0]));
}

/// Winding number of the ring around q (non-zero = inside), an independent
/// point-in-polygon test.
fn winding(pts: &[[f64; 2]], q: [f64; 2]) -> i32 {
    let n = pts.len();
    let mut w = 0;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let side = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
        if a[1] <= q[1] {
            if b[1] > q[1] && side > 0.0 {
                w += 1;
            }
        } else if b[1] <= q[1] && side < 0.0 {
            w -= 1;
        }
    }
    w
}

/// A random star-shaped polygon around (cx, cy): increasing angles with gaps
/// below π, so the ring is simple.
fn star() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (3usize..40, -1e5f64..1e5, -1e5f64..1e5, any::<bool>()).prop_flat_map(|(n, cx, cy, rev)| {
        (
            prop::collection::vec(0.0f64..0.45, n),
            prop::collection::vec(0.1f64..10.0, n),
        )
            .prop_map(move |(jit, rad)| {
                let mut v: Vec<[f64; 2]> = (0..n)
                    .map(|i| {
                        let t = std::f64::consts::TAU * (i as f64 + jit[i]) / n as f64;
                        [cx + rad[i] * t.cos(), cy + rad[i] * t.sin()]
                    })
                    .collect();
                if rev {
                    v.reverse();
                }
                v
            })
    })
}

proptest! {
    #[test]
    fn star_polygons_are_accepted_and_ccw(pts in star()) {
        let shoelace: f64 = (0..pts.len()).map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            a[0] * b[1] - b[0] * a[1]
        }).sum::<f64>() * 0.5;
        let p = Polygon::new(pts.clone()).unwrap();
        prop_assert!(p.signed_area() > 0.0);
        prop_assert_eq!(p.len(), pts.len());
        prop_assert!((p.area() - shoelace.abs()).abs() <= 1e-6 * shoelace.abs());
        let c = p.centroid();
        prop_assert!(c[0].is_finite() && c[1].is_finite());
    }

    #[test]
    fn contains_agrees_with_winding_number(pts in star(), u in 0.0f64..1.0, v in 0.0f64..1.0) {
        let p = Polygon::new(pts).unwrap();
        let [x0, y0, x1, y1] = p.bbox();
        let q = [x0 - 1.0 + u * (x1 - x0 + 2.0), y0 - 1.0 + v * (y1 - y0 + 2.0)];
        prop_assume!(p.distance_to_boundary(q) > 1e-6);
        prop_assert_eq!(p.contains(q), winding(&p.pts, q) != 0);
    }

    #[test]
    fn any_four_points_either_valid_or_bad_area(
        pts in prop::collection::vec((-5i32..5, -5i32..5), 0..7)
    ) {
        // Small integer grids hit every degenerate case: duplicates,
        // collinear, touching, crossing. Never a panic, and accepted polygons
        // are CCW with positive area.
        let pts: Vec<[f64; 2]> = pts.into_iter().map(|(a, b)| [a as f64, b as f64]).collect();
        match Polygon::new(pts) {
            Ok(p) => prop_assert!(p.signed_area() > 0.0 && p.len() >= 3),
            Err(e) => prop_assert!(matches!(e, GeoError::BadArea { .. }), "{}", e),
        }
    }
}

#[test]
fn width_reference_polygons_are_valid_convex_ccw() {
    // width_refs.json (shapely) is for the scan-direction stage; here we only
    // check that its polygons mean the same thing to us as to shapely.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/geo/width_refs.json"
    ))
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let polys = v["polygons"].as_array().unwrap();
    assert!(polys.len() >= 8);
    for p in polys {
        let pts: Vec<[f64; 2]> = p["vertices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
            .collect();
        let poly = Polygon::new(pts.clone()).unwrap();
        assert_eq!(poly.pts, pts, "{}: not already CCW", p["name"]);
        assert!(poly.is_convex(), "{}", p["name"]);
        let area = p["area"].as_f64().unwrap();
        assert!((poly.area() - area).abs() <= 1e-9 * area, "{}", p["name"]);
        assert!(p["width"].as_f64().unwrap() > 0.0);
    }
}
