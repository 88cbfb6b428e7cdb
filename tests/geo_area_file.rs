//! Survey-area files: GeoJSON, KML, CSV, and their error messages.

use std::io::Write;
use std::path::{Path, PathBuf};

use terracover::geo::area_file::read_area;
use terracover::geo::crs::from_lonlat;
use terracover::geo::{Crs, GeoError, Polygon};

const UTM11: Crs = Crs::Epsg(32611);

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/geo")
        .join(name)
}

/// The notched pentagon of the fixtures, in lon/lat, file order (CCW).
const LONLAT: [[f64; 2]; 5] = [
    [-118.35, 34.2],
    [-118.05, 34.2],
    [-118.05, 34.4],
    [-118.2, 34.3],
    [-118.35, 34.4],
];

/// The same vertices projected by pyproj (from proj_refs.csv).
const UTM: [[f64; 2]; 5] = [
    [375619.092945, 3785155.670074],
    [403260.607174, 3784830.218282],
    [403489.669187, 3807008.277697],
    [389570.721788, 3796071.921889],
    [375913.634868, 3807334.624210],
];

fn assert_close(p: &Polygon, want: &[[f64; 2]], tol: f64) {
    assert_eq!(p.pts.len(), want.len(), "{:?}", p.pts);
    for (a, b) in p.pts.iter().zip(want) {
        assert!(
            (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol,
            "{a:?} vs {b:?}"
        );
    }
}

/// Writes `text` to a temp file with the given extension.
fn temp(ext: &str, text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new()
        .suffix(&format!(".{ext}"))
        .tempfile()
        .unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

/// The error message, which must name the file.
fn err(path: &Path, target: &Crs) -> String {
    let e = read_area(path, target).unwrap_err();
    let m = e.to_string();
    let name = path.display().to_string();
    assert!(m.contains(&name), "error does not name the file: {m}");
    assert!(
        matches!(
            e,
            GeoError::BadArea { path: Some(_), .. } | GeoError::Io { .. }
        ),
        "{e:?}"
    );
    m
}

#[test]
fn geojson_feature_collection_to_utm() {
    let p = read_area(&fixture("area_bigtujunga.geojson"), &UTM11).unwrap();
    assert_close(&p, &UTM, 0.01);
    assert!(!p.is_convex());
}

#[test]
fn geojson_in_lonlat_target_is_unchanged() {
    let p = read_area(&fixture("area_bigtujunga.geojson"), &Crs::Epsg(4326)).unwrap();
    assert_close(&p, &LONLAT, 1e-12);
}

#[test]
fn geojson_legacy_crs_member() {
    // Coordinates already in EPSG:32611: used as they are.
    let p = read_area(&fixture("area_bigtujunga_utm11.geojson"), &UTM11).unwrap();
    assert_close(&p, &UTM, 1e-9);
    // And transformable to another target (back to lon/lat).
    let ll = read_area(&fixture("area_bigtujunga_utm11.geojson"), &Crs::Epsg(4326)).unwrap();
    assert_close(&ll, &LONLAT, 1e-7);
}

#[test]
fn kml_to_utm() {
    let p = read_area(&fixture("area_bigtujunga.kml"), &UTM11).unwrap();
    assert_close(&p, &UTM, 0.01);
}

#[test]
fn csv_in_target_crs() {
    let p = read_area(&fixture("area_bigtujunga_utm11.csv"), &UTM11).unwrap();
    assert_close(&p, &UTM, 1e-9);
    // CSV is the way to give an area for a DEM without a CRS.
    let local = read_area(&fixture("area_bigtujunga_utm11.csv"), &Crs::Local).unwrap();
    assert_close(&local, &UTM, 1e-9);
}

#[test]
fn csv_separators_header_comments() {
    for text in [
        "x,y\n0,0\n10,0\n10,10\n0,10\n",
        "# comment\n\n0 0\n10\t0 # trailing\n10 10\n0 10\n0 0\n",
        "x;y;z\n0;0;5\n10;0;5\n10;10;5\n0;10;5\n",
    ] {
        let f = temp("csv", text);
        let p = read_area(f.path(), &Crs::Local).unwrap();
        assert_eq!(p.area(), 100.0, "{text:?}");
    }
    let f = temp("txt", "0 0\n0 10\n10 10\n10 0\n");
    let p = read_area(f.path(), &Crs::Local).unwrap();
    assert!(p.signed_area() > 0.0); // made CCW
}

#[test]
fn bare_polygon_and_single_part_multipolygon() {
    let ring = "[[-118.3,34.2],[-118.1,34.2],[-118.1,34.4],[-118.3,34.2]]";
    for text in [
        format!(r#"{{"type":"Polygon","coordinates":[{ring}]}}"#),
        format!(r#"{{"type":"MultiPolygon","coordinates":[[{ring}]]}}"#),
        format!(
            r#"{{"type":"Feature","properties":null,"geometry":{{"type":"Polygon","coordinates":[{ring}]}}}}"#
        ),
    ] {
        let f = temp("json", &text);
        let p = read_area(f.path(), &UTM11).unwrap();
        let want = from_lonlat(&UTM11, -118.3, 34.2).unwrap();
        assert!(p.pts.iter().any(|q| (q[0] - want[0]).abs() < 1e-6));
        assert_eq!(p.len(), 3);
    }
}

#[test]
fn lonlat_files_refused_for_a_dem_without_crs() {
    for name in ["area_bigtujunga.geojson", "area_bigtujunga.kml"] {
        let m = err(&fixture(name), &Crs::Local);
        assert!(m.contains("no CRS") && m.contains("CSV"), "{m}");
    }
}

#[test]
fn broken_inputs_name_the_file_and_the_fault() {
    let cases: &[(&str, &str, &str)] = &[
        ("geojson", "{\"type\": \"Polygon\", ", "not valid JSON"),
        (
            "geojson",
            r#"{"type":"FeatureCollection","features":[{"type":"Feature","geometry":{"type":"Point","coordinates":[0,0]}}]}"#,
            "no Polygon feature",
        ),
        (
            "geojson",
            r#"{"type":"LineString","coordinates":[[0,0],[1,1]]}"#,
            "not a Polygon",
        ),
        (
            "geojson",
            r#"{"type":"Polygon","coordinates":[[[-118.3,34.2],[-118.1,34.2],[-118.3,34.2]]]}"#,
            "2 distinct vertices",
        ),
        (
            "geojson",
            r#"{"type":"Polygon","coordinates":[[[-118.3,34.2],[-118.1,34.4],[-118.1,34.2],[-118.3,34.4]]]}"#,
            "crosses itself",
        ),
        (
            "geojson",
            r#"{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1],[0,0]],[[0.1,0.1],[0.2,0.1],[0.2,0.2],[0.1,0.1]]]}"#,
            "hole",
        ),
        (
            "geojson",
            r#"{"type":"Polygon","coordinates":[[[0,0],["a",0],[1,1]]]}"#,
            "position 1",
        ),
        (
            "geojson",
            r#"{"type":"Polygon","crs":{"type":"name","properties":{"name":"EPSG:2154"}},"coordinates":[[[0,0],[1,0],[1,1]]]}"#,
            "EPSG:2154",
        ),
        (
            "geojson",
            r#"{"type":"MultiPolygon","coordinates":[[[[-118,34],[-117.99,34],[-117.99,34.01]]],[[[-117.9,34.1],[-117.89,34.1],[-117.89,34.11]]]]}"#,
            "2 parts",
        ),
        ("kml", "<kml><Document>", "not valid XML"),
        (
            "kml",
            "<kml><Placemark><Point><coordinates>1,2</coordinates></Point></Placemark></kml>",
            "no <Polygon>",
        ),
        (
            "kml",
            "<kml><Polygon><outerBoundaryIs><LinearRing><coordinates>-118,34 x,y -117,35</coordinates></LinearRing></outerBoundaryIs></Polygon></kml>",
            "\"x,y\"",
        ),
        (
            "kml",
            "<kml><Polygon><outerBoundaryIs><LinearRing><coordinates>-118,34 -117,34 -117,35</coordinates></LinearRing></outerBoundaryIs><innerBoundaryIs><LinearRing><coordinates>-117.9,34.1 -117.8,34.1 -117.8,34.2</coordinates></LinearRing></innerBoundaryIs></Polygon></kml>",
            "hole",
        ),
        ("csv", "x,y\n0,0\n10,zero\n10,10\n", "line 3"),
        ("csv", "1,x\n0,0\n10,0\n10,10\n", "line 1"),
        ("csv", "# nothing\n", "no vertices"),
        ("csv", "0,0\n10,10\n10,0\n0,10\n", "crosses itself"),
        ("csv", "0,0\n1,1\n2,2\n", "zero area"),
        ("gpkg", "whatever", "unknown extension"),
        ("shp", "whatever", "too short for a shapefile"),
    ];
    for (ext, text, want) in cases {
        let f = temp(ext, text);
        let m = err(f.path(), &UTM11);
        assert!(m.contains(want), "{ext} {text:?}: {m}");
    }
}

#[test]
fn missing_file_is_io_error_naming_it() {
    let p = fixture("no_such_area.geojson");
    let e = read_area(&p, &UTM11).unwrap_err();
    assert!(matches!(e, GeoError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("no_such_area.geojson"));
}

#[test]
fn kml_without_namespace_in_multigeometry() {
    let text = "<kml><Placemark><MultiGeometry><Point><coordinates>0,0</coordinates></Point>\
        <Polygon><outerBoundaryIs><LinearRing><coordinates>\n\
        -118.3,34.2 -118.1,34.2\n\t-118.1,34.4,120.5 -118.3,34.2\n\
        </coordinates></LinearRing></outerBoundaryIs></Polygon></MultiGeometry></Placemark></kml>";
    let f = temp("kml", text);
    let p = read_area(f.path(), &Crs::Epsg(4326)).unwrap();
    assert_eq!(p.pts, vec![[-118.3, 34.2], [-118.1, 34.2], [-118.1, 34.4]]);
}

// ------------------------------------------------ holes and several parts

use terracover::geo::area_file::read_region;

const LL: Crs = Crs::Epsg(4326);

fn region_of(ext: &str, text: &str) -> terracover::geo::Region {
    let f = temp(ext, text);
    read_region(f.path(), &LL).unwrap_or_else(|e| panic!("{ext}: {e}"))
}

fn region_err(ext: &str, text: &str) -> String {
    let f = temp(ext, text);
    let e = read_region(f.path(), &LL).unwrap_err().to_string();
    let name = f.path().file_name().unwrap().to_string_lossy().to_string();
    assert!(e.contains(&name), "the message names the file: {e}");
    e
}

const OUTER: &str = "[[0,0],[10,0],[10,10],[0,10],[0,0]]";
const HOLE: &str = "[[2,2],[2,4],[4,4],[4,2],[2,2]]";
const FAR: &str = "[[20,0],[30,0],[25,8],[20,0]]";

#[test]
fn geojson_holes_multipolygons_and_collections() {
    let r = region_of(
        "geojson",
        &format!(r#"{{"type":"Polygon","coordinates":[{OUTER},{HOLE}]}}"#),
    );
    assert_eq!(r.parts.len(), 1);
    assert_eq!(r.parts[0].holes.len(), 1);
    assert!((r.area() - 96.0).abs() < 1e-9);
    // Holes come back counter-clockwise like every ring; containment is what counts.
    assert!(!r.contains([3.0, 3.0]) && r.contains([5.0, 5.0]));
    let r = region_of(
        "geojson",
        &format!(r#"{{"type":"MultiPolygon","coordinates":[[{OUTER},{HOLE}],[{FAR}]]}}"#),
    );
    assert_eq!(r.parts.len(), 2);
    assert!((r.area() - 136.0).abs() < 1e-9);
    let r = region_of(
        "geojson",
        &format!(
            r#"{{"type":"FeatureCollection","features":[
            {{"type":"Feature","properties":{{}},"geometry":{{"type":"Point","coordinates":[1,1]}}}},
            {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{OUTER},{HOLE}]}}}},
            {{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{FAR}]}}}}]}}"#
        ),
    );
    assert_eq!(r.parts.len(), 2);
    assert_eq!(r.parts[0].holes.len(), 1);
    // read_area, which takes one simple polygon, says what it got.
    let f = temp(
        "geojson",
        &format!(r#"{{"type":"Polygon","coordinates":[{OUTER},{HOLE}]}}"#),
    );
    let e = read_area(f.path(), &LL).unwrap_err().to_string();
    assert!(e.contains("1 parts and 1 holes"), "{e}");
}

#[test]
fn kml_inner_boundaries_and_multigeometry() {
    let ring = |c: &str| format!("<LinearRing><coordinates>{c}</coordinates></LinearRing>");
    let outer = ring("0,0 10,0 10,10 0,10 0,0");
    let hole = ring("2,2 2,4,100 4,4 4,2 2,2");
    let far = ring("20,0 30,0 25,8 20,0");
    let text = format!(
        "<kml xmlns=\"http://www.opengis.net/kml/2.2\"><Placemark><MultiGeometry>\
         <Polygon><outerBoundaryIs>{outer}</outerBoundaryIs><innerBoundaryIs>{hole}</innerBoundaryIs></Polygon>\
         <Polygon><outerBoundaryIs>{far}</outerBoundaryIs></Polygon></MultiGeometry></Placemark></kml>"
    );
    let r = region_of("kml", &text);
    assert_eq!(r.parts.len(), 2);
    assert_eq!(r.parts[0].holes.len(), 1);
    assert!((r.area() - 136.0).abs() < 1e-9);
    // A hole crossing its outer ring.
    let bad = ring("8,2 12,2 12,4 8,4 8,2");
    let e = region_err(
        "kml",
        &format!("<kml><Polygon><outerBoundaryIs>{outer}</outerBoundaryIs><innerBoundaryIs>{bad}</innerBoundaryIs></Polygon></kml>"),
    );
    assert!(
        e.contains("hole 0 crosses or touches the outer ring"),
        "{e}"
    );
}

#[test]
fn csv_blocks_are_rings() {
    // Blocks separated by blank lines: outer, a hole (it starts inside),
    // a separate part, an island in the hole (a part of its own).
    let text = "x,y\n0,0\n100,0\n100,100\n0,100\n\n\
                20,20\n20,60\n60,60\n60,20\n   \n\
                # the second field\n200,0\n300,0\n250,80\n\n\
                30,30\n40,30\n40,40\n30,40\n";
    let r = region_of("csv", text);
    assert_eq!(r.parts.len(), 3, "{r:?}");
    assert_eq!(r.parts[0].holes.len(), 1);
    assert!((r.area() - (10000.0 - 1600.0 + 4000.0 + 100.0)).abs() < 1e-9);
    assert!(r.contains([35.0, 35.0]) && !r.contains([25.0, 25.0]));
    // A comment line does not end a block.
    let r = region_of("csv", "0,0\n10,0\n# note\n10,10\n0,10\n");
    assert!(r.is_simple());
    // A block that starts inside but crosses the outer ring.
    let e = region_err("csv", "0,0\n10,0\n10,10\n0,10\n\n5,5\n15,5\n15,6\n5,6\n");
    assert!(
        e.contains("hole 0 crosses or touches the outer ring"),
        "{e}"
    );
    // A broken ring is named by its block.
    let e = region_err("csv", "0,0\n10,0\n10,10\n0,10\n\n2,2\n3,3\n4,4\n");
    assert!(e.contains("block 1") && e.contains("zero area"), "{e}");
}

#[test]
fn holes_outside_or_overlapping_are_refused() {
    let out = "[[12,2],[14,2],[14,4],[12,2]]";
    let e = region_err(
        "geojson",
        &format!(r#"{{"type":"Polygon","coordinates":[{OUTER},{out}]}}"#),
    );
    assert!(e.contains("hole 0 lies outside the outer ring"), "{e}");
    let e = region_err(
        "geojson",
        &format!(
            r#"{{"type":"Polygon","coordinates":[{OUTER},{HOLE},[[3,3],[5,3],[5,5],[3,5],[3,3]]]}}"#
        ),
    );
    assert!(e.contains("hole 1 overlaps hole 0"), "{e}");
    let e = region_err(
        "geojson",
        &format!(
            r#"{{"type":"MultiPolygon","coordinates":[[{OUTER}],[[[5,5],[15,5],[15,15],[5,5]]]]}}"#
        ),
    );
    assert!(e.contains("part 1 overlaps part 0"), "{e}");
    let e = region_err(
        "geojson",
        &format!(r#"{{"type":"Polygon","coordinates":[{OUTER},[[2,2],[4,4],[2,4],[4,2],[2,2]]]}}"#),
    );
    assert!(e.contains("hole 0") && e.contains("crosses itself"), "{e}");
}

/// Found by fuzzing (fuzz/artifacts, 2026-12-16): a vertex with extra digits
/// made an area 10⁹ m across, whose convex cells no longer added up to its
/// area in f64. Such an area is refused, naming the file and the extent.
#[test]
fn an_area_spanning_over_1000_km_is_refused_as_a_likely_typo() {
    let f = temp(
        "csv",
        "x,y\n403360.6,3784830.2\n403489.7,3807016.3\n389570.7,864338414.3\n",
    );
    let e = err(f.path(), &Crs::Local);
    assert!(
        e.contains(&f.path().display().to_string())
            && e.contains("spans 860554 km")
            && e.contains("at most 1000 km")
            && e.contains("typo"),
        "{e}"
    );
    // The same area without the typo is read.
    let ok = temp(
        "csv",
        "x,y\n403360.6,3784830.2\n403489.7,3807016.3\n389570.7,3796071.9\n",
    );
    assert!(read_region(ok.path(), &Crs::Local).is_ok());
}

/// Found by fuzzing (2026-12-16): a needle spike 10⁻⁶ m wide (out to a
/// vertex and back along the same line) was accepted, and the convex cells
/// then covered 6 % more than the area. A ring that comes within 1 mm of
/// itself is refused, naming the ring and the vertex.
#[test]
fn a_boundary_folding_back_on_itself_is_refused() {
    let f = temp(
        "csv",
        "x,y\n0,0\n0,1000\n1000,500\n1500,900\n1000.000001,500\n600,0\n",
    );
    let e = err(f.path(), &Crs::Local);
    assert!(
        e.contains("outer ring") && e.contains("within 1 mm") && e.contains("folds back"),
        "{e}"
    );
    // The same ring without the spike is read.
    let ok = temp("csv", "x,y\n0,0\n0,1000\n1000,500\n600,0\n");
    assert!(read_region(ok.path(), &Crs::Local).is_ok());
}
