//! Both viewer panels driven through egui itself with egui_kittest: widgets
//! are found by their label (AccessKit), the pointer drags the sliders and
//! clicks the toggles, and what they ask for goes into the [`ViewerState`]
//! the same way the window does it ([`Panes::show`]). The re-plan runs on
//! the planner thread; the tests wait for it through the state
//! ([`ViewerState::wait_for_plan`]). The last test takes a snapshot image of
//! both panels (tests/snapshots/viewer_panels.png).
#![cfg(feature = "gpu")]

use std::time::Duration;

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use terracover::analysis::raster::OverlayKind;
use terracover::app::panes::Panes;
use terracover::app::ViewerState;
use terracover::plan::Direction;
use terracover::scene::LayerId;
use terracover::ui::tools::Action;

const WAIT: Duration = Duration::from_secs(120);

/// The viewer's panels over the bundled state, planning in the background,
/// with the actions the panels left to the window.
struct Viewer {
    panes: Panes,
    window: Vec<Action>,
}

fn harness<'a>(size: [f32; 2]) -> Harness<'a, Viewer> {
    let mut state = ViewerState::bundled().expect("bundled state");
    state.start_background();
    let viewer = Viewer {
        panes: Panes::new(state).expect("panes"),
        window: Vec::new(),
    };
    Harness::builder()
        .with_size(size)
        // egui's default fonts have no "⚠" (the warnings' sign): the viewer
        // draws it as a box too, so a missing glyph is no failure here.
        .allow_missing_glyphs()
        .build_ui_state(
            |ui, v: &mut Viewer| {
                v.panes.state.poll();
                let shown = v.panes.show(ui, None);
                v.window.extend(shown.actions);
            },
            viewer,
        )
}

/// Tall enough that both panels show every section unscrolled.
fn tall<'a>() -> Harness<'a, Viewer> {
    harness([1000.0, 1800.0])
}

/// A few frames: the analysis spinner keeps egui repainting, so
/// [`Harness::run`] would never settle.
fn frames(h: &mut Harness<'_, Viewer>) {
    h.run_steps(3);
}

/// Waits for the planner, then runs frames so the panels show the new plan.
fn settle(h: &mut Harness<'_, Viewer>) {
    assert!(h.state_mut().panes.state.wait_for_plan(WAIT), "no plan");
    frames(h);
}

/// Drags the slider labelled `label` from `from` to `to` (fractions of its
/// width), through egui's pointer events.
fn drag_slider(h: &mut Harness<'_, Viewer>, label: &str, from: f32, to: f32) {
    let r = h.get_by_role_and_label(Role::Slider, label).rect();
    // The rail is the left part of the widget (the value field follows it).
    let rail = r.width().min(h.ctx.global_style().spacing.slider_width);
    let at = |f: f32| egui::pos2(r.min.x + rail * f, r.center().y);
    h.hover_at(at(from));
    h.drag_at(at(from));
    frames(h);
    for k in 1..=5 {
        h.hover_at(at(from + (to - from) * k as f32 / 5.0));
        frames(h);
    }
    h.drop_at(at(to));
    frames(h);
}

#[test]
fn dragging_the_side_overlap_slider_re_plans_and_the_statistics_follow() {
    let mut h = tall();
    frames(&mut h);
    let before = h.state().panes.state.plan.clone().expect("plan");
    drag_slider(&mut h, "side overlap", 0.5, 0.95);
    let side = h.state().panes.panels.params.overlap.side;
    assert!(
        side > before.params.side_overlap + 0.1,
        "side overlap {} → {side}",
        before.params.side_overlap
    );
    settle(&mut h);
    let s = &h.state().panes.state;
    let after = s.plan.clone().expect("plan");
    assert!((after.params.side_overlap - side).abs() < 1e-9);
    assert!(
        after.stats.lines > before.stats.lines,
        "lines {} → {}",
        before.stats.lines,
        after.stats.lines
    );
    // The left panel's statistics show the new plan.
    assert_eq!(h.state().panes.panels.info.stats, after.stats);
    let waypoints = after.stats.waypoints.to_string();
    assert!(
        h.query_all_by_label(&waypoints).next().is_some(),
        "no label {waypoints} in the panels"
    );
}

#[test]
fn dragging_the_distance_slider_changes_the_gsd_and_the_plan() {
    let mut h = tall();
    frames(&mut h);
    let before = h.state().panes.state.plan.clone().expect("plan");
    // Logarithmic over 2–200 m: a drag to the left brings the camera closer.
    drag_slider(&mut h, "distance d", 0.6, 0.3);
    settle(&mut h);
    let after = h.state().panes.state.plan.clone().expect("plan");
    assert!(
        after.params.distance_m < before.params.distance_m,
        "distance {} → {}",
        before.params.distance_m,
        after.params.distance_m
    );
    assert!(after.params.gsd_cm < before.params.gsd_cm);
    assert!(after.stats.waypoints > before.stats.waypoints);
}

#[test]
fn display_checkboxes_hide_layers_without_re_planning() {
    let mut h = tall();
    frames(&mut h);
    let waypoints = h.state().panes.state.plan.clone().expect("plan").waypoints;
    for label in ["air points", "centres", "polygon", "terrain"] {
        h.get_by_role_and_label(Role::CheckBox, label).click();
        frames(&mut h);
    }
    let v = h.state();
    let d = v.panes.panels.display;
    let hidden = [
        LayerId::Air,
        LayerId::Centres,
        LayerId::Polygon,
        LayerId::Terrain,
    ];
    assert!(hidden.iter().all(|&id| !d.layers[id]), "{d:?}");
    assert!(d.layers[LayerId::Path], "the path was not touched");
    let s = &v.panes.state;
    assert!(!s.busy(), "a display toggle re-planned");
    let scene = s.scene.clone().expect("scene");
    assert!(hidden.iter().all(|&id| !scene.shows(id)));
    assert!(scene.shows(LayerId::Path) && !scene.segments_of(LayerId::Path).is_empty());
    assert_eq!(s.plan.clone().expect("plan").waypoints, waypoints);
    // And back on.
    h.get_by_role_and_label(Role::CheckBox, "air points")
        .click();
    frames(&mut h);
    let scene = h.state().panes.state.scene.clone().expect("scene");
    assert!(scene.shows(LayerId::Air));
    assert_eq!(scene.points_of(LayerId::Air).len(), waypoints.len());
}

#[test]
fn heat_map_buttons_choose_the_overlay() {
    let mut h = tall();
    frames(&mut h);
    h.get_by_label("overlap").click();
    frames(&mut h);
    assert_eq!(h.state().panes.state.overlay(), Some(OverlayKind::Overlap));
    assert!(h.state_mut().panes.state.wait_for_analysis(WAIT));
    frames(&mut h);
    assert!(matches!(
        h.state().panes.state.scene.as_ref().expect("scene").legend,
        terracover::scene::Legend::Map { .. }
    ));
    // The analysis is in the statistics now.
    assert!(h.query_by_label("reconstruction est.").is_some());
    h.get_by_label("none").click();
    frames(&mut h);
    assert_eq!(h.state().panes.state.overlay(), None);
}

#[test]
fn the_manual_bearing_turns_the_lines() {
    let mut h = tall();
    frames(&mut h);
    let before = h.state().panes.state.plan.clone().expect("plan");
    h.get_by_role_and_label(Role::CheckBox, "manual bearing")
        .click();
    frames(&mut h);
    drag_slider(&mut h, "bearing", 0.1, 0.6);
    settle(&mut h);
    let after = h.state().panes.state.plan.clone().expect("plan");
    let Direction::Bearing(b) = after.params().direction else {
        panic!(
            "still the optimal direction: {:?}",
            after.params().direction
        );
    };
    let bearing = after.cells[0].line_bearing_deg;
    assert!(
        (bearing - b).abs() < 1e-6,
        "lines at {bearing}°, asked {b}°"
    );
    assert!((bearing - before.cells[0].line_bearing_deg).abs() > 5.0);
}

#[test]
fn the_tools_panel_draws_and_clears_an_area_and_leaves_the_camera_to_the_window() {
    let mut h = tall();
    frames(&mut h);
    h.get_by_label("draw").click();
    frames(&mut h);
    assert!(h.state().panes.state.draft.is_some());
    assert!(h.query_by_label("needs at least 3 vertices").is_some());
    h.get_by_label("clear").click();
    frames(&mut h);
    assert!(h.state().panes.state.draft.is_none());
    // Drawing leaves the photo view: the window is told.
    assert!(h.state().window.contains(&Action::StartDrawing));
    h.get_by_label("frame the area").click();
    frames(&mut h);
    assert!(h.state().window.contains(&Action::FrameArea));
}

#[test]
fn export_from_the_tools_panel_refuses_over_the_item_limit_then_splits() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mission.waypoints");
    let mut h = tall();
    h.state_mut().panes.tools.export.path = out.display().to_string();
    frames(&mut h);
    h.get_by_label("export").click();
    frames(&mut h);
    // The bundled plan is over the 700-item limit: refused, nothing written.
    let msg = h.state().panes.tools.message.clone().unwrap_or_default();
    assert!(
        // The core names the parameter, not a CLI flag (issue 13).
        msg.starts_with("⚠ export:") && msg.contains("max_items") && msg.contains("split it"),
        "{msg}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    assert!(h.query_by_label(&msg).is_some(), "the message is not shown");
    // Split, and export again.
    h.get_by_role_and_label(Role::CheckBox, "split over the item limit")
        .click();
    frames(&mut h);
    h.get_by_label("export").click();
    frames(&mut h);
    let msg = h.state().panes.tools.message.clone().unwrap_or_default();
    assert!(msg.starts_with("exported "), "{msg}");
    let files: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(files.len() >= 2, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(
            text.starts_with("QGC WPL 110"),
            "{}: {text:.40}",
            f.display()
        );
        assert!(
            msg.contains(&f.display().to_string()),
            "{msg} lacks {}",
            f.display()
        );
    }
}

#[test]
fn statistics_show_the_no_fly_check_and_the_area_not_coverable() {
    let mut h = tall();
    let zones = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/geo/nofly_road.geojson");
    {
        let s = &mut h.state_mut().panes.state;
        assert!(s.load_zones(&zones), "{:?}", s.error);
        assert!(s.wait_for_plan(WAIT));
        assert!(s.wait_for_analysis(WAIT));
    }
    frames(&mut h);
    let nf = h
        .state()
        .panes
        .state
        .coverage
        .as_ref()
        .and_then(|c| c.report.no_fly.clone())
        .expect("a no-fly report");
    assert!(h.query_by_label("no-fly check").is_some());
    let ok = format!("ok: {} segments, none enters a zone", nf.segments_checked);
    assert!(h.query_by_label(&ok).is_some(), "no label {ok:?}");
    let area = format!(
        "{:.0} m² ({:.2} ha) under zones",
        nf.not_coverable_m2,
        nf.not_coverable_m2 / 1e4
    );
    assert!(nf.not_coverable_m2 > 0.0 && h.query_by_label(&area).is_some());
    assert!(h.query_by_label("2 (1 at the flown altitudes)").is_some());
    // The tools panel lists the zones.
    let listed = h.state().panes.tools_view(None).zones;
    assert_eq!(listed.len(), 2, "{listed:?}");
    for z in &listed {
        assert!(
            h.query_by_label(z).is_some(),
            "no zone {z:?} in the tools panel"
        );
    }
}

/// Both panels as the viewer shows the bundled plan once analysed (the 3D
/// view between them is the window's). Rendered by kittest's wgpu renderer
/// (llvmpipe here). Analysed first, so no spinner turns in the picture.
#[test]
fn snapshot_of_both_panels() {
    let mut h = harness([600.0, 1000.0]);
    assert!(h.state_mut().panes.state.wait_for_analysis(WAIT));
    h.run();
    h.snapshot("viewer_panels");
}
