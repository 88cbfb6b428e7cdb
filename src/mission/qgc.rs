//! QGroundControl `.plan` JSON: SimpleItems, plannedHomePosition, AltitudeMode,
//! empty geoFence and rallyPoints, and a `terracover` object (QGC ignores
//! unknown top-level keys) carrying the frame, datum and home elevation.

use serde_json::{json, Value};

use super::items::{cmd, frame, AltFrame, Mission, Part};

/// QGC's AltitudeMode: 1 relative (frame 3), 2 absolute (frame 0).
fn altitude_mode(f: AltFrame) -> u8 {
    match f {
        AltFrame::RelativeHome => 1,
        AltFrame::Amsl => 2,
    }
}

/// The .plan JSON of one part, with an empty geoFence.
pub fn write(mission: &Mission, part: &Part, speed_m_s: f64, part_label: &str) -> String {
    write_with_fence(mission, part, speed_m_s, part_label, &[])
}

/// The .plan JSON of one part, with `fence` as exclusion polygons in its
/// `geoFence` (QGC plan file format: geoFence version 2 holds `circles` and
/// `polygons`; each polygon is `{"version": 1, "inclusion": false,
/// "polygon": [[lat, lon], …]}`, docs.qgroundcontrol.com, Plan File Format,
/// and QGCFencePolygon::saveToJson).
pub fn write_with_fence(
    mission: &Mission,
    part: &Part,
    speed_m_s: f64,
    part_label: &str,
    fence: &[super::no_fly::FencePolygon],
) -> String {
    let mut items = Vec::new();
    let skip_home = part
        .items
        .first()
        .is_some_and(|h| h.seq == 0 && h.command == cmd::NAV_WAYPOINT && h.current == 1);
    for (k, it) in part.items.iter().skip(usize::from(skip_home)).enumerate() {
        let (p5, p6) = it.param5_6();
        let [p1, p2, p3, p4] = it.params.map(|v| v as f64);
        let mut o = json!({
            "type": "SimpleItem",
            "command": it.command,
            "frame": it.frame,
            "params": [p1, p2, p3, p4, p5, p6, it.z as f64],
            "autoContinue": it.autocontinue != 0,
            "doJumpId": k + 1,
        });
        if it.frame != frame::MISSION {
            o["AltitudeMode"] = json!(altitude_mode(mission.frame));
            o["Altitude"] = json!(it.z as f64);
            o["AMSLAltAboveTerrain"] = Value::Null;
        }
        items.push(o);
    }
    let h = &mission.home;
    let doc = json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "terracover",
        "mission": {
            "version": 2,
            "firmwareType": 3,
            "vehicleType": 2,
            "cruiseSpeed": speed_m_s,
            "hoverSpeed": speed_m_s,
            "globalPlanAltitudeMode": altitude_mode(mission.frame),
            "plannedHomePosition": [h.lat, h.lon, h.elevation_amsl_m],
            "items": items,
        },
        "geoFence": {
            "circles": [],
            "polygons": fence
                .iter()
                .map(|f| json!({"version": 1, "inclusion": false, "polygon": f.latlon}))
                .collect::<Vec<_>>(),
            "version": 2,
        },
        "rallyPoints": { "points": [], "version": 2 },
        "terracover": {
            "altitude_frame": mission.frame.label(),
            "mav_frame": mission.frame.mav_frame(),
            "vertical_datum": mission.vertical_datum,
            "home_elevation_amsl_m": h.elevation_amsl_m,
            "home_source": h.source,
            "part": part_label,
            "waypoints": part.waypoints,
            "takeoff_amsl_m": part.takeoff_amsl_m,
            "estimated_flight_s": part.flight_s,
            "warnings": mission.warnings,
        },
    });
    let mut s = serde_json::to_string_pretty(&doc).unwrap_or_else(|_| "{}".into());
    s.push('\n');
    s
}
