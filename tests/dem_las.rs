//! LAS/LAZ point clouds as DEMs, against files written by laspy
//! (tests/peers/make_las.py): an analytic ground (a tilted plane plus a
//! bump) with vegetation, unclassified and withheld points 20 m above it.

mod peers;

use std::path::{Path, PathBuf};

use serde_json::Value;
use terracover::dem::{self, las::Gridding, Dem};
use terracover::geo::Crs;

struct Clouds {
    _dir: tempfile::TempDir,
    meta: Value,
}

impl Clouds {
    fn file(&self, name: &str) -> PathBuf {
        PathBuf::from(
            self.meta["files"][name]
                .as_str()
                .expect("file in the peer's list"),
        )
    }
    fn s(&self, k: &str) -> f64 {
        self.meta["surface"][k].as_f64().expect("surface parameter")
    }
    /// The analytic ground the peer sampled.
    fn ground(&self, x: f64, y: f64) -> f64 {
        let r2 = (x - self.s("bx")).powi(2) + (y - self.s("by")).powi(2);
        self.s("z0")
            + self.s("gx") * (x - self.s("x0"))
            + self.s("gy") * (y - self.s("y0"))
            + self.s("bump") * (-r2 / (2.0 * self.s("sigma").powi(2))).exp()
    }
    /// The largest |DEM − ground| over the nodes at least `inset` m inside
    /// the cloud and the DEM (whose edge cells have neighbours on one side only).
    fn worst(&self, d: &Dem, inset: f64) -> f64 {
        let b = d.bounds();
        let x0 = self.s("x0").max(b[0]);
        let y0 = self.s("y0").max(b[1]);
        let size = (self.s("x0") + self.s("size")).min(b[2]) - x0;
        let size_y = (self.s("y0") + self.s("size")).min(b[3]) - y0;
        let mut worst = 0.0f64;
        let mut n = 0;
        for r in 0..d.rows {
            for c in 0..d.cols {
                let [x, y] = d.node_xy(c, r);
                if x < x0 + inset
                    || x > x0 + size - inset
                    || y < y0 + inset
                    || y > y0 + size_y - inset
                {
                    continue;
                }
                worst = worst.max((d.at(c, r) - self.ground(x, y)).abs());
                n += 1;
            }
        }
        assert!(n > 100, "only {n} nodes compared");
        worst
    }
}

fn clouds() -> Option<Clouds> {
    let py = peers::python()?;
    let dir = tempfile::tempdir().unwrap();
    let meta = peers::run_json(
        &py,
        &peers::script("make_las.py"),
        &[dir.path().to_str().unwrap()],
    );
    Some(Clouds { _dir: dir, meta })
}

/// Same grid and heights (the source names differ).
fn same(a: &Dem, b: &Dem) {
    assert_eq!(
        (a.cols, a.rows, a.x0, a.y0, a.dx, a.dy, &a.crs),
        (b.cols, b.rows, b.x0, b.y0, b.dx, b.dy, &b.crs)
    );
    assert!(a
        .z
        .iter()
        .zip(&b.z)
        .all(|(p, q)| p == q || (p.is_nan() && q.is_nan())));
}

fn err(p: &Path) -> String {
    dem::load(p).expect_err("refused").to_string()
}

/// 4 000 ground points (LAS 1.2, format 1, GeoKeys): the least-squares fit.
/// Tolerance 0.15 m: the fit's control net (about 32 × 32 over 400 m) carries
/// a 45 m-wide bump to millimetres and the points are stored to 1 cm, while
/// keeping the 1 500 points 20 m up would lift the surface by metres.
#[test]
fn sparse_cloud_is_fitted_to_its_ground_points_only() {
    let Some(c) = clouds() else { return };
    let (las, st) = dem::las::read_with_stats(&c.file("sparse.las")).unwrap();
    let (laz, st_z) = dem::las::read_with_stats(&c.file("sparse.laz")).unwrap();
    assert_eq!(las.crs, Crs::Epsg(32611));
    assert_eq!(st.points, c.meta["sparse"]["points"].as_u64().unwrap());
    assert_eq!(st.kept, c.meta["sparse"]["ground"].as_u64().unwrap());
    assert_eq!(st.dropped, st.points - st.kept);
    assert!(matches!(st.gridding, Gridding::Fit(_)), "{:?}", st.gridding);
    assert_eq!(st, st_z);
    same(&las, &laz);
    let b = las.bounds();
    let (x0, y0, size) = (c.s("x0"), c.s("y0"), c.s("size"));
    for (got, want) in b.iter().zip([x0, y0, x0 + size, y0 + size]) {
        assert!((got - want).abs() < 10.0, "extent {b:?}");
    }
    let worst = c.worst(&las, 10.0);
    eprintln!("sparse fit: worst {worst:.4} m");
    assert!(worst < 0.15, "fit differs from the ground by {worst} m");
}

/// 60 000 ground points (LAS 1.4, format 6, WKT): binned. Tolerance 0.05 m:
/// a cell's mean of a surface of curvature κ is off by about κh²/12 (3 mm for
/// the bump at 2 m cells) and the slope correction removes the offset of the
/// points from the centre; vegetation would add metres.
#[test]
fn dense_cloud_is_binned_and_las_equals_laz() {
    let Some(c) = clouds() else { return };
    let (las, st) = dem::las::read_with_stats(&c.file("dense.las")).unwrap();
    let (laz, st_z) = dem::las::read_with_stats(&c.file("dense.laz")).unwrap();
    assert_eq!(las.crs, Crs::Epsg(32611));
    assert_eq!(st.kept, c.meta["dense"]["ground"].as_u64().unwrap());
    let Gridding::Bin { cell, nodata, .. } = st.gridding else {
        panic!("{:?}", st.gridding)
    };
    assert_eq!(nodata, 0);
    assert!((1.0..=4.0).contains(&cell), "{cell}");
    assert_eq!(st, st_z);
    same(&las, &laz);
    let worst = c.worst(&las, 2.0 * cell);
    eprintln!(
        "dense bins of {cell} m: worst {worst:.4} m, {:?}",
        st.gridding
    );
    assert!(
        worst < 0.05,
        "binned DEM differs from the ground by {worst} m"
    );
    // Through the format dispatch too.
    same(&dem::load(&c.file("dense.laz")).unwrap(), &laz);
}

/// A window keeps the points near the area only: a box in the south-west
/// corner gives a DEM that stops at the box plus the margin, with the same
/// heights as the whole read.
#[test]
fn window_keeps_only_the_points_near_the_area() {
    let Some(c) = clouds() else { return };
    let p = c.file("dense.laz");
    let (x0, y0) = (c.s("x0"), c.s("y0"));
    let bx = [x0 + 10.0, y0 + 10.0, x0 + 40.0, y0 + 40.0];
    let (w, sw) = dem::las::read_window_with_stats(&p, bx).unwrap();
    let (whole, sf) = dem::las::read_with_stats(&p).unwrap();
    assert!(sw.kept < sf.kept * 3 / 4, "{} of {}", sw.kept, sf.kept);
    let m = dem::xyz::WINDOW_MARGIN_M;
    let (wb, fb) = (w.bounds(), whole.bounds());
    assert!(
        wb[2] <= bx[2] + m + w.dx && wb[3] <= bx[3] + m + w.dy,
        "{wb:?}"
    );
    assert!(
        wb[2] < fb[2] - 50.0 && wb[3] < fb[3] - 50.0,
        "{wb:?} vs {fb:?}"
    );
    // The corner box is at the cloud's south-west corner: same cell, same origin.
    assert_eq!((w.dx, w.x0), (whole.dx, whole.x0));
    assert_eq!(
        w.y0 - (w.rows - 1) as f64 * w.dy,
        whole.y0 - (whole.rows - 1) as f64 * whole.dy
    );
    let worst = c.worst(&w, 2.0 * w.dx);
    assert!(worst < 0.05, "{worst}");
    // Same nodes as the whole read away from the window's edges (which the
    // slope passes reach only a few cells in from), to 1 cm: the void fill's
    // sweeps stop at 0.1 mm of change, from a start that follows the grid.
    let (oc, or) = (
        ((w.x0 - whole.x0) / w.dx).round() as usize,
        ((whole.y0 - w.y0) / w.dy).round() as usize,
    );
    let mut diff = 0.0f64;
    for r in 0..w.rows.saturating_sub(12) {
        for col in 0..w.cols.saturating_sub(12) {
            diff = diff.max((w.at(col, r) - whole.at(col + oc, r + or)).abs());
        }
    }
    assert!(diff < 0.01, "window and whole read differ by {diff} m");
    // A box away from the cloud: an error naming both extents.
    let far = [x0 + 5000.0, y0, x0 + 5100.0, y0 + 100.0];
    let e = dem::las::read_window(&p, far).unwrap_err().to_string();
    assert!(
        e.contains("lies outside the point cloud's extent") && e.contains("dense.laz"),
        "{e}"
    );
}

/// Heights in US survey feet (a compound WKT with NAVD88 ftUS) become metres.
#[test]
fn vertical_feet_are_converted_to_metres() {
    let Some(c) = clouds() else { return };
    let d = dem::load(&c.file("feet.las")).unwrap();
    assert_eq!(d.crs, Crs::Epsg(32611));
    let worst = c.worst(&d, 10.0);
    assert!(worst < 0.15, "{worst}");
}

#[test]
fn bad_clouds_are_refused_with_what_to_do() {
    let Some(c) = clouds() else { return };
    let e = err(&c.file("noground.las"));
    assert!(
        e.contains("noground.las") && e.contains("classified ground"),
        "{e}"
    );
    assert!(
        e.contains("class 1 (unclassified)") && e.contains("lasground"),
        "{e}"
    );
    for f in ["truncated.las", "truncated.laz"] {
        let e = err(&c.file(f));
        assert!(e.contains(f), "{e}");
        assert!(e.contains("truncated") || e.contains("cut short"), "{e}");
    }
}

/// Damaged bytes never panic: every prefix length class and flipped bytes in
/// the header, the VLRs and the points of a LAS and a LAZ file.
#[test]
fn damaged_bytes_are_errors_not_panics() {
    let Some(c) = clouds() else { return };
    for f in ["sparse.las", "sparse.laz", "feet.las"] {
        let bytes = std::fs::read(c.file(f)).unwrap();
        let mut cuts: Vec<usize> = (0..400).step_by(7).collect();
        cuts.extend((0..20).map(|k| bytes.len() * k / 20));
        for n in cuts {
            let _ = dem::las::parse(&bytes[..n.min(bytes.len())], f);
        }
        for at in (0..bytes.len().min(2000))
            .step_by(13)
            .chain([bytes.len() / 2, bytes.len() - 9])
        {
            for v in [0x00, 0xff, 0x7f] {
                let mut b = bytes.clone();
                b[at] = v;
                let _ = dem::las::parse(&b, f);
            }
        }
    }
}

/// Found by the fuzz target: 1.6 KB LAZ files whose chunk claims layers of
/// gigabytes, which the laz crate would allocate before reading.
#[test]
fn a_layer_size_past_the_end_is_refused_before_allocating() {
    // The second: compressor field changed to point-wise, items still layered;
    // the third: header_size one byte short (the VLRs are read after the header).
    for f in ["huge-layer.laz", "layered-version.laz", "short-header.laz"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/las")
            .join(f);
        let bytes = std::fs::read(&p).unwrap();
        let e = dem::las::parse(&bytes, f).unwrap_err().to_string();
        assert!(e.contains(f) && e.contains("LAZ chunk"), "{e}");
    }
    // The fourth: 64 KB point records, read a few megabytes at a time.
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/las/long-records.laz");
    let e = dem::las::parse(&std::fs::read(p).unwrap(), "long-records.laz").unwrap_err();
    assert!(e.to_string().contains("long-records.laz"), "{e}");
}

fn area_csv(c: &Clouds, dir: &Path) -> PathBuf {
    let (x0, y0) = (c.s("x0"), c.s("y0"));
    let p = dir.join("area.csv");
    let pts = [
        (120.0, 120.0),
        (300.0, 130.0),
        (290.0, 280.0),
        (130.0, 290.0),
    ];
    let text: String = pts
        .iter()
        .map(|(x, y)| format!("{},{}\n", x0 + x, y0 + y))
        .collect();
    std::fs::write(&p, text).unwrap();
    p
}

/// `plan --dem cloud.laz` end to end, and `analyze --plan` reloading the same
/// terrain from it; a bad cloud exits 2 naming the file.
#[test]
fn plan_cli_takes_a_laz_cloud() {
    let Some(c) = clouds() else { return };
    let dir = tempfile::tempdir().unwrap();
    let area = area_csv(&c, dir.path());
    let plan = dir.path().join("plan.json");
    let laz = c.file("dense.laz");
    let (code, out, errs) = peers::run(&[
        "plan",
        "--dem",
        laz.to_str().unwrap(),
        "--area",
        area.to_str().unwrap(),
        "--distance",
        "40",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{errs}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["dem"]["crs"], "EPSG:32611", "{}", json["dem"]);
    let (code, out, errs) = peers::run(&["analyze", "--plan", plan.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}\n{errs}");
    for bad in ["truncated.laz", "noground.las"] {
        let (code, _, errs) = peers::run(&[
            "plan",
            "--dem",
            c.file(bad).to_str().unwrap(),
            "--area",
            area.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{errs}");
        assert!(errs.contains(bad), "{errs}");
    }
}
