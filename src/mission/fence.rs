//! No-fly zones as autopilot fence items (issue 17): one
//! MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION item per vertex, param1 the
//! zone's vertex count, lat/lon·1e7 in x/y, uploaded as
//! MAV_MISSION_TYPE_FENCE (see docs/mission.md, "Fences").
//!
//! Each item is written as ArduPilot gives it back
//! (`MissionItemProtocol_Fence::get_item_as_mission_item`: frame 0, z 0,
//! param2-4 0, autocontinue 0), so the read-back compares exactly.

use crate::plan::Plan;

use super::items::{deg_e7, frame, Mission, MissionItem};
use super::no_fly::FencePolygon;
use super::{MissionError, MissionParam};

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

/// The fence of `plan` flown as `m`: the zones [`super::no_fly::fence_polygons`]
/// lets onto a fence, with its notes as warnings.
pub fn for_plan(plan: &Plan, m: &Mission) -> Result<Fence, MissionError> {
    let (polys, notes) = super::no_fly::fence_polygons(plan, m)?;
    let mut fence = build(&polys)?;
    fence.warnings = notes;
    Ok(fence)
}

/// The exclusion-polygon items for `polys` (lat/lon, WGS 84).
///
/// A ring repeated closed (last vertex = first) is taken as open. Fewer than
/// 3 or more than [`MAX_VERTICES`] distinct vertices is an error naming the
/// zone.
pub fn build(polys: &[FencePolygon]) -> Result<Fence, MissionError> {
    let mut fence = Fence::default();
    let bad = |z: &FencePolygon, msg: String| MissionError::BadOption {
        param: MissionParam::NoFly,
        msg: format!("zone {:?}: {msg}", z.name),
    };
    for z in polys {
        // Vertices that round to the same 1e-7° are one vertex on the vehicle.
        let mut ll: Vec<(i32, i32)> = Vec::with_capacity(z.latlon.len());
        for p in &z.latlon {
            let v = (deg_e7(p[0]), deg_e7(p[1]));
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
        fence.zones.push((z.name.clone(), n));
    }
    if fence.items.len() > u16::MAX as usize {
        return Err(MissionError::BadOption {
            param: MissionParam::NoFly,
            msg: format!("{} fence vertices in all; at most 65535", fence.items.len()),
        });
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
    use crate::geo::crs::Crs;

    /// A zone of UTM 11N (EPSG:32611) corners, as `zones_latlon` gives it.
    fn zone(name: &str, ring: Vec<[f64; 2]>) -> FencePolygon {
        let crs = Crs::Epsg(32611);
        FencePolygon {
            name: name.into(),
            latlon: ring
                .iter()
                .map(|p| {
                    let [lon, lat] = crate::geo::crs::to_lonlat(&crs, p[0], p[1]).unwrap();
                    [lat, lon]
                })
                .collect(),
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
        let f = build(&zones).unwrap();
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
        let two = zone(
            "line",
            vec![[500_000.0, 3_800_000.0], [500_010.0, 3_800_000.0]],
        );
        let e = build(&[two]).unwrap_err().to_string();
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
        assert!(build(&[tiny]).is_err());
        let big: Vec<[f64; 2]> = (0..300)
            .map(|k| {
                let a = k as f64 / 300.0 * std::f64::consts::TAU;
                [500_000.0 + 100.0 * a.cos(), 3_800_000.0 + 100.0 * a.sin()]
            })
            .collect();
        let e = build(&[zone("round", big)]).unwrap_err().to_string();
        assert!(e.contains("300 vertices") && e.contains("255"), "{e}");
    }

    #[test]
    fn legs_entering_a_zone_are_found_and_legs_beside_it_are_not() {
        use crate::mission::items::cmd;
        let crs = Crs::Epsg(32611);
        let f = build(&[
            zone("a", square(500_100.0, 3_800_000.0, 50.0)),
            zone("b", square(500_000.0, 3_800_300.0, 50.0)),
        ])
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
    }

    #[test]
    fn no_zones_no_fence() {
        assert_eq!(build(&[]).unwrap(), Fence::default());
    }
}
