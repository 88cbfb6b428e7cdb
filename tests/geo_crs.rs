//! CRS transforms against pyproj (PROJ 9.5) reference values.
//!
//! `tests/fixtures/geo/proj_refs.csv` is written by `make_proj_refs.py` next to
//! it, so this test needs no Python.

use terracover::geo::crs::{from_lonlat, to_lonlat, utm_epsg_for, Transformer};
use terracover::geo::{Crs, GeoError};

struct Ref {
    epsg: u32,
    lon: f64,
    lat: f64,
    x: f64,
    y: f64,
}

fn refs() -> Vec<Ref> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/geo/proj_refs.csv"
    ))
    .expect("fixture proj_refs.csv");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("epsg") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |i: usize| f[i].parse::<f64>().expect("number");
            Ref {
                epsg: f[0].parse().expect("epsg"),
                lon: n(1),
                lat: n(2),
                x: n(3),
                y: n(4),
            }
        })
        .collect()
}

#[test]
fn fixture_covers_the_zones_we_care_about() {
    let r = refs();
    for code in [32633, 32611, 32756, 32719, 3857] {
        assert!(r.iter().filter(|p| p.epsg == code).count() >= 4, "{code}");
    }
}

#[test]
fn forward_agrees_with_pyproj_to_1cm() {
    let mut worst = 0.0f64;
    for r in refs() {
        let crs = Crs::Epsg(r.epsg);
        let [x, y] = from_lonlat(&crs, r.lon, r.lat).unwrap();
        worst = worst.max((x - r.x).abs()).max((y - r.y).abs());
        assert!(
            (x - r.x).abs() < 0.01 && (y - r.y).abs() < 0.01,
            "{crs} ({}, {}) → ({x}, {y}), pyproj ({}, {})",
            r.lon,
            r.lat,
            r.x,
            r.y
        );
    }
    eprintln!("worst forward difference from pyproj: {worst:.2e} m");
}

#[test]
fn inverse_agrees_with_pyproj_to_1cm() {
    for r in refs() {
        let crs = Crs::Epsg(r.epsg);
        let [lon, lat] = to_lonlat(&crs, r.x, r.y).unwrap();
        // 1 cm on the ground, in degrees (longitude scaled by cos(lat)).
        let m_per_deg = 111_320.0;
        let dlon = (lon - r.lon).abs() * m_per_deg * r.lat.to_radians().cos();
        let dlat = (lat - r.lat).abs() * m_per_deg;
        assert!(
            dlon < 0.01 && dlat < 0.01,
            "{crs} ({}, {}) → ({lon}, {lat}), pyproj ({}, {})",
            r.x,
            r.y,
            r.lon,
            r.lat
        );
    }
}

#[test]
fn notes_md_values() {
    let utm33 = Crs::Epsg(32633);
    let t = Transformer::new(&Crs::Epsg(4326), &utm33).unwrap();
    for (lon, lat, e, n) in [
        (15.0, 47.8, 500000.0000, 5294071.4441),
        (13.405, 52.52, 391779.2593, 5820072.1592),
        (16.3738, 48.2082, 602065.2074, 5340353.5943),
    ] {
        let [x, y] = t.convert(lon, lat).unwrap();
        assert!((x - e).abs() < 1e-3 && (y - n).abs() < 1e-3, "({x}, {y})");
    }
    let [lon, lat] = to_lonlat(&utm33, 500000.0, 5300000.0).unwrap();
    assert!((lon - 15.0).abs() < 1e-9);
    assert!((lat - 47.85334194560885).abs() < 1e-9, "{lat}");
}

#[test]
fn geographic_is_identity() {
    let wgs = Crs::Epsg(4326);
    assert_eq!(to_lonlat(&wgs, -118.2, 34.3).unwrap(), [-118.2, 34.3]);
    assert_eq!(from_lonlat(&wgs, 151.2, -33.9).unwrap(), [151.2, -33.9]);
}

#[test]
fn utm_to_utm_across_zones() {
    // A point near the 10/11 boundary, through lon/lat and directly.
    let (z10, z11) = (Crs::Epsg(32610), Crs::Epsg(32611));
    let [x11, y11] = from_lonlat(&z11, -120.1, 35.0).unwrap();
    let direct = Transformer::new(&z11, &z10)
        .unwrap()
        .convert(x11, y11)
        .unwrap();
    let via = from_lonlat(&z10, -120.1, 35.0).unwrap();
    assert!((direct[0] - via[0]).abs() < 1e-4 && (direct[1] - via[1]).abs() < 1e-4);
}

#[test]
fn unsupported_and_local() {
    assert!(matches!(
        to_lonlat(&Crs::Local, 0.0, 0.0),
        Err(GeoError::NoCrs)
    ));
    assert!(matches!(
        from_lonlat(&Crs::Local, 0.0, 0.0),
        Err(GeoError::NoCrs)
    ));
    for code in [2154, 32600, 32661, 32700, 32761, 27700] {
        let e = from_lonlat(&Crs::Epsg(code), 0.0, 0.0).unwrap_err();
        assert!(matches!(e, GeoError::UnsupportedCrs(_)), "{code}: {e}");
        assert!(e.to_string().contains(&format!("EPSG:{code}")), "{e}");
    }
    assert!(Transformer::new(&Crs::Epsg(2154), &Crs::Epsg(2154)).is_err());
}

#[test]
fn bad_input_is_an_error_not_nan() {
    let utm = Crs::Epsg(32611);
    assert!(from_lonlat(&utm, f64::NAN, 34.0).is_err());
    assert!(from_lonlat(&utm, -118.0, 91.0).is_err());
    assert!(to_lonlat(&utm, f64::INFINITY, 0.0).is_err());
    let e = from_lonlat(&utm, -118.0, 91.0).unwrap_err().to_string();
    assert!(e.contains("EPSG:4326") && e.contains("EPSG:32611"), "{e}");
}

#[test]
fn utm_zone_choice() {
    assert_eq!(utm_epsg_for(-118.2, 34.3), 32611);
    assert_eq!(utm_epsg_for(15.0, 47.8), 32633);
    assert_eq!(utm_epsg_for(151.2, -33.9), 32756);
    assert_eq!(utm_epsg_for(-180.0, 10.0), 32601);
    assert_eq!(utm_epsg_for(180.0, -10.0), 32760);
    // The grid's exceptions: Bergen lies in zone 32, not 31; Svalbard skips
    // the even zones; just outside either area the rule is the plain one.
    assert_eq!(utm_epsg_for(5.32, 60.39), 32632);
    assert_eq!(utm_epsg_for(4.0, 55.9), 32631);
    assert_eq!(utm_epsg_for(8.0, 78.0), 32631);
    assert_eq!(utm_epsg_for(15.6, 78.2), 32633);
    assert_eq!(utm_epsg_for(25.0, 78.0), 32635);
    assert_eq!(utm_epsg_for(40.0, 80.0), 32637);
    assert_eq!(utm_epsg_for(40.0, 71.9), 32637);
    assert_eq!(utm_epsg_for(10.0, 71.9), 32632);
    assert_eq!(Crs::Epsg(32756).utm_zone(), Some((56, true)));
    assert_eq!(Crs::Epsg(3857).utm_zone(), None);
}
