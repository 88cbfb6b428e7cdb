//! No-fly zones as volumes: a translucent red prism from the band's floor to
//! its ceiling, or, for a zone closed at all altitudes, a wall from the
//! ground to well above the flight. Drawn with the (alpha-blended) line
//! pipeline: the walls are hatched with close vertical lines and the top
//! (and a floor above the ground) with close horizontal lines, so the zone
//! reads as a filled, see-through volume from the side and from above.

use super::Segment;
use crate::geo::zone_geom;
use crate::plan::{Plan, Terrain};

/// The fill's colour: the outline's red, mostly transparent.
pub const ZONE_FILL: [f32; 4] = [0.95, 0.12, 0.08, 0.22];
/// The band's floor and ceiling outlines.
pub const ZONE_EDGE: [f32; 4] = [0.95, 0.1, 0.08, 0.85];
/// Hatch lines across the zone's width in plan view (per axis).
const HATCH: f64 = 90.0;

/// How far above the highest air point an all-altitude wall reaches.
pub fn wall_top(plan: &Plan, terrain_top: f64) -> f64 {
    let air = plan
        .waypoints
        .iter()
        .map(|w| w.air[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let top = if air.is_finite() { air } else { terrain_top };
    top + 40.0
}

/// The segments of every zone's volume, in world coordinates, through
/// `local` into the scene's frame.
pub fn volumes(
    plan: &Plan,
    terrain: &Terrain,
    width_px: f32,
    local: &dyn Fn([f64; 3]) -> [f32; 3],
) -> Vec<Segment> {
    let surface = &terrain.surface;
    let dom = surface.domain_xy();
    let zmax = super::mesh::height_bounds(surface).1;
    let top_all = wall_top(plan, zmax);
    let mut out = Vec::new();
    let seg = |a: [f64; 3], b: [f64; 3], c: [f32; 4], w: f32, out: &mut Vec<Segment>| {
        out.push(Segment {
            a: local(a),
            b: local(b),
            colour_a: c,
            colour_b: c,
            width_px: w,
        })
    };
    for z in &plan.no_fly {
        let ring = &z.ring;
        if ring.len() < 3 {
            continue;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in ring {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let step = ((x1 - x0).max(y1 - y0) / HATCH).max(0.5);
        // Off the terrain model there is no ground to stand the wall on:
        // the wall starts at the lowest terrain there is.
        let ground = |x: f64, y: f64| {
            surface
                .height_at(x.clamp(dom[0], dom[2]), y.clamp(dom[1], dom[3]))
                .unwrap_or(zmax)
        };
        let (floor, ceil) = match z.band {
            // A band reaching far up (a "ceiling only" zone is 100 km high)
            // is drawn 200 m above the flight or its floor, where it starts.
            Some(b) => (
                Some(b.floor_amsl_m),
                b.ceiling_amsl_m.min(b.floor_amsl_m.max(top_all) + 200.0),
            ),
            None => (None, top_all),
        };
        let bottom = |x: f64, y: f64| {
            let g = ground(x, y);
            floor.map_or(g, |f| f.max(g))
        };
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let k = ((len / step).ceil() as usize).clamp(1, 2000);
            let mut prev: Option<([f64; 3], [f64; 3])> = None;
            for s in 0..=k {
                let t = s as f64 / k as f64;
                let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
                let lo = bottom(x, y).min(ceil);
                let (p_lo, p_hi) = ([x, y, lo], [x, y, ceil]);
                if lo < ceil && s < k {
                    seg(p_lo, p_hi, ZONE_FILL, 2.0 * width_px, &mut out);
                }
                if let Some((q_lo, q_hi)) = prev {
                    seg(q_hi, p_hi, ZONE_EDGE, width_px, &mut out);
                    if floor.is_some() {
                        seg(q_lo, p_lo, ZONE_EDGE, width_px, &mut out);
                    }
                }
                prev = Some((p_lo, p_hi));
            }
        }
        // The top (and a floor that stands above the ground), hatched
        // east–west across the outline.
        let mut y = y0 + 0.5 * step;
        while y < y1 {
            for iv in zone_geom::inside_intervals(ring, [x0 - 1.0, y], [x1 + 1.0, y]) {
                let xa = x0 - 1.0 + iv[0] * (x1 - x0 + 2.0);
                let xb = x0 - 1.0 + iv[1] * (x1 - x0 + 2.0);
                seg(
                    [xa, y, ceil],
                    [xb, y, ceil],
                    ZONE_FILL,
                    2.0 * width_px,
                    &mut out,
                );
                if let Some(f) = floor {
                    let g = ground(0.5 * (xa + xb), y);
                    if f > g {
                        seg([xa, y, f], [xb, y, f], ZONE_FILL, 2.0 * width_px, &mut out);
                    }
                }
            }
            y += step;
        }
    }
    out
}

/// The first point where the ray o + t·d (t ≥ 0) meets the terrain surface,
/// for picking with the mouse. Unlike [`crate::scene::ray_hit`] the eye may
/// lie outside the surface's domain (the orbit camera usually does): the ray
/// is clipped to the domain's box first, then marched in steps of a few
/// metres and the crossing bisected. `heights` bound the surface's heights
/// ([`crate::scene::height_bounds`], which scans the control net: a caller
/// that picks every frame keeps them).
pub fn pick_ground(
    surface: &crate::surface::Surface,
    (zmin, zmax): (f64, f64),
    o: [f64; 3],
    d: [f64; 3],
) -> Option<[f64; 3]> {
    let dom = surface.domain_xy();
    let (lo, hi) = ([dom[0], dom[1], zmin - 1.0], [dom[2], dom[3], zmax + 1.0]);
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    if !(t0 <= t1 && t1.is_finite()) {
        return None;
    }
    let at = |t: f64| [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
    let above = |t: f64| {
        let p = at(t);
        surface.height_at(p[0], p[1]).map(|h| p[2] - h)
    };
    let len = (t1 - t0) * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let steps = ((len / 2.0).ceil() as usize).clamp(16, 20_000);
    let dt = (t1 - t0) / steps as f64;
    let mut prev = t0;
    for k in 0..=steps {
        let t = t0 + k as f64 * dt;
        if above(t).is_some_and(|g| g <= 0.0) {
            if k == 0 {
                return Some(at(t));
            }
            let (mut a, mut b) = (prev, t);
            for _ in 0..50 {
                let m = 0.5 * (a + b);
                if above(m).is_some_and(|g| g > 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(at(0.5 * (a + b)));
        }
        prev = t;
    }
    None
}
