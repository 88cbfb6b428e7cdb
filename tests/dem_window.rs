//! The windowed GeoTIFF reader against rasterio's `read(window=...)`: tiled,
//! striped, a Cloud-Optimised GeoTIFF with overviews, nodata at the window's
//! edge, windows on the raster's border and partly outside it. The rasters are
//! written here by rasterio (GDAL), an independent writer; every sample read
//! over the window must equal rasterio's exactly.

mod peers;
use std::path::Path;

use serde_json::Value;
use terracover::analysis::clearance;
use terracover::dem::{self, geotiff, NodeRange};
use terracover::geo::Polygon;
use terracover::plan::terrain::{self, Terrain};

/// Writes the rasters into `dir` and returns, per file, rasterio's windows:
/// `{file: [{"win": [c0, r0, c1, r1], "x0", "y0", "z": [[v|null]]}]}`
/// (null: nodata), windows already clamped to the raster as ours are.
const SCRIPT: &str = r#"
import sys, json, numpy as np, rasterio
from rasterio.transform import from_origin
from rasterio.windows import Window
d = sys.argv[1]
W, H = 300, 230
yy, xx = np.mgrid[0:H, 0:W]
f = (500 + 40*np.sin(xx/17.0) * np.cos(yy/23.0) + 0.001*xx*yy).astype('float64')
def prof(dtype, nodata, **kw):
    p = dict(driver='GTiff', width=W, height=H, count=1, dtype=dtype, crs='EPSG:32611',
             transform=from_origin(380000.0, 3800000.0, 2.0, 2.0), nodata=nodata)
    p.update(kw); return p
files = {}
# Tiled Float32, DEFLATE with the floating-point predictor; a nodata block
# straddles the edge of the first window.
z = f.astype('float32'); z[40:60, 95:130] = -9999
with rasterio.open(f'{d}/tiled.tif', 'w', **prof('float32', -9999, tiled=True, blockxsize=64, blockysize=64, compress='deflate', predictor=3)) as o: o.write(z, 1)
files['tiled.tif'] = [(100, 30, 181, 97), (0, 0, 70, 65), (250, 180, 400, 300), (236, 0, 300, 230), (64, 64, 128, 128)]
# Striped Int16, LZW with the horizontal predictor, 7 rows a strip.
z = np.round(f).astype('int16'); z[100:103, :] = -32768
with rasterio.open(f'{d}/striped.tif', 'w', **prof('int16', -32768, tiled=False, blockysize=7, compress='lzw', predictor=2)) as o: o.write(z, 1)
files['striped.tif'] = [(10, 95, 120, 101), (0, 220, 300, 230), (290, 0, 300, 14), (5, 3, 7, 5)]
# Striped Float64, uncompressed.
with rasterio.open(f'{d}/plain64.tif', 'w', **prof('float64', None, tiled=False, blockysize=16)) as o: o.write(f, 1)
files['plain64.tif'] = [(1, 1, 299, 229), (150, 200, 310, 240)]
# An obstacle surface over plain64.tif: the ground plus a 15 m block.
z = f.copy(); z[100:130, 120:160] += 15.0
with rasterio.open(f'{d}/dsm.tif', 'w', **prof('float64', None, tiled=True, blockxsize=32, blockysize=32, compress='deflate')) as o: o.write(z, 1)
# A Cloud-Optimised GeoTIFF with overviews: its first image is full resolution.
z = f.astype('float32'); z[0:5, 0:5] = -9999
with rasterio.open(f'{d}/src.tif', 'w', **prof('float32', -9999)) as o: o.write(z, 1)
from rasterio.shutil import copy
copy(f'{d}/src.tif', f'{d}/cog.tif', driver='COG', blocksize=64, overview_resampling='average', compress='deflate', predictor=3, overviews='AUTO')
with rasterio.open(f'{d}/cog.tif') as o: assert o.overviews(1), 'no overviews written'
files['cog.tif'] = [(0, 0, 80, 80), (120, 70, 300, 230)]
out = {}
for name, wins in files.items():
    with rasterio.open(f'{d}/{name}') as o:
        rs = []
        for c0, r0, c1, r1 in wins:
            c1, r1 = min(c1, o.width), min(r1, o.height)
            a = o.read(1, window=Window(c0, r0, c1 - c0, r1 - r0))
            x, y = o.transform * (c0 + 0.5, r0 + 0.5)
            nd = o.nodata
            rows = [[None if (nd is not None and v == nd) else float(v) for v in row] for row in a]
            rs.append(dict(win=[c0, r0, c1, r1], x0=x, y0=y, z=rows))
        out[name] = rs
print(json.dumps(out))
"#;

fn rasterio_windows(py: &Path, dir: &Path) -> Value {
    let out = std::process::Command::new(py)
        .arg("-c")
        .arg(SCRIPT)
        .arg(dir)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "rasterio script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("rasterio's JSON")
}

#[test]
fn windows_equal_rasterio_reads() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let all = rasterio_windows(&py, dir.path());
    let mut checked = 0;
    let mut nodata_seen = 0;
    for (name, wins) in all.as_object().unwrap() {
        let path = dir.path().join(name);
        for w in wins.as_array().unwrap() {
            let b: Vec<usize> = w["win"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as usize)
                .collect();
            // Ask for the unclamped request where the script clamped, as the
            // planner may: the reader clamps to the raster itself.
            let range = NodeRange {
                c0: b[0],
                r0: b[1],
                c1: if b[2] == 300 { 10_000 } else { b[2] },
                r1: if b[3] == 230 { 10_000 } else { b[3] },
            };
            let d =
                geotiff::read_window(&path, range).unwrap_or_else(|e| panic!("{name} {b:?}: {e}"));
            let rows = w["z"].as_array().unwrap();
            assert_eq!((d.cols, d.rows), (b[2] - b[0], b[3] - b[1]), "{name} {b:?}");
            assert_eq!(rows.len(), d.rows);
            assert!(
                (d.x0 - w["x0"].as_f64().unwrap()).abs() < 1e-6,
                "{name} {b:?} x0"
            );
            assert!(
                (d.y0 - w["y0"].as_f64().unwrap()).abs() < 1e-6,
                "{name} {b:?} y0"
            );
            let win = d.window.expect("a windowed read says so");
            assert_eq!(win.offset, [b[0], b[1]]);
            assert_eq!(win.file_size, [300, 230]);
            for (r, row) in rows.iter().enumerate() {
                for (c, v) in row.as_array().unwrap().iter().enumerate() {
                    let ours = d.at(c, r);
                    match v.as_f64() {
                        None => {
                            nodata_seen += 1;
                            assert!(
                                ours.is_nan(),
                                "{name} {b:?} ({c},{r}): {ours}, rasterio nodata"
                            )
                        }
                        Some(v) => assert!(
                            ours.to_bits() == v.to_bits(),
                            "{name} {b:?} ({c},{r}): {ours} vs rasterio {v}"
                        ),
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 50_000, "only {checked} samples compared");
    assert!(
        nodata_seen > 100,
        "the nodata at window edges was not exercised"
    );

    // The window equals the whole read cropped (what the planner did before).
    for name in ["tiled.tif", "striped.tif", "cog.tif"] {
        let path = dir.path().join(name);
        let full = dem::load(&path).unwrap();
        let range = NodeRange {
            c0: 33,
            r0: 61,
            c1: 250,
            r1: 229,
        };
        let w = geotiff::read_window(&path, range).unwrap();
        let c = full.crop(33, 61, 250, 229).unwrap();
        assert_eq!(
            (w.x0, w.y0, w.cols, w.rows),
            (c.x0, c.y0, c.cols, c.rows),
            "{name}"
        );
        assert!(
            w.z.iter()
                .zip(&c.z)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{name}"
        );
    }

    // A window of fewer than 2×2 nodes inside the raster is refused clearly.
    let e = geotiff::read_window(
        &dir.path().join("tiled.tif"),
        NodeRange {
            c0: 299,
            r0: 0,
            c1: 400,
            r1: 10,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("fewer than 2×2"), "{e}");
}

/// The terrain built from the window is the one built from the whole file,
/// and an area leaving the DEM is read whole, so its error is today's.
#[test]
fn terrain_from_window_equals_whole_read() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    rasterio_windows(&py, dir.path());
    let path = dir.path().join("plain64.tif");
    let grid = dem::read_grid(&path)
        .unwrap()
        .expect("a GeoTIFF has a header grid");
    let square = |x0: f64, y0: f64, s: f64| {
        Polygon::new(vec![[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]]).unwrap()
    };
    // 2 m cells, 600 × 460 m: a 100 m area whose 150 m margin is clamped at
    // the raster's west border only.
    let area = square(380_020.0, 3_799_719.0, 100.0);
    let range = terrain::read_window_for(&grid, area.bbox()).expect("inside the DEM");
    assert_eq!(range.c0, 0, "the margin is clamped at the west border");
    assert!(
        range.c1 < 300 && range.r0 > 0 && range.r1 < 230,
        "{range:?}"
    );
    let windowed = dem::load_window(&path, range).unwrap();
    assert!(windowed.cols * windowed.rows < 300 * 230);
    let whole = dem::load(&path).unwrap();
    let tw = Terrain::build(&windowed, area.clone(), Default::default()).unwrap();
    let tf = Terrain::build(&whole, area, Default::default()).unwrap();
    assert_eq!(tw.dem.z, tf.dem.z);
    assert_eq!((tw.dem.x0, tw.dem.y0), (tf.dem.x0, tf.dem.y0));
    assert_eq!(tw.dem_info.size, tf.dem_info.size);
    assert_eq!(
        tw.dem_info.window,
        Some([0, range.r0, windowed.cols, windowed.rows])
    );
    assert_eq!(tf.dem_info.window, None);
    for (x, y) in [(380_030.0, 3_799_710.0), (380_111.0, 3_799_777.0)] {
        assert_eq!(tw.surface.height_at(x, y), tf.surface.height_at(x, y));
    }

    // Partly outside: no window, so the whole read reports the DEM's extent.
    let out = square(380_550.0, 3_799_700.0, 100.0);
    assert_eq!(terrain::read_window_for(&grid, out.bbox()), None);
    let e = Terrain::build(&whole, out, Default::default()).unwrap_err();
    assert!(e.to_string().contains("outside the DEM"), "{e}");
}

/// `terracover plan` over a windowed GeoTIFF and an ASC grid: the JSON's dem
/// section names the window; `--dem-resolution` fits the surface on a coarser
/// grid while the ground for clearance stays the full DEM; bad values are
/// refused with exit code 2.
#[test]
fn plan_cli_reports_the_window_and_the_surface_cell() {
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    rasterio_windows(&py, dir.path());
    let tif = dir.path().join("plain64.tif");
    let area = dir.path().join("area.csv");
    std::fs::write(
        &area,
        "x,y\n380200,3799720\n380400,3799720\n380400,3799820\n380200,3799820\n",
    )
    .unwrap();
    let plan_at = |distance: &str, extra: &[&str]| {
        let out_json = dir.path().join("plan.json");
        let _ = std::fs::remove_file(&out_json);
        let mut args = vec![
            "plan",
            "--dem",
            tif.to_str().unwrap(),
            "--area",
            area.to_str().unwrap(),
        ];
        args.extend_from_slice(&["--distance", distance, "-o", out_json.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_terracover"))
            .args(&args)
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let json: Option<Value> = std::fs::read(&out_json)
            .ok()
            .map(|b| serde_json::from_slice(&b).unwrap());
        (out.status.code(), text, json)
    };
    let plan = |extra: &[&str]| plan_at("30", extra);
    // d = 30: a tenth of the footprint is 3 m, under two 2 m cells, so the
    // default (auto) keeps the DEM as it is.
    let (code, text, json) = plan(&[]);
    assert_eq!(code, Some(0), "{text}");
    let j = json.unwrap();
    assert_eq!(j["dem"]["size"], serde_json::json!([300, 230]));
    let w = j["dem"]["window"].as_array().expect("a window was read");
    assert!(w[2].as_u64().unwrap() < 300, "{w:?}");
    assert!(j["dem"].get("surface_cell_m").is_none());
    assert!(text.contains("DEM read  window of"), "{text}");

    let (code, text, json) = plan(&["--dem-resolution", "8"]);
    assert_eq!(code, Some(0), "{text}");
    let j = json.unwrap();
    assert_eq!(j["dem"]["surface_cell_m"], serde_json::json!([8.0, 8.0]));
    assert_eq!(j["dem"]["cell_m"], serde_json::json!([2.0, 2.0]));
    assert!(text.contains("fitted on a 8.00×8.00 m grid"), "{text}");
    // Re-analysing the plan reloads the same window and the same surface grid:
    // the clearance it measures is the plan's.
    let line = |t: &str| {
        t.lines()
            .find(|l| l.starts_with("clearance"))
            .map(str::to_string)
            .unwrap_or_else(|| panic!("no clearance line in {t}"))
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "analyze",
            "--plan",
            dir.path().join("plan.json").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let again = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{again}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(line(&again), line(&text));

    // An obstacle surface in the planning CRS is read over the window too,
    // and its block is seen whole.
    let dsm = dir.path().join("dsm.tif");
    let (code, text, json) = plan(&["--obstacles", dsm.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{text}");
    let o = &json.unwrap()["coverage"]["clearance"]["obstacles"];
    let top = o["max_above_terrain_m"].as_f64().unwrap();
    // The highest of four posts over a sloping ground (≈ 2 m a post here)
    // reads a little above the block's 15 m, never below it.
    assert!((14.9..18.5).contains(&top), "the 15 m block: {top} ({o})");
    assert_eq!(o["dsm"]["resampled"], false, "{o}");

    // auto: a tenth of the footprint's smaller side (Phantom 4 Pro: d · 8.8 /
    // 8.8 along track): at d = 50, 5 m, so blocks of 2 cells (4 m, not
    // coarser than asked); at d = 30, 3 m, under 2 cells: the DEM as it is.
    let (code, text, json) = plan_at("50", &["--dem-resolution", "auto"]);
    assert_eq!(code, Some(0), "{text}");
    assert_eq!(
        json.unwrap()["dem"]["surface_cell_m"],
        serde_json::json!([4.0, 4.0])
    );
    let (code, text, json) = plan(&["--dem-resolution", "auto"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(json.unwrap()["dem"].get("surface_cell_m").is_none());
    // auto is the default; `native` keeps the DEM's own cell.
    let (code, text, json) = plan_at("50", &[]);
    assert_eq!(code, Some(0), "{text}");
    assert_eq!(
        json.unwrap()["dem"]["surface_cell_m"],
        serde_json::json!([4.0, 4.0])
    );
    assert!(
        text.contains("fitted on a 4.00×4.00 m grid: the 2.00 m DEM block-averaged"),
        "{text}"
    );
    let (code, text, json) = plan_at("50", &["--dem-resolution", "native"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(json.unwrap()["dem"].get("surface_cell_m").is_none());

    for bad in ["0", "-2", "nan", "inf", "1000", "fine"] {
        let (code, text, _) = plan(&["--dem-resolution", bad]);
        assert_eq!(code, Some(2), "{bad}: {text}");
        assert!(text.contains("--dem-resolution"), "{bad}: {text}");
    }
}

/// With a coarser surface, the clearance ground is never below the full DEM.
#[test]
fn coarse_surface_keeps_the_fine_ground_for_clearance() {
    let dem = dem::Dem::from_fn(200, 200, 1.0, |x, y| {
        100.0 + 5.0 * (x / 3.0).sin() * (y / 4.0).cos()
    })
    .unwrap();
    let area = Polygon::new(vec![
        [60.0, 60.0],
        [140.0, 60.0],
        [140.0, 140.0],
        [60.0, 140.0],
    ])
    .unwrap();
    let coarse =
        Terrain::build_with_cell(&dem, area.clone(), Default::default(), Some(6.0)).unwrap();
    let fine = Terrain::build(&dem, area, Default::default()).unwrap();
    assert_eq!(coarse.dem_info.surface_cell_m, Some([6.0, 6.0]));
    assert_eq!(coarse.dem.z, fine.dem.z, "the kept DEM is the full one");
    let mut differs = 0;
    for i in 0..400 {
        let (x, y) = (60.0 + (i % 20) as f64 * 4.1, 60.0 + (i / 20) as f64 * 4.1);
        let g = coarse.ground_at(x, y).unwrap();
        let d = coarse.dem_height_at(x, y).unwrap();
        assert!(
            g >= d,
            "clearance ground {g} below the DEM {d} at ({x}, {y})"
        );
        if (coarse.surface.height_at(x, y).unwrap() - fine.surface.height_at(x, y).unwrap()).abs()
            > 0.1
        {
            differs += 1;
        }
    }
    assert!(differs > 50, "the surface was not coarsened ({differs})");
}

/// XYZ points are streamed and only those near the area are fitted: the fit's
/// grid covers the area's box plus the margin, not the file, and its heights
/// over the area match the whole fit's; an area leaving the points is None
/// (read whole, as before).
#[test]
fn xyz_window_fits_only_the_points_near_the_area() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pts.xyz");
    let h = |x: f64, y: f64| 300.0 + 20.0 * (x / 90.0).sin() * (y / 120.0).cos();
    let mut text = String::from("x y z\n");
    for i in 0..300 {
        for j in 0..300 {
            let (x, y) = (
                1000.0 + i as f64 * 5.0 + (j % 3) as f64,
                5000.0 + j as f64 * 5.0,
            );
            text.push_str(&format!("{x} {y} {}\r\n", h(x, y)));
        }
    }
    std::fs::write(&path, text).unwrap();
    let opts = dem::xyz::FitOptions::default();
    let b = [1700.0, 5700.0, 1800.0, 5800.0];
    let w = dem::xyz::read_window(&path, &opts, b)
        .unwrap()
        .expect("inside the points");
    let whole = dem::xyz::read(&path, &opts).unwrap();
    let (wb, fb) = (w.bounds(), whole.bounds());
    let m = dem::xyz::WINDOW_MARGIN_M;
    assert!(
        wb[0] >= b[0] - m - 10.0 && wb[2] <= b[2] + m + 10.0,
        "{wb:?}"
    );
    assert!(
        wb[1] >= b[1] - m - 10.0 && wb[3] <= b[3] + m + 10.0,
        "{wb:?}"
    );
    assert!(
        wb[0] > fb[0] + 100.0 && wb[2] < fb[2] - 100.0,
        "{wb:?} vs {fb:?}"
    );
    let area = Polygon::new(vec![[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]]).unwrap();
    let tw = Terrain::build(&w, area.clone(), Default::default()).unwrap();
    let tf = Terrain::build(&whole, area, Default::default()).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..100 {
        let (x, y) = (b[0] + (i % 10) as f64 * 11.0, b[1] + (i / 10) as f64 * 11.0);
        worst = worst.max((tw.ground_at(x, y).unwrap() - tf.ground_at(x, y).unwrap()).abs());
    }
    assert!(
        worst < 0.01,
        "window fit differs from the whole fit by {worst} m over the area"
    );
    // Partly outside the points: None.
    assert!(
        dem::xyz::read_window(&path, &opts, [2400.0, 5700.0, 2600.0, 5800.0])
            .unwrap()
            .is_none()
    );
}

/// Under a block-averaged surface the clearance is sampled at the kept DEM's
/// half cell, not the surface's: a one-node spike (a mast in the DEM) between
/// two samples a surface-cell step apart is still found.
#[test]
fn coarse_surface_samples_clearance_at_the_dem_cell() {
    let dem = dem::Dem::from_fn(200, 200, 1.0, |x, y| {
        if (x - 100.0).abs() < 0.25 && (y - 100.0).abs() < 0.25 {
            140.0
        } else {
            100.0
        }
    })
    .unwrap();
    let area = Polygon::new(vec![
        [60.0, 60.0],
        [140.0, 60.0],
        [140.0, 140.0],
        [60.0, 140.0],
    ])
    .unwrap();
    let coarse = Terrain::build_with_cell(&dem, area, Default::default(), Some(6.0)).unwrap();
    assert_eq!(coarse.dem_info.surface_cell_m, Some([6.0, 6.0]));
    let step = coarse.clearance_step();
    assert!(
        step <= 0.5 * coarse.dem.dx,
        "clearance step {step} m on a {} m DEM",
        coarse.dem.dx
    );
    // The node nearest (100, 100), wherever the kept grid's nodes fall.
    let (c, r) = (
        ((100.0 - coarse.dem.x0) / coarse.dem.dx).round(),
        ((coarse.dem.y0 - 100.0) / coarse.dem.dy).round(),
    );
    let (xs, ys) = (
        coarse.dem.x0 + c * coarse.dem.dx,
        coarse.dem.y0 - r * coarse.dem.dy,
    );
    assert_eq!(coarse.dem_height_at(xs, ys), Some(140.0), "the spike node");
    let ground = |x: f64, y: f64| coarse.ground_range(x, y);
    let (a, b) = ([xs - 37.0, ys, 130.0], [xs + 41.0, ys, 130.0]);
    let fine = clearance::sample(&ground, a, b, step);
    assert!(
        fine.min < -5.0,
        "the path at 130 m through a 140 m spike: clearance {}",
        fine.min
    );
    // The surface's own half cell (3 m) steps over the spike on this segment:
    // what the step was before.
    let coarse_step = clearance::sample(&ground, a, b, terrain::march_step(&coarse));
    assert!(coarse_step.min > 20.0, "{}", coarse_step.min);
}
