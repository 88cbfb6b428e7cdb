//! Clearance waypoints inserted by the analysis are flown by the exported
//! mission, between the photos they were inserted after.

use terracover::analysis::clearance::ViaPoint;
use terracover::mission::items::{self, deg_e7, MissionOptions};
use terracover::plan::{self, PlanParams, Terrain};
use terracover::surface::SurfaceOptions;

#[test]
fn vias_between_photos_become_waypoints_in_order() {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    let (a, b) = (&p.waypoints[3], &p.waypoints[4]);
    let mid = |i: usize| 0.5 * (a.air[i] + b.air[i]);
    let (lat, lon) = (
        0.5 * (a.lat.unwrap() + b.lat.unwrap()),
        0.5 * (a.lon.unwrap() + b.lon.unwrap()),
    );
    p.via.push(ViaPoint {
        after_index: Some(3),
        position: [mid(0), mid(1), mid(2) + 30.0],
        agl_m: 40.0,
        lat: Some(lat),
        lon: Some(lon),
        reason: "test".into(),
    });
    let home = items::home_below_first(&p).unwrap();
    let mut opts = MissionOptions::new(home);
    opts.max_items = 10_000;
    let m = items::build(&p, &opts).unwrap();
    let its = &m.parts[0].items;
    let pos = |la: f64, lo: f64| {
        its.iter()
            .position(|i| i.command == 16 && i.x == deg_e7(la) && i.y == deg_e7(lo))
    };
    let k3 = pos(a.lat.unwrap(), a.lon.unwrap()).expect("photo 3");
    let k4 = pos(b.lat.unwrap(), b.lon.unwrap()).expect("photo 4");
    let kv = pos(lat, lon).expect("the via is in the mission");
    assert!(k3 < kv && kv < k4, "order {k3} {kv} {k4}");
    assert!((its[kv].z as f64 - (mid(2) + 30.0)).abs() < 0.01);
}
