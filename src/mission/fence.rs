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
