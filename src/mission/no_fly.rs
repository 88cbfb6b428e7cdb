//! No-fly zones in mission export: the home legs routed round the zones, and
//! the exported items checked against them.
//!
//! The plan's own detours ([`crate::plan::no_fly`]) cover the legs between
//! photos. Each mission part makes its own takeoff and return legs from its
//! own home (items.rs), so they are routed here, on the same shortest-path
//! router, at the part's level altitude and split over the terrain as any
//! leg. Whatever was built, [`check_part`] walks the items as the vehicle
//! flies them — home on the ground, TAKEOFF straight up, each NAV item in
//! turn, RTL straight to home at the altitude reached and down (ArduPilot's
//! RTL climbs to RTL_ALT first only when below it; either way above home is
//! reached along the straight line) — and refuses a part with any segment
//! inside a zone in 3D.

use super::items::{cmd, AltFrame, Home, MissionItem};
use super::{MissionError, MissionParam};
use crate::geo::zone::NoFlyZone;
use crate::geo::zone_geom::{self, Router};
use crate::geo::Crs;

/// The margin the home legs keep from the zones: the plan's own
/// (`no_fly_margin_m`), else the planner's default.
pub fn margin(plan: &crate::plan::Plan) -> f64 {
    plan.no_fly_margin_m
        .filter(|m| m.is_finite() && *m > 0.0)
        .unwrap_or(crate::plan::no_fly::DEFAULT_MARGIN_M)
}

/// The router for the home legs: every zone that reaches `range` (AMSL).
pub fn router(zones: &[NoFlyZone], range: [f64; 2], margin: f64) -> Router {
    let rings = zones
        .iter()
        .filter(|z| zone_geom::band_reaches(z, range[0], range[1], margin))
        .map(|z| z.ring.clone())
        .collect();
    Router::new(rings, margin, None)
}

/// Refuses a home inside a zone whose band reaches the ground at home or the
/// takeoff altitude.
pub fn check_home(zones: &[NoFlyZone], home: &Home, top_amsl: f64) -> Result<(), MissionError> {
    let Some(xy) = home.xy else { return Ok(()) };
    for z in zones {
        let a = [xy[0], xy[1], home.elevation_amsl_m];
        let b = [xy[0], xy[1], top_amsl.max(home.elevation_amsl_m + 1.0)];
        if zone_geom::segment_enters(z, a, b).is_some() {
            return Err(MissionError::BadOption {
                param: MissionParam::Home,
                msg: format!(
                    "home ({}, {}) is inside the no-fly zone {:?}: the takeoff climb would be in it; choose a home outside every zone",
                    home.lat, home.lon, z.name
                ),
            });
        }
    }
    Ok(())
}

/// Checks the items of one part (numbered `part`) against `zones`.
pub fn check_part(
    zones: &[NoFlyZone],
    crs: &Crs,
    home: &Home,
    frame: AltFrame,
    items: &[MissionItem],
    part: usize,
) -> Result<(), MissionError> {
    if zones.is_empty() {
        return Ok(());
    }
    let hxy = match home.xy {
        Some(xy) => xy,
        None => crate::geo::crs::from_lonlat(crs, home.lon, home.lat).map_err(|e| {
            MissionError::Unsafe(format!(
                "cannot place home in {crs} to check the no-fly zones: {e}"
            ))
        })?,
    };
    let amsl = |z: f32| match frame {
        AltFrame::Amsl => z as f64,
        AltFrame::RelativeHome => z as f64 + home.elevation_amsl_m,
    };
    let ground = [hxy[0], hxy[1], home.elevation_amsl_m];
    // (point, item seq that reaches it)
    let mut path: Vec<([f64; 3], Option<u16>)> = vec![(ground, None)];
    let mut at = ground;
    let start = usize::from(
        items
            .first()
            .is_some_and(|i| i.current == 1 && i.command == cmd::NAV_WAYPOINT),
    );
    for it in &items[start..] {
        match it.command {
            cmd::NAV_TAKEOFF => at = [hxy[0], hxy[1], amsl(it.z)],
            cmd::NAV_WAYPOINT | cmd::NAV_LAND => {
                let (lat, lon) = it.param5_6();
                let p = crate::geo::crs::from_lonlat(crs, lon, lat).map_err(|e| {
                    MissionError::Unsafe(format!("item {}: cannot place it in {crs}: {e}", it.seq))
                })?;
                at = [p[0], p[1], amsl(it.z)];
            }
            cmd::NAV_RETURN_TO_LAUNCH => {
                path.push(([hxy[0], hxy[1], at[2]], Some(it.seq)));
                at = ground;
            }
            _ => continue,
        }
        path.push((at, Some(it.seq)));
    }
    for w in path.windows(2) {
        for z in zones {
            if let Some(p) = zone_geom::segment_enters(z, w[0].0, w[1].0) {
                return Err(MissionError::Unsafe(format!(
                    "part {part}: the leg to item {} enters the no-fly zone {:?} at ({:.1}, {:.1}, {:.1} m AMSL)",
                    w[1].1.map_or("home".to_string(), |s| s.to_string()),
                    z.name,
                    p[0],
                    p[1],
                    p[2]
                )));
            }
        }
    }
    Ok(())
}

/// One zone as a fence polygon: latitude/longitude vertices (open ring).
#[derive(Debug, Clone, PartialEq)]
pub struct FencePolygon {
    pub name: String,
    /// [lat, lon] degrees, WGS 84.
    pub latlon: Vec<[f64; 2]>,
    pub band: Option<crate::geo::zone::AltitudeBand>,
}

/// Every zone of the plan in latitude/longitude, for the KML/GeoJSON layers.
pub fn zones_latlon(plan: &crate::plan::Plan) -> Result<Vec<FencePolygon>, MissionError> {
    plan.no_fly
        .iter()
        .map(|z| {
            let latlon = z
                .ring
                .iter()
                .map(|p| {
                    crate::geo::crs::to_lonlat(&plan.crs, p[0], p[1])
                        .map(|[lon, lat]| [lat, lon])
                        .map_err(|_| MissionError::NoLatLon {
                            what: format!("the no-fly zone {:?}", z.name),
                            crs: plan.crs.label(),
                        })
                })
                .collect::<Result<_, _>>()?;
            Ok(FencePolygon {
                name: z.name.clone(),
                latlon,
                band: z.band,
            })
        })
        .collect()
}

/// The zones an autopilot fence can carry, and a note for each left out.
/// ArduPilot's polygon fences (and QGC's .plan polygons) have no altitude
/// limits: an exclusion polygon closes the whole column
/// (ardupilot.org, "GeoFencing": inclusion/exclusion zones, "no
/// height/altitude restriction"). A zone of all altitudes is always fenced.
/// A zone with a band is fenced as its column only where no part of `m`
/// crosses its outline in plan view (then the column fence costs the plan
/// nothing and still protects the band); where the plan flies under or over
/// the band, the column fence would be breached on a planned leg (and
/// FENCE_ACTION taken mid-survey), so that zone is left out, with a note.
/// The planner and the analysis keep the path out of every band either way.
/// This one policy serves the QGC .plan's geoFence and the MAVLink upload.
pub fn fence_polygons(
    plan: &crate::plan::Plan,
    m: &super::items::Mission,
) -> Result<(Vec<FencePolygon>, Vec<String>), MissionError> {
    let mut notes = Vec::new();
    let mut out = Vec::new();
    for (z, f) in plan.no_fly.iter().zip(zones_latlon(plan)?) {
        let Some(b) = f.band else {
            out.push(f);
            continue;
        };
        let column = NoFlyZone {
            band: None,
            ..z.clone()
        };
        let crossed = m.parts.iter().enumerate().any(|(i, p)| {
            check_part(
                std::slice::from_ref(&column),
                &plan.crs,
                &m.home,
                m.frame,
                &p.items,
                i + 1,
            )
            .is_err()
        });
        if crossed {
            notes.push(format!(
                "the no-fly zone {:?} ({:.0}–{:.0} m AMSL) is not in the fence: the plan flies under or over its band, and an autopilot fence polygon closes every altitude (ArduPilot would breach it on a planned leg)",
                f.name, b.floor_amsl_m, b.ceiling_amsl_m
            ));
        } else {
            notes.push(format!(
                "the no-fly zone {:?} ({:.0}–{:.0} m AMSL) is fenced as its whole column: an autopilot fence polygon has no altitude, and the plan does not cross its outline",
                f.name, b.floor_amsl_m, b.ceiling_amsl_m
            ));
            out.push(f);
        }
    }
    Ok((out, notes))
}
