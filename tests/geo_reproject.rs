//! Resampling a geographic DEM onto a UTM grid.

use terracover::dem::reproject::to_planar;
use terracover::dem::Dem;
use terracover::geo::crs::{from_lonlat, to_lonlat};
use terracover::geo::{Crs, GeoError};

/// z = a linear function of lon/lat, which bilinear interpolation reproduces
/// exactly, so resampled values can be checked to rounding.
fn f(lon: f64, lat: f64) -> f64 {
    1200.0 + 3000.0 * (lon + 118.2) - 5000.0 * (lat - 34.3)
}

/// A 1-arc-second geographic DEM over [-118.25, -118.15] × [34.25, 34.35].
fn synthetic() -> Dem {
    let d = 1.0 / 3600.0;
    let (cols, rows) = (361, 361);
    let (x0, y0) = (-118.25, 34.35);
    let z = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| f(x0 + c as f64 * d, y0 - r as f64 * d)))
        .collect();
    Dem::new(
        "synthetic 1\"",
        Crs::Epsg(4326),
        cols,
        rows,
        x0,
        y0,
        d,
        d,
        z,
    )
    .unwrap()
}

#[test]
fn resampled_values_match_the_function_at_each_node() {
    let g = synthetic();
    let u = to_planar(&g, [-118.2, 34.3]).unwrap();
    assert_eq!(u.crs, Crs::Epsg(32611));
    assert_eq!(u.source, g.source);
    // 1" ≈ 25.55 m of longitude at 34.3°N, 30.7 m of latitude → 25 m.
    assert_eq!((u.dx, u.dy), (25.0, 25.0));
    assert_eq!(u.x0 % 25.0, 0.0);
    assert_eq!(u.y0 % 25.0, 0.0);
    // About the same number of nodes as the source, metric extent ~9 × 11 km.
    assert!(u.cols > 300 && u.cols < 400, "{}", u.cols);
    assert!(u.rows > 400 && u.rows < 460, "{}", u.rows);
    let mut worst = 0.0f64;
    for r in (0..u.rows).step_by(7) {
        for c in (0..u.cols).step_by(7) {
            let [x, y] = u.node_xy(c, r);
            let [lon, lat] = to_lonlat(&u.crs, x, y).unwrap();
            let z = u.at(c, r);
            assert!(z.is_finite(), "node ({c}, {r}) is nodata");
            worst = worst.max((z - f(lon, lat)).abs());
        }
    }
    assert!(worst < 1e-6, "worst {worst}");
    // Every node, including the corners, has data: the grid is inside.
    assert!(u.z.iter().all(|z| z.is_finite()));
}

#[test]
fn grid_lies_inside_the_geographic_rectangle_and_nearly_fills_it() {
    let g = synthetic();
    let u = to_planar(&g, [-118.2, 34.3]).unwrap();
    let [gx0, gy0, gx1, gy1] = g.bounds();
    for (c, r) in [
        (0, 0),
        (u.cols - 1, 0),
        (0, u.rows - 1),
        (u.cols - 1, u.rows - 1),
    ] {
        let [x, y] = u.node_xy(c, r);
        let [lon, lat] = to_lonlat(&u.crs, x, y).unwrap();
        assert!(
            lon >= gx0 && lon <= gx1 && lat >= gy0 && lat <= gy1,
            "({lon}, {lat})"
        );
    }
    // The lost margin is the grid rotation (meridian convergence ≈ 0.7° here,
    // 1.2° west of the central meridian: ~130 m on each side over 11 km) plus
    // a cell on each side.
    let [ux0, uy0, ux1, uy1] = u.bounds();
    let [ax, ay] = from_lonlat(&u.crs, gx0, gy0).unwrap();
    let [bx, by] = from_lonlat(&u.crs, gx1, gy1).unwrap();
    let (w, h) = ((bx - ax).abs(), (by - ay).abs());
    assert!(ux1 - ux0 > w - 0.04 * w - 50.0, "{} vs {w}", ux1 - ux0);
    assert!(uy1 - uy0 > h - 0.04 * h - 50.0, "{} vs {h}", uy1 - uy0);
}

#[test]
fn node_positions_against_pyproj() {
    // reproject_refs.csv: UTM 11N nodes on the 25 m grid and their lon/lat
    // from pyproj; the resampled value there must be f(lon, lat).
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/geo/reproject_refs.csv"
    ))
    .unwrap();
    let u = to_planar(&synthetic(), [-118.2, 34.3]).unwrap();
    let mut n = 0;
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("epsg"))
    {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert_eq!(v[0], 32611.0);
        let c = ((v[1] - u.x0) / u.dx).round() as usize;
        let r = ((u.y0 - v[2]) / u.dy).round() as usize;
        assert_eq!(u.node_xy(c, r), [v[1], v[2]], "reference is not a node");
        let z = u.at(c, r);
        // 1e-9° of pyproj/proj4rs disagreement is ~5e-6 m of z here.
        assert!((z - f(v[3], v[4])).abs() < 1e-4, "{z} vs {}", f(v[3], v[4]));
        n += 1;
    }
    assert_eq!(n, 3);
}

#[test]
fn nodata_propagates_and_collars_are_cropped() {
    let mut g = synthetic();
    // A nodata node in the middle and a nodata collar of 20 columns on the west.
    let mid = 180 * g.cols + 180;
    g.z[mid] = f64::NAN;
    for r in 0..g.rows {
        for c in 0..20 {
            g.z[r * g.cols + c] = f64::NAN;
        }
    }
    let u = to_planar(&g, [-118.2, 34.3]).unwrap();
    let nan = u.z.iter().filter(|z| z.is_nan()).count();
    // Only the UTM nodes in the 4 cells around the hole are nodata.
    assert!(nan > 0 && nan < 12, "{nan} nodata nodes");
    // The collar is outside the grid: its west edge is east of column 20.
    let [lon, _] = to_lonlat(&u.crs, u.x0, u.y0).unwrap();
    assert!(lon >= g.x0 + 20.0 * g.dx, "{lon}");
}

#[test]
fn projected_dem_is_returned_unchanged() {
    let d = Dem::new(
        "utm",
        Crs::Epsg(32611),
        2,
        2,
        0.0,
        10.0,
        10.0,
        10.0,
        vec![1.0; 4],
    )
    .unwrap();
    assert_eq!(to_planar(&d, [-118.2, 34.3]).unwrap(), d);
    let l = Dem::new(
        "local",
        Crs::Local,
        2,
        2,
        0.0,
        10.0,
        10.0,
        10.0,
        vec![1.0; 4],
    )
    .unwrap();
    assert_eq!(to_planar(&l, [0.0, 0.0]).unwrap(), l);
}

#[test]
fn southern_hemisphere_zone() {
    let d = 3.0 / 3600.0;
    let (cols, rows) = (61, 61);
    let (x0, y0) = (151.15, -33.85);
    let z = (0..rows)
        .flat_map(|r| {
            (0..cols).map(move |c| 10.0 + (x0 + c as f64 * d) - 2.0 * (y0 - r as f64 * d))
        })
        .collect();
    let g = Dem::new("sydney 3\"", Crs::Epsg(4326), cols, rows, x0, y0, d, d, z).unwrap();
    let u = to_planar(&g, [151.2, -33.9]).unwrap();
    assert_eq!(u.crs, Crs::Epsg(32756));
    // 3" ≈ 76.996 m of longitude at 33.9°S, rounded down → 76 m.
    assert_eq!(u.dx, 76.0);
    assert!(u.z.iter().all(|z| z.is_finite()));
    let [lon, lat] = to_lonlat(&u.crs, u.x0, u.y0).unwrap();
    assert!((u.at(0, 0) - (10.0 + lon - 2.0 * lat)).abs() < 1e-9);
}

#[test]
fn refusals() {
    // All nodata.
    let mut g = synthetic();
    g.z.iter_mut().for_each(|z| *z = f64::NAN);
    let e = to_planar(&g, [-118.2, 34.3]).unwrap_err();
    assert!(
        matches!(e, GeoError::Reproject { .. }) && e.to_string().contains("nodata"),
        "{e}"
    );
    // Too many output cells: ~1 m cells over 20° of latitude (a thin strip
    // on the central meridian, so the inner rectangle is not empty).
    let (cols, rows) = (200, 2);
    let big = Dem::new(
        "huge",
        Crs::Epsg(4326),
        cols,
        rows,
        -117.001,
        40.0,
        1e-5,
        20.0,
        vec![0.0; cols * rows],
    )
    .unwrap();
    let e = to_planar(&big, [-117.0, 30.0]).unwrap_err();
    assert!(
        e.to_string().contains("limit") && e.to_string().contains("huge"),
        "{e}"
    );
    // A bad centre.
    assert!(to_planar(&synthetic(), [f64::NAN, 0.0]).is_err());
}

/// A geographic DEM across the 96° W zone boundary: its centre is in zone 14
/// (the planning CRS), the survey area in zone 15. The DEM is resampled into
/// the planning CRS the area is given in, and the plan lands where the area is.
#[test]
fn area_across_a_zone_boundary_plans_in_the_dems_zone() {
    use terracover::geo::Polygon;
    use terracover::plan::{self, terrain::planning_crs, PlanParams, Terrain};
    let d = 1.0 / 1200.0; // 3 arc-seconds
    let (cols, rows) = (481, 121);
    let (x0, y0) = (-96.30, 32.60);
    let z = (0..rows)
        .flat_map(|r| {
            (0..cols).map(move |c| {
                let (lon, lat) = (x0 + c as f64 * d, y0 - r as f64 * d);
                300.0 + 40.0 * (lon * 60.0).sin() + 25.0 * (lat * 80.0).cos()
            })
        })
        .collect();
    let dem = Dem::new("across 96W", Crs::Epsg(4326), cols, rows, x0, y0, d, d, z).unwrap();
    let crs = planning_crs(&dem);
    assert_eq!(
        crs,
        Crs::Epsg(32614),
        "the DEM's centre (-96.1°) is in zone 14"
    );
    // A 300 m square around (-95.95°, 32.55°), which is in zone 15.
    let c = from_lonlat(&crs, -95.95, 32.55).unwrap();
    let sq = Polygon::new(vec![
        [c[0] - 150.0, c[1] - 150.0],
        [c[0] + 150.0, c[1] - 150.0],
        [c[0] + 150.0, c[1] + 150.0],
        [c[0] - 150.0, c[1] + 150.0],
    ])
    .unwrap();
    let t = Terrain::build(&dem, sq, Default::default()).expect("terrain across the boundary");
    assert_eq!(t.crs(), &crs);
    let params = PlanParams {
        distance_m: 40.0,
        ..PlanParams::default()
    };
    let p = plan::run(&t, &params).expect("plan");
    assert!(!p.waypoints.is_empty());
    for w in &p.waypoints {
        let (lat, lon) = (w.lat.unwrap(), w.lon.unwrap());
        assert!(
            (lon + 95.95).abs() < 0.005 && (lat - 32.55).abs() < 0.005,
            "{lat}, {lon}"
        );
        // The terrain under the centre is the DEM's, within the resampling
        // and the surface's smoothing.
        let [flon, flat] = to_lonlat(&crs, w.footprint[0], w.footprint[1]).unwrap();
        let want_c = 300.0 + 40.0 * (flon * 60.0).sin() + 25.0 * (flat * 80.0).cos();
        assert!(
            (w.footprint[2] - want_c).abs() < 2.0,
            "centre z {} vs {want_c}",
            w.footprint[2]
        );
    }
}
