//! The viewer's logic without a window: parameter changes re-plan, bad files
//! leave the old DEM in place with a message, and clicks draw the area.

use std::path::Path;
use std::time::{Duration, Instant};

use std::sync::Arc;

use terracover::app::ViewerState;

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
    assert!(s.load_dem(&fixture("dem/bt_f64.tif")), "{:?}", s.error);
    assert!(s.error.is_none());
    assert!(s.dem.source.contains("bt_f64"));
    assert!(s.plan.is_some());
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
    assert!(!scene_before.centres.is_empty() && !scene_before.air.is_empty());
    assert!(!scene_before.polygon.is_empty() && scene_before.show_terrain);
    let mut o = s.scene_options.clone();
    o.terrain = false;
    o.polygon = false;
    o.centres = false;
    o.air = false;
    let v0 = s.scene_version;
    s.set_scene_options(o);
    let scene = s.scene.clone().expect("a scene");
    assert!(s.scene_version > v0, "the window must re-upload");
    assert!(scene.centres.is_empty() && scene.air.is_empty() && scene.polygon.is_empty());
    assert!(!scene.show_terrain);
    // The path stays, the bounds (and so the view presets) do not move, and
    // the plan is the same plan, not a new one.
    assert_eq!(scene.path.len(), scene_before.path.len());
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
    let changed = scene
        .terrain
        .vertices
        .iter()
        .zip(&heights)
        .filter(|(v, h)| v.colour != **h)
        .count();
    assert!(changed > 100, "only {changed} vertices recoloured");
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
        Err(e) => assert!(e.contains("limit") && e.contains("split"), "{e}"),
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
    assert!(e.contains("no/such/dir"), "{e}");
}

#[test]
fn saved_plan_reads_back_with_its_coverage() {
    let mut s = ViewerState::bundled().expect("bundled state");
    s.analyse();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    s.save_plan(&out).expect("saved");
    let text = std::fs::read_to_string(&out).unwrap();
    let back = terracover::plan::Plan::from_json(&text, "p.json").expect("a plan file");
    let shown = s.plan.clone().expect("plan");
    assert_eq!(back.waypoints, shown.waypoints);
    let cov = back.coverage.expect("the coverage is saved with it");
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
    o.air = false;
    s.set_scene_options(o);
    let t0 = Instant::now();
    while s.busy() && t0.elapsed() < Duration::from_secs(60) {
        s.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    let plan = s.plan.clone().expect("plan");
    assert_eq!(plan.params.side_overlap, 0.7, "the new plan is shown");
    let scene = s.scene.as_ref().expect("scene");
    assert!(scene.air.is_empty(), "the toggle was lost");
    assert_eq!(scene.centres.len(), plan.waypoints.len());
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
    assert!(e.contains("refused"), "{e}");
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
    o.air = false;
    s.set_scene_options(o);
    s.set_overlay(Some(OverlayKind::Overlap));
    s.set_overlay(None);
    let scene = s.scene.clone().expect("scene");
    assert!(scene.air.is_empty());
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
