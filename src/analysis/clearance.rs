//! Terrain clearance of the flight path, and the altitude-above-ground limit.
//!
//! The aircraft flies straight between consecutive points of the path:
//!
//! ```text
//! home (ground) ─climb─▶ above home at the takeoff altitude
//!   ─takeoff─▶ air 0 ─line/turn/transit─▶ air 1 … air n−1
//!   ─climb─▶ the return altitude ─return─▶ above home ─descent─▶ home
//! ```
//!
//! The takeoff and return legs are flown level, at the lowest altitude that
//! is at least the first (last) air point's and clears the terrain under the
//! leg's plan-view line by twice the minimum clearance, as a return-to-home
//! altitude is chosen — unless that level leg breaks the AGL limit (a valley
//! under it): then, with insertion (the default), it follows the terrain
//! through via points. The report gives both level altitudes for mission
//! export. Home is the terrain under the first photo waypoint unless given
//! (then the takeoff leg is empty).
//!
//! Every straight, non-vertical segment (through the non-photo [`ViaPoint`]s
//! already in the plan) is sampled at half a DEM cell or finer (at most 5 m):
//! the clearance of a sample is its height above the *ground* directly below,
//! the higher of the B-spline surface and the DEM's own bilinear height
//! ([`Terrain::ground_at`]), so a smoothed ridge cannot hide real rock; the
//! AGL limit is measured against the same ground. Vertical climbs and
//! descents are not sampled: they rise from a point that is checked, or meet
//! the ground at home by definition.
//!
//! A segment whose clearance is below [`ClearanceOptions::min_m`] or whose
//! height above ground exceeds [`ClearanceOptions::max_agl_m`] fails the plan,
//! or, with [`ClearanceOptions::insert`] (the default), gets a via point: above
//! its worst sample at twice the minimum clearance when too low, above its
//! highest-AGL sample at the terrain-following height when too high; both
//! halves are re-checked recursively until every sample is within limits.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::geo::{Crs, GeoError};
use crate::plan::obstacles::Obstacles;
/// The via points are the plan's (`Plan::via`); the check inserts them.
pub use crate::plan::ViaPoint;
use crate::plan::{Plan, Terrain};

/// The defaults live in the plan layer, which routes round no-fly zones with them.
pub use crate::plan::params::{DEFAULT_MAX_AGL_M, DEFAULT_MIN_CLEARANCE_M};
/// Spacing of the via points of a terrain-following takeoff or return leg,
/// in clearance samples.
const FOLLOW_SPACING_STEPS: f64 = 10.0;
const FOLLOW_WHY: &str = "terrain following under the AGL limit";

/// Ground heights [lower, higher] in the planning CRS (None outside the
/// terrain model): clearance is measured from the higher, AGL from the lower.
pub type GroundFn<'a> = &'a dyn Fn(f64, f64) -> Option<[f64; 2]>;
/// How many times a segment may be split when inserting via points.
const MAX_SPLIT_DEPTH: usize = 8;

/// Options of the clearance check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceOptions {
    pub min_m: f64,
    pub max_agl_m: f64,
    /// Insert via points where a segment is too low or too high (the
    /// default; off, such a plan fails).
    pub insert: bool,
    /// Planar home position; None: under the first photo waypoint.
    pub home: Option<[f64; 2]>,
}

impl Default for ClearanceOptions {
    fn default() -> Self {
        ClearanceOptions {
            min_m: DEFAULT_MIN_CLEARANCE_M,
            max_agl_m: DEFAULT_MAX_AGL_M,
            insert: true,
            home: None,
        }
    }
}

/// What a segment of the path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentKind {
    /// Between consecutive photos of one line.
    Line,
    /// Between the end of one line and the start of the next in a cell.
    Turn,
    /// Between two cells of a decomposed area.
    Transit,
    /// From above home to the first photo.
    Takeoff,
    /// From the last photo to above home.
    Return,
}

/// The clearance of one straight segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentClearance {
    pub kind: SegmentKind,
    /// Photo waypoint the segment leaves from (None: home).
    pub from: Option<usize>,
    /// Photo waypoint it goes to (None: home).
    pub to: Option<usize>,
    pub start: [f64; 3],
    pub end: [f64; 3],
    /// The smallest height above the terrain along the segment.
    pub min_clearance_m: f64,
    /// The sample where it occurs.
    pub worst_at: [f64; 3],
    /// The largest height above the terrain along the segment.
    pub max_agl_m: f64,
    pub ok: bool,
}

/// The clearance check of a whole plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClearanceReport {
    pub min_clearance_limit_m: f64,
    pub max_agl_limit_m: f64,
    pub home: [f64; 3],
    /// Altitude (AMSL) of the level takeoff leg from above home to photo 0.
    pub takeoff_altitude_m: f64,
    /// Altitude (AMSL) of the level return leg to above home.
    pub return_altitude_m: f64,
    /// Over every sample of every segment.
    pub min_clearance_m: f64,
    pub max_agl_m: f64,
    pub sample_step_m: f64,
    pub segments: Vec<SegmentClearance>,
    /// Indices into `segments` below the minimum clearance.
    pub too_low: Vec<usize>,
    /// Indices into `segments` above the maximum AGL somewhere.
    pub too_high: Vec<usize>,
    /// Via points inserted by this check (already added to the plan).
    pub inserted: Vec<ViaPoint>,
    /// Whether via insertion was on (`--no-insert-waypoints` turns it off).
    #[serde(default = "yes")]
    pub insert_enabled: bool,
    /// Samples whose ground was outside the surface (not checked).
    pub unchecked_samples: usize,
    pub ok: bool,
    /// The obstacle surface, when one was given (`--obstacles`), and which
    /// surface each constraint was measured against.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<ObstacleUse>,
}

/// Which surface each constraint used, with an obstacle surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleUse {
    pub dsm: crate::plan::obstacles::ObstacleInfo,
    /// What d and the camera's normal are measured from.
    pub distance_and_normal_from: String,
    /// What the clearance (and the via points) are measured from.
    pub clearance_from: String,
    /// What the height above ground for the AGL limit is measured from.
    pub agl_from: String,
    /// The most the obstacle surface stands above the terrain (the higher of
    /// the DEM and its B-spline surface) under the sampled path, metres.
    pub max_above_terrain_m: f64,
}

impl ObstacleUse {
    fn of(terrain: &Terrain, obstacles: &Obstacles, report: &ClearanceReport) -> ObstacleUse {
        let mut top = f64::NEG_INFINITY;
        for s in &report.segments {
            let n = ((s.end[0] - s.start[0]).hypot(s.end[1] - s.start[1]) / report.sample_step_m)
                .ceil()
                .max(1.0) as usize;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let (x, y) = (
                    s.start[0] + t * (s.end[0] - s.start[0]),
                    s.start[1] + t * (s.end[1] - s.start[1]),
                );
                let o = obstacles.height_at(x, y);
                let g = terrain
                    .surface
                    .height_at(x, y)
                    .map(|h| terrain.dem_height_at(x, y).map_or(h, |d| d.max(h)));
                if let (Some(o), Some(g)) = (o, g) {
                    top = top.max(o - g);
                }
            }
        }
        ObstacleUse {
            dsm: obstacles.info.clone(),
            distance_and_normal_from: "the DEM's B-spline surface (--dem)".into(),
            clearance_from: "the higher of the terrain (DEM and B-spline surface) and the obstacle surface (--obstacles)".into(),
            agl_from: "the bare terrain (the lower of the DEM and its B-spline surface), not the obstacles: the AGL limit is a height above the ground".into(),
            max_above_terrain_m: top.max(0.0),
        }
    }
}

/// Refuses a path that crosses a place where the obstacle height is unknown.
fn obstacles_cover(
    terrain: &Terrain,
    segments: &[SegmentClearance],
    step: f64,
    dsm: &str,
) -> Result<(), GeoError> {
    let mut first: Option<([f64; 2], SegmentKind)> = None;
    let mut count = 0;
    for s in segments {
        let len = (s.end[0] - s.start[0]).hypot(s.end[1] - s.start[1]);
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (
                s.start[0] + t * (s.end[0] - s.start[0]),
                s.start[1] + t * (s.end[1] - s.start[1]),
            );
            if !terrain.obstacle_known(x, y) {
                count += 1;
                first.get_or_insert(([x, y], s.kind));
            }
        }
    }
    match first {
        None => Ok(()),
        Some((p, kind)) => Err(GeoError::ObstaclesUncovered {
            dsm: dsm.to_string(),
            count,
            x: p[0],
            y: p[1],
            segment: format!("{kind:?}").to_lowercase(),
        }),
    }
}

impl ClearanceReport {
    /// One line per failing segment, for messages.
    pub fn failures(&self) -> Vec<String> {
        let name = |s: &SegmentClearance| {
            let f = |i: Option<usize>| i.map_or("home".to_string(), |i| format!("waypoint {i}"));
            format!("{:?} segment {} → {}", s.kind, f(s.from), f(s.to)).to_lowercase()
        };
        let mut out = Vec::new();
        for &i in &self.too_low {
            let s = &self.segments[i];
            out.push(format!(
                "{}: clearance {:.1} m < {:.1} m at ({:.1}, {:.1}, {:.1})",
                name(s),
                s.min_clearance_m,
                self.min_clearance_limit_m,
                s.worst_at[0],
                s.worst_at[1],
                s.worst_at[2]
            ));
        }
        for &i in &self.too_high {
            let s = &self.segments[i];
            out.push(format!(
                "{}: {:.1} m above ground > {:.1} m",
                name(s),
                s.max_agl_m,
                self.max_agl_limit_m
            ));
        }
        out
    }
}

fn yes() -> bool {
    true
}

impl ClearanceReport {
    /// What fixes the failures, by what failed and whether via insertion was
    /// on: the advice printed with a refusal.
    pub fn advice(&self) -> Vec<String> {
        let mut out = Vec::new();
        // The worst sample on an end: an air point itself is too low.
        let end_low = |s: &SegmentClearance| s.worst_at == s.start || s.worst_at == s.end;
        if !self.too_low.is_empty() {
            if !self.insert_enabled {
                out.push("too low: rerun without --no-insert-waypoints, so via points are inserted above the terrain where a segment is too low (the default)".into());
            } else if self.obstacles.is_some()
                && self.too_low.iter().any(|&i| end_low(&self.segments[i]))
            {
                // With a DSM the usual cause is a photo over a tree or a roof.
                out.push(format!(
                    "too low: an air point itself is less than --min-clearance ({:.1} m) above the obstacle surface (a photo over a tree or a roof), which no via point can fix: raise --distance above the obstacles' height plus the clearance, or, to survey the canopy itself, pass the DSM as --dem",
                    self.min_clearance_limit_m
                ));
            } else if self.too_low.iter().any(|&i| end_low(&self.segments[i])) {
                out.push(format!(
                    "too low: an air point itself is less than --min-clearance ({:.1} m) above the ground, which no via point can fix: raise --distance, or use --surface-mode interpolate so the surface does not cut below the DEM's samples",
                    self.min_clearance_limit_m
                ));
            } else {
                out.push("too low: the via points reached their split limit (the ground under the segment is too rough to clear by splitting it 8 times): raise --distance".into());
            }
        }
        if !self.too_high.is_empty() {
            if !self.insert_enabled {
                out.push("too high: rerun without --no-insert-waypoints, so the takeoff, return and transit legs follow the terrain under --max-agl (the default)".into());
            } else {
                out.push(format!(
                    "too high: a point of the path is more than --max-agl ({:.0} m) above the ground even when following the terrain: lower --distance, or raise --max-agl where your rules allow it",
                    self.max_agl_limit_m
                ));
            }
        }
        out
    }
}

/// Samples of one straight segment: min clearance and where, max AGL and
/// where, and how many samples had no ground below.
pub struct Sampled {
    pub min: f64,
    pub worst: [f64; 3],
    pub max_agl: f64,
    pub highest: [f64; 3],
    pub unchecked: usize,
}

/// Samples the straight segment a→b every `step` metres or finer against `ground`.
pub fn sample(ground: GroundFn, a: [f64; 3], b: [f64; 3], step: f64) -> Sampled {
    let mut out = Sampled {
        min: f64::INFINITY,
        worst: a,
        max_agl: f64::NEG_INFINITY,
        highest: a,
        unchecked: 0,
    };
    for (_, p) in segment_samples(a, b, step) {
        match ground(p.x, p.y) {
            Some([lo, hi]) => {
                let c = p.z - hi;
                if c < out.min {
                    out.min = c;
                    out.worst = p.to_array();
                }
                if p.z - lo > out.max_agl {
                    out.max_agl = p.z - lo;
                    out.highest = p.to_array();
                }
            }
            None => out.unchecked += 1,
        }
    }
    out
}

/// The points of the straight segment a→b every `step` metres or finer, with
/// their parameter t: n = ⌈|ab| / step⌉ ≥ 1 steps, both ends included. The
/// clearance check and the profile sample the same points.
pub fn segment_samples(a: [f64; 3], b: [f64; 3], step: f64) -> impl Iterator<Item = (f64, DVec3)> {
    let (a, ab) = (DVec3::from(a), DVec3::from(b) - DVec3::from(a));
    let n = ((ab.length() / step).ceil() as usize).max(1);
    (0..=n).map(move |k| {
        let t = k as f64 / n as f64;
        (t, a + t * ab)
    })
}

/// The limits a segment must keep, and the height a too-high segment is
/// brought down to.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub min_m: f64,
    pub max_agl_m: f64,
    /// Height above ground of the vias of a terrain-following leg.
    pub follow_agl_m: f64,
}

impl Limits {
    /// The terrain-following height for a plan at distance `d`: d, but at
    /// least twice the minimum clearance and at most half the AGL limit.
    pub fn new(min_m: f64, max_agl_m: f64, d: f64) -> Limits {
        Limits {
            min_m,
            max_agl_m,
            follow_agl_m: d.min(0.5 * max_agl_m).max(2.0 * min_m),
        }
    }
}

/// A terrain-following leg from planar `from` (above which it starts) to the
/// air point `to`: the points flown before `to`, the first above `from` at
/// the following height, each later one every [`FOLLOW_SPACING_STEPS`]
/// samples, refined with [`split_until_safe`] so every sample keeps `lim`.
/// Used by the clearance check and by mission export (with its own home).
pub fn terrain_leg(
    ground: GroundFn,
    from: [f64; 2],
    to: [f64; 3],
    step: f64,
    lim: &Limits,
) -> Vec<[f64; 3]> {
    let mut chain = follow(ground, from, to, step, lim.follow_agl_m);
    chain.push(to);
    let mut out: Vec<[f64; 3]> = Vec::new();
    for w in chain.windows(2) {
        let mut part = split_until_safe(ground, w[0], w[1], step, lim, 0);
        part.pop(); // w[1] starts the next window (or is `to`)
        out.extend(part);
    }
    out
}

/// One straight piece of the path, before sampling.
struct Piece {
    kind: SegmentKind,
    from: Option<usize>,
    to: Option<usize>,
    a: [f64; 3],
    b: [f64; 3],
    /// `after_index` of a via inserted on this piece.
    via_after: Option<usize>,
    /// The plan's via point that `b` is, if it is one.
    end_via: Option<ViaPoint>,
}

/// What every stage of the check reads: the terrain and the ground under
/// the path, the sample step, the limits and the options.
struct Ctx<'a> {
    terrain: &'a Terrain,
    ground: GroundFn<'a>,
    step: f64,
    lim: Limits,
    opts: &'a ClearanceOptions,
}

/// The path as straight pieces, with home and the level legs' altitudes.
struct Route {
    pieces: Vec<Piece>,
    home: [f64; 3],
    z_takeoff: f64,
    z_return: f64,
    /// Vias of terrain-following takeoff and return legs made here.
    inserted: Vec<ViaPoint>,
}

/// Checks the clearance of `plan` over `terrain`; with `opts.insert`, adds via
/// points to `plan.via` until every segment keeps the limits (or the split
/// limit is hit).
pub fn check(
    terrain: &Terrain,
    plan: &mut Plan,
    opts: &ClearanceOptions,
) -> Result<ClearanceReport, GeoError> {
    let g = |x: f64, y: f64| terrain.ground_range(x, y);
    let ctx = Ctx {
        terrain,
        ground: &g,
        step: terrain.clearance_step(),
        lim: Limits::new(opts.min_m, opts.max_agl_m, plan.params.distance_m),
        opts,
    };
    let route = route(&ctx, plan)?;
    let mut report = ClearanceReport {
        min_clearance_limit_m: opts.min_m,
        max_agl_limit_m: opts.max_agl_m,
        home: route.home,
        takeoff_altitude_m: route.z_takeoff,
        return_altitude_m: route.z_return,
        min_clearance_m: f64::INFINITY,
        max_agl_m: f64::NEG_INFINITY,
        sample_step_m: ctx.step,
        segments: Vec::new(),
        too_low: Vec::new(),
        too_high: Vec::new(),
        inserted: route.inserted,
        insert_enabled: opts.insert,
        unchecked_samples: 0,
        ok: true,
        obstacles: None,
    };
    let vias = measure(&ctx, route.pieces, &mut report)?;
    report.ok = report.too_low.is_empty() && report.too_high.is_empty();
    if let Some(o) = &terrain.obstacles {
        obstacles_cover(terrain, &report.segments, ctx.step, &o.info.path)?;
        report.obstacles = Some(ObstacleUse::of(terrain, o, &report));
    }
    if !report.inserted.is_empty() {
        plan.via = vias;
    }
    Ok(report)
}

/// The path of `plan` as pieces: the takeoff leg, the photos through the
/// vias already in the plan, and the return leg.
fn route(ctx: &Ctx, plan: &Plan) -> Result<Route, GeoError> {
    let (ground, step) = (ctx.ground, ctx.step);
    let wps = &plan.waypoints;
    let first = wps.first().map_or([0.0; 3], |w| w.air);
    let last = wps.last().map_or([0.0; 3], |w| w.air);
    let hxy = ctx.opts.home.unwrap_or([first[0], first[1]]);
    let home = [
        hxy[0],
        hxy[1],
        ground(hxy[0], hxy[1]).map_or(f64::NAN, |g| g[1]),
    ];
    let mut route = Route {
        pieces: Vec::new(),
        home,
        z_takeoff: leg_altitude(ground, hxy, first, step, ctx.opts.min_m),
        z_return: leg_altitude(ground, hxy, last, step, ctx.opts.min_m),
        inserted: Vec::new(),
    };
    if wps.is_empty() {
        return Ok(route);
    }
    let vias_after = |k: Option<usize>| -> Vec<ViaPoint> {
        plan.via
            .iter()
            .filter(|v| v.after_index == k)
            .cloned()
            .collect()
    };
    let (a, mids, b) = home_leg(ctx, &mut route, first, None, vias_after(None))?;
    push_chain(
        &mut route.pieces,
        (SegmentKind::Takeoff, None, Some(0)),
        a,
        mids,
        b,
        None,
    );
    for k in 0..wps.len() - 1 {
        let (w0, w1) = (&wps[k], &wps[k + 1]);
        let kind = if w0.line == w1.line {
            SegmentKind::Line
        } else if w0.cell == w1.cell {
            SegmentKind::Turn
        } else {
            SegmentKind::Transit
        };
        let ends = (kind, Some(k), Some(k + 1));
        push_chain(
            &mut route.pieces,
            ends,
            w0.air,
            vias_after(Some(k)),
            w1.air,
            Some(k),
        );
    }
    let n = wps.len() - 1;
    let (a, mids, b) = home_leg(ctx, &mut route, last, Some(n), vias_after(Some(n)))?;
    push_chain(
        &mut route.pieces,
        (SegmentKind::Return, Some(n), None),
        a,
        mids,
        b,
        Some(n),
    );
    Ok(route)
}

/// A straight chain: its start, the vias between, its end.
type Chain = ([f64; 3], Vec<ViaPoint>, [f64; 3]);

/// The takeoff leg to the air point `air` (`after` None) or the return leg
/// from it: its ends and the vias between. A leg that has vias already is
/// flown through them, from (to) home at the altitude of its first (last)
/// via; otherwise it is level at the route's takeoff (return) altitude,
/// unless that breaks the AGL limit over a valley: then, with insertion, it
/// follows the terrain through new vias (added to `route.inserted`).
fn home_leg(
    ctx: &Ctx,
    route: &mut Route,
    air: [f64; 3],
    after: Option<usize>,
    mut mids: Vec<ViaPoint>,
) -> Result<Chain, GeoError> {
    let takeoff = after.is_none();
    let (kind, z) = if takeoff {
        (SegmentKind::Takeoff, route.z_takeoff)
    } else {
        (SegmentKind::Return, route.z_return)
    };
    let home = route.home;
    let (above_home, above_air) = ([home[0], home[1], z], [air[0], air[1], z]);
    let level = if takeoff {
        (above_home, above_air)
    } else {
        (above_air, above_home)
    };
    let too_high = |(a, b): ([f64; 3], [f64; 3])| {
        sample(ctx.ground, a, b, ctx.step).max_agl > ctx.opts.max_agl_m
    };
    if mids.is_empty() && ctx.opts.insert && too_high(level) {
        let mut pts = terrain_leg(ctx.ground, [home[0], home[1]], air, ctx.step, &ctx.lim);
        if !takeoff {
            pts.reverse();
        }
        mids = pts
            .into_iter()
            .map(|p| via_at(ctx.terrain, after, p, kind, FOLLOW_WHY))
            .collect::<Result<_, _>>()?;
        route.inserted.extend(mids.iter().cloned());
    }
    let via_z = if takeoff { mids.first() } else { mids.last() }.map(|v| v.position[2]);
    let (a, b) = match via_z {
        Some(z) if takeoff => ([home[0], home[1], z], air),
        Some(z) => (air, [home[0], home[1], z]),
        None => level,
    };
    Ok((a, mids, b))
}

/// Appends the pieces from `a` through the vias `mids` to `b`, each with the
/// segment's kind and photo indices `(kind, from, to)`.
fn push_chain(
    pieces: &mut Vec<Piece>,
    (kind, from, to): (SegmentKind, Option<usize>, Option<usize>),
    a: [f64; 3],
    mids: Vec<ViaPoint>,
    b: [f64; 3],
    via_after: Option<usize>,
) {
    let mut prev = a;
    let ends = mids
        .into_iter()
        .map(|v| (v.position, Some(v)))
        .chain(std::iter::once((b, None)));
    for (p, end_via) in ends {
        pieces.push(Piece {
            kind,
            from,
            to,
            a: prev,
            b: p,
            via_after,
            end_via,
        });
        prev = p;
    }
}

/// Samples every piece into `report`'s segments (split first, with
/// insertion, until each keeps the limits); returns the via list rebuilt in
/// flight order: the old vias and the new ones between them.
fn measure(
    ctx: &Ctx,
    pieces: Vec<Piece>,
    report: &mut ClearanceReport,
) -> Result<Vec<ViaPoint>, GeoError> {
    let opts = ctx.opts;
    let mut vias: Vec<ViaPoint> = Vec::new();
    for pc in pieces {
        // Degenerate pieces (home right under the first photo) have nothing to sample.
        if DVec3::from(pc.a).abs_diff_eq(pc.b.into(), 1e-9) {
            vias.extend(pc.end_via);
            continue;
        }
        let mut chain = vec![pc.a, pc.b];
        if opts.insert {
            chain = split_until_safe(ctx.ground, pc.a, pc.b, ctx.step, &ctx.lim, 0);
            for &p in &chain[1..chain.len() - 1] {
                let v = via_at(ctx.terrain, pc.via_after, p, pc.kind, "terrain clearance")?;
                report.inserted.push(v.clone());
                vias.push(v);
            }
        }
        vias.extend(pc.end_via.clone());
        for w in chain.windows(2) {
            let s = sample(ctx.ground, w[0], w[1], ctx.step);
            report.unchecked_samples += s.unchecked;
            let seg = SegmentClearance {
                kind: pc.kind,
                from: pc.from,
                to: pc.to,
                start: w[0],
                end: w[1],
                min_clearance_m: s.min,
                worst_at: s.worst,
                max_agl_m: s.max_agl,
                ok: s.min >= opts.min_m && s.max_agl <= opts.max_agl_m,
            };
            report.min_clearance_m = report.min_clearance_m.min(s.min);
            report.max_agl_m = report.max_agl_m.max(s.max_agl);
            if s.min < opts.min_m {
                report.too_low.push(report.segments.len());
            }
            if s.max_agl > opts.max_agl_m {
                report.too_high.push(report.segments.len());
            }
            report.segments.push(seg);
        }
    }
    Ok(vias)
}

/// A via point at `p`, with its height above the ground and latitude/longitude.
fn via_at(
    terrain: &Terrain,
    after_index: Option<usize>,
    p: [f64; 3],
    kind: SegmentKind,
    why: &str,
) -> Result<ViaPoint, GeoError> {
    let agl = terrain.ground_at(p[0], p[1]).map_or(f64::NAN, |h| p[2] - h);
    let (lat, lon) = match terrain.crs() {
        Crs::Local => (None, None),
        crs => {
            let [lon, lat] = crate::geo::crs::to_lonlat(crs, p[0], p[1])?;
            (Some(lat), Some(lon))
        }
    };
    Ok(ViaPoint {
        after_index,
        position: p,
        agl_m: agl,
        lat,
        lon,
        reason: format!(
            "{why} on the {} segment",
            format!("{kind:?}").to_lowercase()
        ),
    })
}

/// Points at `agl` above the ground on the plan-view line from `home` to
/// `air` (home end first, both ends included at home, excluded at `air`),
/// every [`FOLLOW_SPACING_STEPS`] samples.
fn follow(ground: GroundFn, home: [f64; 2], air: [f64; 3], step: f64, agl: f64) -> Vec<[f64; 3]> {
    let (n, at) = plan_line(home, air, FOLLOW_SPACING_STEPS * step);
    (0..n)
        .filter_map(|k| {
            let p = at(k);
            ground(p.x, p.y).map(|h| [p.x, p.y, h[1] + agl])
        })
        .collect()
}

/// The plan-view line from `home` to below `air` in n ≥ 1 steps of at most
/// `spacing`, and its k-th point.
fn plan_line(home: [f64; 2], air: [f64; 3], spacing: f64) -> (usize, impl Fn(usize) -> DVec2) {
    let home = DVec2::from(home);
    let d = DVec3::from(air).truncate() - home;
    let n = ((d.x.hypot(d.y) / spacing).ceil() as usize).max(1);
    (n, move |k| home + (k as f64 / n as f64) * d)
}

/// The altitude of a level leg between planar `home` and air point `air`: at
/// least the air point's, and twice `min_m` above the ground under the leg.
pub fn leg_altitude(ground: GroundFn, home: [f64; 2], air: [f64; 3], step: f64, min_m: f64) -> f64 {
    let (n, at) = plan_line(home, air, step);
    (0..=n)
        .filter_map(|k| {
            let p = at(k);
            ground(p.x, p.y)
        })
        .map(|h| h[1] + 2.0 * min_m)
        .fold(air[2], f64::max)
}

/// The points of a→b with via points added, recursively, until every
/// sub-segment keeps `lim` or the depth limit is reached: above the worst
/// sample at twice the minimum clearance when too low, else above the
/// highest-AGL sample at the following height when too high.
pub fn split_until_safe(
    ground: GroundFn,
    a: [f64; 3],
    b: [f64; 3],
    step: f64,
    lim: &Limits,
    depth: usize,
) -> Vec<[f64; 3]> {
    let s = sample(ground, a, b, step);
    let low = s.min < lim.min_m;
    let high = s.max_agl > lim.max_agl_m;
    if !(low || high) || depth >= MAX_SPLIT_DEPTH {
        return vec![a, b];
    }
    let via = if low {
        let g = s.worst[2] - s.min;
        [s.worst[0], s.worst[1], g + 2.0 * lim.min_m]
    } else {
        let (x, y) = (s.highest[0], s.highest[1]);
        let g = ground(x, y).map_or(s.highest[2] - s.max_agl, |g| g[1]);
        [x, y, g + lim.follow_agl_m]
    };
    // A via on an end point cannot split the segment (an air point itself
    // too high or too low): report it as it is.
    let at_end = |p: [f64; 3]| (p[0] - via[0]).hypot(p[1] - via[1]) < 1e-9;
    if at_end(a) || at_end(b) {
        return vec![a, b];
    }
    let mut left = split_until_safe(ground, a, via, step, lim, depth + 1);
    let right = split_until_safe(ground, via, b, step, lim, depth + 1);
    left.pop();
    left.extend(right);
    left
}
