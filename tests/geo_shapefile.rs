//! Survey areas from ESRI shapefiles, and several areas in one plan from a
//! MultiPolygon GeoJSON and a multi-<Polygon> KML (issue 14, item 5). The
//! files are written by the peer (tests/peers/make_shapefiles.py: pyshp,
//! shapely, pyproj, xml.etree) into a temp dir; the parts, holes, vertices
//! and areas are compared with what pyshp reads back and shapely measures,
//! and `terracover plan --area` must plan every part.

mod peers;
use std::path::Path;
use std::process::Command;

use serde_json::Value;
use terracover::geo::area_file::{parse_shp_region, read_region, read_region_noted};
use terracover::geo::{Crs, Polygon, Region};

const UTM11: Crs = Crs::Epsg(32611);

/// The peer's files in a temp dir, and what it read back from them.
fn make() -> Option<(tempfile::TempDir, Value)> {
    let py = peers::python()?;
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/make_shapefiles.py");
    let out = Command::new(py)
        .arg(script)
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some((dir, serde_json::from_slice(&out.stdout).unwrap()))
}

fn pts(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

/// A ring as a comparable list: no closing vertex, counter-clockwise,
/// starting at its lowest (x, then y) vertex.
fn normal(mut r: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if r.len() > 1 && r.first() == r.last() {
        r.pop();
    }
    let a: f64 = (0..r.len())
        .map(|i| {
            let (p, q) = (r[i], r[(i + 1) % r.len()]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum();
    if a < 0.0 {
        r.reverse();
    }
    let k = (0..r.len())
        .min_by(|&i, &j| {
            r[i][0]
                .total_cmp(&r[j][0])
                .then(r[i][1].total_cmp(&r[j][1]))
        })
        .unwrap();
    r.rotate_left(k);
    r
}

fn same_ring(got: &Polygon, want: &Value, tol: f64, what: &str) {
    let (g, w) = (normal(got.pts.clone()), normal(pts(want)));
    assert_eq!(
        g.len(),
        w.len(),
        "{what}: {} vs {} vertices",
        g.len(),
        w.len()
    );
    for (i, (a, b)) in g.iter().zip(&w).enumerate() {
        let d = (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(d <= tol, "{what}: vertex {i} {a:?} vs {b:?} ({d} m)");
    }
}

/// The region has the peer's parts, holes and vertices (within `tol`
/// metres) and shapely's area (within 10⁻⁶ relative).
fn same_region(r: &Region, want: &Value, tol: f64, what: &str) {
    let parts = want["parts"].as_array().unwrap();
    assert_eq!(r.parts.len(), parts.len(), "{what}: parts");
    for (p, (got, w)) in r.parts.iter().zip(parts).enumerate() {
        same_ring(&got.outer, &w[0], tol, &format!("{what} part {p}"));
        let holes = w[1].as_array().unwrap();
        assert_eq!(got.holes.len(), holes.len(), "{what} part {p}: holes");
        for (h, (gh, wh)) in got.holes.iter().zip(holes).enumerate() {
            same_ring(gh, wh, tol, &format!("{what} part {p} hole {h}"));
        }
    }
    let area = want["area"].as_f64().unwrap();
    assert!(
        (r.area() - area).abs() <= 1e-6 * area,
        "{what}: area {} vs shapely's {area}",
        r.area()
    );
}

#[test]
fn polygons_holes_and_parts_equal_pyshps() {
    let Some((dir, want)) = make() else { return };
    let d = dir.path();
    // UTM with an ESRI .prj: record 0 with its hole, record 1 of two outer rings.
    let (r, notes) = read_region_noted(&d.join("utm.shp"), &UTM11).unwrap();
    same_region(&r, &want["utm"], 1e-9, "utm.shp");
    assert_eq!(r.parts.len(), 3);
    assert_eq!(r.parts[0].holes.len(), 1);
    assert!(notes.is_empty(), "{notes:?}");
    // Z and M are dropped; a GDAL .prj with its EPSG authority.
    for name in ["polygonz", "polygonm"] {
        let r = read_region(&d.join(format!("{name}.shp")), &UTM11).unwrap();
        same_region(&r, &want[name], 1e-9, name);
    }
}

#[test]
fn wgs84_shapefile_is_transformed_as_pyproj_does() {
    let Some((dir, want)) = make() else { return };
    let r = read_region(&dir.path().join("wgs84.shp"), &UTM11).unwrap();
    // proj4rs against PROJ: well under a millimetre.
    same_region(&r, &want["wgs84"], 1e-3, "wgs84.shp");
}

#[test]
fn multipolygon_geojson_and_multi_polygon_kml_are_several_parts() {
    let Some((dir, want)) = make() else { return };
    for (file, key) in [("multi.geojson", "geojson"), ("multi.kml", "kml")] {
        let r = read_region(&dir.path().join(file), &UTM11).unwrap();
        same_region(&r, &want[key], 1e-3, file);
    }
}

/// `terracover plan --area FILE` on the bundled DEM: exit code, stderr,
/// and the plan JSON (exit 0 only).
fn plan_json(area: &Path) -> (i32, String, Option<Value>) {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("plan.json");
    let out = Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args(["plan", "--area"])
        .arg(area)
        .arg("-o")
        .arg(&json)
        .output()
        .unwrap();
    let code = out.status.code().unwrap_or(-1);
    let plan = (code == 0).then(|| serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap());
    (
        code,
        String::from_utf8_lossy(&out.stderr).into_owned(),
        plan,
    )
}

/// Every part of `r` has photo footprint centres in it.
fn every_part_planned(r: &Region, plan: &Value, what: &str) {
    let wps = plan["waypoints"].as_array().unwrap();
    for (p, part) in r.parts.iter().enumerate() {
        let n = wps
            .iter()
            .filter(|w| {
                part.contains([
                    w["footprint"][0].as_f64().unwrap(),
                    w["footprint"][1].as_f64().unwrap(),
                ])
            })
            .count();
        assert!(n > 0, "{what}: no photo over part {p}");
        eprintln!("{what}: part {p}: {n} photos of {}", wps.len());
    }
}

#[test]
fn plan_over_every_part_of_a_shapefile() {
    let Some((dir, _)) = make() else { return };
    let d = dir.path();
    for file in [
        "utm.shp",
        "wgs84.shp",
        "polygonz.shp",
        "multi.geojson",
        "multi.kml",
    ] {
        let (code, err, plan) = plan_json(&d.join(file));
        assert_eq!(code, 0, "{file}: {err}");
        let plan = plan.unwrap();
        let r = read_region(&d.join(file), &UTM11).unwrap();
        every_part_planned(&r, &plan, file);
        // The plan JSON carries the parts beyond the first and the holes.
        let extra = plan["area_parts"].as_array().map_or(0, Vec::len);
        assert_eq!(extra + 1, r.parts.len(), "{file}: area_parts");
    }
    // Without the .shx and the .dbf the shapes are read all the same, and
    // the warning names the missing files.
    let (code, err, plan) = plan_json(&d.join("bare/utm.shp"));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("utm.shx") && err.contains("utm.dbf"), "{err}");
    let r = read_region(&d.join("bare/utm.shp"), &UTM11).unwrap();
    every_part_planned(&r, &plan.unwrap(), "bare/utm.shp");
    // A .dbf of another export: the counts differ, said in a warning.
    let mixed = d.join("mixed");
    std::fs::create_dir(&mixed).unwrap();
    std::fs::copy(d.join("utm.shp"), mixed.join("utm.shp")).unwrap();
    std::fs::copy(d.join("utm.prj"), mixed.join("utm.prj")).unwrap();
    std::fs::copy(d.join("polygonm.dbf"), mixed.join("utm.dbf")).unwrap();
    let (code, err, _) = plan_json(&mixed.join("utm.shp"));
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("has 1 record(s)") && err.contains("has 2"),
        "{err}"
    );
    // Without a .prj: in the DEM's CRS, said in a warning.
    let (code, err, _) = plan_json(&d.join("noprj.shp"));
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("no .prj") && err.contains("EPSG:32611"),
        "{err}"
    );
}

#[test]
fn bad_shapefiles_exit_2_with_a_message_naming_the_file() {
    let Some((dir, _)) = make() else { return };
    let d = dir.path();
    for (file, want) in [
        ("points.shp", &["Point shapes", "polygons"][..]),
        ("lines.shp", &["PolyLine shapes"]),
        ("truncated.shp", &["truncated"]),
        ("cutrecord.shp", &["record 1 is cut off", "truncated"]),
        ("empty.shp", &["no polygon", "0 records"]),
        ("zeroarea.shp", &["record 1, ring 0", "zero area"]),
        ("nan.shp", &["record 1, ring 0, vertex 2", "NaN"]),
        ("lambert.shp", &["lambert.prj", "EPSG:2154"]),
        ("noprj_lonlat.shp", &["longitude/latitude", ".prj"]),
        ("missing.shp", &["missing.shp"]),
        ("utm.dbf", &["sidecar", "utm.shp"]),
    ] {
        let (code, err, _) = plan_json(&d.join(file));
        assert_eq!(code, 2, "{file}: {err}");
        assert!(
            err.contains(file),
            "{file}: the message does not name it: {err}"
        );
        for w in want {
            assert!(err.contains(w), "{file}: no {w:?} in {err}");
        }
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
}

/// Writes a one-record Polygon .shp by hand: the rings as given.
fn shp_of(rings: &[&[[f64; 2]]]) -> Vec<u8> {
    let n: usize = rings.iter().map(|r| r.len()).sum();
    let mut rec = Vec::new();
    rec.extend(5i32.to_le_bytes());
    rec.extend([0u8; 32]);
    rec.extend((rings.len() as i32).to_le_bytes());
    rec.extend((n as i32).to_le_bytes());
    let mut at = 0i32;
    for r in rings {
        rec.extend(at.to_le_bytes());
        at += r.len() as i32;
    }
    for r in rings {
        for p in *r {
            rec.extend(p[0].to_le_bytes());
            rec.extend(p[1].to_le_bytes());
        }
    }
    let mut b = vec![0u8; 100];
    b[0..4].copy_from_slice(&9994i32.to_be_bytes());
    b[28..32].copy_from_slice(&1000i32.to_le_bytes());
    b[32..36].copy_from_slice(&5i32.to_le_bytes());
    b.extend(1i32.to_be_bytes());
    b.extend(((rec.len() / 2) as i32).to_be_bytes());
    b.extend(rec);
    let words = (b.len() / 2) as i32;
    b[24..28].copy_from_slice(&words.to_be_bytes());
    b
}

#[test]
fn ring_winding_decides_outer_rings_and_holes() {
    let sq = |x0: f64, y0: f64, s: f64| {
        vec![
            [x0, y0],
            [x0, y0 + s],
            [x0 + s, y0 + s],
            [x0 + s, y0],
            [x0, y0],
        ]
    };
    let ccw = |r: Vec<[f64; 2]>| r.into_iter().rev().collect::<Vec<_>>();
    // Clockwise outer, counter-clockwise hole inside it, clockwise island
    // in the hole: two parts, one hole.
    let (outer, hole, island) = (
        sq(0.0, 0.0, 100.0),
        ccw(sq(20.0, 20.0, 60.0)),
        sq(40.0, 40.0, 20.0),
    );
    let r = parse_shp_region(
        &shp_of(&[&outer, &hole, &island]),
        None,
        "t.shp",
        &Crs::Local,
    )
    .unwrap();
    assert_eq!(r.parts.len(), 2);
    assert_eq!(r.parts[0].holes.len(), 1);
    assert!((r.area() - (10000.0 - 3600.0 + 400.0)).abs() < 1e-9);
    // A lone ring wound the wrong way is still an area.
    let r = parse_shp_region(
        &shp_of(&[&ccw(sq(0.0, 0.0, 10.0))]),
        None,
        "t.shp",
        &Crs::Local,
    )
    .unwrap();
    assert!((r.area() - 100.0).abs() < 1e-12);
    // A hole outside its record's outer ring is an area of its own (as
    // GDAL and pyshp take it).
    let r = parse_shp_region(
        &shp_of(&[&sq(0.0, 0.0, 10.0), &ccw(sq(50.0, 0.0, 10.0))]),
        None,
        "t.shp",
        &Crs::Local,
    )
    .unwrap();
    assert_eq!(r.parts.len(), 2);
    // A hole crossing its outer ring: named by record and ring.
    let e = parse_shp_region(
        &shp_of(&[
            &sq(0.0, 0.0, 10.0),
            &ccw(sq(5.0, 5.0, 2.0)),
            &ccw(sq(1.0, 1.0, 12.0)),
        ]),
        None,
        "t.shp",
        &Crs::Local,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("t.shp") && e.contains("record 0, ring"), "{e}");
}

#[test]
fn every_prefix_and_every_flipped_byte_is_an_error_or_a_region() {
    // No panic on a cut or corrupt file: each prefix of a good .shp, and the
    // file with each byte flipped.
    let good = shp_of(&[&[
        [0.0, 0.0],
        [0.0, 10.0],
        [10.0, 10.0],
        [10.0, 0.0],
        [0.0, 0.0],
    ]]);
    assert!(parse_shp_region(&good, None, "t.shp", &Crs::Local).is_ok());
    for target in [Crs::Local, UTM11] {
        for n in 0..good.len() {
            let e = parse_shp_region(&good[..n], None, "t.shp", &target).unwrap_err();
            assert!(e.to_string().contains("t.shp"), "{e}");
        }
        for i in 0..good.len() {
            for x in [0x01u8, 0x80, 0xff] {
                let mut b = good.clone();
                b[i] ^= x;
                let _ = parse_shp_region(&b, None, "t.shp", &target);
            }
        }
    }
    // Counts that do not fit the record are refused before anything is
    // reserved for them (a crafted count would ask for gigabytes).
    let mut huge = good.clone();
    huge[100 + 8 + 40..100 + 8 + 44].copy_from_slice(&i32::MAX.to_le_bytes());
    let e = parse_shp_region(&huge, None, "t.shp", &UTM11).unwrap_err();
    assert!(e.to_string().contains("do not fit"), "{e}");
    // Over 1000 vertices in all: the survey areas' limit.
    let many: Vec<[f64; 2]> = (0..=1001)
        .map(|k| {
            let t = -std::f64::consts::TAU * k as f64 / 1001.0;
            [100.0 * t.cos(), 100.0 * t.sin()]
        })
        .collect();
    let e = parse_shp_region(&shp_of(&[&many]), None, "t.shp", &Crs::Local).unwrap_err();
    assert!(e.to_string().contains("more than 1000 vertices"), "{e}");
    // A record of one empty ring (0 vertices), as a lon/lat check sees it.
    let mut empty_ring = shp_of(&[&[]]);
    assert!(parse_shp_region(&empty_ring, None, "t.shp", &UTM11).is_err());
    empty_ring.truncate(100);
    assert!(parse_shp_region(&empty_ring, None, "t.shp", &UTM11).is_err());
}
