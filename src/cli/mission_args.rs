//! Flags shared by `export` and `upload`: where the plan comes from, and how
//! the mission is shaped (frame, home, trigger, end, limits).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use terracover::geo::{self, Crs};
use terracover::mission::items::{home_below_first, Home};
use terracover::mission::{MissionError, MissionOptions, MissionParam};
use terracover::plan::{Plan, Terrain};

use super::values::{EndArg, FrameArg, TriggerArg};
use super::{BadInput, PlanArgs};

#[derive(Args, Debug, Clone)]
pub struct MissionArgs {
    /// Plan JSON written by `terracover plan -o` (otherwise the plan flags make one).
    #[arg(long = "plan", value_name = "FILE", conflicts_with_all = ["dem", "area"])]
    pub plan_file: Option<PathBuf>,
    /// Altitude frame: amsl (MAV_FRAME_GLOBAL, 0) or relative (to home, frame 3).
    #[arg(long, value_enum, default_value = "amsl", value_name = "FRAME")]
    pub frame: FrameArg,
    /// Planned home/takeoff point LAT,LON[,ALT_AMSL] (default: the ground below the first waypoint).
    #[arg(long, value_name = "LAT,LON[,ALT]", allow_hyphen_values = true)]
    pub home: Option<String>,
    /// Photo trigger: digicam (DO_DIGICAM_CONTROL) or capture (IMAGE_START_CAPTURE, ArduPilot 4.4+/PX4).
    #[arg(long, value_enum, default_value = "digicam", value_name = "KIND")]
    pub trigger: TriggerArg,
    /// End of the mission: rtl or land (at home).
    #[arg(long, value_enum, default_value = "rtl", value_name = "END")]
    pub end: EndArg,
    /// Metres kept above the highest terrain on the climb-out and return legs.
    #[arg(help_heading = super::H_SAFETY, long, default_value_t = 20.0, value_name = "M")]
    pub clearance: f64,
    /// Least height above the ground on the takeoff and return legs, metres.
    #[arg(help_heading = super::H_SAFETY, long, default_value_t = terracover::analysis::clearance::DEFAULT_MIN_CLEARANCE_M, value_name = "M")]
    pub min_clearance: f64,
    /// Most height above the ground on the takeoff and return legs, metres: a
    /// level leg over a deeper valley follows the terrain instead.
    #[arg(help_heading = super::H_SAFETY, long, default_value_t = terracover::analysis::clearance::DEFAULT_MAX_AGL_M, value_name = "M")]
    pub max_agl: f64,
    /// Refuse missions with more items than this (or split them with --split).
    #[arg(long, default_value_t = 700, value_name = "N")]
    pub max_items: usize,
    /// Split a mission over --max-items into parts, each from takeoff to RTL/land.
    #[arg(long)]
    pub split: bool,
    /// Split so each part's estimated flight time stays under this many minutes.
    #[arg(long, value_name = "MIN")]
    pub battery_min: Option<f64>,
}

/// The flag that sets mission parameter `p` (the core names the parameter).
pub fn flag(p: MissionParam) -> &'static str {
    match p {
        // A plan without waypoints: the plan file, or the plan the flags made.
        MissionParam::Waypoints => "--plan",
        MissionParam::Home => "--home",
        MissionParam::Clearance => "--clearance",
        MissionParam::ClimbRate => "--climb-rate",
        MissionParam::DescentRate => "--descent-rate",
        MissionParam::MaxFlight => "--battery-min",
        MissionParam::MaxItems => "--max-items",
        // The zones come in the plan (`plan --no-fly`): the plan's field.
        MissionParam::NoFly => "no_fly",
    }
}

/// A mission error for the command line: a bad option or the item limit
/// names its flags ([`BadInput`], exit code 2, as [`MissionError::is_input`]
/// says for both).
pub fn flagged(e: MissionError) -> anyhow::Error {
    match e {
        MissionError::BadOption { param, msg } => BadInput(format!("{}: {msg}", flag(param))).into(),
        MissionError::TooManyItems { count, limit } => BadInput(format!(
            "the mission has {count} items, more than the limit of {limit} (--max-items); split it with --split, or raise the limit if the autopilot has room"
        ))
        .into(),
        e => e.into(),
    }
}

/// A plan and its terrain: made here, or the plan file's DEM reloaded.
pub struct Loaded {
    pub plan: Plan,
    pub terrain: Option<Terrain>,
    /// Why there is no terrain (the plan's DEM could not be reloaded).
    pub no_terrain: Option<String>,
    pub source: String,
}

/// Loads `--plan` or plans from the plan flags.
pub fn load(m: &MissionArgs, p: &PlanArgs) -> Result<Loaded> {
    // The options that need no plan are refused before a large plan is read.
    terracover::mission::items::check_max_items(m.max_items).map_err(flagged)?;
    super::analyze_cmd::check_limits(m.min_clearance, m.max_agl)?;
    if let Some(path) = &m.plan_file {
        if p.no_fly.is_some() {
            return Err(BadInput(
                "--no-fly: give the zones when planning (`terracover plan --no-fly`); a plan file keeps the zones it was made around".into(),
            )
            .into());
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| BadInput(format!("--plan {}: {e}", path.display())))?;
        let stage = terracover::progress::Stage::new("read plan", 0);
        let file = terracover::analysis::PlanFile::from_json(&text, &path.display().to_string())?;
        drop(stage);
        // The plan's DEM, reloaded as `analyze --plan` does, so the takeoff
        // and return legs are checked on the terrain; gone: a loud warning.
        let stage = terracover::progress::Stage::new("reload terrain", 0);
        let reloaded = super::analyze_cmd::terrain_of_with(&file, p.obstacles_path());
        let plan = file.plan;
        drop(stage);
        let (terrain, no_terrain) = match reloaded {
            Ok(t) => (Some(t), None),
            Err(e) => (
                None,
                Some(format!(
                    "the plan's DEM {} could not be reloaded: {}",
                    plan.dem.path,
                    e.root_cause()
                )),
            ),
        };
        return Ok(Loaded {
            plan,
            terrain,
            no_terrain,
            source: path.display().to_string(),
        });
    }
    let params = p.params()?;
    let terrain = p.terrain()?;
    let plan = p.make_plan(&terrain, &params)?;
    Ok(Loaded {
        plan,
        terrain: Some(terrain),
        no_terrain: None,
        source: "planned from the plan flags".into(),
    })
}

fn parse_home(s: &str) -> Result<(f64, f64, Option<f64>)> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    let num = |t: &str| {
        t.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| BadInput(format!("--home {s}: {t:?} is not a number")))
    };
    match v.as_slice() {
        [la, lo] => Ok((num(la)?, num(lo)?, None)),
        [la, lo, al] => Ok((num(la)?, num(lo)?, Some(num(al)?))),
        _ => Err(BadInput(format!("--home {s}: expected LAT,LON or LAT,LON,ALT_AMSL")).into()),
    }
}

/// The home point, with its elevation and where it came from.
pub fn home(m: &MissionArgs, l: &Loaded) -> Result<Home> {
    let Some(spec) = &m.home else {
        return home_below_first(&l.plan).map_err(flagged);
    };
    let (lat, lon, alt) = parse_home(spec)?;
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        return Err(BadInput(format!(
            "--home {spec}: not a latitude,longitude in degrees"
        ))
        .into());
    }
    let xy = match &l.plan.crs {
        Crs::Local => None,
        crs => Some(
            geo::crs::from_lonlat(crs, lon, lat)
                .context("--home: converting to the planning CRS")?,
        ),
    };
    let (elev, source) = match (alt, &l.terrain, xy) {
        (Some(a), ..) => (a, format!("--home {spec} (elevation given)")),
        (None, Some(t), Some(xy)) => match t.surface.height_at(xy[0], xy[1]) {
            Some(z) => (z, format!("--home {lat},{lon}, terrain {z:.2} m AMSL from the DEM")),
            None => {
                return Err(BadInput(format!(
                    "--home {spec}: the point lies outside the DEM's model around the area; give its ground elevation as --home LAT,LON,ALT_AMSL"
                ))
                .into())
            }
        },
        _ => {
            return Err(BadInput(format!(
                "--home {spec}: the ground elevation there is unknown (no DEM at hand with --plan); give it as --home LAT,LON,ALT_AMSL"
            ))
            .into())
        }
    };
    if let (Some(t), Some(xy)) = (&l.terrain, xy) {
        home_legs_on_obstacles(t, &l.plan, xy, spec)?;
    }
    Ok(Home {
        lat,
        lon,
        elevation_amsl_m: elev,
        xy,
        source,
    })
}

/// With an obstacle surface, refuses a home whose takeoff or return leg (on
/// the plan-view line to the first or from the last photo, where the export
/// flies it, terrain-following or level) crosses a place where the DSM is
/// unknown: the export would check those legs against the bare terrain only.
fn home_legs_on_obstacles(t: &Terrain, plan: &Plan, home: [f64; 2], spec: &str) -> Result<()> {
    let Some(o) = &t.obstacles else {
        return Ok(());
    };
    let step = t.clearance_step();
    let ends = [plan.waypoints.first(), plan.waypoints.last()];
    for w in ends.into_iter().flatten() {
        let (dx, dy) = (w.air[0] - home[0], w.air[1] - home[1]);
        let n = ((dx.hypot(dy) / step).ceil() as usize).max(1);
        for k in 0..=n {
            let f = k as f64 / n as f64;
            let (x, y) = (home[0] + f * dx, home[1] + f * dy);
            if !t.obstacle_known(x, y) {
                return Err(BadInput(format!(
                    "--home {spec}: the leg between home and waypoint {} crosses ({x:.1}, {y:.1}), where the obstacle surface {} is unknown (outside it or at its nodata); choose a home inside the DSM, or give a DSM that covers the way there",
                    w.index, o.info.path
                ))
                .into());
            }
        }
    }
    Ok(())
}

impl MissionArgs {
    /// The mission options (terrain is attached by the caller).
    pub fn options<'a>(&self, home: Home) -> Result<MissionOptions<'a>> {
        let mut o = MissionOptions::new(home);
        o.frame = self.frame.into();
        o.trigger = self.trigger.into();
        o.end = self.end.into();
        o.clearance_m = self.clearance;
        super::analyze_cmd::check_limits(self.min_clearance, self.max_agl)?;
        o.min_clearance_m = self.min_clearance;
        o.max_agl_m = self.max_agl;
        o.max_items = self.max_items;
        o.split = self.split;
        o.max_flight_s = self.battery_min.map(|m| m * 60.0);
        Ok(o)
    }
}

/// Sets what the mission needs of the terrain besides the height lookup
/// (which the caller attaches): the sampling step, or why there is none.
pub fn terrain_options(l: &Loaded, o: &mut MissionOptions) {
    match &l.terrain {
        Some(t) => o.terrain_step_m = t.clearance_step(),
        None => o.no_terrain_reason = l.no_terrain.clone(),
    }
}

/// The frame/datum lines printed for every export and upload.
pub fn describe(mission: &terracover::mission::Mission) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let h = &mission.home;
    let _ = writeln!(o, "altitude frame   {}", mission.frame.label());
    let _ = writeln!(o, "vertical datum   {}", mission.vertical_datum);
    let _ = writeln!(
        o,
        "home             {:.8}, {:.8}, ground {:.2} m AMSL — {}",
        h.lat, h.lon, h.elevation_amsl_m, h.source
    );
    for (i, p) in mission.parts.iter().enumerate() {
        let _ = writeln!(
            o,
            "part {}/{}         waypoints {}–{}, {} items, takeoff to {:.1} m AMSL ({:.1} m in frame), return at {:.1} m AMSL, about {:.1} min",
            i + 1,
            mission.parts.len(),
            p.waypoints[0],
            p.waypoints[1],
            p.items.len(),
            p.takeoff_amsl_m,
            mission.alt_in_frame(p.takeoff_amsl_m),
            p.return_amsl_m,
            p.flight_s / 60.0
        );
    }
    for w in &mission.warnings {
        let _ = writeln!(o, "warning          {w}");
    }
    o
}
