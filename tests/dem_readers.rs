//! The DEM readers against GDAL (via rasterio reference values recorded by
//! tests/fixtures/dem/make_fixtures.py), the real shared DEMs, and malformed
//! files that must give a clear error, never a panic or a huge allocation.

use std::path::{Path, PathBuf};

use serde_json::Value;
use terracover::dem::{self, xyz, Dem, DemError};
use terracover::geo::crs::Crs;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/dem");
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/dem");

fn fixture(name: &str) -> PathBuf {
    Path::new(FIXTURES).join(name)
}

fn reference() -> Value {
    let text = std::fs::read_to_string(fixture("rasterio_reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Compares a DEM with what rasterio read from the same file.
fn check_against_rasterio(d: &Dem, r: &Value) {
    check_against_rasterio_tol(d, r, 0.0)
}

/// As above with a relative tolerance on elevations (GDAL reads ASCII grids
/// with decimals as Float32; we keep f64).
fn check_against_rasterio_tol(d: &Dem, r: &Value, rel: f64) {
    assert_eq!(d.cols as u64, r["width"].as_u64().unwrap(), "{}", d.source);
    assert_eq!(d.rows as u64, r["height"].as_u64().unwrap(), "{}", d.source);
    match r["epsg"].as_u64() {
        Some(code) => assert_eq!(d.crs, Crs::Epsg(code as u32), "{}", d.source),
        None => assert_eq!(d.crs, Crs::Local),
    }
    let t: Vec<f64> = r["transform"].as_array().unwrap().iter().map(f).collect();
    let tol = 1e-9 * t[0].abs().max(1.0);
    assert!((d.dx - t[0]).abs() < tol, "dx {} vs {}", d.dx, t[0]);
    assert!((d.dy + t[4]).abs() < tol, "dy {} vs {}", d.dy, -t[4]);
    let n00 = &r["node00"];
    assert!(
        (d.x0 - f(&n00[0])).abs() < 1e-6 && (d.y0 - f(&n00[1])).abs() < 1e-6,
        "{}: node (0,0) at ({}, {}), rasterio says ({}, {})",
        d.source,
        d.x0,
        d.y0,
        n00[0],
        n00[1]
    );
    for s in r["samples"].as_array().unwrap() {
        let (row, col) = (
            s[0].as_u64().unwrap() as usize,
            s[1].as_u64().unwrap() as usize,
        );
        let z = d.at(col, row);
        match s[2].as_f64() {
            Some(v) => assert!(
                (z - v).abs() <= rel * v.abs(),
                "{} cell (col {col}, row {row}): {z} vs rasterio {v}",
                d.source
            ),
            None => assert!(
                z.is_nan(),
                "{} cell (col {col}, row {row}) should be nodata",
                d.source
            ),
        }
    }
    let nodata = d.z.iter().filter(|v| v.is_nan()).count();
    assert_eq!(
        nodata as u64,
        r["nodata_count"].as_u64().unwrap(),
        "{}",
        d.source
    );
    let (lo, hi) = d.elevation_range().unwrap();
    let (rlo, rhi) = (f(&r["min"]), f(&r["max"]));
    assert!(
        (lo - rlo).abs() <= rel * rlo.abs() && (hi - rhi).abs() <= rel * rhi.abs(),
        "{}: range {lo}..{hi} vs rasterio {rlo}..{rhi}",
        d.source
    );
}

fn err_text(r: Result<Dem, DemError>) -> String {
    match r {
        Ok(d) => panic!("expected an error, got a {}×{} DEM", d.cols, d.rows),
        Err(e) => e.to_string(),
    }
}

// ---------------------------------------------------------------- GeoTIFF

#[test]
fn geotiff_variants_match_rasterio() {
    let r = reference();
    for name in [
        "bt_lzw_pred2_i16.tif",
        "bt_deflate_pred3_f32.tif",
        "bt_strip_i32.tif",
        "bt_f64.tif",
        "bt_point_i16.tif",
        "bt_tiled16_i16.tif",
        "bt_u16.tif",
        "ps_geo_i16.tif",
    ] {
        let d = dem::load(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_against_rasterio(&d, &r[name]);
    }
}

#[test]
fn geotiff_pixel_is_point_nodes_are_the_points() {
    let area = dem::load(&fixture("bt_u16.tif")).unwrap();
    let point = dem::load(&fixture("bt_point_i16.tif")).unwrap();
    // Same transform written by rasterio; GDAL puts the point raster's tiepoint
    // at the pixel centre, so both read to the same nodes.
    assert_eq!((area.x0, area.y0), (point.x0, point.y0));
    assert_eq!(reference()["bt_point_i16.tif"]["area_or_point"], "Point");
}

#[test]
fn real_big_tujunga() {
    let d = dem::load(&Path::new(SHARED).join("srtm_bigtujunga30m_utm11.tif")).unwrap();
    assert_eq!((d.cols, d.rows), (1197, 643));
    assert_eq!(d.crs, Crs::Epsg(32611));
    let r = &reference()["real"]["srtm_bigtujunga30m_utm11.tif"];
    check_against_rasterio(&d, r);
    assert_eq!(d.elevation_range(), Some((315.0, 2295.0)));
    assert_eq!((d.dx, d.dy), (30.0, 30.0));
}

#[test]
fn real_pysheds_geographic() {
    let d = dem::load(&Path::new(SHARED).join("pysheds_dem.tif")).unwrap();
    assert_eq!((d.cols, d.rows), (367, 359));
    assert_eq!(d.crs, Crs::Epsg(4326));
    check_against_rasterio(&d, &reference()["real"]["pysheds_dem.tif"]);
    // Longitude/latitude degrees, 3 arc-seconds.
    assert!((d.dx - 1.0 / 1200.0).abs() < 1e-9 && (-98.0..-97.0).contains(&d.x0));
}

#[test]
fn geotiff_bad_files_are_clear_errors() {
    let e = err_text(dem::load(&fixture("bad_nan_undeclared_f32.tif")));
    assert!(
        e.contains("bad_nan_undeclared_f32.tif") && e.contains("column 6, row 4"),
        "{e}"
    );
    let e = err_text(dem::load(&fixture("bad_rotated.tif")));
    assert!(e.contains("rotated") && e.contains("gdalwarp"), "{e}");
    let e = err_text(dem::load(&fixture("bad_rgb.tif")));
    assert!(
        e.contains("3 samples") && e.contains("gdal_translate -b 1"),
        "{e}"
    );
}

/// A minimal little-endian TIFF, one strip, for malformed-file cases. Entries
/// are `tag → (type, bytes)`; StripOffsets is filled in.
struct TiffBuilder {
    entries: std::collections::BTreeMap<u16, (u16, Vec<u8>)>,
    image: Vec<u8>,
}

const SHORT: u16 = 3;
const LONG: u16 = 4;
const DOUBLE: u16 = 12;

fn shorts(v: &[u16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn longs(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn doubles(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl TiffBuilder {
    /// A valid 4×3 Int16 GeoTIFF in EPSG:32611.
    fn new(w: u32, h: u32) -> TiffBuilder {
        let image: Vec<u8> = (0..(w * h).min(1 << 16) as i16)
            .flat_map(|v| (v + 100).to_le_bytes())
            .collect();
        let mut e = std::collections::BTreeMap::new();
        e.insert(256, (LONG, longs(&[w])));
        e.insert(257, (LONG, longs(&[h])));
        e.insert(258, (SHORT, shorts(&[16])));
        e.insert(259, (SHORT, shorts(&[1])));
        e.insert(262, (SHORT, shorts(&[1])));
        e.insert(273, (LONG, longs(&[0])));
        e.insert(277, (SHORT, shorts(&[1])));
        e.insert(278, (LONG, longs(&[h])));
        e.insert(279, (LONG, longs(&[image.len() as u32])));
        e.insert(339, (SHORT, shorts(&[2])));
        e.insert(33550, (DOUBLE, doubles(&[30.0, 30.0, 0.0])));
        e.insert(
            33922,
            (DOUBLE, doubles(&[0.0, 0.0, 0.0, 400000.0, 3800000.0, 0.0])),
        );
        e.insert(
            34735,
            (
                SHORT,
                shorts(&[1, 1, 0, 2, 1024, 0, 1, 1, 3072, 0, 1, 32611]),
            ),
        );
        TiffBuilder { entries: e, image }
    }

    fn bytes(&self) -> Vec<u8> {
        let size = |t: u16| match t {
            SHORT => 2,
            LONG => 4,
            DOUBLE => 8,
            _ => 1,
        };
        let n = self.entries.len();
        let ifd_end = 8 + 2 + 12 * n + 4;
        let mut extra = Vec::new();
        let mut ifd = Vec::new();
        ifd.extend_from_slice(&(n as u16).to_le_bytes());
        let extra_len: usize = self
            .entries
            .values()
            .filter(|(_, d)| d.len() > 4)
            .map(|(_, d)| d.len())
            .sum();
        let image_at = (ifd_end + extra_len) as u32;
        for (&tag, (ty, data)) in &self.entries {
            let data = if tag == 273 {
                longs(&[image_at])
            } else {
                data.clone()
            };
            ifd.extend_from_slice(&tag.to_le_bytes());
            ifd.extend_from_slice(&ty.to_le_bytes());
            ifd.extend_from_slice(&((data.len() / size(*ty)) as u32).to_le_bytes());
            if data.len() <= 4 {
                let mut v = data.clone();
                v.resize(4, 0);
                ifd.extend_from_slice(&v);
            } else {
                ifd.extend_from_slice(&((ifd_end + extra.len()) as u32).to_le_bytes());
                extra.extend_from_slice(&data);
            }
        }
        ifd.extend_from_slice(&0u32.to_le_bytes());
        let mut out = b"II*\0".to_vec();
        out.extend_from_slice(&8u32.to_le_bytes());
        out.extend(ifd);
        out.extend(extra);
        out.extend_from_slice(&self.image);
        out
    }

    fn write(&self, dir: &Path, name: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, self.bytes()).unwrap();
        p
    }
}

#[test]
fn geotiff_builder_baseline_reads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dem::load(&TiffBuilder::new(4, 3).write(dir.path(), "ok.tif")).unwrap();
    assert_eq!((d.cols, d.rows, d.crs.clone()), (4, 3, Crs::Epsg(32611)));
    assert_eq!((d.x0, d.y0), (400015.0, 3799985.0));
    assert_eq!(d.at(1, 1), 105.0);
}

#[test]
fn geotiff_malformed_tags() {
    let dir = tempfile::tempdir().unwrap();
    let case = |name: &str, edit: &dyn Fn(&mut TiffBuilder)| -> String {
        let mut b = TiffBuilder::new(4, 3);
        edit(&mut b);
        let p = b.write(dir.path(), name);
        let e = err_text(dem::load(&p));
        assert!(e.contains(name), "error should name the file: {e}");
        e
    };
    // A header claiming 100000×100000 cells: refused from the tags, nothing decoded.
    let e = case("huge.tif", &|b| {
        b.entries.insert(256, (LONG, longs(&[100_000])));
        b.entries.insert(257, (LONG, longs(&[100_000])));
        b.entries.insert(278, (LONG, longs(&[100_000])));
    });
    assert!(e.contains("exceeds the limit"), "{e}");
    let e = case("nogeo.tif", &|b| {
        b.entries.remove(&33550);
        b.entries.remove(&33922);
    });
    assert!(e.contains("no georeferencing"), "{e}");
    let e = case("zeroscale.tif", &|b| {
        b.entries
            .insert(33550, (DOUBLE, doubles(&[0.0, 30.0, 0.0])));
    });
    assert!(e.contains("pixel size"), "{e}");
    let e = case("southup.tif", &|b| {
        b.entries
            .insert(33550, (DOUBLE, doubles(&[30.0, -30.0, 0.0])));
    });
    assert!(e.contains("south-up"), "{e}");
    let e = case("shorttie.tif", &|b| {
        b.entries
            .insert(33922, (DOUBLE, doubles(&[0.0, 0.0, 0.0, 1.0])));
    });
    assert!(e.contains("ModelTiepoint"), "{e}");
    let e = case("gcps.tif", &|b| {
        b.entries.insert(33922, (DOUBLE, doubles(&[0.0; 12])));
    });
    assert!(e.contains("ground control points"), "{e}");
    let e = case("geokeys.tif", &|b| {
        b.entries
            .insert(34735, (SHORT, shorts(&[1, 1, 0, 9, 1024, 0, 1, 1])));
    });
    assert!(e.contains("GeoKeyDirectory"), "{e}");
    let e = case("userdef.tif", &|b| {
        b.entries
            .insert(34735, (SHORT, shorts(&[1, 1, 0, 1, 3072, 0, 1, 32767])));
    });
    assert!(e.contains("user-defined"), "{e}");
    let e = case("rastertype.tif", &|b| {
        b.entries
            .insert(34735, (SHORT, shorts(&[1, 1, 0, 1, 1025, 0, 1, 7])));
    });
    assert!(e.contains("GTRasterTypeGeoKey"), "{e}");
    let e = case("nodata.tif", &|b| {
        b.entries.insert(42113, (2, b"abc\0".to_vec()));
    });
    assert!(e.contains("GDAL_NODATA"), "{e}");
    let e = case("matrix.tif", &|b| {
        b.entries.insert(34264, (DOUBLE, doubles(&[1.0; 5])));
    });
    assert!(e.contains("ModelTransformation"), "{e}");
    let e = case("truncated.tif", &|b| {
        b.image.truncate(7);
    });
    assert!(e.contains("cannot decode"), "{e}");
    let e = case("badoffset.tif", &|b| {
        b.entries.insert(279, (LONG, longs(&[u32::MAX])));
    });
    assert!(!e.is_empty());
    let e = case("twobands.tif", &|b| {
        b.entries.insert(277, (SHORT, shorts(&[2])));
        b.entries.insert(258, (SHORT, shorts(&[16, 16])));
    });
    assert!(e.contains("2 samples"), "{e}");
}

#[test]
fn geotiff_axis_aligned_transformation_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = TiffBuilder::new(4, 3);
    b.entries.remove(&33550);
    b.entries.remove(&33922);
    let m = [
        30.0, 0.0, 0.0, 400000.0, 0.0, -30.0, 0.0, 3800000.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        1.0,
    ];
    b.entries.insert(34264, (DOUBLE, doubles(&m)));
    let d = dem::load(&b.write(dir.path(), "matrix.tif")).unwrap();
    assert_eq!((d.x0, d.y0, d.dx, d.dy), (400015.0, 3799985.0, 30.0, 30.0));
}

#[test]
fn geotiff_garbage_and_truncated_files() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [
        ("empty.tif", Vec::new()),
        ("text.tif", b"this is not a tiff at all".to_vec()),
        ("header_only.tif", b"II*\0\x08\0\0\0".to_vec()),
        (
            "half.tif",
            std::fs::read(fixture("bt_lzw_pred2_i16.tif")).unwrap()[..900].to_vec(),
        ),
        (
            "tiled_half.tif",
            std::fs::read(fixture("bt_tiled16_i16.tif")).unwrap()[..1500].to_vec(),
        ),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = err_text(dem::load(&p));
        assert!(e.contains(name), "{e}");
    }
    let e = err_text(dem::load(Path::new("/nonexistent/dem.tif")));
    assert!(e.contains("/nonexistent/dem.tif"), "{e}");
}

// ---------------------------------------------------------------- ESRI ASCII

#[test]
fn asc_written_by_gdal_with_esri_prj() {
    let d = dem::load(&fixture("bt_aaigrid.asc")).unwrap();
    // The .prj is ESRI WKT ("WGS_1984_UTM_Zone_11N", no AUTHORITY).
    assert_eq!(d.crs, Crs::Epsg(32611));
    check_against_rasterio(&d, &reference()["bt_aaigrid.asc"]);
}

#[test]
fn asc_real_landlab_grids() {
    let r = reference();
    for name in ["landlab_hugo_site.asc", "landlab_west_bijou_gully.asc"] {
        let d = dem::load(&Path::new(SHARED).join(name)).unwrap();
        assert_eq!(d.crs, Crs::Local);
        check_against_rasterio_tol(&d, &r["real"][name], 1e-7);
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn asc_header_variants() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "c.asc",
        "CellSize 2\r\nYLLCENTER 10\r\nxllcenter 5\r\nNROWS 3\r\nncols 2\r\n1 2 3\n4\n5 6\n",
    );
    let d = dem::load(&p).unwrap();
    assert_eq!((d.x0, d.y0, d.dx, d.dy), (5.0, 14.0, 2.0, 2.0));
    assert_eq!(d.z, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(d.bounds(), [5.0, 10.0, 7.0, 14.0]);
    // An OGC WKT .prj beside it.
    write(
        dir.path(),
        "c.prj",
        r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433],AUTHORITY["EPSG","4326"]]"#,
    );
    assert_eq!(dem::load(&p).unwrap().crs, Crs::Epsg(4326));
    write(
        dir.path(),
        "c.prj",
        r#"PROJCS["Lambert_Mystery",GEOGCS["GCS_Mystery"]]"#,
    );
    let e = err_text(dem::load(&p));
    assert!(e.contains("c.prj") && e.contains("Lambert_Mystery"), "{e}");
}

#[test]
fn asc_malformed_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let head = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n";
    let cases: &[(&str, String, &[&str])] = &[
        (
            "trunc.asc",
            format!("{head}1 2 3\n4 5\n"),
            &["truncated", "5 of 6"],
        ),
        (
            "extra.asc",
            format!("{head}1 2 3\n4 5 6 7\n"),
            &["extra data"],
        ),
        (
            "text.asc",
            format!("{head}1 2 3\n4 five 6\n"),
            &["\"five\"", "row 1, column 1"],
        ),
        (
            "nan.asc",
            format!("{head}1 2 3\n4 nan 6\n"),
            &["not finite", "row 1, column 1"],
        ),
        (
            "negcell.asc",
            head.replace("cellsize 1", "cellsize -5") + "1 2 3 4 5 6",
            &["positive"],
        ),
        (
            "nocell.asc",
            head.replace("cellsize 1\n", "") + "1 2 3 4 5 6",
            &["no cellsize"],
        ),
        (
            "norows.asc",
            head.replace("nrows 2\n", "") + "1 2 3 4 5 6",
            &["no nrows"],
        ),
        (
            "huge.asc",
            head.replace("ncols 3", "ncols 1e9")
                .replace("nrows 2", "nrows 1000000000")
                + "1 2",
            &["exceeds the limit"],
        ),
        (
            "big_but_short.asc",
            head.replace("ncols 3", "ncols 10000")
                .replace("nrows 2", "nrows 10000")
                + "1 2",
            &["truncated"],
        ),
        (
            "fraccols.asc",
            head.replace("ncols 3", "ncols 2.5") + "1 2",
            &["whole number"],
        ),
        (
            "unknownkey.asc",
            head.replace("cellsize", "cellsyze") + "1 2 3 4 5 6",
            &["\"cellsyze\""],
        ),
        (
            "dupkey.asc",
            format!("{head}ncols 3\n1 2 3 4 5 6"),
            &["twice"],
        ),
        (
            "badvalue.asc",
            head.replace("xllcorner 0", "xllcorner abc"),
            &["not a number"],
        ),
        ("empty.asc", String::new(), &["no ncols"]),
        (
            "binary.asc",
            "\u{0}\u{1}\u{2}garbage".to_string(),
            &["unexpected"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = write(dir.path(), name, text);
        let e = err_text(dem::load(&p));
        assert!(e.contains(name), "{name}: error should name the file: {e}");
        for n in *needles {
            assert!(e.contains(n), "{name}: {e:?} lacks {n:?}");
        }
    }
}

// ---------------------------------------------------------------- SRTM .hgt

fn hgt_bytes(n: usize) -> Vec<u8> {
    let mut b = Vec::with_capacity(n * n * 2);
    for r in 0..n {
        for c in 0..n {
            let v: i16 = if (r, c) == (5, 7) {
                -32768
            } else {
                (r as i16 % 100) * 10 + (c as i16 % 10)
            };
            b.extend_from_slice(&v.to_be_bytes());
        }
    }
    b
}

#[test]
fn hgt_3_and_1_arc_second() {
    let dir = tempfile::tempdir().unwrap();
    for (n, name) in [(1201, "N34W119.hgt"), (3601, "s01e010.hgt")] {
        let p = dir.path().join(name);
        std::fs::write(&p, hgt_bytes(n)).unwrap();
        let d = dem::load(&p).unwrap();
        assert_eq!((d.cols, d.rows, d.crs.clone()), (n, n, Crs::Epsg(4326)));
        let step = 1.0 / (n - 1) as f64;
        assert_eq!((d.dx, d.dy), (step, step));
        assert!(d.at(7, 5).is_nan());
        assert_eq!(d.at(3, 2), 23.0);
        let b = d.bounds();
        let (lat, lon) = if n == 1201 {
            (34.0, -119.0)
        } else {
            (-1.0, 10.0)
        };
        for (got, want) in b.iter().zip([lon, lat, lon + 1.0, lat + 1.0]) {
            assert!((got - want).abs() < 1e-9, "{b:?}");
        }
    }
}

#[test]
fn hgt_bad_size_or_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("N34W119.hgt");
    std::fs::write(&p, &hgt_bytes(1201)[..1000]).unwrap();
    let e = err_text(dem::load(&p));
    assert!(e.contains("N34W119.hgt") && e.contains("1000 bytes"), "{e}");
    let p = dir.path().join("tile.hgt");
    std::fs::write(&p, hgt_bytes(1201)).unwrap();
    let e = err_text(dem::load(&p));
    assert!(e.contains("tile.hgt") && e.contains("N34W119"), "{e}");
}

// ---------------------------------------------------------------- XYZ points

/// Deterministic pseudo-random numbers in [0, 1) (no rand dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn scattered(n: usize, seed: u64, f: impl Fn(f64, f64) -> f64) -> Vec<[f64; 3]> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|_| {
            let (x, y) = (500.0 + 120.0 * r.next(), 1000.0 + 80.0 * r.next());
            [x, y, f(x, y)]
        })
        .collect()
}

fn write_points(dir: &Path, name: &str, pts: &[[f64; 3]], sep: &str) -> PathBuf {
    let mut s = "# survey points\nE,N,H\n".replace(',', sep);
    for p in pts {
        s.push_str(&format!("{}{sep}{}{sep}{}\n", p[0], p[1], p[2]));
    }
    write(dir, name, &s)
}

/// Largest |fit − f| over the grid nodes inside the points' bounding box.
fn max_grid_error(d: &Dem, pts: &[[f64; 3]], f: impl Fn(f64, f64) -> f64) -> f64 {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        (x0, x1, y0, y1) = (x0.min(p[0]), x1.max(p[0]), y0.min(p[1]), y1.max(p[1]));
    }
    let mut worst = 0.0f64;
    for r in 0..d.rows {
        for c in 0..d.cols {
            let [x, y] = d.node_xy(c, r);
            if (x0..=x1).contains(&x) && (y0..=y1).contains(&y) {
                worst = worst.max((d.at(c, r) - f(x, y)).abs());
            }
        }
    }
    worst
}

#[test]
fn xyz_reproduces_a_plane() {
    let plane = |x: f64, y: f64| 800.0 + 0.12 * (x - 500.0) - 0.07 * (y - 1000.0);
    let pts = scattered(116, 7, plane);
    let dir = tempfile::tempdir().unwrap();
    let p = write_points(dir.path(), "plane.xyz", &pts, " ");
    let d = dem::load(&p).unwrap();
    assert_eq!(d.crs, Crs::Local);
    let err = max_grid_error(&d, &pts, plane);
    eprintln!("plane: max grid error {err}");
    assert!(err < 1e-6, "plane error {err}");
    // The grid covers the bounding box.
    let b = d.bounds();
    let (xs, ys): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p[0], p[1])).unzip();
    assert!(b[0] <= xs.iter().cloned().fold(f64::MAX, f64::min));
    assert!(b[2] >= xs.iter().cloned().fold(f64::MIN, f64::max));
    assert!(b[1] <= ys.iter().cloned().fold(f64::MAX, f64::min));
    assert!(b[3] >= ys.iter().cloned().fold(f64::MIN, f64::max));
}

#[test]
fn xyz_reproduces_a_gentle_quadratic() {
    let quad = |x: f64, y: f64| {
        let (u, v) = (x - 560.0, y - 1040.0);
        700.0 + 0.05 * u - 0.03 * v + 0.002 * u * u - 0.0015 * u * v + 0.001 * v * v
    };
    let pts = scattered(120, 42, quad);
    let dir = tempfile::tempdir().unwrap();
    let p = write_points(dir.path(), "quad.csv", &pts, ",");
    let (d, stats) = xyz::read_with_stats(&p, &xyz::FitOptions { cell: Some(2.0) }).unwrap();
    assert_eq!((d.dx, d.dy), (2.0, 2.0));
    let err = max_grid_error(&d, &pts, quad);
    // Relief is ~20 m over the area; a few centimetres at most.
    eprintln!("quadratic: max grid error {err}, {stats:?}");
    assert!(err < 0.05, "quadratic error {err} (stats {stats:?})");
    assert!(stats.rms < 0.02, "{stats:?}");
    // The same points with semicolons and decimal commas.
    let mut s = String::new();
    for p in &pts {
        s.push_str(&format!("{};{};{}\n", p[0], p[1], p[2]).replace('.', ","));
    }
    let d2 = xyz::read(
        &write(dir.path(), "quad.txt", &s),
        &xyz::FitOptions { cell: Some(2.0) },
    )
    .unwrap();
    assert_eq!((d2.cols, d2.rows), (d.cols, d.rows));
    for (a, b) in d.z.iter().zip(&d2.z) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn xyz_sparse_corner_stays_finite_and_bounded() {
    // Points dense in one half, a few in the other: the penalty fills the gap.
    let f = |x: f64, y: f64| 300.0 + 0.1 * x + 0.05 * y;
    let mut pts: Vec<[f64; 3]> = scattered(100, 3, f)
        .into_iter()
        .map(|p| [500.0 + (p[0] - 500.0) * 0.4, p[1], p[2]])
        .map(|p| [p[0], p[1], f(p[0], p[1])])
        .collect();
    pts.extend([
        [620.0, 1000.0, f(620.0, 1000.0)],
        [620.0, 1080.0, f(620.0, 1080.0)],
    ]);
    let (d, _) = dem::fit::fit_points("sparse", &pts, None, Crs::Local).unwrap();
    assert!(d.z.iter().all(|z| z.is_finite()));
    assert!(max_grid_error(&d, &pts, f) < 1e-5);
}

#[test]
fn xyz_bad_inputs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let few = scattered(10, 1, |_, _| 1.0);
    let e = err_text(dem::load(&write_points(dir.path(), "few.xyz", &few, " ")));
    assert!(e.contains("few.xyz") && e.contains("10 points"), "{e}");
    let line: Vec<[f64; 3]> = (0..40).map(|i| [i as f64, 2.0 * i as f64, 5.0]).collect();
    let e = err_text(dem::load(&write_points(dir.path(), "line.xyz", &line, " ")));
    assert!(e.contains("one line"), "{e}");
    let same: Vec<[f64; 3]> = (0..40).map(|i| [1.0, 1.0, i as f64]).collect();
    let e = err_text(dem::load(&write_points(dir.path(), "same.xyz", &same, " ")));
    assert!(e.contains("one line"), "{e}");
    let e = err_text(dem::load(&write(
        dir.path(),
        "nan.xyz",
        "x y z\n1 2 3\n4 5 NaN\n",
    )));
    assert!(
        e.contains("nan.xyz") && e.contains("line 3") && e.contains("not finite"),
        "{e}"
    );
    let e = err_text(dem::load(&write(
        dir.path(),
        "word.csv",
        "1,2,3\n4,5,abc\n",
    )));
    assert!(e.contains("line 2") && e.contains("\"abc\""), "{e}");
    let e = err_text(dem::load(&write(
        dir.path(),
        "cols.csv",
        "id,x,y,z\n1,2,3,4\n",
    )));
    assert!(e.contains("expected 3 values"), "{e}");
    let pts = scattered(50, 5, |x, _| x);
    let p = write_points(dir.path(), "tiny_cell.xyz", &pts, " ");
    let e = err_text(xyz::read(&p, &xyz::FitOptions { cell: Some(1e-6) }));
    assert!(e.contains("exceeds the limit"), "{e}");
    let e = err_text(xyz::read(&p, &xyz::FitOptions { cell: Some(-1.0) }));
    assert!(e.contains("positive"), "{e}");
    let e = err_text(dem::load(&write(dir.path(), "bin.xyz", "\u{0}\u{1}")));
    assert!(e.contains("bin.xyz"), "{e}");
    std::fs::write(dir.path().join("utf.xyz"), [0xff, 0xfe, 0x00]).unwrap();
    let e = err_text(dem::load(&dir.path().join("utf.xyz")));
    assert!(e.contains("UTF-8"), "{e}");
}

#[test]
fn xyz_prj_beside_points() {
    let dir = tempfile::tempdir().unwrap();
    let pts = scattered(40, 9, |x, y| x * 0.01 + y * 0.02);
    let p = write_points(dir.path(), "survey.xyz", &pts, "\t");
    std::fs::write(
        dir.path().join("survey.prj"),
        r#"PROJCS["WGS_1984_UTM_Zone_33N",GEOGCS["GCS_WGS_1984"]]"#,
    )
    .unwrap();
    assert_eq!(dem::load(&p).unwrap().crs, Crs::Epsg(32633));
}

#[test]
fn unknown_extension() {
    // (.las was the example before LAS/LAZ were read: tests/dem_las.rs.)
    let e = err_text(dem::load(Path::new("terrain.e57")));
    assert!(
        e.contains("terrain.e57") && e.contains("unsupported"),
        "{e}"
    );
}

/// Corrupted copies of the fixtures (random bytes changed, random cuts) must
/// give a DEM or an error, never a panic.
#[test]
fn corrupted_files_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Lcg(2024);
    for name in [
        "bt_lzw_pred2_i16.tif",
        "bt_deflate_pred3_f32.tif",
        "bt_tiled16_i16.tif",
        "bt_strip_i32.tif",
        "bt_aaigrid.asc",
    ] {
        let orig = std::fs::read(fixture(name)).unwrap();
        let n: usize = std::env::var("DEM_FUZZ_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(300);
        for k in 0..n {
            let mut b = orig.clone();
            if k % 4 == 0 {
                b.truncate((rng.next() * b.len() as f64) as usize);
            } else {
                for _ in 0..1 + k % 5 {
                    let at = (rng.next() * b.len() as f64) as usize;
                    b[at] = (rng.next() * 256.0) as u8;
                }
            }
            let p = dir.path().join(format!("c{k}_{name}"));
            std::fs::write(&p, &b).unwrap();
            if let Ok(d) = dem::load(&p) {
                assert_eq!(d.z.len(), d.cols * d.rows);
            }
        }
    }
}
