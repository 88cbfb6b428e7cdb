//! The panels driven through egui itself, with no window: pointer events go
//! into a headless egui context running [`Panels::show`], and what the panels
//! report changed goes into a [`ViewerState`], as the window does.
#![cfg(feature = "gpu")]

use egui::{Event, Pos2, RawInput, Rect};
use terracover::analysis::raster::OverlayKind;
use terracover::app::ViewerState;
use terracover::render::ViewPreset;
use terracover::scene::LayerId;
use terracover::ui::{Changed, Panels};

/// One egui frame of the panels with `events`; returns what changed.
fn frame(ctx: &egui::Context, panels: &mut Panels, events: Vec<Event>) -> Changed {
    let input = RawInput {
        // Tall enough that every section is on screen, unscrolled.
        screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1000.0, 2400.0))),
        events,
        ..Default::default()
    };
    let mut ch = Changed::default();
    let mut out = ctx.run_ui(input, |ui| {
        let c = panels.show(ui);
        ch.plan |= c.plan;
        ch.scene |= c.scene;
        ch.overlay |= c.overlay;
        ch.view |= c.view;
    });
    // No painter here: drop the font atlas updates on purpose.
    out.textures_delta.clear();
    ch
}

fn button(pos: Pos2, pressed: bool) -> Event {
    Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: Default::default(),
    }
}

/// Clicks the widget drawn under `key`; returns what changed over the frames.
fn click(ctx: &egui::Context, panels: &mut Panels, key: &str) -> Changed {
    let at = panels
        .rects
        .get(key)
        .unwrap_or_else(|| panic!("no widget {key:?}; have {:?}", panels.rects.keys()))
        .center();
    let mut ch = frame(ctx, panels, vec![Event::PointerMoved(at), button(at, true)]);
    let c = frame(ctx, panels, vec![button(at, false)]);
    ch.plan |= c.plan;
    ch.scene |= c.scene;
    ch.overlay |= c.overlay;
    ch
}

fn setup() -> (ViewerState, Panels, egui::Context) {
    let s = ViewerState::bundled().expect("bundled state");
    let plan = s.plan.clone().expect("a plan");
    let panels = Panels::new(&plan, &s.scene_options, true, ViewPreset::Iso);
    let ctx = egui::Context::default();
    (s, panels, ctx)
}

#[test]
fn dragging_the_side_overlap_slider_re_plans() {
    let (mut s, mut panels, ctx) = setup();
    frame(&ctx, &mut panels, vec![]);
    let r = *panels.rects.get("side overlap").expect("slider drawn");
    let before = s.plan.clone().expect("plan");
    let v0 = panels.params.overlap.side;
    // Press on the slider's handle region and drag towards its right end.
    let a = Pos2::new(r.min.x + 0.5 * r.width() * 0.5, r.center().y);
    let b = Pos2::new(r.min.x + 0.5 * r.width() * 0.95, r.center().y);
    let mut changed = frame(
        &ctx,
        &mut panels,
        vec![Event::PointerMoved(a), button(a, true)],
    );
    for k in 1..=5 {
        let p = a + (b - a) * (k as f32 / 5.0);
        changed.plan |= frame(&ctx, &mut panels, vec![Event::PointerMoved(p)]).plan;
    }
    changed.plan |= frame(&ctx, &mut panels, vec![button(b, false)]).plan;
    assert!(changed.plan, "the drag reported no plan change");
    assert!(
        panels.params.overlap.side > v0 + 0.1,
        "side overlap {v0} → {}",
        panels.params.overlap.side
    );
    // What the window does with it.
    s.set_params(panels.params.clone());
    assert!(s.replan());
    let after = s.plan.clone().expect("plan");
    assert!(
        after.stats.lines > before.stats.lines,
        "lines {} → {}",
        before.stats.lines,
        after.stats.lines
    );
}

#[test]
fn display_checkboxes_hide_layers_without_re_planning() {
    let (mut s, mut panels, ctx) = setup();
    frame(&ctx, &mut panels, vec![]);
    for key in ["air points", "centres", "polygon", "terrain"] {
        let ch = click(&ctx, &mut panels, key);
        assert!(ch.scene && !ch.plan, "{key}: {ch:?}");
    }
    let d = panels.display;
    let hidden = [
        LayerId::Air,
        LayerId::Centres,
        LayerId::Polygon,
        LayerId::Terrain,
    ];
    assert!(hidden.iter().all(|&id| !d.layers[id]), "{d:?}");
    assert!(d.layers[LayerId::Path], "the path was not touched");
    let waypoints = s.plan.clone().expect("plan").waypoints;
    s.set_scene_options(panels.scene_options(&s.scene_options));
    let scene = s.scene.clone().expect("scene");
    assert!(hidden.iter().all(|&id| !scene.shows(id)));
    assert!(scene.shows(LayerId::Path) && !scene.segments_of(LayerId::Path).is_empty());
    assert_eq!(s.plan.clone().expect("plan").waypoints, waypoints);
    // And back on.
    click(&ctx, &mut panels, "air points");
    s.set_scene_options(panels.scene_options(&s.scene_options));
    let scene = s.scene.clone().expect("scene");
    assert!(scene.shows(LayerId::Air));
    assert_eq!(scene.points_of(LayerId::Air).len(), waypoints.len());
}

#[test]
fn heat_map_buttons_choose_the_overlay() {
    let (mut s, mut panels, ctx) = setup();
    frame(&ctx, &mut panels, vec![]);
    let ch = click(&ctx, &mut panels, "heat map: overlap");
    assert!(ch.overlay && !ch.plan, "{ch:?}");
    assert_eq!(panels.display.overlay, Some(OverlayKind::Overlap));
    s.set_overlay(panels.display.overlay);
    s.analyse();
    assert!(matches!(
        s.scene.as_ref().expect("scene").legend,
        terracover::scene::Legend::Map { .. }
    ));
    click(&ctx, &mut panels, "heat map: none");
    assert_eq!(panels.display.overlay, None);
}

/// All the text one frame of the panels paints.
fn painted_text(ctx: &egui::Context, panels: &mut Panels) -> String {
    fn walk(s: &egui::Shape, out: &mut String) {
        match s {
            egui::Shape::Text(t) => {
                out.push_str(t.galley.text());
                out.push('\n');
            }
            egui::Shape::Vec(v) => v.iter().for_each(|s| walk(s, out)),
            _ => {}
        }
    }
    let input = RawInput {
        screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1000.0, 2400.0))),
        ..Default::default()
    };
    let mut out = ctx.run_ui(input, |ui| {
        panels.show(ui);
    });
    out.textures_delta.clear();
    let mut text = String::new();
    for c in &out.shapes {
        walk(&c.shape, &mut text);
    }
    text
}

#[test]
fn statistics_show_the_no_fly_check_and_the_area_not_coverable() {
    let (mut s, _, ctx) = setup();
    let zones = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/geo/nofly_road.geojson");
    assert!(s.load_zones(&zones), "{:?}", s.error);
    assert!(s.analyse());
    let plan = s.plan.clone().unwrap();
    let report = s.coverage.as_ref().unwrap().report.clone();
    let nf = report.no_fly.clone().expect("a no-fly report");
    let mut panels = Panels::new(&plan, &s.scene_options, true, ViewPreset::Iso);
    panels.info.coverage = Some(report);
    // Two frames: egui lays out new grids on the second.
    painted_text(&ctx, &mut panels);
    let text = painted_text(&ctx, &mut panels);
    assert!(text.contains("no-fly check"), "{text}");
    let ok = format!("ok: {} segments, none enters a zone", nf.segments_checked);
    assert!(text.contains(&ok), "{text}");
    let area = format!("{:.0} m²", nf.not_coverable_m2);
    assert!(
        nf.not_coverable_m2 > 0.0 && text.contains(&area),
        "{area} in {text}"
    );
    assert!(text.contains("2 (1 at the flown altitudes)"), "{text}");
}
