// The terrain: coloured by height or a draped map and hill-shaded (or, for
// synthetic photos, a procedural ground texture under a plain sun), with
// optional contour lines and a wireframe of the tessellation.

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
    @location(4) local: vec3<f32>,
};

// The ground texture (e.g. an orthophoto), for terrain colour 3.
@group(1) @binding(0) var ground_map: texture_2d<f32>;
@group(1) @binding(1) var ground_sampler: sampler;

// A draped map (terrain colour 0): its cells, sampled nearest when magnified,
// and the survey polygon's signed-distance mask (bilinear) that clips them.
@group(2) @binding(0) var drape_cells: texture_2d<f32>;
@group(2) @binding(1) var drape_sampler: sampler;
@group(2) @binding(2) var area_mask: texture_2d<f32>;
@group(2) @binding(3) var mask_sampler: sampler;

// The shader's switches, fixed when its pipeline is made
// (`render::renderer::TerrainVariant`), not read from the frame uniform: a CPU
// rasteriser such as llvmpipe runs both sides of a branch on a uniform for
// every pixel, so the viewer's height colours paid for the ground texture's
// noise and the map's samples (about twice the terrain's fill time;
// docs/benchmarks.md). A constant condition is folded away when the pipeline
// is compiled.
// Terrain colour: 0 = vertex colours, 1 = procedural ground texture,
// 2 = fract of the local coordinates, unlit, 3 = the ground texture, unlit.
override TERRAIN_COLOUR: u32 = 0u;
// A draped map is bound (group 2).
override DRAPE: bool = false;
// Contour lines (their interval is the frame's contour_m).
override CONTOURS: bool = false;
// The wireframe of the tessellation.
override WIREFRAME: bool = false;

// Texels of signed distance either side of the mask's edge (render::mask::BAND_TEXELS).
const MASK_BAND: f32 = 4.0;
// Slopes are steepened this much for the hillshade only: gentle relief
// (a few degrees) would otherwise shade within a few percent of flat.
const RELIEF: f32 = 1.3;

@vertex
fn vs_terrain(v: TerrainIn) -> TerrainOut {
    var o: TerrainOut;
    o.clip = frame.clip_from_world * vec4<f32>(v.pos, 1.0);
    o.normal = v.normal;
    o.colour = v.colour;
    o.grid = v.grid;
    o.height = v.pos.z;
    o.local = v.pos;
    return o;
}

// Distance in pixels to the nearest multiple of 1 of `x`, from its screen derivative.
fn line_mask(x: f32, width_px: f32) -> f32 {
    let w = max(fwidth(x), 1e-6);
    let d = abs(fract(x - 0.5) - 0.5) / w;
    return 1.0 - clamp(d - 0.5 * width_px + 0.5, 0.0, 1.0);
}

// A hash of a lattice cell and an octave to [0, 1) (integer mixing, so the
// same on every backend).
fn lattice_hash(c: vec2<i32>, k: u32) -> f32 {
    var h = (bitcast<u32>(c.x) * 0x8da6b343u) ^ (bitcast<u32>(c.y) * 0xd8163841u) ^ (k * 0xcb1ab31fu);
    h = (h ^ (h >> 16u)) * 0x7feb352du;
    h = (h ^ (h >> 15u)) * 0x846ca68bu;
    h = h ^ (h >> 16u);
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

// Value noise in [0, 1] with a quintic fade (C2, no creases a feature detector would pick).
fn value_noise(x: vec2<f32>, k: u32) -> f32 {
    let i = floor(x);
    let f = x - i;
    let u = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    let c = vec2<i32>(i);
    let a = lattice_hash(c, k);
    let b = lattice_hash(c + vec2<i32>(1, 0), k);
    let d = lattice_hash(c + vec2<i32>(0, 1), k);
    let e = lattice_hash(c + vec2<i32>(1, 1), k);
    return mix(mix(a, b, u.x), mix(d, e, u.x), u.y);
}

// The ground texture at local (x, y) metres, seen at `px_m` metres per pixel:
// octaves of value noise from 32 m periods down to about four pixels (each
// 0.92 of the last's amplitude: contrast at every scale, as in real ground), each
// turned against the last so no lattice direction shows, fading out where a
// period nears three pixels (so it does not alias). Fixed to the ground: every
// photo sees the same texture at the same place.
fn ground_texture(p: vec2<f32>, px_m: f32) -> vec3<f32> {
    var detail = 0.0;
    var amp = 1.0;
    var period = 32.0;
    var q = p;
    let rot = mat2x2<f32>(0.8, 0.6, -0.6, 0.8);
    for (var k = 0u; k < 16u; k = k + 1u) {
        let px_per_period = period / max(px_m, 1e-5);
        let w = smoothstep(3.0, 6.0, px_per_period);
        if w <= 0.0 {
            break;
        }
        detail = detail + w * amp * (value_noise(q / period, k) - 0.5);
        q = rot * q + vec2<f32>(17.3, -9.1);
        period = period * 0.5;
        amp = amp * 0.92;
    }
    // Patches of grass, soil and rock from two coarse fields.
    let a = value_noise(p / 61.0, 101u);
    let b = value_noise(p / 23.0, 102u);
    let grass = vec3<f32>(0.46, 0.56, 0.30);
    let soil = vec3<f32>(0.66, 0.53, 0.38);
    let rock = vec3<f32>(0.76, 0.74, 0.70);
    let base = mix(mix(grass, soil, smoothstep(0.3, 0.7, a)), rock, smoothstep(0.55, 0.85, b));
    return base * clamp(1.0 + 0.55 * detail, 0.3, 1.7);
}

@fragment
fn fs_terrain(i: TerrainOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let lambert = max(dot(n, frame.sun.xyz), 0.0);
    let ambient = frame.sun.w;
    let interval = frame.contour_m;
    // Derivatives and samples must be taken in uniform control flow, so
    // compute them all first, each under its pipeline's switch.
    var contour = 0.0;
    if CONTOURS && interval > 0.0 {
        contour = line_mask((i.height - frame.terrain_min_z) / max(interval, 1e-3), 1.0);
    }
    var wire = 0.0;
    if WIREFRAME {
        wire = max(line_mask(i.grid.x, 1.0), line_mask(i.grid.y, 1.0));
    }
    var dg = vec2<f32>(0.0);
    if TERRAIN_COLOUR == 1u || TERRAIN_COLOUR == 3u {
        dg = fwidth(i.local.xy);
    }
    var mapped = vec4<f32>(0.0);
    if TERRAIN_COLOUR == 3u {
        let uv = vec2<f32>(i.local.x - frame.ground_rect.x, frame.ground_rect.y - i.local.y) * frame.ground_rect.zw;
        mapped = textureSample(ground_map, ground_sampler, uv);
    }
    var cell = vec4<f32>(0.0);
    var inside = 0.0;
    if TERRAIN_COLOUR == 0u && DRAPE {
        let duv = vec2<f32>(i.local.x - frame.drape_rect.x, frame.drape_rect.y - i.local.y) * frame.drape_rect.zw;
        cell = textureSample(drape_cells, drape_sampler, duv);
        let muv = vec2<f32>(i.local.x - frame.mask_rect.x, frame.mask_rect.y - i.local.y) * frame.mask_rect.zw;
        // Signed distance to the polygon in mask texels (positive inside), and
        // its change per pixel: the edge is antialiased over one pixel, at the
        // polygon itself, however far the cells' squares reach past it.
        let sd = (textureSample(area_mask, mask_sampler, muv).r * 2.0 - 1.0) * MASK_BAND;
        inside = clamp(sd / max(fwidth(sd), 1e-4) + 0.5, 0.0, 1.0);
    }
    var albedo = i.colour.rgb;
    if TERRAIN_COLOUR == 3u && mapped.a > 0.5 {
        return vec4<f32>(mapped.rgb, 1.0);
    }
    if TERRAIN_COLOUR == 2u {
        return vec4<f32>(fract(i.local), 1.0);
    }
    if TERRAIN_COLOUR == 1u || TERRAIN_COLOUR == 3u {
        // (Colour 3 off the ground map too.)
        albedo = ground_texture(i.local.xy, max(dg.x, dg.y));
    }
    var rgb = albedo * (ambient + (1.0 - ambient) * lambert);
    if TERRAIN_COLOUR == 0u {
        // Hillshade: lambert under the cartographic sun (north-west, 45°
        // up), relative to flat ground so the colours keep their value there,
        // times the sky visibility precomputed per vertex (colour.a: valleys
        // and foot slopes darker). Together the relief reads without contours.
        let ne = normalize(vec3<f32>(n.xy * RELIEF, n.z));
        let direct = max(dot(ne, frame.sun.xyz), 0.0) / max(frame.sun.z, 0.2);
        let occlusion = clamp(1.0 - 3.0 * (1.0 - i.colour.a), 0.45, 1.0);
        let light = (0.4 + 0.6 * direct) * occlusion;
        // The map's colours are its values: shaded more gently than the ground.
        let w = select(0.0, cell.a * inside, DRAPE);
        let c = mix(albedo, cell.rgb, w);
        rgb = c * mix(light, 0.35 + 0.65 * light, w);
    }
    if CONTOURS && interval > 0.0 {
        rgb = mix(rgb, rgb * 0.72, contour);
    }
    if WIREFRAME {
        rgb = mix(rgb, vec3<f32>(0.12, 0.12, 0.12), 0.6 * wire);
    }
    return vec4<f32>(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
