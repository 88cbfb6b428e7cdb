//! A photo pass along each no-fly zone's edge, just outside the margin
//! (issue 17: the area outside the zones is to be seen by `--min-views`).
//!
//! Why: the lines are cut where their air points come within the margin of a
//! zone, so the ground between the zone's edge and the last photos is seen
//! too few times: a nadir footprint reaches d·tan(½ FOV) from its air point
//! (7.5 m along, 11.25 m across at d = 15 m for the Phantom 4 Pro), less
//! than the default 10 m margin along the lines, and lines that run nearly
//! parallel to a zone edge leave a strip beside it. The pass flies every edge
//! of the zone grown by the margin, at d along the terrain normal (the height
//! the lines fly at), its photos spaced so that each point beside the edge is
//! within `min_views + ½` footprint lengths, and tilts the camera from −n
//! towards the zone by the smallest angle (in steps of ½°, at most
//! [`MAX_TILT_DEG`]) at which the pinhole model
//! ([`super::pinhole::sees`]) puts the ground from below the air
//! point to [`SLACK_M`] inside the zone into the image. A tilt the gimbal
//! cannot reach (`--gimbal-pitch`/`--gimbal-roll`, or a pitch-only gimbal,
//! which turns the vehicle to face the zone: the shorter side of the image
//! then has to reach) leaves the photo at its best tilt, and the strip it
//! misses is counted by the analysis (`no_fly.short_of_min_views_m2`).
//!
//! Cost: a photo tilted by θ with its air point kept at d along the normal
//! sees its footprint centre at d / cos θ (GSD × 1/cos θ there), and views
//! the far edge at up to θ + ½ FOV from the normal.

use glam::{DVec2, DVec3};

use super::gimbal::{self, GimbalRange};
use super::{PlanError, PlanParams, Terrain, Waypoint};
use crate::geo::zone_geom::{self, Router};

/// The largest tilt of a pass photo's axis from −n, degrees: at d = 15 m the
/// far image edge is then viewed at up to 20° + 36.9° (across) from the
/// normal, about the steepest view the lines' own photos give on the bundled
/// slopes (analysis: max 41°), and the GSD at the centre grows by ≤ 6 %.
pub const MAX_TILT_DEG: f64 = 20.0;
/// How far into the zone the tilted footprint must reach, metres: one default
/// coverage cell (a tenth of the footprint's shorter side at d = 15 m), so a
/// grid cell whose centre lies just outside the zone is still in the image.
pub const SLACK_M: f64 = 1.5;
/// How far beyond the margin the pass flies, metres (rounding and the
/// normal's lean on slopes).
const OUTSIDE_M: f64 = 0.5;

/// What [`lay`] did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pass {
    pub photos: usize,
    /// The smallest and largest tilt from −n, degrees.
    pub tilt_deg: [f64; 2],
    /// Photos whose strip no tilt within range reaches.
    pub unreached: usize,
    /// Names of the zones beside which such photos lie.
    pub unreached_zones: Vec<String>,
}

/// One photo position of the pass, before it is aimed.
#[derive(Debug, Clone)]
struct Sample {
    normal: DVec3,
    air: DVec3,
    /// Along the edge (unit, plan view), and towards the zone.
    tangent: DVec2,
    inward: DVec2,
    targets: Vec<DVec3>,
    zone: usize,
}

/// Lays the pass photos along every zone of `zones` (name, ring), ordered
/// piece by piece from `start` (the last photo of the lines) by the nearest
/// free end, each piece its own line from `first_line` on. `router` keeps the
/// margin (and the terrain model's bounds).
#[allow(clippy::too_many_arguments)]
pub fn lay(
    terrain: &Terrain,
    params: &PlanParams,
    template: &Waypoint,
    zones: &[(String, Vec<[f64; 2]>)],
    router: &Router,
    margin: f64,
    first_line: usize,
    start: [f64; 2],
) -> Result<(Vec<Waypoint>, Pass), PlanError> {
    let cam = &params.camera;
    let [tx, ty] = cam.half_fov_tan();
    let d = params.distance_m;
    let n_views = params.min_views.max(1) as f64;
    // Spacing: each point within the along-edge footprint of min_views + ½
    // photos, with the shorter side along (a pitch-only gimbal turns the
    // vehicle to face the zone), and no wider than the lines' front overlap.
    let short = 2.0 * d * tx.min(ty);
    let step = (short / (n_views + 0.5)).min(2.0 * d * ty * (1.0 - params.overlap.front));
    let mut pieces: Vec<Vec<Sample>> = Vec::new();
    for (zi, (_, ring)) in zones.iter().enumerate() {
        let ccw = signed_area(ring) > 0.0;
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (DVec2::from(ring[i]), DVec2::from(ring[(i + 1) % n]));
            let ab = b - a;
            let len = ab.x.hypot(ab.y);
            if len < 1e-6 {
                continue;
            }
            let t = ab / len;
            // The outward normal: right of the edge on a counter-clockwise ring.
            let out = if ccw { -t.perp() } else { t.perp() };
            let k = (len / step).ceil() as usize;
            let mut piece: Vec<Sample> = Vec::new();
            for j in 0..=k {
                let s = len * j as f64 / k as f64;
                let e = a + s * t;
                match sample(
                    terrain,
                    router,
                    ring,
                    e,
                    t,
                    out,
                    margin,
                    d,
                    step,
                    params.min_views,
                    zi,
                ) {
                    Some(p) => piece.push(p),
                    None if !piece.is_empty() => pieces.push(std::mem::take(&mut piece)),
                    None => {}
                }
            }
            if !piece.is_empty() {
                pieces.push(piece);
            }
        }
    }
    // Greedy chain: the nearest piece end next, flown from that end.
    let mut at = DVec2::from(start);
    let mut out: Vec<Waypoint> = Vec::new();
    let mut pass = Pass {
        tilt_deg: [f64::INFINITY, f64::NEG_INFINITY],
        ..Pass::default()
    };
    let mut line = first_line;
    while !pieces.is_empty() {
        let dist = |p: DVec3| (p.x - at.x).hypot(p.y - at.y);
        let (best, rev) = (0..pieces.len())
            .flat_map(|i| [(i, false), (i, true)])
            .min_by(|&(i, r), &(j, s)| {
                let e = |k: usize, r: bool| {
                    let p = &pieces[k];
                    dist(if r { p[p.len() - 1].air } else { p[0].air })
                };
                e(i, r).total_cmp(&e(j, s))
            })
            .unwrap_or((0, false));
        let mut piece = pieces.swap_remove(best);
        if rev {
            piece.reverse();
            for s in &mut piece {
                s.tangent = -s.tangent;
            }
        }
        let mut prev_rev = false;
        for s in &piece {
            let (w, tilt, reached) = aim(terrain, params, template, s, line, prev_rev)?;
            prev_rev = {
                let back = (w.heading_deg - w.course_deg).rem_euclid(360.0);
                back > 90.0 && back < 270.0
            };
            pass.tilt_deg = [pass.tilt_deg[0].min(tilt), pass.tilt_deg[1].max(tilt)];
            if !reached {
                pass.unreached += 1;
                let name = &zones[s.zone].0;
                if !pass.unreached_zones.contains(name) {
                    pass.unreached_zones.push(name.clone());
                }
            }
            out.push(w);
        }
        if let Some(l) = piece.last() {
            at = l.air.truncate();
        }
        line += 1;
    }
    pass.photos = out.len();
    if out.is_empty() {
        pass.tilt_deg = [0.0, 0.0];
    }
    Ok((out, pass))
}

/// The pass photo beside edge point `e` (None: its air point is not free, or
/// nothing of the area lies in the strip it is for).
#[allow(clippy::too_many_arguments)]
fn sample(
    terrain: &Terrain,
    router: &Router,
    ring: &[[f64; 2]],
    e: DVec2,
    t: DVec2,
    out: DVec2,
    margin: f64,
    d: f64,
    step: f64,
    views: u32,
    zone: usize,
) -> Option<Sample> {
    // Out from the edge until the air point (d along the normal) is free.
    let mut off = margin + OUTSIDE_M;
    for _ in 0..20 {
        let q = e + off * out;
        let sp = terrain.surface.at_xy(q.x, q.y)?;
        let n = sp.normal();
        let air = sp.p + d * n;
        if router.free_point(air.truncate().to_array()) {
            let inward = -out;
            // The ground from the nadir footprint centre q to SLACK_M into
            // the zone, across the photo's share of the edge; only what is
            // in the area.
            let reach = zone_geom::seg_ring_dist(ring, q.to_array(), q.to_array());
            let mut targets = Vec::new();
            // Along the edge: ±min_views/2 steps, so each point of the
            // strip is in min_views photos' targets.
            let half = views.max(1) as i32;
            for f in [0.0, 0.5, 1.0] {
                for a in (-half..=half).map(|i| 0.5 * i as f64) {
                    let r = f * (reach + SLACK_M);
                    let p = q + r * inward + a * step * t;
                    // Only strips whose edge point lies in the area count.
                    let edge = q + reach * inward + a * step * t;
                    if !terrain.area.contains(edge.to_array()) {
                        continue;
                    }
                    if let Some(h) = terrain.surface.height_at(p.x, p.y) {
                        targets.push(p.extend(h));
                    }
                }
            }
            if targets.is_empty() {
                return None;
            }
            return Some(Sample {
                normal: n,
                air,
                tangent: t,
                inward,
                targets,
                zone,
            });
        }
        off += 0.5;
    }
    None
}

/// The pass photo at `s`, tilted towards the zone by the smallest angle that
/// sees all its targets (or, none doing so, the one that sees the most);
/// returns it, the tilt and whether it sees them all.
fn aim(
    terrain: &Terrain,
    params: &PlanParams,
    template: &Waypoint,
    s: &Sample,
    line: usize,
    prefer_reversed: bool,
) -> Result<(Waypoint, f64, bool), PlanError> {
    let n = s.normal;
    // The inward direction in the tangent plane.
    let h = s.inward.extend(0.0);
    let v = h - h.dot(n) * n;
    let v = v / v.length();
    let course = s
        .tangent
        .x
        .atan2(s.tangent.y)
        .to_degrees()
        .rem_euclid(360.0);
    let range: &GimbalRange = &params.gimbal;
    let mut best: Option<(Waypoint, f64, usize)> = None;
    let steps = (MAX_TILT_DEG / 0.5).round() as usize;
    for k in 0..=steps {
        let th = (k as f64 * 0.5).to_radians();
        let axis = -n * th.cos() + v * th.sin();
        let a = gimbal::aim(-axis, course, prefer_reversed, range)?;
        if !(range.pitch_ok(&a.gimbal) && range.roll_ok(&a.gimbal)) {
            continue;
        }
        let c = terrain
            .surface
            .first_hit(s.air, axis, 0.25, 4.0 * params.distance_m, 0.01);
        let mut w = Waypoint {
            line,
            footprint: c.to_array(),
            normal: n.to_array(),
            air: s.air.to_array(),
            course_deg: course,
            heading_deg: a.heading_deg,
            gimbal_pitch_deg: a.gimbal.pitch_deg,
            gimbal_roll_deg: a.gimbal.roll_deg,
            optical_axis: a.gimbal.optical_axis.to_array(),
            alt_amsl_m: s.air.z,
            agl_m: terrain
                .surface
                .height_at(s.air.x, s.air.y)
                .map_or(f64::NAN, |g| s.air.z - g),
            ..template.clone()
        };
        let seen = s
            .targets
            .iter()
            .filter(|&&p| super::pinhole::sees(&params.camera, &w, p))
            .count();
        let tilt = k as f64 * 0.5;
        if seen == s.targets.len() {
            terrain.add_lonlat(std::slice::from_mut(&mut w))?;
            return Ok((w, tilt, true));
        }
        if best.as_ref().is_none_or(|b| seen > b.2) {
            best = Some((w, tilt, seen));
        }
    }
    let (mut w, tilt, _) = best.ok_or_else(|| {
        PlanError::Geometry("no gimbal angle in range aims a zone-pass photo".into())
    })?;
    terrain.add_lonlat(std::slice::from_mut(&mut w))?;
    Ok((w, tilt, false))
}

fn signed_area(r: &[[f64; 2]]) -> f64 {
    let n = r.len();
    (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}
