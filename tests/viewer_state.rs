//! The viewer's logic without a window: parameter changes re-plan, bad files
//! leave the old DEM in place with a message, and clicks draw the area.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use std::sync::Arc;

use terracover::app::{ViewerError, ViewerState};
use terracover::scene::LayerId;

fn fixture(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(p)
}

#[test]
fn slider_change_changes_the_plan() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let before = s.plan.clone().expect("a plan");
    let terrain = s.terrain.clone();
    let mut p = s.params.clone();
    p.overlap.side = 0.8;
    s.set_params(p);
    assert!(s.replan());
    let after = s.plan.clone().expect("a plan");
    assert!(
        after.stats.lines > before.stats.lines,
        "{} → {}",
        before.stats.lines,
        after.stats.lines
    );
    assert!(
        std::sync::Arc::ptr_eq(&terrain, &s.terrain),
        "the surface is not rebuilt for a parameter change"
    );
    assert!(s
        .stats_text()
        .contains(&format!("lines {}", after.stats.lines)));

    // Flight parameters change the time only.
    let mut p = s.params.clone();
    p.flight.hover_s = 5.0;
    s.set_params(p);
    assert!(s.replan());
    let later = s.plan.clone().expect("a plan");
    assert_eq!(later.stats.waypoints, after.stats.waypoints);
    assert!(later.stats.flight_time_s > after.stats.flight_time_s);
}

#[test]
fn background_planning_newest_request_wins() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    let v0 = s.scene_version;
    for d in [10.0, 12.0, 14.0, 16.0, 30.0] {
        let mut p = s.params.clone();
        p.distance_m = d;
        s.set_params(p);
        s.request_replan();
    }
    let t0 = Instant::now();
    while s.busy() {
        s.poll();
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "planner never answered"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(s.scene_version > v0);
    let plan = s.plan.as_ref().expect("a plan");
    assert!((plan.params.distance_m - 30.0).abs() < 1e-9);
}

#[test]
fn bad_parameters_show_an_error_and_keep_the_plan() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let before = s.plan.clone();
    let mut p = s.params.clone();
    p.overlap.front = 1.5;
    s.set_params(p);
    assert!(!s.replan());
    assert!(s.plan_error.as_deref().unwrap_or("").contains("overlap"));
    assert_eq!(s.plan, before);
}

#[test]
fn bad_dem_shows_an_error_and_keeps_the_old_dem() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let old = s.dem.source.clone();
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("garbage.tif");
    std::fs::write(&bad, b"this is not a tiff").unwrap();
    assert!(!s.load_dem(&bad));
    assert!(s.error.is_some(), "an error is shown");
    assert_eq!(s.dem.source, old);
    assert!(s.plan.is_some());

    assert!(!s.load_dem(&dir.path().join("missing.tif")));
    assert!(s.error.is_some());
    assert_eq!(s.dem.source, old);

    // A good DEM replaces it and clears the message.
    let bundled_range = s.elevation_range();
    assert_eq!(bundled_range, s.dem.elevation_range());
    let bundled_ground = s.ground_heights();
    assert_eq!(
        bundled_ground,
        terracover::scene::height_bounds(&s.terrain.surface)
    );
    assert!(s.load_dem(&fixture("dem/bt_f64.tif")), "{:?}", s.error);
    assert!(s.error.is_none());
    assert!(s.dem.source.contains("bt_f64"));
    assert!(s.plan.is_some());
    // The panel's cached height range is the new DEM's.
    assert_eq!(s.elevation_range(), s.dem.elevation_range());
    assert_ne!(s.elevation_range(), bundled_range);
    // And so are the picking's surface bounds.
    assert_eq!(
        s.ground_heights(),
        terracover::scene::height_bounds(&s.terrain.surface)
    );
    assert_ne!(s.ground_heights(), bundled_ground);
}

#[test]
fn area_file_loads() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let dir = tempfile::tempdir().unwrap();
    let c = s.area.centroid();
    let good = dir.path().join("area.csv");
    std::fs::write(
        &good,
        format!(
            "x,y\n{},{}\n{},{}\n{},{}\n",
            c[0] - 50.0,
            c[1] - 50.0,
            c[0] + 50.0,
            c[1] - 50.0,
            c[0],
            c[1] + 50.0
        ),
    )
    .unwrap();
    assert!(s.load_area(&good), "{:?}", s.error);
    assert_eq!(s.area.len(), 3);
    assert!((s.plan.as_ref().unwrap().stats.area_m2 - 5000.0).abs() < 1.0);
    let bad = dir.path().join("bad.geojson");
    std::fs::write(&bad, "{").unwrap();
    let area = s.area.clone();
    assert!(!s.load_area(&bad));
    assert!(s.error.is_some());
    assert_eq!(s.area, area);
}

#[test]
fn clicks_draw_the_polygon() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let c = s.area.centroid();
    let sq = [
        [c[0] - 60.0, c[1] - 50.0],
        [c[0] + 60.0, c[1] - 50.0],
        [c[0] + 60.0, c[1] + 50.0],
        [c[0] - 60.0, c[1] + 50.0],
    ];
    s.start_drawing();
    s.add_vertex(sq[0], None);
    s.add_vertex(sq[1], None);
    let d = s.draft.as_ref().unwrap();
    assert!(d.problem().is_some(), "two vertices are flagged");
    // A bow-tie is flagged, and cannot be closed.
    s.add_vertex(sq[3], None);
    s.add_vertex(sq[2], None);
    assert!(s.draft.as_ref().unwrap().problem().is_some());
    assert!(!s.close_polygon());
    assert!(s.error.is_some());
    // Move the vertices into place: valid now.
    s.move_vertex(2, sq[2]);
    s.move_vertex(3, sq[3]);
    assert_eq!(s.draft.as_ref().unwrap().problem(), None);
    // Add and delete an extra vertex.
    s.add_vertex([c[0], c[1] - 80.0], Some(0));
    assert_eq!(s.draft.as_ref().unwrap().pts.len(), 5);
    assert_eq!(s.nearest_vertex([c[0] + 1.0, c[1] - 79.0], 5.0), Some(1));
    s.delete_vertex(1);
    assert!(s.close_polygon(), "{:?}", s.error);
    assert!(s.draft.is_none());
    assert_eq!(s.area.len(), 4);
    for p in sq {
        assert!(s.area.pts.contains(&p), "{p:?} in {:?}", s.area.pts);
    }
    let plan = s.plan.as_ref().unwrap();
    assert!((plan.stats.area_m2 - 120.0 * 100.0).abs() < 1.0);

    s.start_drawing();
    s.add_vertex(sq[0], None);
    s.clear_drawing();
    assert!(s.draft.is_none());
}

#[test]
fn display_toggles_rebuild_the_scene_without_re_planning() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let plan_before = s.plan.clone().expect("a plan");
    let scene_before = s.scene.clone().expect("a scene");
    let toggled = [
        LayerId::Terrain,
        LayerId::Polygon,
        LayerId::Centres,
        LayerId::Air,
    ];
    assert!(toggled.iter().all(|&id| scene_before.shows(id)));
    assert!(!scene_before.points_of(LayerId::Air).is_empty());
    let mut o = s.scene_options.clone();
    o.visible = o.visible.without(&toggled);
    let v0 = s.scene_version;
    s.set_scene_options(o);
    let scene = s.scene.clone().expect("a scene");
    assert!(s.scene_version > v0, "the window must re-upload");
    assert!(toggled.iter().all(|&id| !scene.shows(id)));
    assert_eq!(scene.points().count(), 0, "no point layer is drawn");
    // The path stays, the bounds (and so the view presets) do not move, and
    // the plan is the same plan, not a new one.
    assert!(scene.shows(LayerId::Path));
    assert_eq!(
        scene.segments_of(LayerId::Path).len(),
        scene_before.segments_of(LayerId::Path).len()
    );
    assert_eq!(scene.bounds, scene_before.bounds);
    assert_eq!(scene.area_bounds, scene_before.area_bounds);
    let plan = s.plan.clone().expect("a plan");
    assert_eq!(plan.waypoints, plan_before.waypoints);
    // The terrain mesh is the cached one, not a new tessellation.
    assert!(Arc::ptr_eq(&scene.terrain, &scene_before.terrain));
}

#[test]
fn re_plans_on_one_terrain_share_its_mesh() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let first = s.scene.clone().expect("a scene").terrain;
    let mut p = s.params.clone();
    p.overlap.side = 0.7;
    s.set_params(p);
    assert!(s.replan());
    let second = s.scene.clone().expect("a scene").terrain;
    assert!(Arc::ptr_eq(&first, &second), "the mesh was re-tessellated");
    // A new surface is a new terrain, so a new mesh.
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.set_surface(surf));
    assert!(s.replan());
    let third = s.scene.clone().expect("a scene").terrain;
    assert!(!Arc::ptr_eq(&second, &third));
}

#[test]
fn heat_map_toggle_drapes_the_analysis_and_back() {
    use terracover::analysis::raster::OverlayKind;
    use terracover::scene::Legend;
    let mut s = ViewerState::bundled().expect("bundled state");
    assert!(s.analysis_pending());
    // Not before the plan has settled (no background: it would run at once).
    let shown_at = Instant::now();
    assert!(!s.analyse_if_settled(shown_at - Duration::from_millis(1)));
    assert!(s.coverage.is_none());
    assert!(s.analyse_if_settled(Instant::now() + terracover::app::state::SETTLE));
    assert!(!s.analysis_pending());
    let report = s.coverage.clone().expect("analysed").report;
    // The paper's parameters on the bundled DEM cover the whole area.
    assert!(report.seen_by_at_least["1"] > 0.999, "{report:?}");

    let heights: Vec<[f32; 4]> = s
        .scene
        .as_ref()
        .expect("scene")
        .terrain
        .vertices
        .iter()
        .map(|v| v.colour)
        .collect();
    s.set_overlay(Some(OverlayKind::Overlap));
    let scene = s.scene.clone().expect("scene");
    // The map is draped as a texture of cells; the vertices keep their colours.
    let map = scene.terrain.drape.as_ref().expect("a draped map");
    let opaque = map.rgba.chunks(4).filter(|p| p[3] > 0).count();
    assert!(opaque > 100, "only {opaque} cells coloured");
    match &scene.legend {
        Legend::Map {
            title,
            range,
            below,
            ..
        } => {
            assert_eq!(title, "photos");
            assert!(range[1] >= 4.0, "{range:?}");
            assert!(below.is_some(), "unseen cells need a key");
        }
        l => panic!("legend {l:?}"),
    }
    s.set_overlay(Some(OverlayKind::Gsd));
    match &s.scene.as_ref().expect("scene").legend {
        Legend::Map { title, range, .. } => {
            assert_eq!(title, "GSD cm/px");
            // Around the planned GSD (0.40 cm/px at d = 15 m).
            assert!(range[0] > 0.2 && range[1] < 0.6, "{range:?}");
        }
        l => panic!("legend {l:?}"),
    }
    s.set_overlay(None);
    let plain = s.scene.clone().expect("scene");
    assert_eq!(plain.legend, Legend::Height);
    let back: Vec<[f32; 4]> = plain.terrain.vertices.iter().map(|v| v.colour).collect();
    assert_eq!(back, heights, "the height colours come back");
    assert!(plain.terrain.drape.is_none(), "the map is gone");

    // A new plan drops the old analysis: it described another plan.
    let mut p = s.params.clone();
    p.overlap.side = 0.7;
    s.set_params(p);
    assert!(s.replan());
    assert!(s.coverage.is_none() && s.analysis_pending());
}

#[test]
fn background_analysis_arrives_after_the_plan_settles() {
    use terracover::analysis::raster::OverlayKind;
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    s.set_overlay(Some(OverlayKind::Overlap));
    let t0 = Instant::now();
    while s.analysis_pending() && t0.elapsed() < Duration::from_secs(60) {
        s.poll();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(!s.analysis_pending(), "no analysis within 60 s");
    assert!(s.coverage.is_some(), "{:?}", s.analysis_error);
    assert!(matches!(
        s.scene.as_ref().expect("scene").legend,
        terracover::scene::Legend::Map { .. }
    ));
}

#[test]
fn flight_changes_reschedule_without_re_planning() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    s.analyse();
    let t0 = Instant::now();
    while s.coverage.is_none() && t0.elapsed() < Duration::from_secs(60) {
        s.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    let before = s.plan.clone().expect("plan");
    assert!(s.coverage.is_some());
    let mut p = s.params.clone();
    p.flight.speed_m_s = 2.0 * before.params.speed_m_s;
    s.set_params(p);
    s.request_replan();
    // At once, with no background job: the same waypoints, a new schedule,
    // and the analysis of the same geometry kept.
    assert!(!s.busy(), "a flight change went to the planner");
    let after = s.plan.clone().expect("plan");
    assert_eq!(after.waypoints, before.waypoints);
    assert_eq!(after.params.speed_m_s, 2.0 * before.params.speed_m_s);
    let moving = |p: &terracover::plan::Plan| {
        p.stats.flight_time_s - p.params.hover_s * p.stats.photos as f64
    };
    assert!((moving(&after) - 0.5 * moving(&before)).abs() < 1e-6 * moving(&before));
    assert!(
        s.coverage.is_some(),
        "the analysis of the same geometry was dropped"
    );
    // The rescheduled figures equal a full re-plan's.
    let mut full = ViewerState::bundled().expect("bundled state");
    full.set_params(s.params.clone());
    assert!(full.replan());
    let f = full.plan.expect("plan").stats;
    assert_eq!(
        (f.waypoints, f.path_length_m),
        (after.stats.waypoints, after.stats.path_length_m)
    );
    assert!((f.flight_time_s - after.stats.flight_time_s).abs() < 1e-9 * f.flight_time_s);

    // A refused speed leaves the plan and says why.
    let mut p = s.params.clone();
    p.flight.speed_m_s = 0.0;
    s.set_params(p);
    s.request_replan();
    assert!(
        s.plan_error.as_deref().is_some_and(|e| e.contains("speed")),
        "{:?}",
        s.plan_error
    );
    assert_eq!(s.plan.clone().expect("plan").stats, after.stats);
}

#[test]
fn dems_open_in_the_background_and_bad_ones_keep_the_old() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    let old = s.dem.source.clone();
    let wait = |s: &mut ViewerState| {
        let t0 = Instant::now();
        while (s.loading().is_some() || s.busy()) && t0.elapsed() < Duration::from_secs(60) {
            s.poll();
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(s.loading().is_none(), "still loading after 60 s");
    };
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("garbage.tif");
    std::fs::write(&bad, b"this is not a tiff").unwrap();
    s.load_dem_in_background(&bad);
    assert_eq!(s.loading(), Some(bad.as_path()));
    wait(&mut s);
    let e = s.error.clone().expect("an error is shown");
    assert!(e.contains("garbage.tif"), "the message names the file: {e}");
    assert_eq!(s.dem.source, old);
    assert!(s.plan.is_some());

    s.load_dem_in_background(&fixture("dem/bt_f64.tif"));
    wait(&mut s);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert!(s.dem.source.contains("bt_f64"));
    let plan = s.plan.clone().expect("a plan on the new DEM");
    assert!(plan.dem.path.contains("bt_f64"), "{}", plan.dem.path);
}

#[test]
fn export_writes_the_mission_the_viewer_shows() {
    use terracover::mission::export::Format;
    use terracover::mission::AltFrame;
    let s = ViewerState::bundled().expect("bundled state");
    let dir = tempfile::tempdir().unwrap();
    let photos = s.plan.as_ref().expect("plan").waypoints.len();

    // KML holds every photo waypoint; no item limit applies.
    let kml = dir.path().join("m.kml");
    let w = s
        .export(Format::Kml, AltFrame::Amsl, false, &kml)
        .expect("kml");
    assert_eq!(w.files, vec![(kml.clone(), photos)]);
    let text = std::fs::read_to_string(&kml).unwrap();
    assert!(text.contains("<kml") && text.contains("absolute"));

    // The autopilot format: over the 700-item limit it is refused with the
    // way out named, and written in parts when split is asked for.
    let wp = dir.path().join("m.waypoints");
    match s.export(Format::Waypoints, AltFrame::RelativeHome, false, &wp) {
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("limit") && m.contains("split"), "{m}");
        }
        Ok(w) => {
            // A plan that fits: one file.
            assert_eq!(w.files.len(), 1);
        }
    }
    let w = s
        .export(Format::Waypoints, AltFrame::RelativeHome, true, &wp)
        .expect("split waypoints");
    let m = w.mission.expect("a mission");
    assert_eq!(m.frame, AltFrame::RelativeHome);
    assert_eq!(w.files.len(), m.parts.len());
    for (p, n) in &w.files {
        let text = std::fs::read_to_string(p).unwrap();
        assert!(text.starts_with("QGC WPL 110"), "{}", p.display());
        assert_eq!(text.lines().count(), n + 1, "{}", p.display());
        // Every waypoint (command 16) in frame 3, none in frame 0, past home (row 0).
        let rows: Vec<Vec<&str>> = text
            .lines()
            .skip(2)
            .map(|r| r.split('\t').collect())
            .collect();
        assert!(rows.iter().any(|r| r[3] == "16"));
        for r in &rows {
            assert_ne!(r[2], "0", "{r:?}");
            if r[3] == "16" {
                assert_eq!(r[2], "3", "{r:?}");
            }
        }
    }

    // An unwritable place: the error names it and nothing is left behind.
    let bad = dir.path().join("no/such/dir/m.kml");
    let e = s
        .export(Format::Kml, AltFrame::Amsl, false, &bad)
        .expect_err("no such directory");
    assert!(e.to_string().contains("no/such/dir"), "{e}");
}

#[test]
fn saved_plan_reads_back_with_its_coverage() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.analyse();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    s.save_plan(&out).expect("saved");
    let text = std::fs::read_to_string(&out).unwrap();
    let back = terracover::analysis::PlanFile::from_json(&text, "p.json").expect("a plan file");
    let (back, back_coverage) = (back.plan, back.coverage);
    let shown = s.plan.clone().expect("plan");
    assert_eq!(back.waypoints, shown.waypoints);
    let cov = back_coverage.expect("the coverage is saved with it");
    // The coverage of the plan as checked for writing: the viewer's own
    // analysis of it, with the clearance via points the mission flies.
    let shown_cov = s.coverage.clone().expect("analysed").report;
    assert_eq!(cov.seen_by_at_least, shown_cov.seen_by_at_least);
    assert!(cov.safe());
    assert_eq!(back.via.len(), cov.clearance.inserted.len());
    // The CLI takes it: export from the saved plan.
    let csv = dir.path().join("p.csv");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args([
            "export",
            "--plan",
            out.to_str().unwrap(),
            "--format",
            "csv",
            "-o",
        ])
        .arg(&csv)
        .output()
        .expect("run terracover");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    // Comment lines (frame, datum), the header, then one row per waypoint.
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows = text.lines().filter(|l| !l.starts_with('#')).count();
    assert_eq!(rows, shown.waypoints.len() + 1);
}

#[test]
fn a_toggle_made_while_planning_holds_when_the_plan_arrives() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    let mut p = s.params.clone();
    p.overlap.side = 0.7;
    s.set_params(p);
    s.request_replan();
    // Before the new plan is back, the air points are switched off.
    let mut o = s.scene_options.clone();
    o.visible[LayerId::Air] = false;
    s.set_scene_options(o);
    let t0 = Instant::now();
    while s.busy() && t0.elapsed() < Duration::from_secs(60) {
        s.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    let plan = s.plan.clone().expect("plan");
    assert_eq!(plan.params.side_overlap, 0.7, "the new plan is shown");
    let scene = s.scene.as_ref().expect("scene");
    assert!(!scene.shows(LayerId::Air), "the toggle was lost");
    assert_eq!(
        scene.points_of(LayerId::Centres).len(),
        plan.waypoints.len()
    );
}

#[test]
fn nothing_is_exported_when_the_plan_shown_is_not_the_parameters_set() {
    use terracover::mission::export::Format;
    use terracover::mission::AltFrame;
    let mut s = ViewerState::bundled().expect("bundled state");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.kml");
    // Refused parameters: the old plan stays on screen but is not written.
    let mut p = s.params.clone();
    p.distance_m = -5.0;
    s.set_params(p);
    s.request_replan();
    assert!(s.plan_error.is_some() && s.plan.is_some());
    let e = s
        .export(Format::Kml, AltFrame::Amsl, false, &out)
        .expect_err("an older plan must not be exported");
    // Typed, with the message the panel shows.
    assert!(matches!(e, ViewerError::Refused(_)), "{e:?}");
    assert!(e.to_string().contains("refused"), "{e}");
    assert!(s.save_plan(&dir.path().join("p.json")).is_err());
    assert!(!out.exists());
    // Fixed parameters: written.
    let mut p = s.params.clone();
    p.distance_m = 20.0;
    s.set_params(p);
    s.request_replan();
    s.export(Format::Kml, AltFrame::Amsl, false, &out)
        .expect("the plan of the parameters set");
    assert!(out.exists());
}

#[test]
fn display_changes_before_a_re_plan_keep_the_plans_own_terrain() {
    use terracover::analysis::raster::OverlayKind;
    let mut s = ViewerState::bundled().expect("bundled state");
    let shown = s.scene.clone().expect("scene").terrain;
    // A new surface (a new terrain) with the old plan still shown.
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.set_surface(surf));
    let mut o = s.scene_options.clone();
    o.visible[LayerId::Air] = false;
    s.set_scene_options(o);
    s.set_overlay(Some(OverlayKind::Overlap));
    s.set_overlay(None);
    let scene = s.scene.clone().expect("scene");
    assert!(!scene.shows(LayerId::Air));
    assert!(
        Arc::ptr_eq(&scene.terrain, &shown),
        "the old plan was drawn on the new terrain's mesh"
    );
    // Once re-planned, the new terrain's mesh.
    assert!(s.replan());
    assert!(!Arc::ptr_eq(
        &s.scene.clone().expect("scene").terrain,
        &shown
    ));
}

/// The camera view: looking through photo k, stepping, and back to the orbit.
#[cfg(feature = "gpu")]
mod camera_view {
    use terracover::app::photo_view::{PhotoKey, PhotoView, ViewerCamera};
    use terracover::app::ViewerState;
    use terracover::geo::Polygon;
    use terracover::plan::gimbal::camera_frame;
    use terracover::render::camera::photo_aspect;
    use terracover::render::ViewPreset;
    use terracover::scene::LayerId;
    use terracover::scene::{ground_corners, Scene};

    const ASPECT: f32 = 1.6;

    fn unit(v: [f32; 3]) -> [f32; 3] {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / n)
    }

    /// The view looks from waypoint k's air point along its optical axis,
    /// image up as up, and the photo's ground corners land on the frame's corners.
    fn assert_pose(cam: &mut ViewerCamera, s: &ViewerState, scene: &Scene, k: usize) {
        let plan = s.plan.as_ref().unwrap();
        let w = &plan.waypoints[k];
        assert_eq!(cam.photo().map(|p| p.k), Some(k));
        let c = cam.camera(ViewPreset::Iso, scene, ASPECT);
        let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
        let eye = scene.to_local(w.air);
        for i in 0..3 {
            assert!(
                (c.eye[i] - eye[i]).abs() < 1e-3,
                "photo {k}: eye {:?} vs {eye:?}",
                c.eye
            );
        }
        let dir = unit([0, 1, 2].map(|i| c.target[i] - c.eye[i]));
        for (i, d) in dir.iter().enumerate() {
            assert!((d - f.axis[i] as f32).abs() < 1e-4, "photo {k}: axis");
            assert!((c.up[i] - f.up[i] as f32).abs() < 1e-4, "photo {k}: up");
        }
        // The photo's own corner rays, cast on the terrain, project onto its frame.
        let p = cam.photo().unwrap();
        let (wpx, hpx) = (1600u32, 1000u32);
        let m = c.matrices(ASPECT, &scene.bounds);
        let fr = p.frame_px(wpx, hpx);
        let [tx, ty] = plan.params.camera.half_fov_tan();
        let corners = ground_corners(&s.plan_terrain().surface, w, tx, ty, plan.params.distance_m);
        // front-right, front-left, back-left, back-right: image top is the front.
        let expect = [
            [fr[2], fr[1]],
            [fr[0], fr[1]],
            [fr[0], fr[3]],
            [fr[2], fr[3]],
        ];
        for (g, e) in corners.iter().zip(expect) {
            let q = m.project(scene.to_local(*g), wpx, hpx).unwrap();
            assert!(
                (q[0] - e[0]).abs() < 1.0 && (q[1] - e[1]).abs() < 1.0,
                "photo {k}: corner at {q:?}, frame corner {e:?}"
            );
        }
        // The frame has the photo's aspect and fits the window.
        let aspect = (fr[2] - fr[0]) / (fr[3] - fr[1]);
        assert!((aspect - photo_aspect(&plan.params.camera)).abs() < 1e-3);
        assert!(fr[0] > 0.0 && fr[1] > 0.0 && fr[2] < wpx as f32 && fr[3] < hpx as f32);
        // Its footprint centre is in the middle of the view.
        let q = m.project(scene.to_local(w.footprint), wpx, hpx).unwrap();
        assert!(
            (q[0] - 800.0).abs() < 1.0 && (q[1] - 500.0).abs() < 1.0,
            "{q:?}"
        );
    }

    #[test]
    fn stepping_photos_moves_the_camera_and_esc_restores_the_orbit() {
        let s = ViewerState::bundled().expect("bundled state");
        let plan = s.plan.clone().unwrap();
        let scene = s.scene.clone().unwrap();
        let terrain = s.plan_terrain().clone();
        let n = plan.waypoints.len();
        let mut cam = ViewerCamera::default();
        cam.camera(ViewPreset::Iso, &scene, ASPECT);
        // An orbit the user moved away from the preset.
        cam.orbit.as_mut().unwrap().rotate(40.0, -8.0);
        cam.orbit.as_mut().unwrap().zoom(0.6, None);
        let orbit = cam.orbit;
        let before = cam.camera(ViewPreset::Iso, &scene, ASPECT);

        // Keys do nothing outside the camera view.
        assert!(!cam.key(PhotoKey::Next, &plan, &terrain, &scene));
        assert!(cam.photo().is_none());

        assert!(cam.look_through(&plan, &terrain, &scene, n).is_err());
        assert!(cam.photo().is_none(), "a bad photo number keeps the view");
        cam.look_through(&plan, &terrain, &scene, 10).unwrap();
        assert_pose(&mut cam, &s, &scene, 10);
        assert!(cam.key(PhotoKey::Next, &plan, &terrain, &scene));
        assert_pose(&mut cam, &s, &scene, 11);
        assert!(cam.key(PhotoKey::Previous, &plan, &terrain, &scene));
        assert!(cam.key(PhotoKey::Previous, &plan, &terrain, &scene));
        assert_pose(&mut cam, &s, &scene, 9);
        // The ends hold.
        cam.look_through(&plan, &terrain, &scene, 0).unwrap();
        assert!(!cam.key(PhotoKey::Previous, &plan, &terrain, &scene));
        assert_pose(&mut cam, &s, &scene, 0);
        cam.look_through(&plan, &terrain, &scene, n - 1).unwrap();
        assert!(!cam.key(PhotoKey::Next, &plan, &terrain, &scene));
        assert_pose(&mut cam, &s, &scene, n - 1);
        // The orbit was not touched meanwhile, and Esc brings it back.
        assert_eq!(cam.orbit, orbit);
        assert!(cam.key(PhotoKey::Leave, &plan, &terrain, &scene));
        assert!(cam.photo().is_none());
        assert_eq!(cam.camera(ViewPreset::Iso, &scene, ASPECT), before);
        assert!(!cam.key(PhotoKey::Leave, &plan, &terrain, &scene));
        // egui's keys map to these.
        assert_eq!(PhotoKey::from_egui(egui::Key::N), Some(PhotoKey::Next));
        assert_eq!(
            PhotoKey::from_egui(egui::Key::ArrowLeft),
            Some(PhotoKey::Previous)
        );
        assert_eq!(
            PhotoKey::from_egui(egui::Key::Escape),
            Some(PhotoKey::Leave)
        );
        assert_eq!(PhotoKey::from_egui(egui::Key::A), None);
    }

    #[test]
    fn neighbours_are_the_line_and_the_overlapping_photos_beside_it() {
        let s = ViewerState::bundled().expect("bundled state");
        let plan = s.plan.clone().unwrap();
        let scene = s.scene.clone().unwrap();
        let terrain = s.plan_terrain().clone();
        let wps = &plan.waypoints;
        let [tx, ty] = plan.params.camera.half_fov_tan();
        let foot = |k: usize| {
            let c = ground_corners(&terrain.surface, &wps[k], tx, ty, plan.params.distance_m);
            Polygon::new(c.iter().map(|p| [p[0], p[1]]).collect()).unwrap()
        };
        // A photo inside a line, on a line with lines on both sides.
        let k = (1..wps.len() - 1)
            .find(|&k| {
                let l = wps[k].line;
                l > 0
                    && wps[k - 1].line == l
                    && wps[k + 1].line == l
                    && wps.iter().any(|o| o.line == l + 1)
            })
            .expect("a photo inside a middle line");
        let view = PhotoView::new(&plan, &terrain, &scene, k).unwrap();
        let nb = &view.neighbours;
        assert!(nb.contains(&(k - 1)) && nb.contains(&(k + 1)), "{nb:?}");
        // Independently: the footprints beside it that share area, by sampling.
        let mine = foot(k);
        let b = mine.bbox();
        let samples: Vec<[f64; 2]> = (0..=40)
            .flat_map(|i| (0..=40).map(move |j| (i, j)))
            .map(|(i, j)| {
                [
                    b[0] + (b[2] - b[0]) * i as f64 / 40.0,
                    b[1] + (b[3] - b[1]) * j as f64 / 40.0,
                ]
            })
            .filter(|p| mine.contains(*p))
            .collect();
        let mut beside = 0;
        for (i, o) in wps.iter().enumerate() {
            if o.line.abs_diff(wps[k].line) != 1 {
                assert!(
                    nb.contains(&i) == (i + 1 == k || i == k + 1),
                    "photo {i} on line {} is not a neighbour of {k}",
                    o.line
                );
                continue;
            }
            let theirs = foot(i);
            let shared = samples.iter().filter(|p| theirs.contains(**p)).count();
            // Clear cases only: a sliver at the sampling's resolution could go either way.
            if shared >= 3 {
                assert!(nb.contains(&i), "photo {i} overlaps {k} ({shared} samples)");
                beside += 1;
            } else if shared == 0 {
                assert!(!nb.contains(&i), "photo {i} does not overlap {k}");
            }
        }
        assert!(
            beside >= 2,
            "the fixture has overlapping photos beside it: {beside}"
        );
        // Their frustums are drawn, translucent: four edges and a footprint each.
        assert!(view.segments.len() >= 8 * nb.len());
        assert!(view.segments.iter().all(|g| g.colour_a[3] < 1.0));
        let shown = view.scene(&scene);
        assert!(shown.shows(LayerId::Frustums));
        assert_eq!(
            shown.segments_of(LayerId::Frustums).len(),
            view.segments.len()
        );
        assert!(shown.segments_of(LayerId::Footprints).is_empty());

        // The panel's facts, measured.
        let i = &view.info;
        let w = &wps[k];
        assert_eq!((i.index, i.count), (k, wps.len()));
        assert_eq!(i.position, w.air);
        assert!(i.latlon.is_some(), "the bundled DEM has a CRS");
        let t = i.heading_true_deg.expect("a true heading");
        let diff = (t - i.heading_grid_deg + 540.0).rem_euclid(360.0) - 180.0;
        assert!(diff.abs() < 3.0, "grid convergence {diff}°");
        let d = i.distance_m.expect("the axis meets the terrain");
        // Measured on the higher of surface and DEM, so near d and not beyond it by much.
        assert!(
            (d - plan.params.distance_m).abs() < 0.25 * plan.params.distance_m,
            "{d}"
        );
        let g = i.gsd_cm.unwrap();
        assert!((g - plan.params.camera.gsd_cm(d)).abs() < 1e-9);
        let rows = view.rows();
        assert!(rows
            .iter()
            .any(|(a, b)| *a == "heading" && b.contains("grid") && b.contains("true")));
        assert!(rows.iter().any(|(a, _)| *a == "GSD"));
    }

    #[test]
    fn a_re_plan_keeps_the_photo_number_or_the_last() {
        let mut s = ViewerState::bundled().expect("bundled state");
        let mut cam = ViewerCamera::default();
        let n = s.plan.as_ref().unwrap().waypoints.len();
        {
            let (plan, scene) = (s.plan.clone().unwrap(), s.scene.clone().unwrap());
            cam.look_through(&plan, s.plan_terrain(), &scene, n - 1)
                .unwrap();
        }
        let mut p = s.params.clone();
        p.distance_m *= 1.6; // fewer photos
        s.set_params(p);
        assert!(s.replan());
        let (plan, scene) = (s.plan.clone().unwrap(), s.scene.clone().unwrap());
        let m = plan.waypoints.len();
        assert!(m < n, "{m} vs {n}");
        cam.refresh(&plan, s.plan_terrain(), &scene);
        assert_pose(&mut cam, &s, &scene, m - 1);
    }
}

#[test]
fn obstacles_stay_with_the_terrain_and_a_misplaced_dsm_keeps_the_old() {
    let mut s = ViewerState::bundled().expect("bundled state");
    // The bundled DEM itself as the DSM, raised 3 m: a uniform canopy.
    let mut dsm = terracover::assets::dem().unwrap();
    dsm.z.iter_mut().for_each(|z| *z += 3.0);
    assert!(s.set_obstacles(Some(dsm.clone())), "{:?}", s.error);
    assert!(s.terrain.obstacles.is_some());
    // An area edit rebuilds the terrain with the DSM still applied.
    let c = s.area.centroid();
    let tri = terracover::geo::Polygon::new(vec![
        [c[0] - 50.0, c[1] - 50.0],
        [c[0] + 50.0, c[1] - 50.0],
        [c[0], c[1] + 50.0],
    ])
    .unwrap();
    assert!(s.set_area(tri), "{:?}", s.error);
    assert!(
        s.terrain.obstacles.is_some(),
        "the DSM survives an area edit"
    );
    // A DSM of another place: refused, the terrain keeps the old one.
    let mut far = dsm;
    far.x0 += 50_000.0;
    let before = s.terrain.clone();
    assert!(!s.set_obstacles(Some(far)));
    assert!(
        s.error.as_deref().unwrap_or("").contains("obstacles"),
        "{:?}",
        s.error
    );
    assert!(Arc::ptr_eq(&before, &s.terrain));
    assert!(s.terrain.obstacles.is_some());
    // And removed.
    assert!(s.set_obstacles(None));
    assert!(s.terrain.obstacles.is_none());
}

/// The state's profile, of the bundled plan, once analysed (on this thread).
fn analysed_bundled() -> ViewerState {
    let mut s = ViewerState::bundled().expect("bundled state");
    assert!(s.profile().is_none(), "a profile before the analysis");
    assert!(s.analyse(), "the analysis ran");
    assert!(s.profile().is_some(), "no profile after the analysis");
    s
}

#[test]
fn the_profile_panel_draws_the_analysis_profile_of_the_plan_shown() {
    use terracover::analysis::{self, profile};
    use terracover::mission::export::Format;
    use terracover::mission::AltFrame;
    let s = analysed_bundled();
    let shown = s.profile().unwrap().clone();
    // The profile as `analyze --profile-png` makes it of the same plan.
    let t = s.plan_terrain().clone();
    let mut plan = s.plan.clone().unwrap();
    let a = analysis::analyze(&t, &mut plan, &Default::default()).unwrap();
    let parts = terracover::mission::parts::export_parts(&t, &plan, None).unwrap();
    let own = profile::profile(&t, &plan, &a.report.clearance, &parts);
    assert_eq!(*shown, own);
    // Its part boundaries are the files the viewer's split export writes.
    let dir = tempfile::tempdir().unwrap();
    let w = s
        .export(
            Format::Waypoints,
            AltFrame::Amsl,
            true,
            &dir.path().join("m.waypoints"),
        )
        .unwrap();
    assert!(w.files.len() > 1, "the case needs a split mission");
    assert_eq!(shown.part_starts_m.len() + 1, w.files.len());
    // The series drawn are the samples' own heights.
    let ser = shown.series();
    assert_eq!(ser.flight.len(), shown.samples.len());
    for (q, f) in shown.samples.iter().zip(&ser.flight) {
        assert_eq!(*f, [q.distance_m, q.altitude_m]);
    }
    let ground: Vec<[f64; 2]> = shown
        .samples
        .iter()
        .filter_map(|q| {
            let g = t.ground_at(q.x, q.y)?;
            Some([q.distance_m, g])
        })
        .collect();
    assert_eq!(ser.ground.len(), ground.len());
    for (a, b) in ser.ground.iter().zip(&ground) {
        assert_eq!(a[0], b[0]);
        assert!((a[1] - b[1]).abs() < 1e-9, "{a:?} {b:?}");
    }
    for (b, g) in ser.band_top.iter().zip(&ser.ground) {
        assert!((b[1] - g[1] - shown.min_clearance_limit_m).abs() < 1e-9);
    }
    assert_eq!(ser.photos.len(), plan.waypoints.len());
    assert_eq!(ser.part_starts, shown.part_starts_m);
    // The flight and the ground fit the y range.
    let [y0, y1] = ser.y_range;
    assert!(ser
        .flight
        .iter()
        .chain(&ser.ground)
        .all(|q| q[1] > y0 && q[1] < y1));
}

#[test]
fn hovering_the_profile_at_s_marks_that_path_point_in_3d() {
    let mut s = analysed_bundled();
    let plan = s.plan.clone().unwrap();
    let t = s.plan_terrain().clone();
    let prof = s.profile().unwrap().clone();
    let (k, f) = (100, 0.3);
    let (d0, d1) = (
        prof.photo(k).unwrap().distance_m,
        prof.photo(k + 1).unwrap().distance_m,
    );
    // At a photo: the marker is that waypoint.
    assert!(s.hover_profile(Some(d0)));
    let m = s.profile_marker().expect("a marker");
    let (a, b) = (plan.waypoints[k].air, plan.waypoints[k + 1].air);
    for i in 0..3 {
        assert!((m.air[i] - a[i]).abs() < 1e-6, "{:?} vs {a:?}", m.air);
    }
    // Between photos k and k + 1 (a straight leg here): that share of the leg,
    // the ground below it on the terrain, the tick vertical.
    assert!(plan.via.is_empty(), "the case changed: vias on the legs");
    let d = d0 + f * (d1 - d0);
    assert!(s.hover_profile(Some(d)));
    let m = s.profile_marker().unwrap();
    let horiz = (b[0] - a[0]).hypot(b[1] - a[1]);
    assert!((horiz - (d1 - d0)).abs() < 1e-6);
    for i in 0..3 {
        let want = a[i] + f * (b[i] - a[i]);
        assert!(
            (m.air[i] - want).abs() < 1e-6,
            "axis {i}: {} vs {want}",
            m.air[i]
        );
    }
    assert_eq!([m.ground[0], m.ground[1]], [m.air[0], m.air[1]]);
    let g = t.ground_at(m.air[0], m.air[1]).unwrap();
    assert!(
        (m.ground[2] - g).abs() < 0.3,
        "ground {} vs {g}",
        m.ground[2]
    );
    assert!(m.ground[2] < m.air[2]);
    assert_eq!(m.distance_m, d);
    // Off the panel: no marker.
    assert!(s.hover_profile(None));
    assert!(s.profile_marker().is_none());
    // The photo the 3D view points at is marked at its distance.
    s.set_profile_photo(Some(k + 1));
    assert_eq!(s.profile_photo().unwrap().distance_m, d1);
    s.set_profile_photo(None);
    assert!(s.profile_photo().is_none());
    // A new plan drops the old profile and its marker.
    s.hover_profile(Some(d));
    let mut p = s.params.clone();
    p.overlap.side = 0.6;
    s.set_params(p);
    assert!(s.replan());
    assert!(s.profile().is_none() && s.profile_marker().is_none());
}

/// A failed save or export (issue 16): the viewer shows "⚠ …" with the path
/// and the reason, the plan stays shown, and an old file keeps its bytes.
#[test]
fn failed_save_or_export_keeps_the_plan_and_the_old_file() {
    use terracover::mission::export::Format;
    use terracover::mission::AltFrame;
    let s = ViewerState::bundled().expect("bundled state");
    let shown = s.plan.clone().expect("a plan");
    let version = s.scene_version;
    let dir = tempfile::tempdir().unwrap();
    let both = |s: &ViewerState, json: &Path, kml: &Path| {
        (
            s.save_plan_message(json),
            s.export_message(Format::Kml, AltFrame::Amsl, false, kml),
        )
    };
    let still_shown = |s: &ViewerState| {
        let now = s.plan.as_ref().expect("the plan stays shown");
        assert_eq!(now.waypoints, shown.waypoints);
        assert_eq!(s.scene_version, version, "the scene was not rebuilt");
        assert!(s.scene.is_some());
    };

    // A path under a file (not a directory): nothing can be written there.
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let (json, kml) = (file.join("p.json"), file.join("m.kml"));
    let (save, export) = both(&s, &json, &kml);
    assert!(
        save.starts_with("⚠ save: ") && save.contains("a-file/p.json"),
        "{save}"
    );
    assert!(
        export.starts_with("⚠ export: ") && export.contains("a-file/m.kml"),
        "{export}"
    );
    still_shown(&s);

    // Old files whose replacement cannot be written: the temporary file's
    // place (atomic::write's `.NAME.tmp-PID`) is taken by a directory, which
    // stops even root. Both old files keep their bytes, and no temporary is
    // left.
    let (json, kml) = (dir.path().join("p.json"), dir.path().join("m.kml"));
    std::fs::write(&json, b"old plan").unwrap();
    std::fs::write(&kml, b"old kml").unwrap();
    let pid = std::process::id();
    let blocks = [
        dir.path().join(format!(".p.json.tmp-{pid}")),
        dir.path().join(format!(".m.kml.tmp-{pid}")),
    ];
    for b in &blocks {
        std::fs::create_dir(b).unwrap();
    }
    let (save, export) = both(&s, &json, &kml);
    assert!(
        save.starts_with("⚠ save: ") && save.contains("p.json"),
        "{save}"
    );
    assert!(
        export.starts_with("⚠ export: ") && export.contains("m.kml"),
        "{export}"
    );
    assert_eq!(std::fs::read(&json).unwrap(), b"old plan");
    assert_eq!(std::fs::read(&kml).unwrap(), b"old kml");
    still_shown(&s);

    // A read-only directory holding the old files (skipped where the test
    // runs as root, which writes there anyway).
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    let (ro_json, ro_kml) = (ro.join("p.json"), ro.join("m.kml"));
    std::fs::write(&ro_json, b"old plan").unwrap();
    std::fs::write(&ro_kml, b"old kml").unwrap();
    set_mode(&ro, 0o555);
    if std::fs::write(ro.join("probe"), b"").is_err() {
        let (save, export) = both(&s, &ro_json, &ro_kml);
        assert!(
            save.starts_with("⚠ save: ") && save.contains("ro/p.json"),
            "{save}"
        );
        assert!(
            export.starts_with("⚠ export: ") && export.contains("ro/m.kml"),
            "{export}"
        );
        assert_eq!(std::fs::read(&ro_json).unwrap(), b"old plan");
        assert_eq!(std::fs::read(&ro_kml).unwrap(), b"old kml");
        assert_eq!(
            std::fs::read_dir(&ro).unwrap().count(),
            2,
            "a temporary was left"
        );
        still_shown(&s);
    } else {
        eprintln!("running as root: the read-only directory case is skipped");
    }
    set_mode(&ro, 0o755);

    // Once the way is clear the same calls write: the checks above could fail.
    for b in &blocks {
        std::fs::remove_dir(b).unwrap();
    }
    let (save, export) = both(&s, &json, &kml);
    assert!(save.starts_with("saved "), "{save}");
    assert!(
        export.starts_with("exported ") && export.contains("m.kml"),
        "{export}"
    );
    assert_ne!(std::fs::read(&json).unwrap(), b"old plan");
    assert!(std::fs::read_to_string(&kml).unwrap().contains("<kml"));
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.contains(".tmp-")), "{names:?}");
}

fn set_mode(p: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode)).unwrap();
}

use common::settle;

#[test]
fn area_and_surface_changes_fit_on_the_loader_thread_and_bad_ones_keep_the_old() {
    use terracover::geo::{Polygon, Region};
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    let c = s.area.centroid();
    let tri = Polygon::new(vec![
        [c[0] - 50.0, c[1] - 50.0],
        [c[0] + 50.0, c[1] - 50.0],
        [c[0], c[1] + 50.0],
    ])
    .unwrap();
    // Asked for, not done on this thread: the old area and terrain stay
    // until poll puts the new one in place.
    let (old_area, old_terrain) = (s.area.clone(), s.terrain.clone());
    assert!(s.request_region(Region::single(tri.clone())));
    assert_eq!(s.fitting(), Some("area"));
    assert_eq!(s.area, old_area);
    assert!(Arc::ptr_eq(&s.terrain, &old_terrain));
    settle(&mut s);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.area, tri);
    assert!((s.plan.as_ref().unwrap().stats.area_m2 - 5000.0).abs() < 1.0);

    // An area off the DEM: the message names the area, the old one stays.
    let far = Polygon::new(vec![
        [c[0] + 1e5, c[1]],
        [c[0] + 1e5 + 100.0, c[1]],
        [c[0] + 1e5, c[1] + 100.0],
    ])
    .unwrap();
    let before = s.terrain.clone();
    assert!(s.request_region(Region::single(far)));
    settle(&mut s);
    let e = s.error.clone().expect("an error is shown");
    assert!(e.starts_with("area:"), "{e}");
    assert_eq!(s.area, tri);
    assert!(Arc::ptr_eq(&s.terrain, &before));

    // A drawn polygon goes the same way; the draft stays open until its
    // terrain is in place.
    s.error = None;
    let sq = [
        [c[0] - 60.0, c[1] - 50.0],
        [c[0] + 60.0, c[1] - 50.0],
        [c[0] + 60.0, c[1] + 50.0],
        [c[0] - 60.0, c[1] + 50.0],
    ];
    s.start_drawing();
    for p in sq {
        s.add_vertex(p, None);
    }
    assert!(s.close_polygon(), "{:?}", s.error);
    assert_eq!(s.fitting(), Some("area"));
    assert!(s.draft.is_some());
    settle(&mut s);
    assert!(s.draft.is_none());
    assert_eq!(s.area.len(), 4);

    // Other surface options: rebuilt there too, the plan follows.
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.request_surface(surf));
    assert_eq!(s.fitting(), Some("surface"));
    assert_ne!(s.terrain.surface.options.degree, [2, 2]);
    settle(&mut s);
    assert_eq!(s.surface, surf);
    assert_eq!(s.terrain.surface.options.degree, [2, 2]);
    assert_eq!(s.plan.as_ref().unwrap().surface.degree, [2, 2]);

    // An area and a surface change back to back: the newest request holds both.
    assert!(s.request_region(Region::single(tri.clone())));
    surf.degree = [3, 3];
    assert!(s.request_surface(surf));
    settle(&mut s);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.area, tri);
    assert_eq!(s.terrain.surface.options.degree, [3, 3]);
}

#[test]
fn an_area_drawn_while_a_dem_opens_goes_with_that_dem() {
    use terracover::geo::{Polygon, Region};
    // A triangle on the other DEM (another place than the bundled one).
    let mut other = ViewerState::bundled().expect("bundled state");
    assert!(
        other.load_dem(&fixture("dem/bt_f64.tif")),
        "{:?}",
        other.error
    );
    let c = other.area.centroid();
    let tri = Polygon::new(vec![
        [c[0] - 50.0, c[1] - 50.0],
        [c[0] + 50.0, c[1] - 50.0],
        [c[0], c[1] + 50.0],
    ])
    .unwrap();
    let mut s = ViewerState::bundled().expect("bundled state");
    s.start_background();
    s.load_dem_in_background(&fixture("dem/bt_f64.tif"));
    // The newest request holds the DEM, the area and the surface options:
    // none is lost (alone on the bundled DEM the triangle would be refused).
    assert!(s.request_region(Region::single(tri.clone())));
    let mut surf = s.surface;
    surf.degree = [2, 2];
    assert!(s.request_surface(surf));
    settle(&mut s);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert!(s.dem.source.contains("bt_f64"), "{}", s.dem.source);
    assert_eq!(s.area, tri);
    assert_eq!(s.surface, surf);
    assert_eq!(s.terrain.surface.options.degree, [2, 2]);
}

#[test]
fn display_toggles_flag_a_scene_built_with_every_layer() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let before = s.scene.clone().expect("a scene");
    let mut o = s.scene_options.clone();
    o.visible[LayerId::Frustums] = false;
    o.visible[LayerId::Path] = false;
    o.wireframe = true;
    let v0 = s.scene_version;
    s.set_scene_options(o.clone());
    let scene = s.scene.clone().expect("a scene");
    assert!(s.scene_version > v0, "the window must re-upload");
    assert!(!scene.shows(LayerId::Frustums) && !scene.shows(LayerId::Path));
    assert!(scene.wireframe);
    // Flagged, not rebuilt: the hidden layers keep their primitives.
    assert_eq!(
        scene.segments_of(LayerId::Frustums),
        before.segments_of(LayerId::Frustums)
    );
    assert!(!scene.segments_of(LayerId::Path).is_empty());
    // A plan made while they are hidden has them too, so showing them again
    // needs no rebuild either.
    assert!(s.replan());
    let hidden = s.scene.clone().expect("a scene");
    assert!(!hidden.shows(LayerId::Path));
    assert_eq!(
        hidden.segments_of(LayerId::Path).len(),
        before.segments_of(LayerId::Path).len()
    );
    o.visible[LayerId::Path] = true;
    s.set_scene_options(o);
    assert!(s.scene.as_ref().unwrap().shows(LayerId::Path));
    assert_eq!(
        s.scene.as_ref().unwrap().segments_of(LayerId::Path),
        hidden.segments_of(LayerId::Path)
    );
}

/// A one-record Polygon shapefile of the clockwise square `[x0, y0, x1, y1]`
/// (the spec's outer-ring winding), written by hand.
fn square_shp(path: &std::path::Path, b: [f64; 4]) {
    let ring = [
        [b[0], b[1]],
        [b[0], b[3]],
        [b[2], b[3]],
        [b[2], b[1]],
        [b[0], b[1]],
    ];
    let mut content = Vec::new();
    content.extend(5i32.to_le_bytes());
    for v in b {
        content.extend(v.to_le_bytes());
    }
    content.extend(1i32.to_le_bytes());
    content.extend((ring.len() as i32).to_le_bytes());
    content.extend(0i32.to_le_bytes());
    for p in ring {
        content.extend(p[0].to_le_bytes());
        content.extend(p[1].to_le_bytes());
    }
    let total = 100 + 8 + content.len();
    let mut f = Vec::new();
    f.extend(9994i32.to_be_bytes());
    f.extend([0u8; 20]);
    f.extend(((total / 2) as i32).to_be_bytes());
    f.extend(1000i32.to_le_bytes());
    f.extend(5i32.to_le_bytes());
    for v in b {
        f.extend(v.to_le_bytes());
    }
    f.extend([0u8; 32]);
    f.extend(1i32.to_be_bytes());
    f.extend(((content.len() / 2) as i32).to_be_bytes());
    f.extend(content);
    std::fs::write(path, f).unwrap();
}

/// A shapefile read with warnings (no `.prj`, no `.shx`/`.dbf`) opens as the
/// area and keeps the reader's warnings for the panel; the next clean file
/// clears them.
#[test]
fn area_file_warnings_reach_the_viewer() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let c = s.area.centroid();
    let dir = tempfile::tempdir().unwrap();
    let shp = dir.path().join("survey.shp");
    square_shp(&shp, [c[0] - 40.0, c[1] - 40.0, c[0] + 40.0, c[1] + 40.0]);
    assert!(s.load_area(&shp), "{:?}", s.error);
    assert!((s.plan.as_ref().unwrap().stats.area_m2 - 6400.0).abs() < 1.0);
    assert!(
        s.area_warnings.iter().any(|w| w.contains(".prj")),
        "{:?}",
        s.area_warnings
    );
    let csv = dir.path().join("a.csv");
    let square = |d: f64| {
        format!(
            "x,y\n{},{}\n{},{}\n{},{}\n",
            c[0] - d,
            c[1] - d,
            c[0] + d,
            c[1] - d,
            c[0],
            c[1] + d
        )
    };
    std::fs::write(&csv, square(50.0)).unwrap();
    assert!(s.load_area(&csv), "{:?}", s.error);
    assert!(s.area_warnings.is_empty(), "{:?}", s.area_warnings);
}
