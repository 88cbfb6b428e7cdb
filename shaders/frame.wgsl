// The frame uniform shared by every pipeline (group 0, binding 0), mirrored
// field by field by `render::FrameUniform` in Rust (tests/shaders.rs checks
// their offsets). Every other shader is appended to this file.

struct Frame {
    clip_from_world: mat4x4<f32>,
    view_from_world: mat4x4<f32>,
    clip_from_view: mat4x4<f32>,
    // xyz: the eye in world (local) metres.
    eye: vec4<f32>,
    // xyz: unit direction towards the sun; w: ambient light.
    sun: vec4<f32>,
    // width, height, 1/width, 1/height in pixels.
    viewport: vec4<f32>,
    // 1 = hard edges, no derivatives-based effects (snapshots).
    deterministic: f32,
    // Metres points and lines are pulled towards the eye.
    pull_m: f32,
    // Target pixels per displayed pixel (1; under 1 while the viewer's view
    // moves): disc and line sizes are scaled by it.
    px_scale: f32,
    // Contour interval in metres (0 = none).
    contour_m: f32,
    // The near plane's distance.
    near: f32,
    // The terrain's lowest height (local).
    terrain_min_z: f32,
    // The plan's point spacing in metres (discs shrink to stay apart; 0 = off).
    point_spacing_m: f32,
    // Unused, as _pad0.
    _pad1: f32,
    // The ground texture's rectangle: local x of its west edge, y of its north
    // edge, 1 / width, 1 / height (metres).
    ground_rect: vec4<f32>,
    // The draped map's cells (terrain group 2), as ground_rect; z = 0: no map.
    drape_rect: vec4<f32>,
    // The survey polygon's signed-distance mask that clips the map, as ground_rect.
    mask_rect: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

// Pulls a view-space point `m` metres towards the eye, so lines and points
// lying on the terrain win the depth test without z-fighting.
fn pull_towards_eye(view_pos: vec4<f32>, m: f32) -> vec4<f32> {
    let d = length(view_pos.xyz);
    if d <= m * 2.0 {
        return view_pos;
    }
    return vec4<f32>(view_pos.xyz * (1.0 - m / d), 1.0);
}
