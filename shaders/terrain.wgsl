// The terrain: lit by a directional sun plus ambient, coloured by height,
// with optional contour lines and a wireframe of the tessellation.

struct TerrainIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
    @location(3) grid: vec2<f32>,
};

struct TerrainOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) colour: vec4<f32>,
    @location(2) grid: vec2<f32>,
    @location(3) height: f32,
};

@vertex
fn vs_terrain(v: TerrainIn) -> TerrainOut {
    var o: TerrainOut;
    o.clip = frame.clip_from_world * vec4<f32>(v.pos, 1.0);
    o.normal = v.normal;
    o.colour = v.colour;
    o.grid = v.grid;
    o.height = v.pos.z;
    return o;
}

// Distance in pixels to the nearest multiple of 1 of `x`, from its screen derivative.
fn line_mask(x: f32, width_px: f32) -> f32 {
    let w = max(fwidth(x), 1e-6);
    let d = abs(fract(x - 0.5) - 0.5) / w;
    return 1.0 - clamp(d - 0.5 * width_px + 0.5, 0.0, 1.0);
}

@fragment
fn fs_terrain(i: TerrainOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let lambert = max(dot(n, frame.sun.xyz), 0.0);
    let ambient = frame.sun.w;
    var rgb = i.colour.rgb * (ambient + (1.0 - ambient) * lambert);
    let interval = frame.params.w;
    // Derivatives must be taken in uniform control flow, so compute both masks.
    let contour = line_mask((i.height - frame.extra.y) / max(interval, 1e-3), 1.0);
    let wire = max(line_mask(i.grid.x, 1.0), line_mask(i.grid.y, 1.0));
    if interval > 0.0 {
        rgb = mix(rgb, rgb * 0.72, contour);
    }
    if frame.params.z > 0.5 {
        rgb = mix(rgb, vec3<f32>(0.12, 0.12, 0.12), 0.6 * wire);
    }
    return vec4<f32>(rgb, 1.0);
}
