//! No-fly zones as autopilot fence items (issue 17): one
//! MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION item per vertex, param1 the
//! zone's vertex count, lat/lon·1e7 in x/y, uploaded as
//! MAV_MISSION_TYPE_FENCE (see docs/mission.md, "Fences").
//!
//! Each item is written as ArduPilot gives it back
//! (`MissionItemProtocol_Fence::get_item_as_mission_item`: frame 0, z 0,
//! param2-4 0, autocontinue 0), so the read-back compares exactly.

use crate::geo::crs::{Crs, Transformer};
use crate::geo::zone::NoFlyZone;

use super::items::{deg_e7, frame, MissionItem};
use super::MissionError;

/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
pub const FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
/// ArduPilot stores a polygon's vertex count in one byte and refuses fewer
/// than 3 (`MissionItemProtocol_Fence::convert_MISSION_ITEM_INT_to_AC_PolyFenceItem`,
/// `AC_PolyFence_loader::validate_fence`).
pub const MAX_VERTICES: usize = 255;
/// Where ArduPilot says its inclusion/exclusion polygons have no altitude.
pub const ARDUPILOT_FENCE_DOC: &str =
    "https://ardupilot.org/copter/docs/common-geofencing-landing-page.html";

/// The fence of a plan: its items in upload order, and what the user must know.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fence {
    pub items: Vec<MissionItem>,
    /// (zone name, vertex count) in item order.
    pub zones: Vec<(String, usize)>,
    pub warnings: Vec<String>,
}

/// The exclusion-polygon items for `zones`, whose rings are in `crs`.
///
/// A ring repeated closed (last vertex = first) is taken as open. Fewer than
/// 3 or more than [`MAX_VERTICES`] distinct vertices, or a vertex that does
/// not convert to WGS 84, is an error naming the zone.
pub fn build(crs: &Crs, zones: &[NoFlyZone]) -> Result<Fence, MissionError> {
    let mut fence = Fence::default();
    if zones.is_empty() {
        return Ok(fence);
    }
    let to_ll = Transformer::new(crs, &Crs::Epsg(4326)).map_err(|_| MissionError::NoLatLon {
        what: "the no-fly fence".into(),
        crs: crs.label(),
    })?;
    let bad = |z: &NoFlyZone, msg: String| MissionError::BadOption {
        flag: "no_fly",
        msg: format!("zone {:?}: {msg}", z.name),
    };
    let mut banded = Vec::new();
    for z in zones {
        let mut ring = z.ring.as_slice();
        if ring.len() > 1 && ring.first() == ring.last() {
            ring = &ring[..ring.len() - 1];
        }
        // Vertices that round to the same 1e-7° are one vertex on the vehicle.
        let mut ll: Vec<(i32, i32)> = Vec::with_capacity(ring.len());
        for (k, p) in ring.iter().enumerate() {
            let [lon, lat] = to_ll
                .convert(p[0], p[1])
                .map_err(|e| bad(z, format!("vertex {k} ({}, {}): {e}", p[0], p[1])))?;
            let v = (deg_e7(lat), deg_e7(lon));
            if ll.last() != Some(&v) {
                ll.push(v);
            }
        }
        if ll.len() > 1 && ll.first() == ll.last() {
            ll.pop();
        }
        let n = ll.len();
        if n < 3 {
            return Err(bad(
                z,
                format!("has {n} distinct vertices; a fence polygon needs at least 3"),
            ));
        }
        if n > MAX_VERTICES {
            return Err(bad(
                z,
                format!(
                    "has {n} vertices; an autopilot fence polygon takes at most {MAX_VERTICES} (simplify the outline)"
                ),
            ));
        }
        for (lat, lon) in ll {
            fence.items.push(MissionItem {
                seq: fence.items.len() as u16,
                frame: frame::GLOBAL,
                command: FENCE_POLYGON_VERTEX_EXCLUSION,
                current: 0,
                autocontinue: 0,
                params: [n as f32, 0.0, 0.0, 0.0],
                x: lat,
                y: lon,
                z: 0.0,
            });
        }
        if let Some(b) = z.band {
            banded.push(format!(
                "{:?} ({:.0}–{:.0} m AMSL)",
                z.name, b.floor_amsl_m, b.ceiling_amsl_m
            ));
        }
        fence.zones.push((z.name.clone(), n));
    }
    if fence.items.len() > u16::MAX as usize {
        return Err(MissionError::BadOption {
            flag: "no_fly",
            msg: format!("{} fence vertices in all; at most 65535", fence.items.len()),
        });
    }
    if !banded.is_empty() {
        fence.warnings.push(format!(
            "the altitude band of zone(s) {} is not on the vehicle: ArduPilot's polygon fences have no altitude ({ARDUPILOT_FENCE_DOC}), so the whole column above each outline is fenced; a path planned over or under a band breaches the fence (FENCE_ACTION)",
            banded.join(", ")
        ));
    }
    Ok(fence)
}

/// Where the mission's path enters a fence zone in plan view, as a 2D fence
/// sees it: (zone index, seq of the leg's start, seq of its end), the first
/// leg per zone. The path is the positional NAV items (WAYPOINT, TAKEOFF,
/// LAND) in order, and after an RTL the straight way back to item 0 (home).
pub fn path_entries(fence: &Fence, items: &[MissionItem]) -> Vec<(usize, u16, u16)> {
    use super::items::cmd;
    let Some(first) = fence.items.first() else {
        return Vec::new();
    };
    // Degrees, longitude scaled by cos(latitude): near-conformal over a survey.
    let k = (first.x as f64 / 1e7).to_radians().cos();
    let pt = |it: &MissionItem| [it.y as f64 / 1e7 * k, it.x as f64 / 1e7];
    let mut polys = Vec::new();
    let mut at = 0;
    for (_, n) in &fence.zones {
        polys.push(fence.items[at..at + n].iter().map(pt).collect::<Vec<_>>());
        at += n;
    }
    let nav = |it: &&MissionItem| {
        it.is_positional()
            && matches!(
                it.command,
                cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF | cmd::NAV_LAND
            )
    };
    let mut path: Vec<&MissionItem> = items.iter().filter(nav).collect();
    let home = items.first().filter(|h| h.seq == 0 && nav(h));
    if let (Some(h), true) = (
        home,
        items.iter().any(|i| i.command == cmd::NAV_RETURN_TO_LAUNCH),
    ) {
        path.push(h);
    }
    let mut out = Vec::new();
    for (z, poly) in polys.iter().enumerate() {
        let hit = path
            .windows(2)
            .find(|w| segment_enters(pt(w[0]), pt(w[1]), poly));
        if let Some(w) = hit {
            out.push((z, w[0].seq, w[1].seq));
        }
    }
    out
}

/// What a leg a→b that enters `zone` in plan view ([`path_entries`])
/// means: `(true, why)` when it flies into the zone (inside its band, or a
/// zone of all altitudes), `(false, why)` when it passes over or under the
/// band, where only the 2D fence on the vehicle is breached. Altitudes are
/// AMSL: frame 0 as is, frame 3 above `home_amsl`; any other frame counts as
/// possibly inside the band.
pub fn entry(zone: &NoFlyZone, a: &MissionItem, b: &MissionItem, home_amsl: f64) -> (bool, String) {
    let amsl = |it: &MissionItem| match it.frame {
        frame::GLOBAL => Some(it.z as f64),
        frame::GLOBAL_RELATIVE_ALT => Some(it.z as f64 + home_amsl),
        _ => None,
    };
    let leg = format!(
        "the leg from item {} to item {} enters no-fly zone {:?} in plan view",
        a.seq, b.seq, zone.name
    );
    let Some(band) = zone.band else {
        return (
            true,
            format!("{leg}: the plan flies into it; re-plan around it"),
        );
    };
    match (amsl(a), amsl(b)) {
        (Some(za), Some(zb))
            if za.max(zb) < band.floor_amsl_m || za.min(zb) > band.ceiling_amsl_m =>
        {
            (false, format!(
                "{leg} at {:.0}–{:.0} m AMSL, outside its band ({:.0}–{:.0} m), but the fence on the vehicle is 2D: with the fence enforced this is a breach (FENCE_ACTION)",
                za.min(zb),
                za.max(zb),
                band.floor_amsl_m,
                band.ceiling_amsl_m
            ))
        }
        _ => (true, format!(
            "{leg} within its band ({:.0}–{:.0} m AMSL): the plan flies into it; re-plan around it",
            band.floor_amsl_m, band.ceiling_amsl_m
        )),
    }
}

/// Whether segment ab has a point inside (or on) the polygon.
fn segment_enters(a: [f64; 2], b: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    let inside = |q: [f64; 2]| {
        let mut c = false;
        let mut j = poly.len() - 1;
        for i in 0..poly.len() {
            let (p, r) = (poly[i], poly[j]);
            if (p[1] > q[1]) != (r[1] > q[1])
                && q[0] < p[0] + (q[1] - p[1]) / (r[1] - p[1]) * (r[0] - p[0])
            {
                c = !c;
            }
            j = i;
        }
        c
    };
    if inside(a) || inside(b) {
        return true;
    }
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (p, q) = (poly[j], poly[i]);
        let (d1, d2) = (cross(p, q, a), cross(p, q, b));
        let (d3, d4) = (cross(a, b, p), cross(a, b, q));
        if d1 * d2 <= 0.0 && d3 * d4 <= 0.0 && (d1 != 0.0 || d2 != 0.0 || d3 != 0.0) {
            return true;
        }
        j = i;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::zone::AltitudeBand;

    fn zone(name: &str, ring: Vec<[f64; 2]>) -> NoFlyZone {
        NoFlyZone {
            name: name.into(),
            ring,
            band: None,
        }
    }

    fn square(x: f64, y: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn utm_rings_become_one_item_per_vertex_with_the_count() {
        let crs = Crs::Epsg(32611);
        let zones = [
            zone("lake", square(500_000.0, 3_800_000.0, 100.0)),
            zone("mast", {
                let mut r = square(501_000.0, 3_801_000.0, 50.0);
                r.push(r[0]); // closed: taken as open
                r.insert(2, [501_050.0, 3_801_025.0]);
                r
            }),
        ];
        let f = build(&crs, &zones).unwrap();
        assert_eq!(f.items.len(), 4 + 5);
        assert_eq!(f.zones, vec![("lake".into(), 4), ("mast".into(), 5)]);
        for (k, it) in f.items.iter().enumerate() {
            assert_eq!(it.seq as usize, k);
            assert_eq!(it.command, 5002);
            assert_eq!(it.frame, 0);
            assert_eq!(it.params[0], if k < 4 { 4.0 } else { 5.0 });
        }
        // Easting 500 000 is zone 11's central meridian, −117°.
        let [lon, lat] = crate::geo::crs::to_lonlat(&crs, 500_000.0, 3_800_000.0).unwrap();
        assert!((lon + 117.0).abs() < 1e-9, "{lon}");
        assert_eq!((f.items[0].x, f.items[0].y), (deg_e7(lat), deg_e7(lon)));
        assert!(f.warnings.is_empty());
    }

    #[test]
    fn bad_zones_are_errors_naming_the_zone() {
        let crs = Crs::Epsg(32611);
        let two = zone(
            "line",
            vec![[500_000.0, 3_800_000.0], [500_010.0, 3_800_000.0]],
        );
        let e = build(&crs, &[two]).unwrap_err().to_string();
        assert!(e.contains("\"line\"") && e.contains("at least 3"), "{e}");
        // Vertices 1 mm apart are one vertex at 1e-7°.
        let tiny = zone(
            "dot",
            vec![
                [500_000.0, 3_800_000.0],
                [500_000.001, 3_800_000.0],
                [500_000.0, 3_800_000.001],
            ],
        );
        assert!(build(&crs, &[tiny]).is_err());
        let big: Vec<[f64; 2]> = (0..300)
            .map(|k| {
                let a = k as f64 / 300.0 * std::f64::consts::TAU;
                [500_000.0 + 100.0 * a.cos(), 3_800_000.0 + 100.0 * a.sin()]
            })
            .collect();
        let e = build(&crs, &[zone("round", big)]).unwrap_err().to_string();
        assert!(e.contains("300 vertices") && e.contains("255"), "{e}");
        let nan = zone("nan", vec![[f64::NAN, 0.0], [1.0, 0.0], [1.0, 1.0]]);
        let e = build(&crs, &[nan]).unwrap_err().to_string();
        assert!(e.contains("\"nan\"") && e.contains("vertex 0"), "{e}");
    }

    #[test]
    fn legs_entering_a_zone_are_found_and_legs_beside_it_are_not() {
        use crate::mission::items::cmd;
        let crs = Crs::Epsg(32611);
        let f = build(
            &crs,
            &[
                zone("a", square(500_100.0, 3_800_000.0, 50.0)),
                zone("b", square(500_000.0, 3_800_300.0, 50.0)),
            ],
        )
        .unwrap();
        let wp = |seq: u16, command: u16, x: f64, y: f64| {
            let [lon, lat] = crate::geo::crs::to_lonlat(&crs, x, y).unwrap();
            MissionItem {
                seq,
                frame: frame::GLOBAL,
                command,
                current: 0,
                autocontinue: 1,
                params: [0.0; 4],
                x: deg_e7(lat),
                y: deg_e7(lon),
                z: 100.0,
            }
        };
        let rtl = MissionItem {
            seq: 4,
            frame: frame::MISSION,
            command: cmd::NAV_RETURN_TO_LAUNCH,
            ..wp(4, 0, 0.0, 0.0)
        };
        // Home west of zone a, a leg east to 40 m short of it (1→2), north
        // to 50 m short of zone b (2→3), then RTL, clear of both.
        let items = vec![
            wp(0, cmd::NAV_WAYPOINT, 500_000.0, 3_800_025.0),
            wp(1, cmd::NAV_TAKEOFF, 500_000.0, 3_800_025.0),
            wp(2, cmd::NAV_WAYPOINT, 500_060.0, 3_800_025.0),
            wp(3, cmd::NAV_WAYPOINT, 500_060.0, 3_800_250.0),
            rtl,
        ];
        assert!(path_entries(&f, &items).is_empty(), "beside both zones");
        let mut across = items.clone();
        across[2] = wp(2, cmd::NAV_WAYPOINT, 500_200.0, 3_800_025.0);
        across[3] = wp(3, cmd::NAV_WAYPOINT, 500_200.0, 3_800_400.0);
        assert_eq!(path_entries(&f, &across), vec![(0, 1, 2)]);
        // The RTL's straight way home from (500 025, 3 800 400) crosses b.
        let mut home_leg = items.clone();
        home_leg[3] = wp(3, cmd::NAV_WAYPOINT, 500_025.0, 3_800_400.0);
        home_leg[2] = wp(2, cmd::NAV_WAYPOINT, 499_900.0, 3_800_400.0);
        assert_eq!(path_entries(&f, &home_leg), vec![(1, 3, 0)]);
        // What each entry means, by the zone's band and the leg's altitudes
        // (z 100 m in frame 0; 40 m above a home at 1000 m in frame 3).
        let (a, b) = (&across[1], &across[2]);
        let mut z = zone("a", Vec::new());
        let (inside, w) = entry(&z, a, b, 0.0);
        assert!(
            inside && w.contains("item 1 to item 2") && w.contains("flies into it"),
            "{w}"
        );
        z.band = Some(AltitudeBand {
            floor_amsl_m: 150.0,
            ceiling_amsl_m: 300.0,
        });
        let (inside, w) = entry(&z, a, b, 0.0);
        assert!(
            !inside && w.contains("outside its band") && w.contains("2D"),
            "{w}"
        );
        let rel = |it: &MissionItem| MissionItem {
            frame: frame::GLOBAL_RELATIVE_ALT,
            z: 40.0,
            ..*it
        };
        assert!(!entry(&z, &rel(a), &rel(b), 100.0).0);
        assert!(
            !entry(&z, &rel(a), &rel(b), 1000.0).0,
            "1040 m is over the band"
        );
        let (inside, w) = entry(&z, &rel(a), &rel(b), 200.0);
        assert!(
            inside && w.contains("within its band"),
            "240 m is inside it: {w}"
        );
        let terrain = MissionItem { frame: 10, ..*a };
        assert!(
            entry(&z, a, &terrain, 0.0).0,
            "an unknown altitude may be in the band"
        );
    }

    #[test]
    fn a_band_is_warned_about_and_a_local_crs_has_no_fence() {
        let mut z = zone("nest", square(500_000.0, 3_800_000.0, 80.0));
        z.band = Some(AltitudeBand {
            floor_amsl_m: 900.0,
            ceiling_amsl_m: 1200.0,
        });
        let f = build(&Crs::Epsg(32611), &[z.clone()]).unwrap();
        assert_eq!(f.items.len(), 4);
        assert_eq!(f.warnings.len(), 1);
        assert!(
            f.warnings[0].contains("\"nest\" (900–1200 m AMSL)")
                && f.warnings[0].contains(ARDUPILOT_FENCE_DOC),
            "{:?}",
            f.warnings
        );
        let e = build(&Crs::Local, &[z]).unwrap_err();
        assert!(matches!(e, MissionError::NoLatLon { .. }), "{e}");
        assert_eq!(build(&Crs::Local, &[]).unwrap(), Fence::default());
    }
}
