//! The terrain shader's switches (colour, contours, wireframe) are override
//! constants, one pipeline per combination (`render::renderer::TerrainVariant`):
//! each switch must still change the picture, turning it back must give the
//! same picture again, and a combination once compiled is reused.
#![cfg(feature = "gpu")]

mod render_common;

use render_common::hill;
use render_common::snapshot::headless;
use terracover::headless::{CameraSpec, HeadlessOptions, Image};
use terracover::render::{FrameOptions, TerrainColour, ViewPreset};
use terracover::scene::{self, SceneOptions};

fn options(frame: FrameOptions, wireframe: bool) -> HeadlessOptions {
    HeadlessOptions {
        width: 240,
        height: 160,
        camera: CameraSpec::Preset(ViewPreset::Iso),
        ui: false,
        overlay: false,
        frame: FrameOptions {
            deterministic: true,
            ..frame
        },
        scene: SceneOptions {
            mesh_resolution: 64,
            wireframe,
            ..SceneOptions::default()
        },
    }
}

/// Pixels of `a` and `b` that differ in any channel.
fn differing(a: &Image, b: &Image) -> usize {
    a.rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(p, q)| p != q)
        .count()
}

#[test]
fn each_terrain_switch_changes_the_picture_and_each_pipeline_is_compiled_once() {
    let Some(mut hl) = headless() else { return };
    let (plan, terrain) = hill();
    let mut shot = |frame: FrameOptions, wireframe: bool| {
        let o = options(frame, wireframe);
        let scene = scene::build(&plan, &terrain, &o.scene);
        let img = hl.render(&plan, &scene, &o).expect("render").image;
        (img, hl.renderer.terrain_pipelines())
    };
    let plain = FrameOptions::default();
    assert!(plain.contours, "the default draws contours");
    let (base, n0) = shot(plain, false);
    let (no_contours, n1) = shot(
        FrameOptions {
            contours: false,
            ..plain
        },
        false,
    );
    let (wire, n2) = shot(plain, true);
    let (texture, n3) = shot(
        FrameOptions {
            terrain_colour: TerrainColour::Texture,
            ..plain
        },
        false,
    );
    let (again, n4) = shot(plain, false);

    let px = (base.width * base.height) as usize;
    for (what, img) in [
        ("contours off", &no_contours),
        ("wireframe on", &wire),
        ("ground texture", &texture),
    ] {
        let d = differing(&base, img);
        // Contour lines and grid lines are thin; the texture recolours the terrain.
        assert!(d > px / 200, "{what}: only {d} of {px} pixels changed");
    }
    assert!(differing(&base, &texture) > px / 4);
    assert_eq!(
        differing(&base, &again),
        0,
        "the default again is the same picture"
    );
    // One pipeline per combination seen, none compiled twice.
    assert_eq!((n1, n2, n3), (n0 + 1, n0 + 2, n0 + 3));
    assert_eq!(n4, n3);
}
