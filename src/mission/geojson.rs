//! GeoJSON: the path, air points, footprint centres and the area, with
//! properties (index, altitudes, gimbal angles) and the frame/datum.

use serde_json::{json, Value};

use crate::plan::Plan;

use super::items::{latlon, true_heading_of, Mission};
use super::kml::project;
use super::MissionError;

/// The FeatureCollection text.
pub fn write(plan: &Plan, mission: &Mission) -> Result<String, MissionError> {
    let mut feats = Vec::new();
    let mut path = Vec::new();
    for w in &plan.waypoints {
        let (lat, lon) = latlon(w, "GeoJSON export", plan)?;
        path.push(json!([lon, lat, w.alt_amsl_m]));
        feats.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [lon, lat, w.alt_amsl_m]},
            "properties": {
                "kind": "air_point", "index": w.index, "line": w.line,
                "alt_amsl_m": w.alt_amsl_m, "agl_m": w.agl_m,
                "mission_alt_m": mission.alt_in_frame(w.alt_amsl_m),
                "heading_grid_deg": w.heading_deg,
                "heading_true_deg": true_heading_of(plan, w),
                "gimbal_pitch_deg": w.gimbal_pitch_deg, "gimbal_roll_deg": w.gimbal_roll_deg,
            },
        }));
    }
    for w in &plan.waypoints {
        let [lon, lat] = project(
            plan,
            w.footprint[0],
            w.footprint[1],
            "GeoJSON footprint centres",
        )?;
        feats.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [lon, lat, w.footprint[2]]},
            "properties": {"kind": "footprint_centre", "index": w.index, "alt_amsl_m": w.footprint[2]},
        }));
    }
    let mut ring = Vec::new();
    for p in plan.area.iter().chain(plan.area.first()) {
        let [lon, lat] = project(plan, p[0], p[1], "GeoJSON survey polygon")?;
        ring.push(json!([lon, lat]));
    }
    feats.insert(
        0,
        json!({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"kind": "survey_area"},
        }),
    );
    feats.insert(
        0,
        json!({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": path},
            "properties": {"kind": "path", "altitudes": "AMSL"},
        }),
    );
    for z in super::no_fly::zones_latlon(plan)? {
        let ring: Vec<Value> = z
            .latlon
            .iter()
            .chain(z.latlon.first())
            .map(|p| json!([p[1], p[0]]))
            .collect();
        feats.push(json!({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {
                "kind": "no_fly_zone",
                "name": z.name,
                "floor_m": z.band.map(|b| b.floor_amsl_m),
                "ceiling_m": z.band.map(|b| b.ceiling_amsl_m),
                "altitudes": "AMSL",
            },
        }));
    }
    let doc: Value = json!({
        "type": "FeatureCollection",
        "properties": {
            "altitude_frame": mission.frame.label(),
            "coordinate_altitudes": "AMSL",
            "vertical_datum": mission.vertical_datum,
            "home": [mission.home.lon, mission.home.lat, mission.home.elevation_amsl_m],
            "home_source": mission.home.source,
        },
        "features": feats,
    });
    let mut s =
        serde_json::to_string_pretty(&doc).map_err(|e| MissionError::Protocol(e.to_string()))?;
    s.push('\n');
    Ok(s)
}
