// Screen-space discs with a diameter in pixels, so points stay visible at any
// zoom; a dark rim separates them from the terrain. Hard edges (no smoothing)
// keep snapshots deterministic.

struct PointIn {
    @builtin(vertex_index) vid: u32,
    @location(0) pos: vec3<f32>,
    @location(1) diameter_px: f32,
    @location(2) colour: vec4<f32>,
};

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    // Position in the quad, in pixels from the centre.
    @location(0) offset_px: vec2<f32>,
    @location(1) colour: vec4<f32>,
    @location(2) radius_px: f32,
};

@vertex
fn vs_point(p: PointIn) -> PointOut {
    var cx = array<f32, 6>(-1.0, 1.0, 1.0, -1.0, 1.0, -1.0);
    var cy = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    // Pulled further than lines, so a point wins over the lines that end at it.
    let view = pull_towards_eye(frame.view_from_world * vec4<f32>(p.pos, 1.0), 1.5 * frame.pull_m);
    let c = frame.clip_from_view * view;
    // Dense plans seen from afar: no disc wider than 80 % of the gap to its
    // neighbours at its depth (but never under 3 px), so the terrain shows.
    var diameter = p.diameter_px * frame.px_scale;
    if frame.point_spacing_m > 0.0 && c.w > 0.0 {
        let gap_px = frame.point_spacing_m * 0.5 * frame.viewport.y * frame.clip_from_view[1][1] / c.w;
        diameter = min(diameter, max(3.0 * frame.px_scale, 0.8 * gap_px));
    }
    let r = 0.5 * diameter + 0.5;
    let off = vec2<f32>(cx[p.vid], cy[p.vid]) * r;
    var o: PointOut;
    if view.z > -frame.near {
        o.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
    } else {
        o.clip = vec4<f32>(c.xy + off * 2.0 * frame.viewport.zw * c.w, c.z, c.w);
    }
    o.offset_px = off;
    o.colour = p.colour;
    o.radius_px = 0.5 * diameter;
    return o;
}

@fragment
fn fs_point(i: PointOut) -> @location(0) vec4<f32> {
    let d = length(i.offset_px);
    if d > i.radius_px {
        discard;
    }
    let rim = vec4<f32>(0.05, 0.05, 0.08, 1.0);
    // Discs shrunk to a few pixels keep their colour and lose the rim.
    if i.radius_px < 2.5 {
        return i.colour;
    }
    if frame.deterministic > 0.5 {
        // Deterministic: a hard rim.
        return select(i.colour, rim, d > i.radius_px - 1.0);
    }
    // Otherwise a soft one-pixel transition from fill to rim.
    return mix(i.colour, rim, clamp(d - (i.radius_px - 1.5), 0.0, 1.0));
}
