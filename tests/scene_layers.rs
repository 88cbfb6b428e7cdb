//! The scene as a list of layers: a layer is drawn by its kind alone, and
//! the display panel lists its toggle because it is in `scene::LAYERS`. So
//! a new drawn layer (a no-fly polygon, a fence) touches its producer, the
//! layer list and its label, and neither the renderer nor the panel.

mod render_common;

use render_common::flat;
use terracover::scene::{self, LayerId, SceneOptions};

#[test]
fn every_toggle_comes_from_the_layer_table() {
    // The panel's toggles are the table's rows with a toggle of their own,
    // by their labels; the zones' volumes go with the polygon.
    let labels: Vec<&str> = LayerId::toggles().map(LayerId::label).collect();
    assert_eq!(labels.len(), scene::LAYERS.len() - 1);
    assert!(labels.contains(&"cells") && labels.contains(&"air points"));
    assert!(!labels.contains(&LayerId::Zones.label()));
    // A scene has one layer of each id, in draw order, each of its kind.
    let (plan, terrain) = flat();
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    assert_eq!(s.layers.len(), scene::LAYERS.len());
    let ranks: Vec<u8> = s.layers.iter().map(|l| l.id.info().draw_rank).collect();
    assert!(ranks.windows(2).all(|w| w[0] < w[1]), "{ranks:?}");
    for l in &s.layers {
        assert_eq!(l.data.kind(), l.id.kind(), "{:?}", l.id);
    }
}

#[cfg(feature = "gpu")]
mod drawn {
    use std::sync::Mutex;

    use super::*;
    use terracover::headless::{CameraSpec, HeadlessOptions};
    use terracover::render::{FrameOptions, ViewPreset};
    use terracover::scene::{LayerData, Scene, Segment, Visibility};

    /// One GPU test at a time (llvmpipe is slow enough with one).
    static GPU: Mutex<()> = Mutex::new(());

    /// A horizontal bar of `colour` across local (x0..x1, y), just above the terrain.
    fn bar(scene: &Scene, x: [f32; 2], y: f32, colour: [f32; 4]) -> Vec<Segment> {
        let z = scene.bounds.max[2] + 1.0;
        (0..5)
            .map(|k| {
                let dy = y + k as f32 * 2.0;
                Segment {
                    a: [x[0], dy, z],
                    b: [x[1], dy, z],
                    colour_a: colour,
                    colour_b: colour,
                    width_px: 8.0,
                }
            })
            .collect()
    }

    /// Pixels within 40 of `c` (0–255) in every channel.
    fn count(rgba: &[u8], c: [u8; 3]) -> usize {
        rgba.chunks(4)
            .filter(|p| (0..3).all(|k| p[k].abs_diff(c[k]) <= 40))
            .count()
    }

    fn top_view(scene: SceneOptions) -> HeadlessOptions {
        HeadlessOptions {
            width: 320,
            height: 240,
            camera: CameraSpec::Preset(ViewPreset::Top),
            ui: false,
            overlay: false,
            frame: FrameOptions {
                deterministic: true,
                ..Default::default()
            },
            scene,
        }
    }

    #[test]
    fn the_display_panel_shows_a_toggle_per_layer_label() {
        use terracover::ui::Panels;
        let (plan, _) = flat();
        let mut panels = Panels::new(&plan, &SceneOptions::default(), true, ViewPreset::Iso);
        let ctx = egui::Context::default();
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(1000.0, 2400.0),
            )),
            ..Default::default()
        };
        let mut out = ctx.run_ui(input, |ui| {
            panels.show(ui);
        });
        out.textures_delta.clear();
        fn texts(shape: &egui::Shape, out: &mut Vec<String>) {
            match shape {
                egui::Shape::Text(t) => out.push(t.galley.text().to_string()),
                egui::Shape::Vec(v) => v.iter().for_each(|s| texts(s, out)),
                _ => {}
            }
        }
        let mut shown = Vec::new();
        for c in &out.shapes {
            texts(&c.shape, &mut shown);
        }
        for id in LayerId::toggles() {
            assert!(
                shown.iter().any(|t| t == id.label()),
                "no toggle {:?} in the panel",
                id.label()
            );
        }
    }

    #[test]
    fn a_segments_layer_draws_by_its_kind_alone() {
        let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
        let Some(mut hl) = render_common::snapshot::headless() else {
            return;
        };
        let (plan, terrain) = flat();
        // Only the terrain and one segments layer, whose producer here is the
        // test: a magenta fence the renderer has never heard of.
        let opts = top_view(SceneOptions {
            mesh_resolution: 64,
            visible: Visibility::only(&[LayerId::Terrain, LayerId::Cells]),
            ..SceneOptions::default()
        });
        let mut s = scene::build(&plan, &terrain, &opts.scene);
        let fence = bar(&s, [-40.0, 40.0], 0.0, [1.0, 0.0, 1.0, 1.0]);
        s.layer_mut(LayerId::Cells).data = LayerData::Segments(fence);
        let on = hl.render(&plan, &s, &opts).expect("render");
        let magenta = count(&on.image.rgba, [255, 0, 255]);
        assert!(magenta > 200, "the fence is drawn: {magenta} px");
        // Its toggle hides it.
        s.layer_mut(LayerId::Cells).visible = false;
        let off = hl.render(&plan, &s, &opts).expect("render");
        assert_eq!(count(&off.image.rgba, [255, 0, 255]), 0);
    }

    #[test]
    fn thinned_frustums_still_draw_the_obstacles_and_zones() {
        // The frustums thinned per view once took a path of their own that
        // dropped the layers drawn beside them.
        let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
        let Some(mut hl) = render_common::snapshot::headless() else {
            return;
        };
        let (plan, terrain) = flat();
        let opts = top_view(SceneOptions {
            mesh_resolution: 64,
            ..SceneOptions::default()
        });
        let mut s = scene::build(&plan, &terrain, &opts.scene);
        assert!(!s.frustum_groups.is_empty(), "the frustums are thinnable");
        let cyan = bar(&s, [-60.0, -20.0], -10.0, [0.0, 1.0, 1.0, 1.0]);
        let magenta = bar(&s, [20.0, 60.0], -10.0, [1.0, 0.0, 1.0, 1.0]);
        s.layer_mut(LayerId::Obstacles).data = LayerData::Segments(cyan);
        s.layer_mut(LayerId::Zones).data = LayerData::Segments(magenta);
        let shot = hl.render(&plan, &s, &opts).expect("render");
        assert!(
            !shot.frustums_drawn.is_empty(),
            "drawn through the thinning"
        );
        let (c, m) = (
            count(&shot.image.rgba, [0, 255, 255]),
            count(&shot.image.rgba, [255, 0, 255]),
        );
        assert!(c > 100 && m > 100, "obstacles {c} px, zones {m} px");
    }

    #[test]
    fn the_photos_points_thin_to_a_regular_subset_and_keep_the_selected_one() {
        let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
        let Some(mut hl) = render_common::snapshot::headless() else {
            return;
        };
        let (plan, terrain) = flat();
        let opts = top_view(SceneOptions {
            mesh_resolution: 64,
            visible: Visibility::only(&[LayerId::Terrain, LayerId::Air]),
            ..SceneOptions::default()
        });
        let s = scene::build(&plan, &terrain, &opts.scene);
        let blue = |p: [u8; 4]| p[2] > 170 && p[0] < 90 && p[1] < 150;
        let drawn_at = |shot: &terracover::headless::Rendered, w: usize| {
            let [x, y] = shot
                .project_world(&s, plan.waypoints[w].air)
                .expect("in view");
            blue(shot.image.pixel(x as u32, y as u32))
        };
        let n = plan.waypoints.len();
        let all = hl.render(&plan, &s, &opts).expect("render");
        assert!((0..n).all(|w| drawn_at(&all, w)), "unthinned, every photo");
        // Asked to keep points farther apart than the area is wide: the
        // coarsest stride, the prefix of the photo order only.
        hl.renderer.point_gap_px = 1e4;
        let thin = hl.render(&plan, &s, &opts).expect("render");
        let order = &s.photo_order;
        let kept = order.prefix[scene::POINT_LEVELS] as usize;
        assert!(kept >= 1 && kept < n / 4, "{kept} of {n}");
        for (r, &w) in order.order.iter().enumerate() {
            assert_eq!(
                drawn_at(&thin, w as usize),
                r < kept,
                "photo {w} (rank {r})"
            );
        }
        // The photo selected (and its neighbours in flight order) show at any stride.
        let k = order.order[n - 1] as usize;
        hl.renderer.frustum_keep = vec![k];
        let sel = hl.render(&plan, &s, &opts).expect("render");
        assert!(drawn_at(&sel, k));
        assert!(!drawn_at(&thin, k));
    }
}
