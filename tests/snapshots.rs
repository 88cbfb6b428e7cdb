//! Snapshot tests: small scenes rendered on GL / Mesa llvmpipe and compared
//! with the goldens in tests/snapshots/ (see render_common/snapshot.rs for
//! the rules and the tolerance).
#![cfg(feature = "gpu")]

mod render_common;

use std::sync::Mutex;

use render_common::snapshot::{check, headless};
use render_common::{bundled, flat, hill};
use terracover::headless::{CameraSpec, HeadlessOptions, Rendered};
use terracover::plan::{Plan, Terrain};
use terracover::render::{FrameOptions, ViewPreset};
use terracover::scene::{self, LayerId, Scene, SceneOptions, Visibility};

/// One GL context at a time: EGL on llvmpipe is not worth racing.
static GPU: Mutex<()> = Mutex::new(());

fn shoot(
    name: &str,
    plan: &Plan,
    terrain: &Terrain,
    view: ViewPreset,
    size: [u32; 2],
    ui: bool,
) -> Option<(Rendered, Scene)> {
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let mut hl = headless()?;
    let opts = HeadlessOptions {
        width: size[0],
        height: size[1],
        camera: CameraSpec::Preset(view),
        ui,
        overlay: true,
        frame: FrameOptions {
            deterministic: true,
            ..Default::default()
        },
        scene: SceneOptions {
            mesh_resolution: 128,
            ..SceneOptions::default()
        },
    };
    let scene = scene::build(plan, terrain, &opts.scene);
    let shot = hl.render(plan, &scene, &opts).expect("render");
    assert_eq!((shot.image.width, shot.image.height), (size[0], size[1]));
    check(name, &shot.image, &hl.gpu.describe());
    Some((shot, scene))
}

fn is_blue(p: [u8; 4]) -> bool {
    p[2] > 170 && p[0] < 90 && p[1] < 150
}

#[test]
fn flat_top() {
    let (plan, terrain) = flat();
    let Some((shot, scene)) = shoot(
        "flat_top",
        &plan,
        &terrain,
        ViewPreset::Top,
        [320, 240],
        false,
    ) else {
        return;
    };
    // Straight down, the air point hides its centre: each is a blue disc,
    // unless the legend's panel lies over it.
    let mut blue = 0;
    for w in &plan.waypoints {
        let [x, y] = shot
            .project_world(&scene, w.air)
            .expect("air point in view");
        let p = shot.image.pixel(x as u32, y as u32);
        blue += is_blue(p) as usize;
    }
    assert!(
        blue * 10 >= plan.waypoints.len() * 9,
        "{blue} of {} air points are blue",
        plan.waypoints.len()
    );
}

#[test]
fn flat_iso() {
    let (plan, terrain) = flat();
    shoot(
        "flat_iso",
        &plan,
        &terrain,
        ViewPreset::Iso,
        [320, 240],
        false,
    );
}

#[test]
fn hill_iso() {
    let (plan, terrain) = hill();
    shoot(
        "hill_iso",
        &plan,
        &terrain,
        ViewPreset::Iso,
        [320, 240],
        false,
    );
}

#[test]
fn hill_top() {
    let (plan, terrain) = hill();
    shoot(
        "hill_top",
        &plan,
        &terrain,
        ViewPreset::Top,
        [320, 240],
        false,
    );
}

#[test]
fn bundled_top() {
    let (plan, terrain) = bundled().expect("bundled plan");
    shoot(
        "bundled_top",
        &plan,
        &terrain,
        ViewPreset::Top,
        [320, 240],
        false,
    );
}

#[test]
fn bundled_iso() {
    let (plan, terrain) = bundled().expect("bundled plan");
    shoot(
        "bundled_iso",
        &plan,
        &terrain,
        ViewPreset::Iso,
        [320, 240],
        false,
    );
}

#[test]
fn bundled_ui() {
    let (plan, terrain) = bundled().expect("bundled plan");
    shoot(
        "bundled_ui",
        &plan,
        &terrain,
        ViewPreset::Iso,
        // Both panels (290 + 260 points) and the 3D view between them at
        // the 510 pixels it had beside the left panel alone.
        [1060, 480],
        true,
    );
}

/// Points behind a ridge are hidden: a wall between the eye and half the area.
#[test]
fn depth_hides_points_behind_a_ridge() {
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    // Flat ground with a 120 m ridge along y = 20, south of the area; looking
    // north from low down, the ridge hides the southern rows.
    let dem = render_common::synthetic_dem(40, 40, 10.0, |_, y| {
        100.0 + 120.0 * (-((y - 20.0) / 12.0).powi(2)).exp()
    });
    let area = terracover::geo::Polygon::new(vec![
        [60.0, 60.0],
        [330.0, 60.0],
        [330.0, 300.0],
        [60.0, 300.0],
    ])
    .unwrap();
    let terrain = Terrain::build(&dem, area, Default::default()).unwrap();
    let params = terracover::plan::PlanParams {
        distance_m: 40.0,
        ..Default::default()
    };
    let plan = terracover::plan::run(&terrain, &params).unwrap();
    let only_points = SceneOptions {
        visible: Visibility::default().without(&[
            LayerId::Frustums,
            LayerId::Footprints,
            LayerId::Path,
        ]),
        ..SceneOptions::default()
    };
    let scene = scene::build(&plan, &terrain, &only_points);
    let eye = [195.0, -150.0, 400.0];
    let target = [195.0, 200.0, 100.0];
    let opts = HeadlessOptions {
        width: 320,
        height: 240,
        camera: CameraSpec::Explicit {
            eye,
            target,
            fov_y_deg: 60.0,
        },
        overlay: false,
        ..HeadlessOptions::default()
    };
    let shot = hl.render(&plan, &scene, &opts).unwrap();
    if let Ok(p) = std::env::var("SAVE_DEPTH_SHOT") {
        terracover::headless::write_png(std::path::Path::new(&p), &shot.image).unwrap();
    }
    let (mut hidden, mut shown) = (0, 0);
    for w in &plan.waypoints {
        let Some([x, y]) = shot.project_world(&scene, w.footprint) else {
            continue;
        };
        // The sight line's least clearance over the terrain, short of the centre.
        let c = w.footprint;
        let len =
            ((c[0] - eye[0]).powi(2) + (c[1] - eye[1]).powi(2) + (c[2] - eye[2]).powi(2)).sqrt();
        let clearance = (1..1000)
            .map(|k| k as f64 / 1000.0)
            .filter(|t| t * len < len - 20.0)
            .filter_map(|t| {
                let p = [0, 1, 2].map(|i| eye[i] + t * (c[i] - eye[i]));
                terrain.surface.height_at(p[0], p[1]).map(|h| p[2] - h)
            })
            .fold(f64::INFINITY, f64::min);
        let red = {
            let p = shot.image.pixel(x as u32, y as u32);
            p[0] > 170 && p[1] < 80 && p[2] < 80
        };
        if clearance < -3.0 {
            assert!(!red, "centre {} behind the ridge is drawn", w.index);
            hidden += 1;
        } else if clearance > 3.0 && red {
            shown += 1;
        }
    }
    assert!(hidden > 0, "the fixture hides some centres");
    assert!(shown > 0, "the fixture shows some centres");
}

/// Seen from far, a dense plan's discs shrink to stay apart, so the terrain
/// shows between them; close up they keep their full size.
#[test]
fn dense_points_shrink_to_stay_apart() {
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    let (plan, terrain) = flat();
    let only_air = SceneOptions {
        visible: Visibility::default().without(&[
            LayerId::Frustums,
            LayerId::Footprints,
            LayerId::Path,
            LayerId::Polygon,
            LayerId::Centres,
        ]),
        ..SceneOptions::default()
    };
    let mut shoot = |scene: &Scene, height_m: f64| {
        let opts = HeadlessOptions {
            width: 320,
            height: 240,
            camera: CameraSpec::Explicit {
                eye: [150.0, 100.0, 100.0 + height_m],
                target: [150.0, 100.1, 100.0],
                fov_y_deg: 50.0,
            },
            overlay: false,
            ..HeadlessOptions::default()
        };
        hl.render(&plan, scene, &opts).expect("render").image.rgba
    };
    let scene = scene::build(&plan, &terrain, &only_air);
    assert!(scene.point_spacing_m > 1.0, "{}", scene.point_spacing_m);
    let mut unlimited = scene.clone();
    unlimited.point_spacing_m = 0.0;
    let mut bare = scene.clone();
    bare.layer_mut(LayerId::Air).visible = false;
    // Pixels the discs cover: those that differ from the render without them.
    let covered = |a: &[u8], b: &[u8]| a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count();
    // 16 m photo spacing: about 5 px apart from 800 m up (discs of 4 px, not 7), 20 px from 200 m.
    for (height, shrinks) in [(800.0, true), (200.0, false)] {
        let base = shoot(&bare, height);
        let limited = covered(&shoot(&scene, height), &base);
        let full = covered(&shoot(&unlimited, height), &base);
        assert!(limited > 0, "from {height} m the discs vanished");
        if shrinks {
            assert!(
                limited * 2 < full,
                "from {height} m: discs cover {limited} px with the limit, {full} without"
            );
        } else {
            assert!(
                (limited as f64 - full as f64).abs() <= 0.02 * full as f64,
                "from {height} m: {limited} vs {full} px"
            );
        }
    }
}

/// The viewer's camera view through a photo in the middle of the hill plan,
/// as `render --photo` and the window paint it: the frame outlined and the
/// margin dimmed, the neighbours' frustums faded in, the facts at the top left.
#[test]
fn hill_photo() {
    use terracover::app::photo_view::{render_headless, PhotoView};
    let (plan, terrain) = hill();
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    let opts = SceneOptions {
        mesh_resolution: 128,
        ..SceneOptions::default()
    };
    let scene = scene::build(&plan, &terrain, &opts);
    let k = plan.waypoints.len() / 2;
    let view = PhotoView::new(&plan, &terrain, &scene, k).expect("photo view");
    assert!(view.neighbours.len() >= 3, "{:?}", view.neighbours);
    let (w, h) = (640, 400);
    let frame = FrameOptions {
        deterministic: true,
        ..Default::default()
    };
    let img = render_headless(&mut hl, &scene, &view, w, h, frame).expect("render");
    assert_eq!((img.width, img.height), (w, h));
    check("hill_photo", &img, &hl.gpu.describe());
    // The photo's own footprint centre is the red disc in the middle.
    let p = img.pixel(w / 2, h / 2);
    assert!(p[0] > 170 && p[1] < 80 && p[2] < 80, "centre pixel {p:?}");
    // The frame's side edges are amber, and the margin beyond them darker than inside.
    let f = view.frame_px(w, h);
    let amber = |p: [u8; 4]| p[0] > 220 && p[1] > 160 && p[2] < 110;
    let y = (0.6 * h as f32) as u32;
    for x in [f[0], f[2]] {
        let hit = (x as u32 - 1..=x as u32 + 1).any(|x| amber(img.pixel(x, y)));
        assert!(hit, "no frame edge at x = {x}");
    }
    let lum = |p: [u8; 4]| p[0] as u32 + p[1] as u32 + p[2] as u32;
    let (outside, inside) = (img.pixel(f[0] as u32 - 6, y), img.pixel(f[0] as u32 + 6, y));
    assert!(lum(outside) < lum(inside), "{outside:?} vs {inside:?}");
}

/// A draped map stays inside the survey polygon and keeps crisp cells: over
/// the L-shaped hill area, a checkerboard map covering the whole terrain
/// (so unclipped it would show everywhere) is drawn only where the pixel's
/// ground point lies inside the polygon, and each cell shows its own colour
/// up to its edge (nearest cell, not blended with the next).
#[test]
fn heat_map_is_clipped_to_the_polygon_and_sharp() {
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    let (plan, terrain) = hill();
    let bare = SceneOptions {
        mesh_resolution: 128,
        visible: Visibility::only(&[LayerId::Terrain, LayerId::Obstacles]),
        ..SceneOptions::default()
    };
    let mut scene = scene::build(&plan, &terrain, &bare);
    let [x0, y0, x1, y1] = terrain.surface.domain_xy();
    let cell = 8.0;
    let (cols, rows) = (
        ((x1 - x0) / cell).ceil() as usize,
        ((y1 - y0) / cell).ceil() as usize,
    );
    let magenta = |c: usize, r: usize| (c + r).is_multiple_of(2);
    let rgba: Vec<u8> = (0..rows * cols)
        .flat_map(|k| {
            if magenta(k % cols, k / cols) {
                [255, 0, 255, 255]
            } else {
                [0, 255, 255, 255]
            }
        })
        .collect();
    scene::drape_grid(&mut scene, x0, y1, cell, cols, rows, &rgba);
    let (w, h) = (480u32, 360u32);
    let opts = HeadlessOptions {
        width: w,
        height: h,
        camera: CameraSpec::Preset(ViewPreset::Top),
        overlay: false,
        scene: bare,
        ..HeadlessOptions::default()
    };
    let shot = hl.render(&plan, &scene, &opts).unwrap();
    if let Ok(p) = std::env::var("SAVE_CLIP_SHOT") {
        terracover::headless::write_png(std::path::Path::new(&p), &shot.image).unwrap();
    }
    // Each pixel's ray, from the camera, to the terrain (world).
    let cam = &shot.camera;
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f32; 3], b: [f32; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let unit = |a: [f32; 3]| {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        a.map(|c| c / n)
    };
    let f = unit(sub(cam.target, cam.eye));
    let r = unit(cross(f, cam.up));
    let u = cross(r, f);
    let tan_v = (0.5 * cam.fov_y_deg.to_radians()).tan();
    let tan_h = tan_v * w as f32 / h as f32;
    let eye = scene.to_world(cam.eye);
    // The ground a pixel spans, metres: the tolerance at the edges.
    let px_m = {
        let d = ((eye[2] - terrain.surface.height_at(eye[0], eye[1]).unwrap_or(0.0)).abs()) as f32;
        2.0 * tan_v * d / h as f32
    } as f64;
    let (mut inside, mut outside, mut pure, mut checked_pure) = (0, 0, 0, 0);
    for py in (0..h).step_by(3) {
        for px in (0..w).step_by(3) {
            let sx = 2.0 * (px as f32 + 0.5) / w as f32 - 1.0;
            let sy = 1.0 - 2.0 * (py as f32 + 0.5) / h as f32;
            let d = unit([0, 1, 2].map(|k| f[k] + sx * tan_h * r[k] + sy * tan_v * u[k]));
            let d = d.map(|c| c as f64);
            let Some(g) = scene::ray_hit(&terrain.surface, eye, d, 1e5) else {
                continue;
            };
            let p = shot.image.pixel(px, py);
            let (rr, gg, bb) = (p[0] as i32, p[1] as i32, p[2] as i32);
            let is_magenta = rr > gg + 60 && bb > gg + 60;
            let is_cyan = gg > rr + 60 && bb > rr + 60;
            let q = [g[0], g[1]];
            let edge = terrain.area.distance_to_boundary(q);
            if edge < 2.0 * px_m {
                continue;
            }
            if terrain.area.contains(q) {
                assert!(
                    is_magenta || is_cyan,
                    "pixel ({px}, {py}) over {q:?}, inside, shows no map: {p:?}"
                );
                inside += 1;
                // Away from the cell's edges by two pixels, its own colour, unmixed.
                let (fc, fr) = ((g[0] - x0) / cell, (y1 - g[1]) / cell);
                let margin = 2.0 * px_m / cell;
                let near_edge = |t: f64| t.fract() < margin || t.fract() > 1.0 - margin;
                if !near_edge(fc) && !near_edge(fr) {
                    let want_magenta = magenta(fc as usize, fr as usize);
                    let own = if want_magenta {
                        is_magenta && gg * 5 < rr.min(bb)
                    } else {
                        is_cyan && rr * 5 < gg.min(bb)
                    };
                    assert!(own, "pixel ({px}, {py}) in cell ({fc:.2}, {fr:.2}): {p:?}");
                    checked_pure += 1;
                    pure += own as usize;
                }
            } else {
                assert!(
                    !is_magenta && !is_cyan,
                    "pixel ({px}, {py}) over {q:?}, outside the area, shows the map: {p:?}"
                );
                outside += 1;
            }
        }
    }
    assert!(
        inside > 500 && outside > 500,
        "inside {inside}, outside {outside}"
    );
    assert!(checked_pure > 100 && pure == checked_pure);
}

/// From afar the frustums thin to a regular subset, always with the photo
/// looked through and its neighbours; zoomed in, every one is drawn.
#[test]
fn frustums_thin_from_afar_and_all_show_close_up() {
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    let (plan, terrain) = hill();
    let opts = HeadlessOptions {
        width: 480,
        height: 360,
        camera: CameraSpec::Preset(ViewPreset::Iso),
        overlay: false,
        ..HeadlessOptions::default()
    };
    let scene = scene::build(&plan, &terrain, &opts.scene);
    let n = plan.waypoints.len();
    let sel = n / 2;
    hl.renderer.frustum_keep = vec![sel];
    let far = hl.render(&plan, &scene, &opts).unwrap();
    assert!(
        far.frustums_drawn.len() * 3 < n,
        "{} of {n} frustums from afar",
        far.frustums_drawn.len()
    );
    for k in [sel - 1, sel, sel + 1] {
        assert!(far.frustums_drawn.contains(&k), "photo {k} dropped");
    }
    // The same view, the same subset (snapshots stay stable).
    let again = hl.render(&plan, &scene, &opts).unwrap();
    assert_eq!(again.frustums_drawn, far.frustums_drawn);
    // A 10× zoom from the same eye: neighbours stand far apart on screen.
    let close = HeadlessOptions {
        camera: CameraSpec::Explicit {
            eye: scene.to_world(far.camera.eye),
            target: scene.to_world(far.camera.target),
            fov_y_deg: far.camera.fov_y_deg / 10.0,
        },
        ..opts.clone()
    };
    let near = hl.render(&plan, &scene, &close).unwrap();
    assert_eq!(
        near.frustums_drawn.len(),
        n,
        "close up every frustum is drawn"
    );
}

/// The overlap map draped on the hill, seen from the iso preset (no discs):
/// crisp cells inside the L-shaped polygon, the hill's shading through them,
/// and the height colours outside.
#[test]
fn hill_overlap_iso() {
    let (mut plan, terrain) = hill();
    let _guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let Some(mut hl) = headless() else { return };
    let opts = HeadlessOptions {
        width: 320,
        height: 240,
        camera: CameraSpec::Preset(ViewPreset::Iso),
        ui: false,
        overlay: true,
        frame: FrameOptions {
            deterministic: true,
            ..Default::default()
        },
        // The map is the subject: no discs over it.
        scene: SceneOptions {
            mesh_resolution: 128,
            visible: Visibility::default().without(&[LayerId::Centres, LayerId::Air]),
            ..SceneOptions::default()
        },
    };
    let a = terracover::analysis::analyze(&terrain, &mut plan, &Default::default()).unwrap();
    let mut scene = scene::build(&plan, &terrain, &opts.scene);
    let kind = terracover::analysis::raster::OverlayKind::Overlap;
    let (n, _) = scene::drape_coverage(&mut scene, &a.grid, kind);
    assert!(n > 0);
    let shot = hl.render(&plan, &scene, &opts).expect("render");
    check("hill_overlap_iso", &shot.image, &hl.gpu.describe());
}
