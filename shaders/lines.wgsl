// Segments as instanced quads with a width in pixels (wgpu lines are 1 px).
// Each instance is one segment; six vertices make its quad, extended by half
// the width at both ends so joints of a polyline close.

struct SegmentIn {
    @builtin(vertex_index) vid: u32,
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
    @location(2) colour_a: vec4<f32>,
    @location(3) colour_b: vec4<f32>,
    @location(4) width_px: f32,
};

struct SegmentOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_line(s: SegmentIn) -> SegmentOut {
    // Corner k of the quad: along (0 = a, 1 = b) and side (−1, +1).
    var along = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var side = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    let t = along[s.vid];
    let sd = side[s.vid];

    let pull = frame.pull_m;
    var va = pull_towards_eye(frame.view_from_world * vec4<f32>(s.a, 1.0), pull);
    var vb = pull_towards_eye(frame.view_from_world * vec4<f32>(s.b, 1.0), pull);
    // Clip the segment to the near plane in view space (the camera looks down −z).
    let near = -frame.near;
    if va.z > near && vb.z > near {
        var o: SegmentOut;
        o.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
        o.colour = s.colour_a;
        return o;
    }
    if va.z > near {
        va = mix(va, vb, (va.z - near) / (va.z - vb.z));
    } else if vb.z > near {
        vb = mix(vb, va, (vb.z - near) / (vb.z - va.z));
    }
    let ca = frame.clip_from_view * va;
    let cb = frame.clip_from_view * vb;
    let half_vp = 0.5 * frame.viewport.xy;
    let sa = ca.xy / ca.w * half_vp;
    let sb = cb.xy / cb.w * half_vp;
    var dir = sb - sa;
    let len = length(dir);
    if len < 1e-4 {
        dir = vec2<f32>(1.0, 0.0);
    } else {
        dir = dir / len;
    }
    let nrm = vec2<f32>(-dir.y, dir.x);
    // Scaled, but not under a target pixel (or the width itself when
    // thinner): a thin line would break up at a reduced resolution.
    let hw = 0.5 * max(s.width_px * frame.px_scale, min(s.width_px, 1.0));
    let c = select(ca, cb, t > 0.5);
    let ext = select(-hw, hw, t > 0.5);
    let offset_px = nrm * (sd * hw) + dir * ext;
    var o: SegmentOut;
    o.clip = vec4<f32>(c.xy + offset_px / half_vp * c.w, c.z, c.w);
    o.colour = mix(s.colour_a, s.colour_b, t);
    return o;
}

@fragment
fn fs_line(i: SegmentOut) -> @location(0) vec4<f32> {
    return i.colour;
}
