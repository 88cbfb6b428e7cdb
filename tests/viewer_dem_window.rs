//! The viewer reads a GeoTIFF only over the window its area's terrain keeps,
//! as `terracover plan` does, and reads another window when the area moves:
//! the terrain and plan on each window are those of the whole file, an area
//! off the DEM keeps the old one with a message, and a window is never
//! reused for another area's ground.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use terracover::app::{state::open_dem, ViewerState};
use terracover::dem;
use terracover::geo::{Polygon, Region};
use terracover::plan::{self, dem_file::DemFile, PlanParams, Terrain};
use terracover::scene::SceneOptions;
use terracover::surface::SurfaceOptions;

/// The bundled DEM's file: 60 × 60 SRTM posts, 30 m apart, in UTM 11N.
fn tif() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bigtujunga_crop.tif")
}

/// A 200 m square whose south-west corner is `(dx, dy)` metres from the
/// grid's south-west node.
fn square(file: &DemFile, dx: f64, dy: f64) -> Region {
    square_at(grid(file).bounds(), dx, dy)
}

fn grid(file: &DemFile) -> &terracover::dem::Grid {
    file.grid.as_ref().expect("a grid")
}

/// A 200 m square `(dx, dy)` metres from the south-west corner of box `b`.
fn square_at(b: [f64; 4], dx: f64, dy: f64) -> Region {
    let (x, y) = (b[0] + dx, b[1] + dy);
    Region::single(
        Polygon::new(vec![
            [x, y],
            [x + 200.0, y],
            [x + 200.0, y + 200.0],
            [x, y + 200.0],
        ])
        .expect("square"),
    )
}

/// The plan `terracover plan` makes of `region` on the whole file.
fn whole_file_plan(region: &Region, params: &PlanParams) -> plan::Plan {
    let whole = dem::load(&tif()).expect("whole read");
    let t = Terrain::build_region(&whole, region.clone(), SurfaceOptions::default())
        .expect("terrain on the whole file");
    plan::run(&t, params).expect("plan")
}

/// The photo positions of a plan, for comparing plans made on different
/// reads of one file (their DEM records differ by the window).
fn photos(p: &plan::Plan) -> Vec<[f64; 3]> {
    p.waypoints.iter().map(|w| w.air).collect()
}

/// The viewer's state on what was read of a file for `region`, as
/// `terracover view` makes it.
fn state_on(dem: dem::Dem, file: Option<Arc<DemFile>>, region: &Region) -> ViewerState {
    ViewerState::new_region(
        dem,
        region.clone(),
        SurfaceOptions::default(),
        PlanParams::default(),
        SceneOptions::default(),
    )
    .expect("state")
    .with_dem_file(file)
}

#[test]
fn each_area_reads_its_own_window_and_plans_as_on_the_whole_file() {
    let file = DemFile::open(&tif())
        .expect("header")
        .expect("a grid read by window");
    let (west, east) = (square(&file, 300.0, 1200.0), square(&file, 1300.0, 250.0));

    let opened = open_dem(&tif(), &west, SurfaceOptions::default()).expect("opened");
    let w = opened.dem.window.expect("only a window is read");
    assert!(opened.dem.cols < grid(&file).cols && opened.dem.rows < grid(&file).rows);
    assert_eq!(w.file_size, [grid(&file).cols, grid(&file).rows]);
    assert_eq!(opened.file.as_deref(), Some(&file));
    assert_eq!(opened.terrain.region, west);

    let params = PlanParams::default();
    let mut s = state_on(opened.dem, opened.file, &west);
    assert_eq!(
        photos(s.plan.as_ref().expect("plan")),
        photos(&whole_file_plan(&west, &params))
    );

    // Another area, at once: its own window, and the whole file's plan.
    let first = s.dem.window.expect("window");
    assert!(s.set_region(east.clone()), "{:?}", s.error);
    let second = s.dem.window.expect("still a window");
    assert_ne!(first.offset, second.offset);
    assert_eq!(
        photos(s.plan.as_ref().expect("plan")),
        photos(&whole_file_plan(&east, &params))
    );

    // Back to the first area, on the loader thread this time.
    s.start_background();
    assert!(s.request_region(west.clone()));
    common::settle(&mut s);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.dem.window.map(|w| w.offset), Some(first.offset));
    assert_eq!(
        photos(s.plan.as_ref().expect("plan")),
        photos(&whole_file_plan(&west, &params))
    );

    // The same area again reads nothing: the window in memory is kept.
    let dem_before = s.dem.clone();
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.request_surface(surf));
    common::settle(&mut s);
    assert!(Arc::ptr_eq(&s.dem, &dem_before));
    assert_eq!(s.terrain.surface.options.degree, [2, 2]);
}

#[test]
fn an_area_off_the_dem_keeps_the_old_window_with_a_message() {
    let file = DemFile::open(&tif()).expect("header").expect("a grid");
    let west = square(&file, 300.0, 1200.0);
    let opened = open_dem(&tif(), &west, SurfaceOptions::default()).expect("opened");
    let mut s = state_on(opened.dem, opened.file, &west);
    let (dem, terrain) = (s.dem.clone(), s.terrain.clone());
    assert!(!s.set_region(square(&file, 1e5, 0.0)));
    let e = s.error.clone().expect("a message");
    assert!(e.starts_with("area:") && e.contains("does not meet"), "{e}");
    assert!(Arc::ptr_eq(&s.dem, &dem) && Arc::ptr_eq(&s.terrain, &terrain));
    assert_eq!(s.region, west);
}

#[test]
fn a_dem_of_another_place_opens_on_the_window_of_its_centre() {
    let file = DemFile::open(&tif()).expect("header").expect("a grid");
    let elsewhere = square(&file, 1e6, 1e6);
    let opened = open_dem(&tif(), &elsewhere, SurfaceOptions::default()).expect("opened");
    assert!(opened.dem.window.is_some(), "read by window");
    let b = grid(&file).bounds();
    let c = opened.terrain.area.centroid();
    assert!((c[0] - 0.5 * (b[0] + b[2])).abs() < 1.0);
    assert!((c[1] - 0.5 * (b[1] + b[3])).abs() < 1.0);
    // Central 40 % of the grid, with its margin: less than the whole file.
    assert!(opened.dem.cols * opened.dem.rows < grid(&file).cols * grid(&file).rows);
}

#[test]
fn a_window_without_its_file_is_not_reused_for_another_area() {
    let file = DemFile::open(&tif()).expect("header").expect("a grid");
    let west = square(&file, 300.0, 1200.0);
    let opened = open_dem(&tif(), &west, SurfaceOptions::default()).expect("opened");
    // The file is not handed over: another area must not be built on it.
    let mut s = state_on(opened.dem, None, &west);
    let east = square(&file, 1300.0, 250.0);
    assert!(!s.set_region(east));
    let e = s.error.clone().expect("a message");
    assert!(e.contains("only a window"), "{e}");
}

#[test]
fn obstacles_from_a_grid_file_are_read_per_window_as_the_whole_dsm_gives_them() {
    use terracover::app::state::ObstacleSource;
    let file = DemFile::open(&tif()).expect("header").expect("a grid");
    let (west, east) = (square(&file, 300.0, 1200.0), square(&file, 1300.0, 250.0));
    let opened = open_dem(&tif(), &west, SurfaceOptions::default()).expect("opened");
    let state = |obstacles_by_file: bool| {
        let mut s = state_on(opened.dem.clone(), opened.file.clone(), &west);
        // The DEM itself serves as the obstacle surface: a DSM of this place.
        let ok = if obstacles_by_file {
            s.load_obstacles(&tif())
        } else {
            s.set_obstacles(Some(dem::load(&tif()).expect("whole DSM")))
        };
        assert!(ok, "{:?}", s.error);
        s
    };
    let (mut by_file, mut whole) = (state(true), state(false));
    assert!(matches!(by_file.obstacles, Some(ObstacleSource::File(_))));
    assert!(matches!(whole.obstacles, Some(ObstacleSource::Dem(_))));
    let dsm = |s: &ViewerState| {
        s.terrain
            .obstacles
            .as_ref()
            .expect("obstacles")
            .grid
            .clone()
    };
    assert_eq!(dsm(&by_file), dsm(&whole));
    // Another area: its own window of the DSM, the same as the whole one's crop.
    assert!(by_file.set_region(east.clone()), "{:?}", by_file.error);
    assert!(whole.set_region(east), "{:?}", whole.error);
    assert_eq!(dsm(&by_file), dsm(&whole));

    // An unreadable DSM: a message naming it, and the old obstacles stay.
    let missing = tif().with_file_name("no-such-dsm.tif");
    assert!(!by_file.load_obstacles(&missing));
    let e = by_file.error.clone().expect("a message");
    assert!(
        e.starts_with("obstacles:") && e.contains("no-such-dsm.tif"),
        "{e}"
    );
    assert!(matches!(by_file.obstacles, Some(ObstacleSource::File(_))));
}

/// An XYZ file of rolling ground on a 4 m lattice over 800 × 800 m in UTM
/// 11N, with its `.prj`.
fn xyz_points(dir: &Path) -> PathBuf {
    use std::fmt::Write as _;
    let p = dir.join("ground.xyz");
    let mut text = String::new();
    for j in 0..=200 {
        for i in 0..=200 {
            let (x, y) = (4.0 * i as f64, 4.0 * j as f64);
            let z = 600.0 + 12.0 * (x / 90.0).sin() * (y / 70.0).cos() + 0.03 * y;
            writeln!(text, "{:.2} {:.2} {z:.3}", 380_000.0 + x, 3_800_000.0 + y).unwrap();
        }
    }
    std::fs::write(&p, text).unwrap();
    let prj = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/dem/bt_aaigrid.prj"
    );
    std::fs::copy(prj, dir.join("ground.prj")).unwrap();
    p
}

#[test]
fn points_are_fitted_near_each_area_as_the_planner_fits_them() {
    let dir = tempfile::tempdir().unwrap();
    let xyz = xyz_points(dir.path());
    let file = DemFile::open(&xyz)
        .expect("crs")
        .expect("points read per area");
    assert!(file.grid.is_none());
    let b = [380_000.0, 3_800_000.0, 380_800.0, 3_800_800.0];
    let (west, east) = (square_at(b, 300.0, 300.0), square_at(b, 320.0, 330.0));
    // What `terracover plan --dem ground.xyz --area …` fits for an area.
    let fit = |r: &Region| {
        dem::xyz::read_window(&xyz, &dem::xyz::FitOptions::default(), r.bbox())
            .expect("read")
            .expect("inside the points")
    };

    let opened = open_dem(&xyz, &west, SurfaceOptions::default()).expect("opened");
    assert_eq!(opened.dem, fit(&west));
    let mut s = state_on(opened.dem, opened.file, &west);
    // Another area is fitted on its own points, not on the first fit.
    assert!(s.set_region(east.clone()), "{:?}", s.error);
    assert_eq!(*s.dem, fit(&east));
    let on_east = Terrain::build_region(&fit(&east), east, SurfaceOptions::default()).unwrap();
    assert_eq!(s.terrain.surface, on_east.surface);
    // A surface change on the same area fits nothing again.
    let before = s.dem.clone();
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.set_surface(surf), "{:?}", s.error);
    assert!(Arc::ptr_eq(&s.dem, &before));
}
