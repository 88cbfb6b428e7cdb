//! The mission item sequence for ArduPilot Copter (and PX4 where the same
//! commands apply), built from a plan:
//!
//! ```text
//! [home] TAKEOFF(T) CHANGE_SPEED [WP above first at T]
//!   per photo k: MOUNT_CONTROL(pitch_k, roll_k) [CONDITION_YAW(ψ_k)] WAYPOINT_k(hold) TRIGGER
//! [WP above last at R] RTL | WP(home, R) LAND(home)
//! ```
//!
//! DO commands run when the preceding NAV command completes, so the gimbal
//! command for photo k runs as the vehicle leaves photo k−1 and has the whole
//! leg to settle; the trigger runs after the hold at the waypoint.
//! CONDITION_YAW is added where ArduPilot's default yaw (face the next
//! waypoint) would differ from the line heading: the first photo of each line,
//! reached across a turn. The heading also goes into NAV_WAYPOINT param 4
//! (PX4 uses it; ArduPilot Copter ignores it).
//!
//! The first photo of a part holds [`FIRST_TURN_S`] longer: it is reached
//! straight after the vertical climb, from whatever heading the vehicle took
//! off with, and ArduPilot's NAV_WAYPOINT does not wait for CONDITION_YAW
//! (seen in SITL: 3.1° still to go after a 90° turn and a 1 s hold).

use crate::analysis::clearance::{self, Limits};
use crate::geo;
use crate::plan::{Plan, Waypoint};

use super::{MissionError, MissionParam};

/// MAVLink command ids used here.
pub mod cmd {
    pub const NAV_WAYPOINT: u16 = 16;
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    pub const NAV_LAND: u16 = 21;
    pub const NAV_TAKEOFF: u16 = 22;
    pub const CONDITION_YAW: u16 = 115;
    pub const DO_CHANGE_SPEED: u16 = 178;
    pub const DO_DIGICAM_CONTROL: u16 = 203;
    pub const DO_MOUNT_CONTROL: u16 = 205;
    pub const IMAGE_START_CAPTURE: u16 = 2000;
}

/// MAVLink frames used here.
pub mod frame {
    /// Altitude above mean sea level.
    pub const GLOBAL: u8 = 0;
    /// Not a coordinate frame: a command without a position. QGC sends its
    /// param5/6 unscaled only with this frame, so every DO/CONDITION item uses it.
    pub const MISSION: u8 = 2;
    /// Altitude relative to home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
}

/// Extra hold at a part's first photo, seconds: a turn of up to 180° from
/// the unknown takeoff heading at ArduCopter's auto-yaw slew of 60°/s
/// (ATC_SLEW_YAW default 6000 cdeg/s, used for CONDITION_YAW at rate 0),
/// plus the yaw controller's settling. A whole number: ArduPilot stores the
/// hold in whole seconds.
pub const FIRST_TURN_S: f64 = 3.0;

/// MAV_MOUNT_MODE_MAVLINK_TARGETING: DO_MOUNT_CONTROL param 7.
pub const MOUNT_MODE_MAVLINK_TARGETING: f32 = 2.0;

/// One mission item, as MISSION_ITEM_INT carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionItem {
    pub seq: u16,
    pub frame: u8,
    pub command: u16,
    pub current: u8,
    pub autocontinue: u8,
    pub params: [f32; 4],
    /// Latitude·1e7 for positional items, else raw param 5.
    pub x: i32,
    /// Longitude·1e7 for positional items, else raw param 6.
    pub y: i32,
    /// Altitude in the item's frame, or param 7.
    pub z: f32,
}

impl MissionItem {
    /// Whether x/y/z are a position (lat·1e7, lon·1e7, altitude).
    pub fn is_positional(&self) -> bool {
        self.frame != frame::MISSION
    }

    /// param5 and param6 as real numbers (degrees for positional items).
    pub fn param5_6(&self) -> (f64, f64) {
        if self.is_positional() {
            (self.x as f64 / 1e7, self.y as f64 / 1e7)
        } else {
            (self.x as f64, self.y as f64)
        }
    }
}

/// The altitude frame of a mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AltFrame {
    /// MAV_FRAME_GLOBAL (0): metres above mean sea level, straight from the DEM.
    Amsl,
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT (3): metres above the home elevation.
    RelativeHome,
}

impl AltFrame {
    pub fn mav_frame(self) -> u8 {
        match self {
            AltFrame::Amsl => frame::GLOBAL,
            AltFrame::RelativeHome => frame::GLOBAL_RELATIVE_ALT,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            AltFrame::Amsl => "AMSL (MAV_FRAME_GLOBAL, 0)",
            AltFrame::RelativeHome => "relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3)",
        }
    }
}

/// How photos are triggered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// DO_DIGICAM_CONTROL shutter (any ArduPilot camera backend).
    Digicam,
    /// IMAGE_START_CAPTURE, one image (ArduPilot 4.4+, PX4, MAVLink cameras).
    ImageStartCapture,
}

/// What the mission does at the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Rtl,
    Land,
}

/// The planned home / takeoff point.
#[derive(Debug, Clone, PartialEq)]
pub struct Home {
    pub lat: f64,
    pub lon: f64,
    /// Ground elevation at home, metres AMSL (the plan's vertical datum).
    pub elevation_amsl_m: f64,
    /// Home in the planning CRS, when known (for terrain checks).
    pub xy: Option<[f64; 2]>,
    /// Where the home and its elevation came from, for the user.
    pub source: String,
}

/// Terrain height lookup in the planning CRS (None outside the model).
pub type TerrainFn<'a> = &'a dyn Fn(f64, f64) -> Option<f64>;

/// Everything that shapes the mission besides the plan.
#[derive(Clone)]
pub struct MissionOptions<'a> {
    pub frame: AltFrame,
    pub trigger: Trigger,
    pub end: End,
    pub home: Home,
    /// Height kept above the highest terrain on the climb-out and return legs.
    pub clearance_m: f64,
    /// Refuse (or split, with `split`) missions with more items than this:
    /// 10 to 65 535 (MAVLink counts items in 16 bits), or [`NO_ITEM_LIMIT`].
    pub max_items: usize,
    pub split: bool,
    /// Split so that each part's estimated flight time stays under this.
    pub max_flight_s: Option<f64>,
    /// Put home as item 0 (ArduPilot, QGC WPL); PX4 takes none.
    pub include_home: bool,
    pub climb_m_s: f64,
    pub descent_m_s: f64,
    /// The ground (the higher of the surface and the DEM), when a DEM is at
    /// hand: the plan was made here, or `--plan`'s DEM was reloaded.
    pub terrain: Option<TerrainFn<'a>>,
    /// Why there is no terrain, for the warning (e.g. the plan's DEM is gone).
    pub no_terrain_reason: Option<String>,
    /// Sampling step of the takeoff and return legs on the terrain, metres.
    pub terrain_step_m: f64,
    /// The takeoff and return legs keep at least this clearance ...
    pub min_clearance_m: f64,
    /// ... and at most this height above the ground; a level leg that breaks
    /// it follows the terrain at `clearance_m` instead.
    pub max_agl_m: f64,
}

impl<'a> MissionOptions<'a> {
    /// Defaults: AMSL, DIGICAM, RTL, 20 m clearance, 700 items, no split.
    pub fn new(home: Home) -> MissionOptions<'a> {
        MissionOptions {
            frame: AltFrame::Amsl,
            trigger: Trigger::Digicam,
            end: End::Rtl,
            home,
            clearance_m: 20.0,
            max_items: 700,
            split: false,
            max_flight_s: None,
            include_home: true,
            climb_m_s: 2.5,
            descent_m_s: 1.5,
            terrain: None,
            no_terrain_reason: None,
            terrain_step_m: 5.0,
            min_clearance_m: crate::analysis::clearance::DEFAULT_MIN_CLEARANCE_M,
            max_agl_m: crate::analysis::clearance::DEFAULT_MAX_AGL_M,
        }
    }
}

/// One flyable mission: takeoff to RTL/land.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub items: Vec<MissionItem>,
    /// Plan waypoint indices flown, [first, last].
    pub waypoints: [usize; 2],
    /// Takeoff / climb-out altitude and return altitude, metres AMSL.
    pub takeoff_amsl_m: f64,
    pub return_amsl_m: f64,
    /// Estimated flight time, seconds.
    pub flight_s: f64,
}

/// The whole mission: one part, or several when split.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub parts: Vec<Part>,
    pub frame: AltFrame,
    pub vertical_datum: String,
    pub home: Home,
    /// Notes for the user (terrain not checked, headings not converted, ...).
    pub warnings: Vec<String>,
}

impl Mission {
    /// Altitude of a point given in AMSL, in the mission's frame.
    pub fn alt_in_frame(&self, amsl: f64) -> f64 {
        alt_in_frame(self.frame, &self.home, amsl)
    }
}

fn alt_in_frame(f: AltFrame, home: &Home, amsl: f64) -> f64 {
    match f {
        AltFrame::Amsl => amsl,
        AltFrame::RelativeHome => amsl - home.elevation_amsl_m,
    }
}

/// lat/lon of every waypoint, or the error naming the export.
pub fn latlon(w: &Waypoint, what: &str, plan: &Plan) -> Result<(f64, f64), MissionError> {
    match (w.lat, w.lon) {
        (Some(la), Some(lo)) if la.is_finite() && lo.is_finite() => Ok((la, lo)),
        _ => Err(MissionError::NoLatLon {
            what: what.to_string(),
            crs: plan.crs.label(),
        }),
    }
}

/// Degrees to the MAVLink integer (1e-7 degree) representation.
pub fn deg_e7(d: f64) -> i32 {
    (d * 1e7).round() as i32
}

/// Local east/north metres of (lat, lon) from (lat0, lon0), WGS 84 radii of
/// curvature: accurate to well under 0.1 % over a survey's extent.
pub fn enu(lat0: f64, lon0: f64, lat: f64, lon: f64) -> [f64; 2] {
    const A: f64 = 6_378_137.0;
    const E2: f64 = 6.694_379_990_14e-3;
    let phi = (0.5 * (lat0 + lat)).to_radians();
    let w = (1.0 - E2 * phi.sin().powi(2)).sqrt();
    let n = A / w;
    let m = A * (1.0 - E2) / (w * w * w);
    [
        (lon - lon0).to_radians() * n * phi.cos(),
        (lat - lat0).to_radians() * m,
    ]
}

/// True bearing (degrees clockwise from true north) from a to b.
fn bearing(a: (f64, f64), b: (f64, f64)) -> f64 {
    let d = enu(a.0, a.1, b.0, b.1);
    d[0].atan2(d[1]).to_degrees().rem_euclid(360.0)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The true heading of each waypoint. The plan's headings are from grid
/// north; the vehicle yaws from true north, so a point 10 m ahead along the
/// grid heading is converted through the CRS and the true bearing taken
/// (this applies the grid convergence, up to a few degrees in a UTM zone).
/// Air points wiggle across the line (they follow the normals), so their own
/// lat/lon cannot give the line's direction. Falls back to the grid heading
/// with a warning when the CRS has no transform (local frames).
fn true_headings(plan: &Plan, warnings: &mut Vec<String>) -> Vec<f64> {
    let mut fallback = 0usize;
    let out = plan
        .waypoints
        .iter()
        .map(|w| {
            match w
                .lat
                .zip(w.lon)
                .map(|(la, lo)| true_heading(&plan.crs, w, la, lo))
            {
                Some(Ok(h)) => h,
                _ => {
                    fallback += 1;
                    w.heading_deg
                }
            }
        })
        .collect();
    if fallback > 0 {
        warnings.push(format!(
            "{fallback} waypoint(s): yaw set to the grid heading (the CRS {} has no transform to true north); the error is the grid convergence",
            plan.crs
        ));
    }
    out
}

/// The true heading of waypoint `w`, whose air point is at (lat, lon): the
/// true bearing of a point 10 m ahead along its grid heading, converted
/// through `crs` (mission export's yaw; check-flight compares against it).
pub fn true_heading(
    crs: &crate::geo::Crs,
    w: &Waypoint,
    lat: f64,
    lon: f64,
) -> Result<f64, crate::geo::GeoError> {
    let (s, c) = w.heading_deg.to_radians().sin_cos();
    let [lo, la] = geo::crs::to_lonlat(crs, w.air[0] + 10.0 * s, w.air[1] + 10.0 * c)?;
    Ok(bearing((lat, lon), (la, lo)))
}

/// The true heading of `w` where it has lat/lon and the CRS converts, else None.
pub fn true_heading_of(plan: &Plan, w: &Waypoint) -> Option<f64> {
    let (lat, lon) = w.lat.zip(w.lon)?;
    true_heading(&plan.crs, w, lat, lon).ok()
}

/// Builds the mission, splitting by item count or flight time if asked.
pub fn build(plan: &Plan, opt: &MissionOptions) -> Result<Mission, MissionError> {
    if plan.waypoints.is_empty() {
        return Err(MissionError::BadOption {
            param: MissionParam::Waypoints,
            msg: "the plan has no waypoints".into(),
        });
    }
    for w in &plan.waypoints {
        latlon(w, "the mission", plan)?;
    }
    check_options(opt)?;
    let mut warnings = Vec::new();
    let headings = true_headings(plan, &mut warnings);
    let ctx = Ctx {
        plan,
        opt,
        headings,
        router: (!plan.no_fly.is_empty()).then(|| {
            let [lo, hi] = crate::plan::no_fly::flown_range(plan);
            super::no_fly::router(
                &plan.no_fly,
                [lo.min(opt.home.elevation_amsl_m), hi + opt.clearance_m],
                super::no_fly::margin(plan),
            )
        }),
    };
    super::no_fly::check_home(
        &plan.no_fly,
        &opt.home,
        plan.waypoints[0]
            .alt_amsl_m
            .max(opt.home.elevation_amsl_m + opt.clearance_m),
    )?;
    if opt.terrain.is_none() || opt.home.xy.is_none() {
        let why = match (&opt.no_terrain_reason, opt.terrain.is_none()) {
            (Some(r), true) => r.clone(),
            (None, true) => "no DEM is at hand".to_string(),
            _ => "home is not known in the planning CRS".to_string(),
        };
        warnings.push(format!(
            "the climb-out and return legs were NOT checked against the terrain between home and the survey ({why}), neither for clearance nor for the {:.0} m AGL limit; the takeoff and return altitudes are the highest terrain known in the plan + {} m",
            opt.max_agl_m,
            opt.clearance_m
        ));
    }
    let n = plan.waypoints.len();
    let mut parts = Vec::new();
    let mut start = 0;
    let whole = ctx.part(start, n - 1, &mut warnings)?;
    let needs_split =
        whole.items.len() > opt.max_items || opt.max_flight_s.is_some_and(|t| whole.flight_s > t);
    if !needs_split {
        parts.push(whole);
    } else if whole.items.len() > opt.max_items && !opt.split && opt.max_flight_s.is_none() {
        return Err(MissionError::TooManyItems {
            count: whole.items.len(),
            limit: opt.max_items,
        });
    } else {
        let mut scratch = Vec::new();
        while start < n {
            let fits = |p: &Part| {
                p.items.len() <= opt.max_items && opt.max_flight_s.is_none_or(|t| p.flight_s <= t)
            };
            let first = ctx.part(start, start, &mut scratch)?;
            if !fits(&first) {
                return Err(MissionError::BadOption {
                    param: if first.items.len() > opt.max_items { MissionParam::MaxItems } else { MissionParam::MaxFlight },
                    msg: format!(
                        "even a part with the single waypoint {start} does not fit ({} items, about {:.0} s of flight): \
                         the climb-out and return legs to it from home follow the terrain, so on a large survey they \
                         alone fill a part; plan the area in blocks each flown from a home beside it (--area per block, \
                         --home), or raise the limit if the autopilot has room",
                        first.items.len(),
                        first.flight_s
                    ),
                });
            }
            let mut best = first;
            let mut end = start;
            while end + 1 < n {
                let cand = ctx.part(start, end + 1, &mut scratch)?;
                if !fits(&cand) {
                    break;
                }
                best = cand;
                end += 1;
            }
            parts.push(best);
            start = end + 1;
        }
    }
    Ok(Mission {
        parts,
        frame: opt.frame,
        vertical_datum: plan.altitude.vertical_datum.clone(),
        home: opt.home.clone(),
        warnings,
    })
}

/// No item limit: for files that are only looked at (KML, GeoJSON, CSV),
/// which no autopilot loads, so a 100 km² survey is drawn whole.
pub const NO_ITEM_LIMIT: usize = usize::MAX;

/// The item limit a mission may be given: at least a takeoff, a few photos
/// and the return; at most what MAVLink's 16-bit sequence numbers count.
pub fn check_max_items(n: usize) -> Result<(), MissionError> {
    if n < 10 || n > u16::MAX as usize {
        return Err(MissionError::BadOption {
            param: MissionParam::MaxItems,
            msg: format!("must be between 10 and 65535, got {n}"),
        });
    }
    Ok(())
}

fn check_options(opt: &MissionOptions) -> Result<(), MissionError> {
    let pos = |param: MissionParam, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(MissionError::BadOption {
                param,
                msg: format!("must be a positive number, got {v}"),
            })
        }
    };
    pos(MissionParam::Clearance, opt.clearance_m)?;
    pos(MissionParam::ClimbRate, opt.climb_m_s)?;
    pos(MissionParam::DescentRate, opt.descent_m_s)?;
    if let Some(t) = opt.max_flight_s {
        pos(MissionParam::MaxFlight, t)?;
    }
    if opt.max_items != NO_ITEM_LIMIT {
        check_max_items(opt.max_items)?;
    }
    let h = &opt.home;
    if !(h.lat.is_finite() && h.lon.is_finite() && h.lat.abs() <= 90.0 && h.lon.abs() <= 180.0) {
        return Err(MissionError::BadOption {
            param: MissionParam::Home,
            msg: format!("({}, {}) is not a latitude/longitude", h.lat, h.lon),
        });
    }
    if !h.elevation_amsl_m.is_finite() {
        return Err(MissionError::BadOption {
            param: MissionParam::Home,
            msg: "the home elevation is unknown".into(),
        });
    }
    Ok(())
}

struct Ctx<'p, 'o> {
    plan: &'p Plan,
    opt: &'p MissionOptions<'o>,
    headings: Vec<f64>,
    /// Routes the home legs round the plan's no-fly zones (None: no zones).
    router: Option<crate::geo::zone_geom::Router>,
}

impl Ctx<'_, '_> {
    fn ll(&self, k: usize) -> (f64, f64) {
        let w = &self.plan.waypoints[k];
        (w.lat.unwrap_or(f64::NAN), w.lon.unwrap_or(f64::NAN))
    }

    /// The highest terrain between home and waypoint k, AMSL.
    fn terrain_max(&self, k: usize, warnings: &mut Vec<String>) -> f64 {
        let w = &self.plan.waypoints[k];
        let home = &self.opt.home;
        let below_wp = w.alt_amsl_m - w.agl_m;
        let known = [home.elevation_amsl_m, below_wp]
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        if let (Some(t), Some(h)) = (self.opt.terrain, home.xy) {
            let (a, b) = (h, [w.air[0], w.air[1]]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let steps = ((len / 5.0).ceil() as usize).max(1);
            let mut m = known;
            let mut missing = 0usize;
            for s in 0..=steps {
                let f = s as f64 / steps as f64;
                match t(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])) {
                    Some(z) if z.is_finite() => m = m.max(z),
                    _ => missing += 1,
                }
            }
            if missing > 0 {
                let all = self.plan_terrain_max();
                let msg = format!(
                    "part of the leg between home and waypoint(s) lies outside the DEM's model; assumed terrain up to the survey's highest ({all:.1} m AMSL) there"
                );
                if !warnings.contains(&msg) {
                    warnings.push(msg);
                }
                m = m.max(all);
            }
            m
        } else {
            known.max(self.plan_terrain_max())
        }
    }

    /// The highest footprint or below-air-point terrain of the whole plan.
    fn plan_terrain_max(&self) -> f64 {
        self.plan
            .waypoints
            .iter()
            .flat_map(|w| [w.footprint[2], w.alt_amsl_m - w.agl_m])
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The takeoff (`to_wp`) or return leg between home and waypoint k, as
    /// flown above the terrain (planning CRS, AMSL), home end first; empty:
    /// the level leg at `level` is kept. A level leg that breaks the AGL limit
    /// (a valley under it) follows the terrain instead; either is sampled on
    /// the ground and refused when it breaks a limit.
    fn leg(
        &self,
        k: usize,
        level: f64,
        what: &str,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<[f64; 3]>, MissionError> {
        let opt = self.opt;
        let (Some(height), Some(h)) = (opt.terrain, opt.home.xy) else {
            return Ok(Vec::new());
        };
        let g = |x: f64, y: f64| height(x, y).map(|z| [z, z]);
        let t: clearance::GroundFn = &g;
        let air = self.plan.waypoints[k].air;
        let step = opt.terrain_step_m.clamp(0.1, 5.0);
        let lim = Limits::new(opt.min_clearance_m, opt.max_agl_m, opt.clearance_m);
        let top = [h[0], h[1], level];
        let over = [air[0], air[1], level];
        let level_s = clearance::sample(t, top, over, step);
        let mut pts = Vec::new();
        let chain = if level_s.max_agl > opt.max_agl_m {
            pts = clearance::terrain_leg(t, h, air, step, &lim);
            let mut c = pts.clone();
            c.push(air);
            warnings.push(format!(
                "the {what} leg (home – waypoint {k}) follows the terrain through {} waypoint(s) at {:.0} m above the ground: flown level at {level:.1} m AMSL it would be {:.1} m above the ground, over --max-agl {:.0} m",
                pts.len(),
                lim.follow_agl_m,
                level_s.max_agl,
                opt.max_agl_m
            ));
            c
        } else {
            vec![top, over]
        };
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for w in chain.windows(2) {
            let s = clearance::sample(t, w[0], w[1], step);
            lo = lo.min(s.min);
            hi = hi.max(s.max_agl);
        }
        if lo < opt.min_clearance_m || hi > opt.max_agl_m {
            return Err(MissionError::Unsafe(format!(
                "the {what} leg between home and waypoint {k} is {lo:.1} m above the ground at its lowest (--min-clearance {:.1}) and {hi:.1} m at its highest (--max-agl {:.0}) even following the terrain; choose a --home nearer the survey, or lower --clearance",
                opt.min_clearance_m, opt.max_agl_m
            )));
        }
        Ok(pts)
    }

    /// lat/lon of a point of the planning CRS.
    /// A home leg (takeoff: home → photo `k`; else photo `k` → home) routed
    /// round the no-fly zones, level at `level` and split over the terrain as
    /// any leg; None when the straight leg keeps clear (or there are no zones).
    /// The points are in flight order: the takeoff's starts above home, the
    /// return's ends above home (as [`Self::leg`]'s).
    fn detour(
        &self,
        k: usize,
        level: f64,
        takeoff: bool,
        warnings: &mut Vec<String>,
    ) -> Result<Option<Vec<[f64; 3]>>, MissionError> {
        let (Some(router), Some(h)) = (&self.router, self.opt.home.xy) else {
            return Ok(None);
        };
        let air = self.plan.waypoints[k].air;
        let what = if takeoff { "takeoff" } else { "return" };
        let corners = router.route(h, [air[0], air[1]]).ok_or_else(|| {
            MissionError::Unsafe(format!(
                "the {what} leg between home and waypoint {k}: no way round the no-fly zones keeps {} m from them; choose another --home",
                super::no_fly::margin(self.plan)
            ))
        })?;
        if corners.is_empty() {
            return Ok(None);
        }
        // Each corner at the level, or higher where the ground under it is
        // (the level was found on the straight leg, not on the detour).
        let over = |c: [f64; 2]| {
            let g = self.opt.terrain.and_then(|t| t(c[0], c[1]));
            [
                c[0],
                c[1],
                g.map_or(level, |g| level.max(g + self.opt.clearance_m)),
            ]
        };
        let mut chain = vec![[h[0], h[1], level]];
        chain.extend(corners.iter().map(|&c| over(c)));
        chain.push([air[0], air[1], level]);
        if !takeoff {
            chain.reverse();
        }
        let opt = self.opt;
        let Some(height) = opt.terrain else {
            return Ok(Some(chain));
        };
        let g = |x: f64, y: f64| height(x, y).map(|z| [z, z]);
        let t: clearance::GroundFn = &g;
        let step = opt.terrain_step_m.clamp(0.1, 5.0);
        let lim = Limits::new(opt.min_clearance_m, opt.max_agl_m, opt.clearance_m);
        let mut out = vec![chain[0]];
        for w in chain.windows(2) {
            let part = clearance::split_until_safe(t, w[0], w[1], step, &lim, 0);
            for p in part.windows(2) {
                let s = clearance::sample(t, p[0], p[1], step);
                if s.unchecked > 0 || s.min < opt.min_clearance_m || s.max_agl > opt.max_agl_m {
                    return Err(MissionError::Unsafe(format!(
                        "the {what} leg between home and waypoint {k}, routed round the no-fly zones, is {:.1} m above the ground at its lowest (--min-clearance {:.1}) and {:.1} m at its highest (--max-agl {:.0}){}; choose a --home nearer the survey",
                        s.min,
                        opt.min_clearance_m,
                        s.max_agl,
                        opt.max_agl_m,
                        if s.unchecked > 0 { ", and leaves the DEM" } else { "" }
                    )));
                }
            }
            out.extend(part.into_iter().skip(1));
        }
        warnings.push(format!(
            "the {what} leg (home – waypoint {k}) goes round the no-fly zones through {} waypoint(s)",
            out.len() - 1
        ));
        Ok(Some(out))
    }

    fn ll_of(&self, p: [f64; 3]) -> Result<(f64, f64), MissionError> {
        let [lon, lat] = geo::crs::to_lonlat(&self.plan.crs, p[0], p[1]).map_err(|_| {
            MissionError::NoLatLon {
                what: "a terrain-following waypoint".into(),
                crs: self.plan.crs.label(),
            }
        })?;
        Ok((lat, lon))
    }

    fn item(&self, command: u16, params: [f32; 4], pos: Option<(f64, f64, f64)>) -> MissionItem {
        match pos {
            Some((lat, lon, amsl)) => MissionItem {
                seq: 0,
                frame: self.opt.frame.mav_frame(),
                command,
                current: 0,
                autocontinue: 1,
                params,
                x: deg_e7(lat),
                y: deg_e7(lon),
                z: alt_in_frame(self.opt.frame, &self.opt.home, amsl) as f32,
            },
            None => MissionItem {
                seq: 0,
                frame: frame::MISSION,
                command,
                current: 0,
                autocontinue: 1,
                params,
                x: 0,
                y: 0,
                z: 0.0,
            },
        }
    }

    /// The part flying waypoints first..=last.
    fn part(
        &self,
        first: usize,
        last: usize,
        warnings: &mut Vec<String>,
    ) -> Result<Part, MissionError> {
        let opt = self.opt;
        let home = &opt.home;
        let wps = &self.plan.waypoints;
        let speed = self.plan.params.speed_m_s.max(0.1);
        let hold = self.plan.params.hover_s as f32;
        let first_alt = wps[first].alt_amsl_m;
        let last_alt = wps[last].alt_amsl_m;
        let t_level = first_alt.max(self.terrain_max(first, warnings) + opt.clearance_m);
        let r_level = last_alt.max(self.terrain_max(last, warnings) + opt.clearance_m);
        let take = match self.detour(first, t_level, true, warnings)? {
            Some(d) => d,
            None => self.leg(first, t_level, "takeoff", warnings)?,
        };
        let ret = match self.detour(last, r_level, false, warnings)? {
            Some(d) => d,
            None => {
                let mut r = self.leg(last, r_level, "return", warnings)?;
                r.reverse();
                r
            }
        };
        // A terrain-following takeoff climbs to its first point, above home.
        let t_up = take.first().map_or(t_level, |p| p[2]);
        let hll = (home.lat, home.lon);
        let mut items = Vec::new();
        let mut time = 0.0;
        if opt.include_home {
            let mut h = self.item(
                cmd::NAV_WAYPOINT,
                [0.0; 4],
                Some((home.lat, home.lon, home.elevation_amsl_m)),
            );
            h.current = 1;
            items.push(h);
        }
        items.push(self.item(cmd::NAV_TAKEOFF, [0.0; 4], Some((home.lat, home.lon, t_up))));
        time += (t_up - home.elevation_amsl_m).max(0.0) / opt.climb_m_s;
        items.push(self.item(cmd::DO_CHANGE_SPEED, [1.0, speed as f32, -1.0, 0.0], None));
        let mut prev = hll;
        let mut prev_alt = t_up;
        for &p in take.iter().skip(1) {
            let q = self.ll_of(p)?;
            items.push(self.item(
                cmd::NAV_WAYPOINT,
                [0.0, 0.0, 0.0, self.headings[first] as f32],
                Some((q.0, q.1, p[2])),
            ));
            time += dist(prev, q) / speed + vertical_time(prev_alt, p[2], opt);
            prev = q;
            prev_alt = p[2];
        }
        if take.is_empty() && t_up > first_alt + 0.5 {
            let p = self.ll(first);
            items.push(self.item(
                cmd::NAV_WAYPOINT,
                [0.0, 0.0, 0.0, self.headings[first] as f32],
                Some((p.0, p.1, t_up)),
            ));
            time += dist(prev, p) / speed;
            prev = p;
        }
        for (k, w) in wps.iter().enumerate().take(last + 1).skip(first) {
            let p = self.ll(k);
            let yaw = self.headings[k];
            items.push(self.item(
                cmd::DO_MOUNT_CONTROL,
                [
                    w.gimbal_pitch_deg as f32,
                    w.gimbal_roll_deg as f32,
                    0.0,
                    0.0,
                ],
                None,
            ));
            if let Some(m) = items.last_mut() {
                m.z = MOUNT_MODE_MAVLINK_TARGETING;
            }
            let leg = dist(prev, p);
            if leg < 1.0 || angle_diff(bearing(prev, p), yaw) > 2.0 {
                items.push(self.item(cmd::CONDITION_YAW, [yaw as f32, 0.0, 0.0, 0.0], None));
            }
            let extra = if k == first { FIRST_TURN_S } else { 0.0 };
            items.push(self.item(
                cmd::NAV_WAYPOINT,
                [hold + extra as f32, 0.0, 0.0, yaw as f32],
                Some((p.0, p.1, w.alt_amsl_m)),
            ));
            let trig = match opt.trigger {
                Trigger::Digicam => {
                    let mut t = self.item(cmd::DO_DIGICAM_CONTROL, [0.0; 4], None);
                    t.x = 1; // param5: shutter
                    t
                }
                Trigger::ImageStartCapture => {
                    self.item(cmd::IMAGE_START_CAPTURE, [0.0, 0.0, 1.0, 0.0], None)
                }
            };
            items.push(trig);
            time += leg.max(0.0) / speed
                + vertical_time(prev_alt, w.alt_amsl_m, opt)
                + self.plan.params.hover_s
                + extra;
            prev = p;
            prev_alt = w.alt_amsl_m;
            // Vias the clearance check inserted between this photo and the next
            // (`analyze --insert-waypoints`): the straight segment would cut the
            // terrain, so they are flown as plain waypoints, in list order.
            // The plan's vias of the takeoff and return legs are not flown:
            // this mission makes its own legs from its own home (`leg`), level
            // at T / R, or following the terrain where level breaks --max-agl.
            if k < last {
                for v in self.plan.via.iter().filter(|v| v.after_index == Some(k)) {
                    let (Some(lat), Some(lon)) = (v.lat, v.lon) else {
                        return Err(MissionError::NoLatLon {
                            what: format!("the inserted clearance waypoint after photo {k}"),
                            crs: self.plan.crs.label(),
                        });
                    };
                    items.push(self.item(
                        cmd::NAV_WAYPOINT,
                        [0.0, 0.0, 0.0, self.headings[k + 1] as f32],
                        Some((lat, lon, v.position[2])),
                    ));
                    time += dist(prev, (lat, lon)) / speed
                        + vertical_time(prev_alt, v.position[2], opt);
                    prev = (lat, lon);
                    prev_alt = v.position[2];
                }
            }
        }
        // The return: through the terrain-following points (the last above
        // home), or up to R above the last photo and level home.
        let r_up = match ret.last() {
            Some(p) => p[2],
            None => r_level.max(last_alt),
        };
        for &p in &ret {
            let q = self.ll_of(p)?;
            items.push(self.item(
                cmd::NAV_WAYPOINT,
                [0.0, 0.0, 0.0, self.headings[last] as f32],
                Some((q.0, q.1, p[2])),
            ));
            time += dist(prev, q) / speed + vertical_time(prev_alt, p[2], opt);
            prev = q;
            prev_alt = p[2];
        }
        if ret.is_empty() && r_level > last_alt + 0.5 {
            let p = self.ll(last);
            items.push(self.item(
                cmd::NAV_WAYPOINT,
                [0.0, 0.0, 0.0, self.headings[last] as f32],
                Some((p.0, p.1, r_level)),
            ));
            time += vertical_time(prev_alt, r_level, opt);
        }
        let back =
            dist(prev, hll) / speed + (r_up - home.elevation_amsl_m).max(0.0) / opt.descent_m_s;
        time += back;
        match opt.end {
            End::Rtl => items.push(self.item(cmd::NAV_RETURN_TO_LAUNCH, [0.0; 4], None)),
            End::Land => {
                items.push(self.item(
                    cmd::NAV_WAYPOINT,
                    [0.0; 4],
                    Some((home.lat, home.lon, r_up)),
                ));
                items.push(self.item(
                    cmd::NAV_LAND,
                    [0.0; 4],
                    Some((home.lat, home.lon, home.elevation_amsl_m)),
                ));
            }
        }
        for (i, it) in items.iter_mut().enumerate() {
            it.seq = i as u16;
        }
        super::no_fly::check_part(
            &self.plan.no_fly,
            &self.plan.crs,
            home,
            opt.frame,
            &items,
            first,
        )?;
        Ok(Part {
            items,
            waypoints: [first, last],
            takeoff_amsl_m: t_up,
            return_amsl_m: r_up,
            flight_s: time,
        })
    }
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    let d = enu(a.0, a.1, b.0, b.1);
    d[0].hypot(d[1])
}

fn vertical_time(from: f64, to: f64, opt: &MissionOptions) -> f64 {
    if to > from {
        (to - from) / opt.climb_m_s
    } else {
        (from - to) / opt.descent_m_s
    }
}

/// Home below the first waypoint: its lat/lon, and the terrain there
/// (the air point's altitude minus its AGL).
pub fn home_below_first(plan: &Plan) -> Result<Home, MissionError> {
    let w = plan
        .waypoints
        .first()
        .ok_or_else(|| MissionError::BadOption {
            param: MissionParam::Waypoints,
            msg: "the plan has no waypoints".into(),
        })?;
    let (lat, lon) = latlon(w, "the mission", plan)?;
    let elev = w.alt_amsl_m - w.agl_m;
    if !elev.is_finite() {
        return Err(MissionError::BadOption {
            param: MissionParam::Home,
            msg: "the terrain below the first waypoint is unknown (its AGL is missing); give --home LAT,LON,ALT".into(),
        });
    }
    Ok(Home {
        lat,
        lon,
        elevation_amsl_m: elev,
        xy: Some([w.air[0], w.air[1]]),
        source: format!("the terrain below waypoint 0 ({elev:.2} m AMSL)"),
    })
}
