//! The B-spline surface against scipy's NdBSpline (cross-checked with geomdl):
//! points, first derivatives and unit normals to 1e-9 relative.
//! Fixture: tests/fixtures/bspline/refs.json, made by make_refs.py beside it.

use glam::DVec3;
use serde_json::Value;
use terracover::surface::Surface;

fn arr(v: &Value) -> DVec3 {
    let a = v.as_array().unwrap();
    DVec3::new(
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    )
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn surface_matches_scipy_and_geomdl() {
    let text = include_str!("fixtures/bspline/refs.json");
    let refs: Value = serde_json::from_str(text).unwrap();
    let mut checked = 0;
    for case in refs["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let xs = floats(&case["xs"]);
        let ys = floats(&case["ys"]);
        let z: Vec<f64> = case["z"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(floats)
            .collect();
        let deg = floats(&case["degree"]);
        let s = Surface::from_control(xs, ys, z, [deg[0] as usize, deg[1] as usize]).unwrap();
        for pt in case["points"].as_array().unwrap() {
            let (u, v) = (pt["u"].as_f64().unwrap(), pt["v"].as_f64().unwrap());
            let got = s.eval(u, v);
            let want_p = arr(&pt["p"]);
            for (c, (g, w)) in got
                .p
                .to_array()
                .into_iter()
                .zip(want_p.to_array())
                .enumerate()
            {
                let tol = 1e-9 * w.abs().max(1.0);
                assert!((g - w).abs() <= tol, "{name} ({u},{v}) P[{c}] {g} vs {w}");
            }
            // Derivatives and normals as vectors: relative to their length.
            for (label, g, w) in [
                ("Su", got.su, arr(&pt["su"])),
                ("Sv", got.sv, arr(&pt["sv"])),
                ("N", got.normal(), arr(&pt["n"])),
            ] {
                let err = g.distance(w) / w.length().max(1.0);
                assert!(
                    err <= 1e-9,
                    "{name} ({u},{v}) {label} {g:?} vs {w:?} rel {err:e}"
                );
            }
            // The inverse map lands on the same point.
            let back = s.at_xy(got.p[0], got.p[1]).unwrap();
            assert!(
                (back.p[2] - got.p[2]).abs() <= 1e-9 * got.p[2].abs().max(1.0),
                "{name}: at_xy z"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 76);
}
