//! The viewer's terrain level of detail (`scene::TerrainLod`): a frame drawn
//! while the view moves (half resolution, `render::VIEWER_MOTION_LOD_PX`)
//! sets up far fewer terrain triangles than a still one
//! (`render::VIEWER_LOD_PX`) and shows the same picture.
#![cfg(feature = "gpu")]

mod render_common;

use render_common::snapshot::headless;
use terracover::headless::Image;
use terracover::render::{
    RenderTarget, ViewCamera, ViewPreset, VIEWER_LOD_PX, VIEWER_MOTION_LOD_PX,
};
use terracover::scene::{self, LodView, TerrainLod};

#[test]
fn a_motion_frame_draws_coarser_terrain_and_the_same_picture() {
    let Some(mut hl) = headless() else { return };
    let (plan, terrain) = render_common::bundled().unwrap();
    let s = scene::build(&plan, &terrain, &Default::default());
    // The window's motion frame: a 1280 × 720 view drawn at half resolution.
    let (w, h) = (640, 360);
    let cam = ViewCamera::preset(ViewPreset::Iso, &s, w as f32 / h as f32);
    let lod = TerrainLod::build(&s.terrain);
    let triangles = |px: f32| {
        let m = hl.renderer.matrices(&cam, w, h);
        let v = LodView {
            eye: cam.eye,
            clip_from_world: m.clip_from_world,
            px_per_m_at_1m: 0.5 * h as f32 / (0.5 * cam.fov_y_deg.to_radians()).tan(),
            target_px: px,
        };
        lod.ranges(&lod.levels(&v))
            .iter()
            .map(|r| r.len())
            .sum::<usize>()
            / 3
    };
    let (still, moving) = (triangles(VIEWER_LOD_PX), triangles(VIEWER_MOTION_LOD_PX));
    assert!(
        moving * 2 < still,
        "{moving} terrain triangles while moving, {still} still"
    );
    hl.renderer.pixel_scale = 0.5;
    hl.renderer.options.deterministic = true;
    // Set before prepare, as the window does: the tiles' levels are uploaded with the mesh.
    hl.renderer.terrain_lod_px = VIEWER_LOD_PX;
    hl.renderer.prepare(&s);
    let target = RenderTarget::new(&hl.gpu.device, w, h).unwrap();
    let mut shot = |px: f32| {
        hl.renderer.terrain_lod_px = px;
        hl.renderer.render(&target, &cam);
        Image {
            width: w,
            height: h,
            rgba: target.read_rgba(&hl.gpu.device, &hl.gpu.queue).unwrap(),
        }
    };
    let (a, b) = (shot(VIEWER_LOD_PX), shot(VIEWER_MOTION_LOD_PX));
    let whole = shot(0.0);
    let differ = |p: &Image, q: &Image, tol: u8| {
        p.rgba
            .chunks_exact(4)
            .zip(q.rgba.chunks_exact(4))
            .filter(|(x, y)| x.iter().zip(*y).any(|(u, v)| u.abs_diff(*v) > tol))
            .count()
    };
    let n = (w * h) as usize;
    // The same picture within a shade or so, but for a few edge pixels.
    let d = differ(&a, &b, 8);
    assert!(
        d * 100 < n,
        "{d} of {n} pixels differ between the two levels"
    );
    // And the level of detail does change what is drawn (the test can fail).
    assert!(
        differ(&whole, &b, 0) > 0,
        "the coarse level drew the whole mesh"
    );
}
