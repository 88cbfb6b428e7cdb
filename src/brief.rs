//! The field briefing page (`terracover brief`): one self-contained HTML file
//! a pilot takes to the field, its pictures embedded as data URIs so it opens
//! offline from a phone or a laptop with nothing beside it.
//!
//! It holds the pictures (3D view, maps, profile), the camera and overlap
//! settings, photos / flight time / batteries per mission part, the takeoff
//! point, the altitude frame and datum, every warning of the plan, the
//! analysis and the mission, and the checklist items the plan implies. A
//! short inline script counts the images that decoded, so a broken page
//! says so (and the browser test reads it).

use std::fmt::Write as _;

use crate::analysis::CoverageReport;
use crate::mission::Mission;
use crate::plan::Plan;

/// One picture of the page.
pub struct Picture {
    pub title: String,
    pub png: Vec<u8>,
    pub caption: String,
}

/// What the page is made of.
pub struct BriefInput<'a> {
    pub plan: &'a Plan,
    /// Where the plan came from (its file).
    pub source: String,
    pub report: &'a CoverageReport,
    /// The mission as export would build it; None when it cannot be (no
    /// lat/lon), with the reason in `mission_note`.
    pub mission: Option<&'a Mission>,
    pub mission_note: Option<String>,
    pub pictures: Vec<Picture>,
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= ch.len() {
                out.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The checklist items the plan implies: what must be set or checked on the
/// aircraft before it flies this plan.
pub fn checklist(plan: &Plan, report: &CoverageReport, mission: Option<&Mission>) -> Vec<String> {
    let p = &plan.params;
    let mut out = Vec::new();
    let roll = plan
        .waypoints
        .iter()
        .map(|w| w.gimbal_roll_deg.abs())
        .fold(0.0, f64::max);
    let (pmin, pmax) = plan
        .waypoints
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
            (a.min(w.gimbal_pitch_deg), b.max(w.gimbal_pitch_deg))
        });
    if roll > 0.05 {
        out.push(format!(
            "Gimbal must roll ±{:.0}° (the plan's largest roll is {roll:.1}°): a 3-axis gimbal with roll control is needed",
            roll.ceil()
        ));
    } else {
        out.push("Gimbal roll stays 0° (pitch-only plan)".to_string());
    }
    if pmin.is_finite() {
        out.push(format!(
            "Gimbal pitch must reach {pmin:.0}° to {pmax:.0}° (−90° = straight down)"
        ));
    }
    out.push(format!(
        "Camera: {} ({}×{} mm sensor, f {} mm, {}×{} px); fixed focus for {:.1} m, shutter fast enough for {:.1} m/s",
        p.camera.name,
        p.camera.sensor_width_mm,
        p.camera.sensor_height_mm,
        p.camera.focal_length_mm,
        p.camera.image_width_px,
        p.camera.image_height_px,
        p.distance_m,
        p.speed_m_s
    ));
    if let Some(m) = mission {
        out.push(format!(
            "Altitudes are {} in {}: check the autopilot shows the same frame before upload",
            m.frame.label(),
            m.vertical_datum
        ));
        out.push(format!(
            "Take off from {:.7}, {:.7} (ground {:.1} m AMSL); set home there",
            m.home.lat, m.home.lon, m.home.elevation_amsl_m
        ));
        let n = m.parts.len();
        let longest = m.parts.iter().map(|p| p.flight_s).fold(0.0, f64::max);
        out.push(format!(
            "{n} {} charged (each part ≤ {:.1} min of flight, plus reserve)",
            if n == 1 { "battery" } else { "batteries" },
            longest / 60.0
        ));
        out.push("Upload with `terracover upload` and keep its read-back verification".to_string());
    }
    out.push(format!(
        "Obstacles: clearance is measured on the DEM (min {:.1} m on the plan, limit {:.1} m); trees, masts and buildings are not in the DEM: walk or check the line",
        report.clearance.min_clearance_m, report.clearance.min_clearance_limit_m
    ));
    out.push(format!(
        "Height above ground stays under {:.0} m (plan max {:.1} m): check the local legal limit",
        report.clearance.max_agl_limit_m, report.clearance.max_agl_m
    ));
    if !plan.via.is_empty() {
        out.push(format!(
            "{} via point(s) inserted for terrain clearance: they are part of the mission, do not delete them",
            plan.via.len()
        ));
    }
    out
}

/// The whole page.
pub fn html(inp: &BriefInput) -> String {
    let plan = inp.plan;
    let p = &plan.params;
    let r = inp.report;
    let mut o = String::new();
    let _ = write!(
        o,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>terracover field briefing: {title}</title>
<style>
body {{ font-family: "DejaVu Sans", Arial, sans-serif; margin: 1.2em auto; max-width: 1150px; color: #111; padding: 0 1em; }}
h1 {{ font-size: 1.5em; margin-bottom: 0.2em; }} h2 {{ font-size: 1.15em; border-bottom: 2px solid #333; margin-top: 1.4em; }}
table {{ border-collapse: collapse; margin: 0.4em 0; }} td, th {{ border: 1px solid #999; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }}
th {{ background: #eee; }} figure {{ margin: 0.8em 0; }} figure img {{ max-width: 100%; border: 1px solid #ccc; }}
figcaption {{ font-size: 0.9em; color: #444; }} .warn li {{ color: #8a1000; }} .check li {{ list-style: "☐  "; margin: 0.2em 0; }}
#img-check {{ font-size: 0.8em; color: #666; }} .maps {{ display: grid; grid-template-columns: 1fr 1fr; gap: 0.8em; }}
@media print {{ h2 {{ break-after: avoid; }} figure {{ break-inside: avoid; }} }}
</style></head><body>
<h1>Field briefing: {title}</h1>
<p>Plan {source}; DEM {dem} ({crs}); {photos} photos on {lines} lines, {area:.0} m², {len:.0} m of path.</p>
"#,
        title = esc(&inp.source),
        source = esc(&inp.source),
        dem = esc(&plan.dem.path),
        crs = esc(&plan.crs.to_string()),
        photos = plan.waypoints.len(),
        lines = plan.stats.lines,
        area = plan.stats.area_m2,
        len = plan.stats.path_length_m,
    );

    // Safety first: the altitude frame and datum, and the takeoff point.
    o.push_str("<h2>Altitudes and takeoff</h2>\n<table>\n");
    let row = |o: &mut String, k: &str, v: &str| {
        let _ = writeln!(o, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(v));
    };
    row(
        &mut o,
        "Plan altitudes",
        &format!("{} ({})", plan.altitude.frame, plan.altitude.vertical_datum),
    );
    match inp.mission {
        Some(m) => {
            row(&mut o, "Mission altitude frame", m.frame.label());
            row(&mut o, "Vertical datum", &m.vertical_datum);
            row(
                &mut o,
                "Takeoff (home)",
                &format!(
                    "{:.7}, {:.7}; ground {:.1} m AMSL ({})",
                    m.home.lat, m.home.lon, m.home.elevation_amsl_m, m.home.source
                ),
            );
        }
        None => row(
            &mut o,
            "Mission",
            inp.mission_note.as_deref().unwrap_or("not built"),
        ),
    }
    row(
        &mut o,
        "Clearance",
        &format!(
            "min {:.1} m above the ground (limit {:.1} m); max {:.1} m above ground (limit {:.0} m); {}",
            r.clearance.min_clearance_m,
            r.clearance.min_clearance_limit_m,
            r.clearance.max_agl_m,
            r.clearance.max_agl_limit_m,
            if r.clearance.ok { "OK" } else { "NOT SAFE TO FLY" }
        ),
    );
    o.push_str("</table>\n");

    // Parts and batteries.
    o.push_str("<h2>Photos, flight time and batteries per part</h2>\n");
    match inp.mission {
        Some(m) => {
            o.push_str("<table><tr><th>Part (battery)</th><th>Waypoints</th><th>Photos</th><th>Mission items</th><th>Takeoff / return altitude (m AMSL)</th><th>Flight time</th></tr>\n");
            for (i, part) in m.parts.iter().enumerate() {
                let _ = writeln!(
                    o,
                    "<tr><td>{} of {}</td><td>{}–{}</td><td>{}</td><td>{}</td><td>{:.1} / {:.1}</td><td>{:.1} min</td></tr>",
                    i + 1,
                    m.parts.len(),
                    part.waypoints[0],
                    part.waypoints[1],
                    part.waypoints[1] + 1 - part.waypoints[0],
                    part.items.len(),
                    part.takeoff_amsl_m,
                    part.return_amsl_m,
                    part.flight_s / 60.0
                );
            }
            o.push_str("</table>\n");
        }
        None => {
            let _ = writeln!(
                o,
                "<p>{} photos, about {:.1} min of flight (no mission: {}).</p>",
                plan.waypoints.len(),
                plan.stats.flight_time_s / 60.0,
                esc(inp.mission_note.as_deref().unwrap_or("not built"))
            );
        }
    }

    // Settings.
    o.push_str("<h2>Camera and overlap settings</h2>\n<table>\n");
    row(
        &mut o,
        "Camera",
        &format!(
            "{}: {}×{} mm sensor, f {} mm, {}×{} px",
            p.camera.name,
            p.camera.sensor_width_mm,
            p.camera.sensor_height_mm,
            p.camera.focal_length_mm,
            p.camera.image_width_px,
            p.camera.image_height_px
        ),
    );
    row(
        &mut o,
        "Distance and GSD",
        &format!(
            "d = {:.2} m along the terrain normal; planned GSD {:.3} cm/px (measured {:.3}–{:.3})",
            p.distance_m, p.gsd_cm, r.gsd_cm.min, r.gsd_cm.max
        ),
    );
    row(
        &mut o,
        "Footprint",
        &format!("{:.2} × {:.2} m", p.footprint_width_m, p.footprint_length_m),
    );
    row(
        &mut o,
        "Overlap",
        &format!(
            "front {:.3} / side {:.3} planned; measured front min {:.3}, side min {:.3}",
            p.front_overlap, p.side_overlap, r.front_overlap.min, r.side_overlap.min
        ),
    );
    row(
        &mut o,
        "Speed and hover",
        &format!("{:.1} m/s, {:.1} s at each photo", p.speed_m_s, p.hover_s),
    );
    o.push_str("</table>\n");

    // Warnings.
    let mut warnings: Vec<&str> = plan.warnings.iter().map(String::as_str).collect();
    warnings.extend(r.warnings.iter().map(String::as_str));
    if let Some(m) = inp.mission {
        warnings.extend(m.warnings.iter().map(String::as_str));
    }
    let _ = writeln!(o, "<h2>Warnings ({})</h2>", warnings.len());
    if warnings.is_empty() {
        o.push_str("<p>None.</p>\n");
    } else {
        o.push_str("<ul class=\"warn\">\n");
        for w in warnings {
            let _ = writeln!(o, "<li>{}</li>", esc(w));
        }
        o.push_str("</ul>\n");
    }

    // Checklist.
    o.push_str("<h2>Checklist</h2>\n<ul class=\"check\">\n");
    for c in checklist(plan, r, inp.mission) {
        let _ = writeln!(o, "<li>{}</li>", esc(&c));
    }
    o.push_str("</ul>\n");

    // Pictures.
    o.push_str("<h2>Pictures</h2>\n");
    for pic in &inp.pictures {
        let _ = writeln!(
            o,
            "<figure><img alt=\"{t}\" src=\"data:image/png;base64,{b}\"><figcaption><b>{t}</b>: {c}</figcaption></figure>",
            t = esc(&pic.title),
            b = base64(&pic.png),
            c = esc(&pic.caption)
        );
    }
    let _ = write!(
        o,
        r#"<p id="img-check">images: checking…</p>
<script>
window.addEventListener("load", function () {{
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++;
  document.getElementById("img-check").textContent = "images loaded: " + ok + " of " + imgs.length;
}});
</script>
<p>Made by terracover {ver}.</p>
</body></html>
"#,
        ver = env!("CARGO_PKG_VERSION")
    );
    o
}

#[cfg(test)]
mod tests {
    use super::base64;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o, "{i:?}");
        }
    }
}
