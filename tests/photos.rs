//! `terracover photos`: the rendered photos are the plan's pinhole on the
//! plan's surface (read back through a ground-coordinates colouring), bad
//! input exits 2, and the photos reconstruct with COLMAP (pycolmap peer) into
//! the planned cameras and the terrain.
#![cfg(feature = "gpu")]

mod peers;

use std::path::Path;

use terracover::colmap::{Pinhole, Pose};
use terracover::photos::{self, PhotoRenderer};
use terracover::plan::{self, Plan, PlanParams, Terrain};
use terracover::render::{BackendChoice, TerrainColour, ViewCamera};
use terracover::scene;

/// A small area on the bundled Big Tujunga crop (SRTM 30 m, steep slopes):
/// about 55 × 53 m.
const SMALL_AREA: [[f64; 2]; 4] = [
    [382595.0, 3804270.0],
    [382650.0, 3804267.0],
    [382653.0, 3804320.0],
    [382598.0, 3804323.0],
];
/// d = 15 m (the default GSD's) over it gives 42 photos in 7 lines.
const DISTANCE_M: f64 = 15.0;

fn xdg() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join(format!("tc-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        std::env::set_var("XDG_RUNTIME_DIR", d);
    }
}

fn small_terrain() -> Terrain {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::geo::Polygon::new(SMALL_AREA.to_vec()).unwrap();
    Terrain::build(&dem, area, Default::default()).unwrap()
}

fn write_area_csv(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("area.csv");
    let mut s = "x,y\n".to_string();
    for q in SMALL_AREA {
        s += &format!("{},{}\n", q[0], q[1]);
    }
    std::fs::write(&p, s).unwrap();
    p
}

/// `terracover plan` on the small area; the plan (with its analysis) read back.
fn plan_file(dir: &Path) -> (std::path::PathBuf, Plan) {
    let area = write_area_csv(dir);
    let path = dir.join("plan.json");
    let d = DISTANCE_M.to_string();
    let (code, out, err) = peers::run(&[
        "plan",
        "--area",
        area.to_str().unwrap(),
        "--distance",
        &d,
        "-o",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "plan: {out}\n{err}");
    let plan = Plan::from_json(&std::fs::read_to_string(&path).unwrap(), "plan.json").unwrap();
    (path, plan)
}

/// The nearest value to `expect` whose fractional part is `frac` (the
/// colouring keeps metres modulo 1).
fn unwrap_mod1(frac: f64, expect: f64) -> f64 {
    let k = (expect - frac).round();
    k + frac
}

#[test]
fn rendered_ground_is_the_plans_pinhole_on_its_surface() {
    xdg();
    let terrain = small_terrain();
    let params = PlanParams {
        distance_m: DISTANCE_M,
        ..PlanParams::default()
    };
    let plan = plan::run(&terrain, &params).unwrap();
    let (scene, mesh) = photos::photo_scene(&plan, &terrain);
    assert!(
        mesh.max_error_m <= photos::MESH_TOLERANCE_M,
        "mesh {mesh:?}"
    );
    let pin = Pinhole::for_photo(&plan.params.camera, 320);
    let pr = PhotoRenderer::new(BackendChoice::Gl, &scene, pin, TerrainColour::Coordinates)
        .expect("llvmpipe (apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)");
    let [w, h] = [pin.width, pin.height];
    // The four pixels around the image centre, and pixels towards each corner.
    let pixels: Vec<[u32; 2]> = vec![
        [w / 2 - 1, h / 2 - 1],
        [w / 2, h / 2 - 1],
        [w / 2 - 1, h / 2],
        [w / 2, h / 2],
        [w / 8, h / 8],
        [7 * w / 8, h / 8],
        [w / 8, 7 * h / 8],
        [7 * w / 8, 7 * h / 8],
    ];
    let mut worst: f64 = 0.0;
    let step = (plan.waypoints.len() / 6).max(1);
    for wp in plan.waypoints.iter().step_by(step) {
        let pose = Pose::of(wp);
        // The plan's own ray through the image centre meets the surface at the footprint centre.
        let axis = pose.to_world_dir(pin.ray([pin.cx, pin.cy]));
        let axis = (axis / axis.length()).to_array();
        let hit = scene::ray_hit(&terrain.surface, wp.air, axis, 4.0 * DISTANCE_M).unwrap();
        let d = dist(hit, wp.footprint);
        assert!(
            d < 0.01,
            "photo {}: centre ray meets {hit:?}, footprint {:?}",
            wp.index,
            wp.footprint
        );
        let cam = ViewCamera::through_photo(&scene, wp, &plan.params.camera);
        let rgba = pr.render(&cam).unwrap();
        let mut centre = [0.0; 3];
        for (k, px) in pixels.iter().enumerate() {
            let ray = pose.to_world_dir(pin.ray([px[0] as f64 + 0.5, px[1] as f64 + 0.5]));
            let ray = (ray / ray.length()).to_array();
            let want = scene::ray_hit(&terrain.surface, wp.air, ray, 4.0 * DISTANCE_M)
                .expect("every pixel's ray meets the surface");
            let i = ((px[1] * w + px[0]) * 4) as usize;
            let local = scene.to_local(want);
            let got_local: [f64; 3] =
                [0, 1, 2].map(|c| unwrap_mod1(rgba[i + c] as f64 / 255.0, local[c] as f64));
            let got = scene.to_world([
                got_local[0] as f32,
                got_local[1] as f32,
                got_local[2] as f32,
            ]);
            let e = dist(got, want);
            worst = worst.max(e);
            // 8-bit colour keeps 3.9 mm; the mesh is within 5 mm of the surface.
            assert!(
                e < 0.012,
                "photo {} pixel {px:?}: drawn ground {got:?}, the ray meets {want:?} ({e:.4} m)",
                wp.index
            );
            if k < 4 {
                for c in 0..3 {
                    centre[c] += 0.25 * got[c];
                }
            }
        }
        // The footprint centre lands at the image centre of the drawn ground,
        // within half a pixel's ground sample and the colour's step.
        let gsd = DISTANCE_M / pin.fx;
        let e = dist(centre, wp.footprint);
        assert!(
            e < 0.75 * gsd + 0.008,
            "photo {}: image centre shows {centre:?}, footprint {:?} ({e:.4} m, GSD {gsd:.4})",
            wp.index,
            wp.footprint
        );
    }
    eprintln!(
        "worst drawn-ground error {:.1} mm over {} photos",
        worst * 1e3,
        plan.waypoints.len().div_ceil(step)
    );
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn bad_input_exits_2_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("photos");
    let o = out.to_str().unwrap();
    let (code, _, err) = peers::run(&["photos", "--plan", "/nonexistent/plan.json", "-o", o]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/nonexistent/plan.json") && err.contains("no such file"),
        "{err}"
    );
    let (plan, _) = plan_file(dir.path());
    let p = plan.to_str().unwrap();
    for width in ["8", "100000"] {
        let (code, _, err) = peers::run(&["photos", "--plan", p, "-o", o, "--width", width]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("--width"), "{err}");
    }
    let (code, _, err) = peers::run(&["photos", "--plan", p, "--out", "/nonexistent/dir/photos"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not exist"), "{err}");
    // A folder of someone else's files is not replaced.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let (code, _, err) = peers::run(&["photos", "--plan", p, "-o", o]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).unwrap(),
        "mine"
    );
    // Nothing half-written is left beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp-")), "{names:?}");
}

/// Cells of `cell` metres over `poly` (centres inside): (cells, cells holding a point).
fn cell_share(poly: &terracover::geo::Polygon, pts: &[[f64; 3]], cell: f64) -> (usize, usize) {
    let b = poly.bbox();
    let (nx, ny) = (
        ((b[2] - b[0]) / cell).ceil() as usize,
        ((b[3] - b[1]) / cell).ceil() as usize,
    );
    let mut hit = vec![false; nx * ny];
    for p in pts {
        let (i, j) = (
            ((p[0] - b[0]) / cell).floor(),
            ((p[1] - b[1]) / cell).floor(),
        );
        if i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny {
            hit[j as usize * nx + i as usize] = true;
        }
    }
    let (mut inside, mut held) = (0, 0);
    for j in 0..ny {
        for i in 0..nx {
            let c = [
                b[0] + (i as f64 + 0.5) * cell,
                b[1] + (j as f64 + 0.5) * cell,
            ];
            if poly.contains(c) {
                inside += 1;
                held += hit[j * nx + i] as usize;
            }
        }
    }
    (inside, held)
}

/// The issue-12 check: 42 photos of the small plan at 640 px, SIFT, matching
/// the pairs whose footprints overlap, incremental mapping with the planned
/// intrinsics fixed (the poses are not given to COLMAP).
#[test]
fn photos_reconstruct_into_the_planned_cameras_and_terrain() {
    xdg();
    let Some(py) = peers::python() else { return };
    let t0 = std::time::Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let (plan_path, plan) = plan_file(dir.path());
    let photos_dir = dir.path().join("photos");
    let (code, out, err) = peers::run(&[
        "photos",
        "--plan",
        plan_path.to_str().unwrap(),
        "-o",
        photos_dir.to_str().unwrap(),
        "--width",
        "640",
        "--backend",
        "gl",
    ]);
    assert_eq!(code, 0, "photos: {out}\n{err}");
    let t_photos = t0.elapsed().as_secs_f64();
    let n = plan.waypoints.len();
    assert!((25..=50).contains(&n), "{n} photos");
    for wp in &plan.waypoints {
        assert!(photos_dir
            .join(terracover::colmap::image_name(wp.index))
            .is_file());
    }

    let terrain = small_terrain();
    let [tx, ty] = plan.params.camera.half_fov_tan();
    let mut fp = serde_json::Map::new();
    for wp in &plan.waypoints {
        let c = scene::ground_corners(&terrain.surface, wp, tx, ty, plan.params.distance_m);
        fp.insert(
            terracover::colmap::image_name(wp.index),
            serde_json::json!(c.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>()),
        );
    }
    let fp_path = dir.path().join("footprints.json");
    std::fs::write(&fp_path, serde_json::Value::Object(fp).to_string()).unwrap();

    let work = dir.path().join("colmap");
    let r = peers::run_json(
        &py,
        &peers::script("reconstruct_photos.py"),
        &[
            photos_dir.to_str().unwrap(),
            fp_path.to_str().unwrap(),
            work.to_str().unwrap(),
            "4096",
        ],
    );
    let registered = r["registered"].as_u64().unwrap() as usize;
    let models = r["models"].as_u64().unwrap();
    let rms = r["centre_rms_m"].as_f64().unwrap_or(f64::NAN);
    let pts: Vec<[f64; 3]> = r["points"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|p| [0, 1, 2].map(|k| p[k].as_f64().unwrap()))
                .collect()
        })
        .unwrap_or_default();
    // Height of each point above the surface the plan aimed at, and above the DEM.
    let mut dz_surface: Vec<f64> = pts
        .iter()
        .filter_map(|p| {
            terrain
                .surface
                .height_at(p[0], p[1])
                .map(|z| (p[2] - z).abs())
        })
        .collect();
    let mut dz_dem: Vec<f64> = pts
        .iter()
        .filter_map(|p| terrain.dem_height_at(p[0], p[1]).map(|z| (p[2] - z).abs()))
        .collect();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let med_surface = median(&mut dz_surface);
    let med_dem = median(&mut dz_dem);
    let (cells, held) = cell_share(&terrain.area, &pts, 0.75);
    let share = held as f64 / cells as f64;
    let text = std::fs::read_to_string(&plan_path).unwrap();
    let file = terracover::analysis::PlanFile::from_json(&text, "plan.json").unwrap();
    let seen3 = file
        .coverage
        .as_ref()
        .and_then(|c| c.seen_by_at_least.get("3").copied())
        .expect("the plan file carries its analysis");
    eprintln!(
        "reconstruction: {registered}/{n} registered in {models} model(s), centres RMS {:.1} mm (max {:.1} mm), \
         reprojection {:.3} px, {} points, |dz| median {:.1} mm to the surface ({:.1} mm to the DEM), \
         0.75 m cells holding a point {:.1} % vs seen by ≥ 3 {:.1} %; timing {}; photos {t_photos:.1} s, total {:.1} s",
        rms * 1e3,
        r["centre_max_m"].as_f64().unwrap_or(f64::NAN) * 1e3,
        r["mean_reprojection_px"].as_f64().unwrap_or(f64::NAN),
        pts.len(),
        med_surface * 1e3,
        med_dem * 1e3,
        share * 100.0,
        seen3 * 100.0,
        r["timing"],
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(models, 1, "{r}");
    assert_eq!(registered, n, "every photo registered");
    assert!(
        rms < 0.05,
        "camera centres {rms} m RMS from the plan after a similarity alignment"
    );
    assert!(pts.len() > 1000, "{} points", pts.len());
    assert!(
        med_surface < 0.10,
        "points {med_surface} m median from the surface"
    );
    assert!(
        (share - seen3).abs() <= 0.10,
        "reconstructed share {share:.3} of 0.75 m cells vs the planner's seen-by-≥3 share {seen3:.3}"
    );
}

/// The colour make_ortho.py paints at UTM (x, y).
fn ortho_colour(x: f64, y: f64) -> [f64; 3] {
    let s = |v: f64, p: f64| 128.0 + 100.0 * (2.0 * std::f64::consts::PI * v / p).sin();
    [s(x, 20.0), s(y, 20.0), s(x + y, 50.0)]
}

/// `--texture`: an orthophoto in EPSG:4326 (written by rasterio, colours a
/// function of UTM x, y) is reprojected into the plan's UTM zone and draped:
/// each photo's centre shows the orthophoto's colour at its footprint centre.
#[test]
fn draped_orthophoto_lands_where_its_crs_says() {
    xdg();
    let Some(py) = peers::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (plan_path, plan) = plan_file(dir.path());
    let ortho = dir.path().join("ortho.tif");
    let b = terracover::geo::Polygon::new(SMALL_AREA.to_vec())
        .unwrap()
        .bbox();
    let m = 40.0;
    let (xmin, ymin, xmax, ymax) = (
        (b[0] - m).to_string(),
        (b[1] - m).to_string(),
        (b[2] + m).to_string(),
        (b[3] + m).to_string(),
    );
    peers::run_json(
        &py,
        &peers::script("make_ortho.py"),
        &[
            ortho.to_str().unwrap(),
            "32611",
            &xmin,
            &ymin,
            &xmax,
            &ymax,
            "1e-6",
        ],
    );
    let out = dir.path().join("photos");
    let (code, stdout, err) = peers::run(&[
        "photos",
        "--plan",
        plan_path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "320",
        "--backend",
        "gl",
        "--texture",
        ortho.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "photos --texture: {stdout}\n{err}");
    assert!(stdout.contains("orthophoto"), "{stdout}");
    let mut worst: f64 = 0.0;
    for wp in plan.waypoints.iter().step_by(5) {
        let png = std::fs::read(out.join(terracover::colmap::image_name(wp.index))).unwrap();
        let img = terracover::headless::decode_png(&png).unwrap();
        let (cx, cy) = (img.width / 2, img.height / 2);
        let mut got = [0.0; 3];
        for (x, y) in [(cx - 1, cy - 1), (cx, cy - 1), (cx - 1, cy), (cx, cy)] {
            let p = img.pixel(x, y);
            for k in 0..3 {
                got[k] += 0.25 * p[k] as f64;
            }
        }
        let want = ortho_colour(wp.footprint[0], wp.footprint[1]);
        for k in 0..3 {
            let e = (got[k] - want[k]).abs();
            worst = worst.max(e);
            // 31 colour steps a metre at most: 10 steps is about 0.3 m.
            assert!(e < 10.0, "photo {} channel {k}: {got:?}, the orthophoto has {want:?} at the footprint centre", wp.index);
        }
    }
    eprintln!("orthophoto: worst centre colour error {worst:.1} of 255");
    // A file that is no orthophoto is bad input.
    let (code, _, err) = peers::run(&[
        "photos",
        "--plan",
        plan_path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--texture",
        plan_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--texture"), "{err}");
}
