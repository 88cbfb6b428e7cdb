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
//! altitude is chosen; the report gives both altitudes for mission export.
//! Home is the terrain under the first photo waypoint unless given (then the
//! takeoff leg is empty).
//!
//! Every straight, non-vertical segment (through the non-photo [`ViaPoint`]s
//! already in the plan) is sampled at half a DEM cell or finer (at most 5 m):
//! the clearance of a sample is its height above the surface directly below.
//! Vertical climbs and descents are not sampled: they rise from a point that
//! is checked, or meet the ground at home by definition.
//!
//! A segment whose clearance is below [`ClearanceOptions::min_m`] fails the
//! plan, or, with [`ClearanceOptions::insert`], gets a via point above its
//! worst sample at twice the minimum clearance, re-checked recursively on both
//! halves until every sample clears.

use serde::{Deserialize, Serialize};

use crate::geo::{Crs, GeoError};
use crate::plan::{Plan, Terrain};
use crate::surface::Surface;

/// Default minimum clearance above the terrain, metres.
pub const DEFAULT_MIN_CLEARANCE_M: f64 = 5.0;
/// Default maximum height above ground (a common legal limit: 120 m in the
/// EU's open category and 400 ft in the US).
pub const DEFAULT_MAX_AGL_M: f64 = 120.0;
/// Spacing of the via points of a terrain-following takeoff or return leg,
/// in clearance samples.
const FOLLOW_SPACING_STEPS: f64 = 10.0;
const FOLLOW_WHY: &str = "terrain following under the AGL limit";
/// How many times a segment may be split when inserting via points.
const MAX_SPLIT_DEPTH: usize = 8;

/// Options of the clearance check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceOptions {
    pub min_m: f64,
    pub max_agl_m: f64,
    /// Insert via points above the terrain where a segment is too low.
    pub insert: bool,
    /// Planar home position; None: under the first photo waypoint.
    pub home: Option<[f64; 2]>,
}

impl Default for ClearanceOptions {
    fn default() -> Self {
        ClearanceOptions {
            min_m: DEFAULT_MIN_CLEARANCE_M,
            max_agl_m: DEFAULT_MAX_AGL_M,
            insert: false,
            home: None,
        }
    }
}

/// A non-photo waypoint of the path (inserted for terrain clearance), flown
/// after photo waypoint `after_index` (None: on the takeoff leg, before photo
/// 0; the last photo's index: on the return leg). Vias with the same
/// `after_index` are flown in list order. Mission export must emit them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViaPoint {
    pub after_index: Option<usize>,
    /// Position in the planning CRS, z above mean sea level (as the photo waypoints).
    pub position: [f64; 3],
    pub agl_m: f64,
    /// WGS 84 latitude/longitude (absent without a CRS).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lat: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub lon: Option<f64>,
    pub reason: String,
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
    /// Samples whose ground was outside the surface (not checked).
    pub unchecked_samples: usize,
    pub ok: bool,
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

/// Samples of one straight segment: (min clearance, where, max AGL, unchecked).
struct Sampled {
    min: f64,
    worst: [f64; 3],
    max_agl: f64,
    unchecked: usize,
}

fn sample(surface: &Surface, a: [f64; 3], b: [f64; 3], step: f64) -> Sampled {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
    let n = ((len / step).ceil() as usize).max(1);
    let mut out = Sampled {
        min: f64::INFINITY,
        worst: a,
        max_agl: f64::NEG_INFINITY,
        unchecked: 0,
    };
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let p = [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ];
        match surface.height_at(p[0], p[1]) {
            Some(h) => {
                let c = p[2] - h;
                if c < out.min {
                    out.min = c;
                    out.worst = p;
                }
                out.max_agl = out.max_agl.max(c);
            }
            None => out.unchecked += 1,
        }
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

/// Checks the clearance of `plan` over `terrain`; with `opts.insert`, adds via
/// points to `plan.via` until every segment clears (or the split limit is hit).
pub fn check(
    terrain: &Terrain,
    plan: &mut Plan,
    opts: &ClearanceOptions,
) -> Result<ClearanceReport, GeoError> {
    let surface = &terrain.surface;
    let step = super::coverage::march_step(terrain).min(5.0);
    let wps = &plan.waypoints;
    let first = wps.first().map_or([0.0; 3], |w| w.air);
    let last = wps.last().map_or([0.0; 3], |w| w.air);
    let hxy = opts.home.unwrap_or([first[0], first[1]]);
    let home = [
        hxy[0],
        hxy[1],
        surface.height_at(hxy[0], hxy[1]).unwrap_or(f64::NAN),
    ];
    let vias_after = |k: Option<usize>| -> Vec<ViaPoint> {
        plan.via
            .iter()
            .filter(|v| v.after_index == k)
            .cloned()
            .collect()
    };
    // Vias of terrain-following takeoff/return legs made here.
    let mut inserted_legs: Vec<ViaPoint> = Vec::new();
    // The path as pieces, through the vias already in the plan.
    let mut pieces: Vec<Piece> = Vec::new();
    let mut push_chain = |kind, from, to, a: [f64; 3], mids: Vec<ViaPoint>, b, via_after| {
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
    };
    let z_takeoff = leg_altitude(surface, [home[0], home[1]], first, step, opts.min_m);
    let z_return = leg_altitude(surface, [home[0], home[1]], last, step, opts.min_m);
    // Over rough terrain a level leg may break the AGL limit; with insertion
    // it follows the terrain instead, through via points at the plan's
    // distance above it. A leg that has vias already is flown through them,
    // from (to) home at the altitude of its first (last) via.
    let follow_agl = plan
        .params
        .distance_m
        .min(0.5 * opts.max_agl_m)
        .max(2.0 * opts.min_m);
    let home_xy = [home[0], home[1]];
    let level_too_high =
        |a: [f64; 3], b: [f64; 3]| sample(surface, a, b, step).max_agl > opts.max_agl_m;
    if !wps.is_empty() {
        let mut mids = vias_after(None);
        let top = [home[0], home[1], z_takeoff];
        let over_first = [first[0], first[1], z_takeoff];
        let mut new_takeoff = Vec::new();
        if mids.is_empty() && opts.insert && level_too_high(top, over_first) {
            new_takeoff = follow(surface, home_xy, first, step, follow_agl);
            mids = new_takeoff
                .iter()
                .map(|&p| via_at(surface, terrain, None, p, SegmentKind::Takeoff, FOLLOW_WHY))
                .collect::<Result<_, _>>()?;
        }
        let (a, b) = match mids.first() {
            Some(v) => ([home[0], home[1], v.position[2]], first),
            None => (top, over_first),
        };
        inserted_legs.extend(mids.iter().filter(|_| !new_takeoff.is_empty()).cloned());
        push_chain(SegmentKind::Takeoff, None, Some(0), a, mids, b, None);
        for k in 0..wps.len() - 1 {
            let (w0, w1) = (&wps[k], &wps[k + 1]);
            let kind = if w0.line == w1.line {
                SegmentKind::Line
            } else if w0.cell == w1.cell {
                SegmentKind::Turn
            } else {
                SegmentKind::Transit
            };
            push_chain(
                kind,
                Some(k),
                Some(k + 1),
                w0.air,
                vias_after(Some(k)),
                w1.air,
                Some(k),
            );
        }
        let n = wps.len() - 1;
        let mut mids = vias_after(Some(n));
        let start = [last[0], last[1], z_return];
        let over_home = [home[0], home[1], z_return];
        let mut new_return = false;
        if mids.is_empty() && opts.insert && level_too_high(start, over_home) {
            let mut pts = follow(surface, home_xy, last, step, follow_agl);
            pts.reverse();
            mids = pts
                .iter()
                .map(|&p| {
                    via_at(
                        surface,
                        terrain,
                        Some(n),
                        p,
                        SegmentKind::Return,
                        FOLLOW_WHY,
                    )
                })
                .collect::<Result<_, _>>()?;
            new_return = true;
        }
        let (a, b) = match mids.last() {
            Some(v) => (last, [home[0], home[1], v.position[2]]),
            None => (start, over_home),
        };
        if new_return {
            inserted_legs.extend(mids.iter().cloned());
        }
        push_chain(SegmentKind::Return, Some(n), None, a, mids, b, Some(n));
    }
    let mut report = ClearanceReport {
        min_clearance_limit_m: opts.min_m,
        max_agl_limit_m: opts.max_agl_m,
        home,
        takeoff_altitude_m: z_takeoff,
        return_altitude_m: z_return,
        min_clearance_m: f64::INFINITY,
        max_agl_m: f64::NEG_INFINITY,
        sample_step_m: step,
        segments: Vec::new(),
        too_low: Vec::new(),
        too_high: Vec::new(),
        inserted: Vec::new(),
        unchecked_samples: 0,
        ok: true,
    };
    report.inserted.extend(inserted_legs);
    // The via list rebuilt in flight order: old vias and new ones between them.
    let mut vias: Vec<ViaPoint> = Vec::new();
    for pc in pieces {
        // Degenerate pieces (home right under the first photo) have nothing to sample.
        if (0..3).all(|i| (pc.a[i] - pc.b[i]).abs() < 1e-9) {
            vias.extend(pc.end_via);
            continue;
        }
        let mut chain = vec![pc.a, pc.b];
        if opts.insert {
            chain = split_until_clear(surface, pc.a, pc.b, step, opts.min_m, 0);
            for &p in &chain[1..chain.len() - 1] {
                let v = via_at(
                    surface,
                    terrain,
                    pc.via_after,
                    p,
                    pc.kind,
                    "terrain clearance",
                )?;
                report.inserted.push(v.clone());
                vias.push(v);
            }
        }
        vias.extend(pc.end_via.clone());
        for w in chain.windows(2) {
            let s = sample(surface, w[0], w[1], step);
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
    report.ok = report.too_low.is_empty() && report.too_high.is_empty();
    if !report.inserted.is_empty() {
        plan.via = vias;
    }
    Ok(report)
}

/// A via point at `p`, with its AGL and latitude/longitude.
fn via_at(
    surface: &Surface,
    terrain: &Terrain,
    after_index: Option<usize>,
    p: [f64; 3],
    kind: SegmentKind,
    why: &str,
) -> Result<ViaPoint, GeoError> {
    let agl = surface.height_at(p[0], p[1]).map_or(f64::NAN, |h| p[2] - h);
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

/// Points at `agl` above the terrain on the plan-view line from `home` to
/// `air` (home end first, both ends included at home, excluded at `air`),
/// every [`FOLLOW_SPACING_STEPS`] samples.
fn follow(surface: &Surface, home: [f64; 2], air: [f64; 3], step: f64, agl: f64) -> Vec<[f64; 3]> {
    let len = (air[0] - home[0]).hypot(air[1] - home[1]);
    let n = ((len / (FOLLOW_SPACING_STEPS * step)).ceil() as usize).max(1);
    (0..n)
        .filter_map(|k| {
            let t = k as f64 / n as f64;
            let (x, y) = (
                home[0] + t * (air[0] - home[0]),
                home[1] + t * (air[1] - home[1]),
            );
            surface.height_at(x, y).map(|h| [x, y, h + agl])
        })
        .collect()
}

/// The altitude of a level leg between planar `home` and air point `air`: at
/// least the air point's, and twice `min_m` above the terrain under the leg.
fn leg_altitude(surface: &Surface, home: [f64; 2], air: [f64; 3], step: f64, min_m: f64) -> f64 {
    let len = (air[0] - home[0]).hypot(air[1] - home[1]);
    let n = ((len / step).ceil() as usize).max(1);
    (0..=n)
        .filter_map(|k| {
            let t = k as f64 / n as f64;
            surface.height_at(
                home[0] + t * (air[0] - home[0]),
                home[1] + t * (air[1] - home[1]),
            )
        })
        .map(|h| h + 2.0 * min_m)
        .fold(air[2], f64::max)
}

/// The points of a→b with via points added above the worst sample, recursively,
/// until every sub-segment clears `min_m` or the depth limit is reached.
fn split_until_clear(
    surface: &Surface,
    a: [f64; 3],
    b: [f64; 3],
    step: f64,
    min_m: f64,
    depth: usize,
) -> Vec<[f64; 3]> {
    let s = sample(surface, a, b, step);
    if s.min >= min_m || depth >= MAX_SPLIT_DEPTH {
        return vec![a, b];
    }
    let ground = s.worst[2] - s.min;
    let via = [s.worst[0], s.worst[1], ground + 2.0 * min_m];
    let mut left = split_until_clear(surface, a, via, step, min_m, depth + 1);
    let right = split_until_clear(surface, via, b, step, min_m, depth + 1);
    left.pop();
    left.extend(right);
    left
}
