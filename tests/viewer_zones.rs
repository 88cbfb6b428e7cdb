//! The viewer's no-fly zones without a window (issue 17 item 5): loading a
//! zone file re-plans around it, vertex edits re-plan, deleting the zone
//! gives back the zone-free plan, and bad files or refused edits keep what
//! is shown. Every plan is measured by the analysis' own 3D path check
//! (`analysis::no_fly`), not trusted from the planner.

use std::path::{Path, PathBuf};

use terracover::app::ViewerState;
use terracover::geo::zone::NoFlyZone;
use terracover::geo::zone_geom;
use terracover::plan::Plan;

fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/geo")
        .join(p)
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "terracover-viewer-zones-{tag}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Analyses the plan shown (on this thread) and returns its no-fly report.
fn checked(s: &mut ViewerState) -> terracover::analysis::no_fly::NoFlyReport {
    assert!(s.analyse(), "the analysis ran");
    assert_eq!(s.analysis_error, None);
    let c = s.coverage.as_ref().expect("analysed");
    c.report.no_fly.clone().expect("a no-fly report")
}

/// Whether any straight piece between consecutive air points of `plan`
/// enters `zone` (in 3D, the analysis' own segment test).
fn path_enters(plan: &Plan, zone: &NoFlyZone) -> bool {
    plan.waypoints
        .windows(2)
        .any(|w| zone_geom::segment_enters(zone, w[0].air, w[1].air).is_some())
}

#[test]
fn loading_zones_re_plans_and_no_flown_segment_enters_a_zone() {
    let mut s = ViewerState::bundled().unwrap();
    let free = s.plan.clone().unwrap();
    assert!(
        s.load_zones(&fixture("nofly_road.geojson")),
        "{:?}",
        s.error
    );
    assert_eq!(s.plan_error, None);
    let plan = s.plan.clone().unwrap();
    assert_eq!(plan.no_fly.len(), 2);
    assert_eq!(plan.no_fly, *s.zones);
    // The road crosses the zone-free plan's path; the new plan is cut round it.
    let road = &s.zones[0];
    assert!(
        path_enters(&free, road),
        "the fixture's road misses the path"
    );
    assert_ne!(plan.waypoints, free.waypoints);
    let nf = checked(&mut s);
    assert!(nf.ok, "{:?}", nf.violations);
    assert!(nf.violations.is_empty());
    assert!(nf.segments_checked > plan.waypoints.len());
    assert!(
        nf.not_coverable_m2 > 0.0,
        "the road covers part of the area"
    );
    let stats = s.stats_text();
    assert!(stats.contains("no_fly_ok true"), "{stats}");
    assert!(stats.contains("no_fly_violations 0"), "{stats}");
}

/// A triangle just west of the area's bounding box, clear of the path.
fn zone_beside(s: &ViewerState) -> NoFlyZone {
    let a = &s.area.pts;
    let (x0, y0, y1) = a.iter().fold((f64::MAX, f64::MAX, f64::MIN), |m, p| {
        (m.0.min(p[0]), m.1.min(p[1]), m.2.max(p[1]))
    });
    let ym = 0.5 * (y0 + y1);
    NoFlyZone {
        name: "beside".into(),
        ring: vec![
            [x0 - 60.0, ym - 20.0],
            [x0 - 40.0, ym],
            [x0 - 60.0, ym + 20.0],
        ],
        band: None,
    }
}

#[test]
fn dragging_a_zone_vertex_across_the_path_re_plans_around_it() {
    let mut s = ViewerState::bundled().unwrap();
    let free = s.plan.clone().unwrap();
    let z = zone_beside(&s);
    s.set_zones(vec![z.clone()]);
    assert_eq!(s.plan_error, None);
    let beside = s.plan.clone().unwrap();
    assert_eq!(beside.no_fly, vec![z.clone()]);
    assert_eq!(checked(&mut s).violations, vec![]);
    // Drag the tip to the area's centroid: the zone now crosses lines flown.
    let c = s.area.centroid();
    let mut moved = z.clone();
    moved.ring[1] = c;
    assert!(path_enters(&free, &moved), "the moved zone misses the path");
    s.select_zone(s.zone_at([z.ring[1][0] - 5.0, z.ring[1][1]]));
    assert_eq!(s.selected_zone, Some(0));
    let tol = 5.0;
    let i = s.nearest_zone_vertex(0, [z.ring[1][0] + 1.0, z.ring[1][1]], tol);
    assert_eq!(i, Some(1));
    assert!(s.move_zone_vertex(0, 1, c), "{:?}", s.error);
    assert_eq!(s.plan_error, None);
    let routed = s.plan.clone().unwrap();
    assert_eq!(routed.no_fly[0].ring[1], c);
    // No photo is left in the moved zone (the flown legs are the analysis' to check).
    assert!(routed
        .waypoints
        .iter()
        .all(|w| !zone_geom::contains(&s.zones[0].ring, [w.air[0], w.air[1]])));
    assert_ne!(routed.waypoints, beside.waypoints);
    let nf = checked(&mut s);
    assert!(nf.ok && nf.violations.is_empty(), "{:?}", nf.violations);
    assert!(nf.not_coverable_m2 > 0.0);
}

#[test]
fn deleting_the_zone_restores_the_zone_free_plan_exactly() {
    let mut s = ViewerState::bundled().unwrap();
    let free = s.plan.clone().unwrap();
    assert!(s.load_zones(&fixture("nofly_road.geojson")));
    assert_ne!(s.plan.as_ref().unwrap(), &free);
    assert!(s.delete_zone(1));
    assert_eq!(s.zones.len(), 1);
    assert_ne!(s.plan.as_ref().unwrap(), &free);
    assert!(s.delete_zone(0));
    assert!(s.zones.is_empty());
    assert!(!s.delete_zone(0), "no zone left to delete");
    assert_eq!(s.plan.as_ref().unwrap(), &free);
}

#[test]
fn a_bad_zone_file_names_the_file_and_keeps_the_old_state() {
    let mut s = ViewerState::bundled().unwrap();
    assert!(s.load_zones(&fixture("nofly_road.geojson")));
    let (zones, plan) = (s.zones.clone(), s.plan.clone());
    let d = tmp("bad");
    let bad = d.join("broken.geojson");
    std::fs::write(&bad, "{\"type\": \"FeatureCollection\", \"features\": [").unwrap();
    assert!(!s.load_zones(&bad));
    let e = s.error.clone().unwrap();
    assert!(e.contains(&bad.display().to_string()), "{e}");
    assert_eq!(s.zones, zones);
    assert_eq!(s.plan, plan);
    assert!(!s.load_zones(&d.join("missing.geojson")));
    assert!(s.error.as_ref().unwrap().contains("missing.geojson"));
    assert_eq!(s.plan, plan);
    std::fs::remove_dir_all(d).ok();
}

#[test]
fn an_edit_the_planner_refuses_keeps_the_last_good_plan() {
    let mut s = ViewerState::bundled().unwrap();
    let mut z = zone_beside(&s);
    // A square: vertex 0 moved past the opposite side makes a bow-tie.
    let [x, y] = z.ring[0];
    z.ring = vec![[x, y], [x + 40.0, y], [x + 40.0, y + 40.0], [x, y + 40.0]];
    s.set_zones(vec![z.clone()]);
    assert_eq!(s.plan_error, None);
    let good = s.plan.clone().unwrap();
    // A crossing outline is refused before planning.
    let far = [x + 60.0, y + 20.0];
    assert!(!s.move_zone_vertex(0, 0, far));
    assert!(
        s.error.as_ref().unwrap().contains("beside"),
        "{:?}",
        s.error
    );
    assert_eq!(s.zones[0], z);
    // A zone over the whole area leaves no photo and no home: the planner
    // refuses, and the plan shown stays the last good one.
    let [x0, y0, x1, y1] = s.area.bbox();
    s.set_zones(vec![NoFlyZone {
        name: "all".into(),
        ring: vec![
            [x0 - 5.0, y0 - 5.0],
            [x1 + 5.0, y0 - 5.0],
            [x1 + 5.0, y1 + 5.0],
            [x0 - 5.0, y1 + 5.0],
        ],
        band: None,
    }]);
    let e = s.plan_error.clone().expect("the planner refused");
    assert!(e.starts_with("no_fly: "), "{e}");
    assert_eq!(s.plan.as_ref(), Some(&good));
    // Nothing is written while the plan shown is not of the zones set.
    let out = tmp("refused").join("m.waypoints");
    let msg = s.save_plan_message(&out);
    assert!(msg.starts_with("⚠ save:"), "{msg}");
    assert!(!out.exists());
}

#[test]
fn clicks_draw_a_zone_and_vertex_edits_re_plan() {
    let mut s = ViewerState::bundled().unwrap();
    let area = s.area.clone();
    let z = zone_beside(&s);
    s.start_zone_drawing();
    for p in &z.ring {
        s.add_vertex(*p, None);
    }
    assert!(s.close_polygon(), "{:?}", s.error);
    assert_eq!(s.area, area, "the area stays");
    assert_eq!(s.zones.len(), 1);
    assert_eq!(s.selected_zone, Some(0));
    assert_eq!(s.zones[0].band, None);
    assert_eq!(s.plan.as_ref().unwrap().no_fly.len(), 1);
    assert!(s.zone_label(0).unwrap().contains("all altitudes"));
    // Insert a vertex on the first edge, then delete it again.
    let mid = [
        0.5 * (z.ring[0][0] + z.ring[1][0]) - 5.0,
        0.5 * (z.ring[0][1] + z.ring[1][1]),
    ];
    let ring = s.zones[0].ring.clone();
    let e = s.nearest_zone_edge(0, mid).unwrap();
    assert!(s.insert_zone_vertex(0, e, mid));
    assert_eq!(s.zones[0].ring.len(), 4);
    assert_eq!(s.plan.as_ref().unwrap().no_fly[0].ring.len(), 4);
    let k = s.nearest_zone_vertex(0, mid, 1.0).unwrap();
    assert!(s.delete_zone_vertex(0, k));
    assert_eq!(s.zones[0].ring, ring);
    // A triangle keeps its vertices.
    assert!(!s.delete_zone_vertex(0, 0));
    assert!(s.error.as_ref().unwrap().contains("at least 3"));
}

#[test]
fn banded_zone_label_gives_its_band_amsl() {
    let mut s = ViewerState::bundled().unwrap();
    assert!(s.load_zones(&fixture("nofly_road.geojson")));
    let l = s.zone_label(1).unwrap();
    assert!(
        l.contains("\"high\"") && l.contains("2500.0–3000.0 m AMSL"),
        "{l}"
    );
    assert!(!s.set_no_fly_margin(-1.0));
    assert!(s.set_no_fly_margin(20.0));
    assert_eq!(s.plan.as_ref().unwrap().no_fly_margin_m, Some(20.0));
}

#[test]
fn zone_drags_re_plan_in_the_background_and_the_last_move_wins() {
    let mut s = ViewerState::bundled().unwrap();
    let free = s.plan.clone().unwrap();
    s.start_background();
    let z = zone_beside(&s);
    s.set_zones(vec![z.clone()]);
    // A drag: the tip moves in steps to the area's centroid, each step a request.
    let c = s.area.centroid();
    for k in 1..=5 {
        let t = f64::from(k) / 5.0;
        let p = [0, 1].map(|i| z.ring[1][i] + t * (c[i] - z.ring[1][i]));
        assert!(s.move_zone_vertex(0, 1, p), "{:?}", s.error);
    }
    let t0 = std::time::Instant::now();
    while s.busy() {
        s.poll();
        assert!(t0.elapsed().as_secs() < 60, "planner never answered");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert_eq!(s.plan_error, None);
    let plan = s.plan.clone().unwrap();
    assert_eq!(
        plan.no_fly[0].ring[1], c,
        "the newest drag position is planned"
    );
    assert_ne!(plan.waypoints, free.waypoints);
}

#[test]
fn the_saved_plan_keeps_the_detours_and_passes_the_no_fly_check() {
    let mut s = ViewerState::bundled().unwrap();
    assert!(s.load_zones(&fixture("nofly_road.geojson")));
    let shown = s.plan.clone().unwrap();
    let detours = |p: &Plan| {
        p.via
            .iter()
            .filter(|v| v.reason.starts_with(terracover::plan::no_fly::DETOUR_WHY))
            .count()
    };
    assert!(detours(&shown) > 0, "the road is routed round");
    let d = tmp("save");
    let out = d.join("plan.json");
    let msg = s.save_plan_message(&out);
    assert!(msg.starts_with("saved"), "{msg}");
    let text = std::fs::read_to_string(&out).unwrap();
    let file = terracover::analysis::PlanFile::from_json(&text, "saved").unwrap();
    let saved = file.plan;
    // The clearance check re-inserts its own vias; the detours stay.
    assert_eq!(detours(&saved), detours(&shown));
    let c = file.coverage.as_ref().unwrap();
    assert!(c.checks.no_fly);
    assert!(c
        .no_fly
        .as_ref()
        .is_some_and(|n| n.ok && n.violations.is_empty()));
    assert_eq!(saved.no_fly, *s.zones);
    std::fs::remove_dir_all(d).ok();
}
