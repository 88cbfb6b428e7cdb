//! CSV: one row per photo waypoint. Works without lat/lon (x, y only), so a
//! plan on a local DEM can still be inspected.

use crate::plan::Plan;

use super::Mission;

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.decimals$}"))
}

/// The CSV text. `mission` adds the altitude in the mission's frame.
pub fn write(plan: &Plan, mission: Option<&Mission>) -> String {
    let mut o = String::new();
    match mission {
        Some(m) => o.push_str(&format!(
            "# terracover mission; altitude frame {}; vertical datum {}; home elevation {:.3} m AMSL\n",
            m.frame.label(),
            m.vertical_datum,
            m.home.elevation_amsl_m
        )),
        None => o.push_str(&format!(
            "# terracover plan; altitudes AMSL; vertical datum {}; no lat/lon (CRS {})\n",
            plan.altitude.vertical_datum, plan.crs
        )),
    }
    o.push_str(&format!(
        "# x, y in {}; heading_grid_deg clockwise from grid north, heading_true_deg from true north; gimbal pitch -90 = down, roll + = right side down (ArduPilot DO_MOUNT_CONTROL)\n",
        plan.crs
    ));
    o.push_str("index,line,lat,lon,x,y,alt_amsl_m,agl_m,mission_alt_m,heading_grid_deg,heading_true_deg,gimbal_pitch_deg,gimbal_roll_deg\n");
    for w in &plan.waypoints {
        let malt = mission.map(|m| m.alt_in_frame(w.alt_amsl_m));
        o.push_str(&format!(
            "{},{},{},{},{:.3},{:.3},{:.3},{:.3},{},{:.3},{},{:.3},{:.3}\n",
            w.index,
            w.line,
            opt(w.lat, 9),
            opt(w.lon, 9),
            w.air[0],
            w.air[1],
            w.alt_amsl_m,
            w.agl_m,
            opt(malt, 3),
            w.heading_deg,
            opt(super::items::true_heading_of(plan, w), 3),
            w.gimbal_pitch_deg,
            w.gimbal_roll_deg
        ));
    }
    o
}
