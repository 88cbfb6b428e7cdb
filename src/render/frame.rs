//! The frame uniform: what every pipeline reads at group 0, binding 0,
//! mirrored field by field by `struct Frame` in `shaders/frame.wgsl`
//! (tests/shaders.rs checks the offsets against naga's layout).

use bytemuck::{Pod, Zeroable};

/// One frame's camera, light, viewport and terrain style.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct FrameUniform {
    pub clip_from_world: [[f32; 4]; 4],
    pub view_from_world: [[f32; 4]; 4],
    pub clip_from_view: [[f32; 4]; 4],
    /// The eye (local metres), w = 1.
    pub eye: [f32; 4],
    /// xyz towards the sun, w ambient.
    pub sun: [f32; 4],
    /// width, height, 1/width, 1/height.
    pub viewport: [f32; 4],
    /// 1: hard edges and fixed parameters, for snapshots.
    pub deterministic: f32,
    /// How far points and lines are pulled towards the eye (m).
    pub pull_m: f32,
    /// Target pixels per displayed pixel: the sizes of discs and lines
    /// (given in displayed pixels) are scaled by it, so a frame rendered at
    /// a reduced resolution and shown enlarged draws them the same size.
    pub px_scale: f32,
    /// Contour interval (m), 0: none.
    pub contour_m: f32,
    /// The near plane's distance.
    pub near: f32,
    /// The terrain's lowest height (local).
    pub terrain_min_z: f32,
    /// The plan's point spacing (m, 0 = off).
    pub point_spacing_m: f32,
    /// Unused, as `_pad0`.
    pub _pad1: f32,
    /// The ground texture's rectangle: local x of its west edge, y of its
    /// north edge, 1 / its width, 1 / its height (metres).
    pub ground_rect: [f32; 4],
    /// The draped map's cells, as `ground_rect`; zero width: no map.
    pub drape_rect: [f32; 4],
    /// The survey polygon's mask that clips the map, as `ground_rect`.
    pub mask_rect: [f32; 4],
}

/// Every field's name and byte offset, in order: what the WGSL struct must
/// match (see tests/shaders.rs).
pub fn layout() -> Vec<(&'static str, usize)> {
    use std::mem::offset_of;
    macro_rules! fields {
        ($($f:ident),*) => { vec![$((stringify!($f), offset_of!(FrameUniform, $f))),*] };
    }
    fields!(
        clip_from_world,
        view_from_world,
        clip_from_view,
        eye,
        sun,
        viewport,
        deterministic,
        pull_m,
        px_scale,
        contour_m,
        near,
        terrain_min_z,
        point_spacing_m,
        _pad1,
        ground_rect,
        drape_rect,
        mask_rect
    )
}
