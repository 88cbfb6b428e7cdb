//! Planning around no-fly zones (`--no-fly`, issue 17).
//!
//! After the photos are laid ([`super::run`]), [`apply`]:
//! 1. finds the zones that reach the plan's altitudes (a zone whose band lies
//!    wholly above or below every point flown, by more than the margin, does
//!    not cut the plan; the analysis still checks the path against it in 3D);
//! 2. drops every photo whose air point lies inside such a zone or nearer
//!    than the margin to it: the scan lines are cut at the zone grown by the
//!    margin, with a photo at each cut; the cut lines' pieces are re-ordered
//!    so that each side of a zone is flown together ([`reorder`]), and a
//!    tilted photo pass along each zone's edge just outside the margin sees
//!    the strip the cut leaves ([`super::zone_pass`]);
//! 3. routes every leg between consecutive photos, and the takeoff and return
//!    legs from and to home, that would come nearer than the margin: on the
//!    shortest way through the free space ([`crate::geo::zone_geom::Router`],
//!    bounded by the terrain model, so every routed leg lies over known
//!    ground). The corners become non-photo via points (as the clearance
//!    vias), at the higher of the leg's own altitude and the terrain-following
//!    height over the ground there; the clearance check that runs next splits
//!    the routed legs further where the terrain demands (in plan view on the
//!    same straight pieces, so they stay in the free space).
//!
//! A home inside a zone (or within the margin), or a photo that no route
//! reaches, is an error. Nothing here is taken as proof: the analysis checks
//! every flown segment against every zone ([`crate::analysis::no_fly`]), and
//! mission export checks the exported items.

use glam::{DVec2, DVec3};

use super::{zone_pass, Plan, PlanError, Terrain, ViaPoint};
use crate::geo::zone::NoFlyZone;
use crate::geo::zone_geom::{self, Router};
use crate::geo::Crs;

/// The default `--no-fly-margin`, metres. A multicopter in AUTO holds its
/// track to about a metre in calm air, but its GNSS position is off by a
/// few metres without RTK (consumer receivers: ~2–5 m horizontal), gusts add
/// drift, and ArduPilot rounds the corners of waypoints it does not stop at;
/// 10 m is twice the worst of these summed, and still narrow beside a
/// footprint (≈ 22 × 15 m at the default d = 15 m).
pub const DEFAULT_MARGIN_M: f64 = 10.0;

/// The reason written on the vias of routed legs.
pub const DETOUR_WHY: &str = "no-fly zone detour";

/// What [`apply`] did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Applied {
    /// Zones that reach the plan's altitudes (indices into `plan.no_fly`).
    pub blocking: Vec<usize>,
    pub dropped_photos: usize,
    /// Photos added where a line is cut, at the margin.
    pub cut_photos: usize,
    pub routed_legs: usize,
    pub vias: usize,
    /// The cut lines' pieces were flown in a new order (shorter).
    pub reordered: bool,
    /// The pass along the zones' edges.
    pub pass: zone_pass::Pass,
}

fn param(msg: String) -> PlanError {
    PlanError::Param {
        param: super::Param::NoFly,
        msg,
    }
}

/// The altitudes the plan flies at: from the lowest ground under a photo to
/// the highest air point (the takeoff and return climbs span that range).
pub fn flown_range(plan: &Plan) -> [f64; 2] {
    let lo = plan
        .waypoints
        .iter()
        .map(|w| {
            if w.agl_m.is_finite() {
                w.air[2] - w.agl_m
            } else {
                w.air[2]
            }
        })
        .fold(f64::INFINITY, f64::min);
    let hi = plan
        .waypoints
        .iter()
        .map(|w| w.air[2])
        .fold(f64::NEG_INFINITY, f64::max);
    [lo, hi]
}

/// The zones of `plan.no_fly` that reach altitudes [lo, hi] grown by `margin`.
pub fn blocking(zones: &[NoFlyZone], range: [f64; 2], margin: f64) -> Vec<usize> {
    (0..zones.len())
        .filter(|&i| zone_geom::band_reaches(&zones[i], range[0], range[1], margin))
        .collect()
}

/// Cuts and routes `plan` around `zones` (see the module). `home`: the planar
/// home, None: under the first photo left. The zones are stored in
/// `plan.no_fly`.
pub fn apply(
    terrain: &Terrain,
    plan: &mut Plan,
    zones: Vec<NoFlyZone>,
    margin: f64,
    home: Option<[f64; 2]>,
) -> Result<Applied, PlanError> {
    if !(margin.is_finite() && margin > 0.0) {
        return Err(PlanError::Param {
            param: super::Param::NoFlyMargin,
            msg: format!("must be a positive number of metres, got {margin}"),
        });
    }
    plan.no_fly = zones;
    if plan.no_fly.is_empty() {
        plan.no_fly_margin_m = None;
        return Ok(Applied::default());
    }
    plan.no_fly_margin_m = Some(margin);
    let block = blocking(&plan.no_fly, flown_range(plan), margin);
    let rings: Vec<Vec<[f64; 2]>> = block.iter().map(|&i| plan.no_fly[i].ring.clone()).collect();
    let name_at = |p: [f64; 2]| {
        block
            .iter()
            .map(|&i| &plan.no_fly[i])
            .min_by(|a, b| {
                zone_geom::seg_ring_dist(&a.ring, p, p)
                    .total_cmp(&zone_geom::seg_ring_dist(&b.ring, p, p))
            })
            .map_or(String::new(), |z| z.name.clone())
    };
    let unbounded = Router::new(rings.clone(), margin, None);
    // 2. Cut the lines, with a photo at each cut.
    let before = plan.waypoints.len();
    let keep: Vec<bool> = plan
        .waypoints
        .iter()
        .map(|w| unbounded.free_point([w.air[0], w.air[1]]))
        .collect();
    let params = plan.params();
    let old = std::mem::take(&mut plan.waypoints);
    let mut cut_photos = 0usize;
    for (i, w) in old.iter().enumerate() {
        let next = old.get(i + 1).filter(|n| n.line == w.line);
        if keep[i] {
            plan.waypoints.push(w.clone());
        }
        // A kept photo next to a dropped one on the same line: one more photo
        // between them, as near the zone as the margin allows.
        let pair = match (keep[i], next.map(|_| keep[i + 1])) {
            (true, Some(false)) => next.map(|d| (w, d)),
            (false, Some(true)) => next.map(|k| (k, w)),
            _ => None,
        };
        if let Some((k, d)) = pair {
            if let Some(c) = cut_photo(terrain, &params, k, d, &|p| unbounded.free_point(p))? {
                plan.waypoints.push(c);
                cut_photos += 1;
            }
        }
    }
    let dropped = (before + cut_photos).saturating_sub(plan.waypoints.len());
    if plan.waypoints.is_empty() {
        return Err(param(format!(
            "every photo of the plan lies within {margin} m of a no-fly zone: the whole area is closed"
        )));
    }
    let router = Router::new(rings, margin, Some(terrain.surface.domain_xy()));
    // 2a. Fly the pieces of the cut lines side by side (see `reorder`).
    let reordered = reorder(&mut plan.waypoints, &router);
    // 2b. The pass along the zones' edges (see zone_pass), after the lines.
    let named: Vec<(String, Vec<[f64; 2]>)> = block
        .iter()
        .map(|&i| (plan.no_fly[i].name.clone(), plan.no_fly[i].ring.clone()))
        .collect();
    let template = plan.waypoints[plan.waypoints.len() - 1].clone();
    let first_line = plan.waypoints.iter().map(|w| w.line).max().unwrap_or(0) + 1;
    let (extra, pass) = zone_pass::lay(
        terrain,
        &params,
        &template,
        &named,
        &router,
        margin,
        first_line,
        [template.air[0], template.air[1]],
    )?;
    plan.waypoints.extend(extra);
    for (i, w) in plan.waypoints.iter_mut().enumerate() {
        w.index = i;
    }
    // Home.
    let first = plan.waypoints[0].air;
    let hxy = home.unwrap_or([first[0], first[1]]);
    for &i in &block {
        let z = &plan.no_fly[i];
        if zone_geom::contains(&z.ring, hxy) {
            return Err(param(format!(
                "home ({:.1}, {:.1}) is inside the no-fly zone {:?}: the takeoff would start in it; move home out of the zone",
                hxy[0], hxy[1], z.name
            )));
        }
    }
    if !unbounded.free_point(hxy) {
        return Err(param(format!(
            "home ({:.1}, {:.1}) is within the {margin} m margin of the no-fly zone {:?}; move home farther out or lower --no-fly-margin",
            hxy[0],
            hxy[1],
            name_at(hxy)
        )));
    }
    // 3. Route the legs, inside the terrain model.
    let follow = plan
        .params
        .distance_m
        .max(2.0 * super::params::DEFAULT_MIN_CLEARANCE_M);
    let crs = terrain.crs().clone();
    let mut vias: Vec<ViaPoint> = Vec::new();
    let mut routed = 0usize;
    let mut leg = |a: [f64; 3],
                   b: [f64; 3],
                   after: Option<usize>,
                   what: String|
     -> Result<(), PlanError> {
        let corners = router.route([a[0], a[1]], [b[0], b[1]]).ok_or_else(|| {
            param(format!(
                "{what} cannot be reached: no way round the no-fly zone(s) (near {:?}) keeps the {margin} m margin inside the terrain model around the area; that part of the area is unreachable — shrink the zone, lower --no-fly-margin, or split the area",
                name_at([b[0], b[1]])
            ))
        })?;
        if corners.is_empty() {
            return Ok(());
        }
        routed += 1;
        let mut pts = vec![[a[0], a[1]]];
        pts.extend(corners.iter().copied());
        pts.push([b[0], b[1]]);
        let lens: Vec<f64> = pts
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .collect();
        let total: f64 = lens.iter().sum::<f64>().max(1e-9);
        let mut run = 0.0;
        for (k, c) in corners.iter().enumerate() {
            run += lens[k];
            let t = run / total;
            let z_leg = a[2] + t * (b[2] - a[2]);
            let g = terrain.ground_range(c[0], c[1]).map(|g| g[1]);
            let z = g.map_or(z_leg, |g| z_leg.max(g + follow));
            let (lat, lon) = match &crs {
                Crs::Local => (None, None),
                crs => {
                    let [lon, lat] = crate::geo::crs::to_lonlat(crs, c[0], c[1])?;
                    (Some(lat), Some(lon))
                }
            };
            vias.push(ViaPoint {
                after_index: after,
                position: [c[0], c[1], z],
                agl_m: terrain.ground_at(c[0], c[1]).map_or(f64::NAN, |h| z - h),
                lat,
                lon,
                reason: format!("{DETOUR_WHY} ({what})"),
            });
        }
        Ok(())
    };
    let wps = &plan.waypoints;
    let n = wps.len();
    let ground_home = terrain.ground_at(hxy[0], hxy[1]).unwrap_or(first[2]);
    let up = |p: [f64; 3]| [hxy[0], hxy[1], p[2].max(ground_home + follow)];
    leg(up(first), first, None, "the takeoff leg to photo 0".into())?;
    for k in 0..n - 1 {
        leg(
            wps[k].air,
            wps[k + 1].air,
            Some(k),
            format!("photo {}", k + 1),
        )?;
    }
    let last = wps[n - 1].air;
    leg(
        last,
        up(last),
        Some(n - 1),
        "home, on the return leg".into(),
    )?;
    let added = vias.len();
    plan.via = vias;
    // The stats of the path as it now is.
    let old_len = plan.stats.path_length_m;
    let new_len = path_length(plan);
    plan.stats.waypoints = n;
    plan.stats.photos = n;
    plan.stats.path_length_m = new_len;
    plan.stats.flight_time_s += (new_len - old_len) / plan.params.speed_m_s.max(0.1)
        + (pass.photos as f64 - dropped as f64) * plan.params.hover_s;
    if dropped > 0 || routed > 0 {
        plan.warnings.push(format!(
            "no-fly zones: {dropped} photo(s) within {margin} m of {} zone(s) left out, {cut_photos} photo(s) added at the cuts, {}{routed} leg(s) routed round them through {added} via point(s)",
            block.len(),
            if reordered {
                "the cut lines' pieces flown side by side, "
            } else {
                ""
            }
        ));
    }
    if pass.photos > 0 {
        let [tx, ty] = params.camera.half_fov_tan();
        let half = tx.max(ty).atan().to_degrees();
        let hi = pass.tilt_deg[1];
        plan.warnings.push(format!(
            "no-fly zones: {} photo(s) in a pass along the zone edges {:.1} m out, tilted {:.1}–{hi:.1}° from the normal towards the zone: GSD at their footprint centre up to ×{:.3} (1/cos θ), view angle to the normal up to {:.1}° at the far image edge",
            pass.photos,
            margin,
            pass.tilt_deg[0],
            1.0 / hi.to_radians().cos(),
            hi + half
        ));
    }
    if pass.unreached > 0 {
        plan.warnings.push(format!(
            "no-fly zones: {1} pass photo(s) beside {0:?} do not bring the zone edge into the image over their whole share of it: no tilt within {2}° of the normal that the gimbal reaches ({3} gimbal, pitch {4}..{5}°, roll ±{6}°) does from {margin} m out; the strip their neighbours do not make up for is not coverable, its area is measured by the analysis (no_fly.short_of_min_views_m2) — lower --no-fly-margin or use a pitch-roll gimbal",
            pass.unreached_zones,
            pass.unreached,
            zone_pass::MAX_TILT_DEG,
            params.gimbal.mode.name(),
            params.gimbal.pitch_min_deg,
            params.gimbal.pitch_max_deg,
            params.gimbal.roll_max_deg
        ));
    }
    Ok(Applied {
        blocking: block,
        dropped_photos: dropped,
        cut_photos,
        routed_legs: routed,
        vias: added,
        reordered,
        pass,
    })
}

/// A photo between the kept photo `k` and the dropped `d` of one line: the
/// footprint centre moved from k's towards d's, as far as its air point stays
/// in the free space (bisection), aimed as k is. None when it would sit
/// within a tenth of the way of k (it would add nothing).
fn cut_photo(
    terrain: &Terrain,
    params: &super::PlanParams,
    k: &super::Waypoint,
    d: &super::Waypoint,
    free: &dyn Fn([f64; 2]) -> bool,
) -> Result<Option<super::Waypoint>, PlanError> {
    let dist = params.distance_m;
    let (kf, df) = (
        DVec2::from_slice(&k.footprint),
        DVec2::from_slice(&d.footprint),
    );
    let at = |t: f64| -> Option<(DVec3, DVec3, DVec3)> {
        let q = kf + t * (df - kf);
        let sp = terrain.surface.at_xy(q.x, q.y)?;
        let n = sp.normal();
        let air = sp.p + dist * n;
        free(air.truncate().to_array()).then_some((sp.p, n, air))
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..30 {
        let m = 0.5 * (lo + hi);
        if at(m).is_some() {
            lo = m;
        } else {
            hi = m;
        }
    }
    let Some((c, n, air)) = at(lo).filter(|_| lo >= 0.1) else {
        return Ok(None);
    };
    let course = k.course_deg;
    let back = (k.heading_deg - course).rem_euclid(360.0);
    let reversed = back > 90.0 && back < 270.0;
    let aim = super::gimbal::aim(n, course, reversed, &params.gimbal)?;
    let mut w = super::Waypoint {
        footprint: c.to_array(),
        normal: n.to_array(),
        air: air.to_array(),
        heading_deg: aim.heading_deg,
        gimbal_pitch_deg: aim.gimbal.pitch_deg,
        gimbal_roll_deg: aim.gimbal.roll_deg,
        optical_axis: aim.gimbal.optical_axis.to_array(),
        alt_amsl_m: air.z,
        agl_m: terrain
            .surface
            .height_at(air.x, air.y)
            .map_or(f64::NAN, |h| air.z - h),
        ..k.clone()
    };
    terrain.add_lonlat(std::slice::from_mut(&mut w))?;
    Ok(Some(w))
}

/// Plan-view length of the way from a to b round the zones (None: none).
fn way(router: &Router, a: [f64; 3], b: [f64; 3]) -> Option<f64> {
    let c = router.route([a[0], a[1]], [b[0], b[1]])?;
    let mut pts = vec![[a[0], a[1]]];
    pts.extend(c);
    pts.push([b[0], b[1]]);
    Some(
        pts.windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum(),
    )
}

/// Re-orders the pieces of the cut lines (runs of one line whose straight
/// legs keep the margin) so that each is followed by the remaining piece
/// nearest by the way round the zones, from the first photo on (home stays
/// below it); each piece keeps its direction, so its photos keep their aim,
/// and the pieces of one side of a zone, alternating in direction as the
/// lines do, are flown together instead of crossing round the zone at every
/// line. Kept only when the legs between pieces get shorter; returns whether.
fn reorder(wps: &mut Vec<super::Waypoint>, router: &Router) -> bool {
    let mut pieces: Vec<Vec<super::Waypoint>> = Vec::new();
    for w in wps.drain(..) {
        let cont = pieces.last().and_then(|p| p.last()).is_some_and(|l| {
            l.line == w.line && router.free_segment([l.air[0], l.air[1]], [w.air[0], w.air[1]])
        });
        match pieces.last_mut() {
            Some(p) if cont => p.push(w),
            _ => pieces.push(vec![w]),
        }
    }
    let n = pieces.len();
    let end = |k: usize| pieces[k][pieces[k].len() - 1].air;
    let start = |k: usize| pieces[k][0].air;
    let mut legs = vec![vec![f64::INFINITY; n]; n];
    for (i, row) in legs.iter_mut().enumerate() {
        for (j, l) in row.iter_mut().enumerate() {
            if i != j {
                *l = way(router, end(i), start(j)).unwrap_or(f64::INFINITY);
            }
        }
    }
    let old: f64 = (1..n).map(|k| legs[k - 1][k]).sum();
    let mut order = vec![0usize];
    let mut left: Vec<usize> = (1..n).collect();
    while !left.is_empty() {
        let at = order[order.len() - 1];
        let (pos, _) = left
            .iter()
            .enumerate()
            .min_by(|a, b| legs[at][*a.1].total_cmp(&legs[at][*b.1]))
            .unwrap_or((0, &0));
        order.push(left.remove(pos));
    }
    let new: f64 = order.windows(2).map(|w| legs[w[0]][w[1]]).sum();
    let better = new.is_finite() && new < old - 1e-6;
    let order: Vec<usize> = if better { order } else { (0..n).collect() };
    let mut slots: Vec<Option<Vec<super::Waypoint>>> = pieces.into_iter().map(Some).collect();
    for k in order {
        wps.extend(slots[k].take().unwrap_or_default());
    }
    better
}

/// 3D length through the photos and the vias between them.
fn path_length(plan: &Plan) -> f64 {
    let mut pts: Vec<[f64; 3]> = Vec::new();
    for (k, w) in plan.waypoints.iter().enumerate() {
        pts.push(w.air);
        pts.extend(
            plan.via
                .iter()
                .filter(|v| v.after_index == Some(k) && k + 1 < plan.waypoints.len())
                .map(|v| v.position),
        );
    }
    pts.windows(2)
        .map(|w| DVec3::from(w[1]).distance(w[0].into()))
        .sum()
}
