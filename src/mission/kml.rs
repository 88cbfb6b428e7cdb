//! KML for Google Earth: the 3D path (absolute altitudes), the air points,
//! the footprint centres, and the survey polygon.

use crate::geo;
use crate::plan::Plan;

use super::items::{latlon, true_heading_of, Mission};
use super::MissionError;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// lon, lat of a planning-CRS point (footprints and the area carry no lat/lon).
pub fn project(plan: &Plan, x: f64, y: f64, what: &str) -> Result<[f64; 2], MissionError> {
    geo::crs::to_lonlat(&plan.crs, x, y).map_err(|e| {
        MissionError::Protocol(format!(
            "{what}: cannot convert planning coordinates ({}) to latitude/longitude: {e}",
            plan.crs
        ))
    })
}

/// The KML document.
pub fn write(plan: &Plan, mission: &Mission) -> Result<String, MissionError> {
    let mut coords = Vec::new();
    let mut points = String::new();
    for w in &plan.waypoints {
        let (lat, lon) = latlon(w, "KML export", plan)?;
        coords.push(format!("{lon:.9},{lat:.9},{:.3}", w.alt_amsl_m));
        points.push_str(&format!(
            "<Placemark><name>{}</name><styleUrl>#air</styleUrl><description>line {} heading {:.2}° true ({:.2}° grid) pitch {:.2} roll {:.2} AMSL {:.2} AGL {:.2}</description><Point><altitudeMode>absolute</altitudeMode><coordinates>{lon:.9},{lat:.9},{:.3}</coordinates></Point></Placemark>\n",
            w.index, w.line, true_heading_of(plan, w).unwrap_or(w.heading_deg), w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg, w.alt_amsl_m, w.agl_m, w.alt_amsl_m
        ));
    }
    let mut foot = String::new();
    for w in &plan.waypoints {
        let [lon, lat] = project(
            plan,
            w.footprint[0],
            w.footprint[1],
            "KML footprint centres",
        )?;
        foot.push_str(&format!(
            "<Placemark><name>C{}</name><styleUrl>#foot</styleUrl><Point><altitudeMode>absolute</altitudeMode><coordinates>{lon:.9},{lat:.9},{:.3}</coordinates></Point></Placemark>\n",
            w.index, w.footprint[2]
        ));
    }
    let mut ring = Vec::new();
    for p in plan.area.iter().chain(plan.area.first()) {
        let [lon, lat] = project(plan, p[0], p[1], "KML survey polygon")?;
        ring.push(format!("{lon:.9},{lat:.9},0"));
    }
    let mut zones = String::new();
    for z in super::no_fly::zones_latlon(plan)? {
        let ring: Vec<String> = z
            .latlon
            .iter()
            .chain(z.latlon.first())
            .map(|p| format!("{:.9},{:.9},0", p[1], p[0]))
            .collect();
        let band = z.band.map_or("every altitude".to_string(), |b| {
            format!("{:.1}–{:.1} m AMSL", b.floor_amsl_m, b.ceiling_amsl_m)
        });
        zones.push_str(&format!(
            "<Placemark><name>{}</name><styleUrl>#nofly</styleUrl><description>no-fly zone, {}</description><Polygon><altitudeMode>clampToGround</altitudeMode><outerBoundaryIs><LinearRing><coordinates>{}</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>\n",
            esc(&z.name),
            esc(&band),
            ring.join(" ")
        ));
    }
    let desc = format!(
        "altitudes AMSL ({}); mission frame {}; home elevation {:.2} m AMSL ({})",
        mission.vertical_datum,
        mission.frame.label(),
        mission.home.elevation_amsl_m,
        mission.home.source
    );
    Ok(format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2">
<Document>
<name>terracover mission</name>
<description>{}</description>
<Style id="path"><LineStyle><color>ff00ffff</color><width>2</width></LineStyle></Style>
<Style id="air"><IconStyle><scale>0.5</scale></IconStyle></Style>
<Style id="foot"><IconStyle><scale>0.3</scale></IconStyle></Style>
<Style id="nofly"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle><PolyStyle><color>660000ff</color></PolyStyle></Style>
<Style id="area"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle><PolyStyle><color>3f0000ff</color></PolyStyle></Style>
<Placemark><name>path</name><styleUrl>#path</styleUrl><LineString><altitudeMode>absolute</altitudeMode><coordinates>{}</coordinates></LineString></Placemark>
<Placemark><name>survey area</name><styleUrl>#area</styleUrl><Polygon><altitudeMode>clampToGround</altitudeMode><outerBoundaryIs><LinearRing><coordinates>{}</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
<Folder><name>air points</name>
{}</Folder>
<Folder><name>footprint centres</name>
{}</Folder>
<Folder><name>no-fly zones</name>
{}</Folder>
</Document>
</kml>
"#,
        esc(&desc),
        coords.join(" "),
        ring.join(" "),
        points,
        foot,
        zones
    ))
}
