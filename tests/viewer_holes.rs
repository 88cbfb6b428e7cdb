//! The viewer's holes (issue 17), without a window: a region with a hole
//! loads and plans as `terracover plan --area` does, and its holes are
//! edited like the area, each edit validated, an invalid one changing
//! nothing shown.

use std::path::Path;

use terracover::app::{HoleVertex, ViewerState};
use terracover::geo::{self, Region};
use terracover::plan::{self, Plan, Terrain};

/// A square hole of half-side `h` around `c`, counter-clockwise.
fn square(c: [f64; 2], h: f64) -> Vec<[f64; 2]> {
    vec![
        [c[0] - h, c[1] - h],
        [c[0] + h, c[1] - h],
        [c[0] + h, c[1] + h],
        [c[0] - h, c[1] + h],
    ]
}

/// The CSV of the bundled area's ring and one hole (blocks split by a blank line).
fn write_region_csv(path: &Path, outer: &[[f64; 2]], hole: &[[f64; 2]]) {
    let mut t = String::from("x,y\n");
    for p in outer {
        t.push_str(&format!("{},{}\n", p[0], p[1]));
    }
    t.push('\n');
    for p in hole {
        t.push_str(&format!("{},{}\n", p[0], p[1]));
    }
    std::fs::write(path, t).unwrap();
}

/// The plan `terracover plan` makes for `region` with the state's settings.
fn cli_like_plan(s: &ViewerState, region: Region) -> Plan {
    let t = Terrain::build_region(&s.dem, region, s.surface).expect("terrain");
    plan::run(&t, &s.params).expect("plan")
}

/// The bundled state with a hole of half-side 40 m at the area's centroid.
fn with_hole() -> (ViewerState, tempfile::TempDir, std::path::PathBuf) {
    let mut s = ViewerState::bundled().expect("bundled state");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("holed.csv");
    let outer = s.area.pts.clone();
    write_region_csv(&file, &outer, &square(s.area.centroid(), 40.0));
    assert!(s.load_area(&file), "{:?}", s.error);
    (s, dir, file)
}

#[test]
fn a_region_with_a_hole_plans_as_the_cli_does() {
    let bundled = ViewerState::bundled().expect("bundled state");
    let (s, _dir, file) = with_hole();
    assert_eq!(s.region.parts.len(), 1);
    assert_eq!(s.region.parts[0].holes.len(), 1);
    assert_eq!(s.terrain.region, s.region);
    let plan = s.plan.clone().expect("a plan");
    let crs = plan::terrain::planning_crs(&s.dem);
    let region = geo::area_file::read_region(&file, &crs).expect("region");
    assert_eq!(plan, cli_like_plan(&s, region.clone()));
    assert_eq!(plan.area_holes.len(), 1);
    let hole_m2 = 80.0 * 80.0;
    let free = bundled.plan.as_ref().unwrap();
    assert!(
        (free.stats.area_m2 - plan.stats.area_m2 - hole_m2).abs() < 1.0,
        "{} - {}",
        free.stats.area_m2,
        plan.stats.area_m2
    );
    // As `view --area` builds it.
    let v = ViewerState::new_region(
        (*s.dem).clone(),
        region,
        s.surface,
        s.params.clone(),
        s.scene_options.clone(),
    )
    .expect("state");
    assert_eq!(v.plan.as_ref(), Some(&plan));

    // And the binary's own `plan --area` of the same file: the same lines
    // and waypoints (its JSON also carries the analysis' vias).
    let out = tempfile::tempdir().unwrap();
    let json = out.path().join("plan.json");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_terracover"))
        .args(["plan", "--area"])
        .arg(&file)
        .arg("-o")
        .arg(&json)
        .output()
        .expect("terracover plan");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let cli = Plan::from_json(&std::fs::read_to_string(&json).unwrap(), "plan.json").unwrap();
    assert_eq!(cli.stats.lines, plan.stats.lines);
    assert_eq!(cli.area_holes.len(), 1);
    assert_eq!(cli.waypoints.len(), plan.waypoints.len());
    for (a, b) in cli.waypoints.iter().zip(&plan.waypoints) {
        for k in 0..3 {
            assert!(
                (a.air[k] - b.air[k]).abs() < 1e-6,
                "{:?} {:?}",
                a.air,
                b.air
            );
        }
    }
}

#[test]
fn dragging_a_hole_vertex_replans() {
    let (mut s, _dir, _) = with_hole();
    let before = s.plan.clone().unwrap();
    let v0 = s.region.parts[0].holes[0].pts[0];
    let near = [v0[0] + 2.0, v0[1] - 1.0];
    let v = s
        .nearest_hole_vertex(near, 5.0)
        .expect("the hole's vertex 0");
    assert_eq!(
        v,
        HoleVertex {
            part: 0,
            hole: 0,
            vertex: 0
        }
    );
    assert_eq!(s.nearest_hole_vertex([v0[0] + 30.0, v0[1]], 5.0), None);
    let to = [v0[0] - 12.0, v0[1] - 12.0];
    assert!(s.move_hole_vertex(v, to), "{:?}", s.error);
    assert_eq!(s.region.parts[0].holes[0].pts[0], to);
    let after = s.plan.clone().unwrap();
    assert_ne!(after, before);
    assert!(after.stats.area_m2 < before.stats.area_m2);
    assert_eq!(after, cli_like_plan(&s, s.region.clone()));
    assert!(s.error.is_none());
}

#[test]
fn an_invalid_drag_keeps_the_region_and_the_plan() {
    let (mut s, _dir, _) = with_hole();
    let region = s.region.clone();
    let plan = s.plan.clone();
    let version = s.scene_version;
    let v = HoleVertex {
        part: 0,
        hole: 0,
        vertex: 2,
    };
    // Far out of the area: the hole crosses the outer ring.
    let far = [s.area.bbox()[2] + 500.0, s.area.bbox()[3] + 500.0];
    assert!(!s.move_hole_vertex(v, far));
    let e = s.error.clone().expect("an error");
    assert!(e.contains("hole 0") && e.contains("outer ring"), "{e}");
    assert_eq!(s.region, region);
    assert_eq!(s.plan, plan);
    assert_eq!(s.scene_version, version);
    // A self-crossing hole is refused too, naming the hole.
    // Vertex 3 to the right of the square's right edge: edge 3-0 crosses 1-2.
    let c = s.region.parts[0].holes[0].pts[2];
    let v3 = HoleVertex { vertex: 3, ..v };
    assert!(!s.move_hole_vertex(v3, [c[0] + 10.0, c[1] - 60.0]));
    let v1 = HoleVertex { vertex: 1, ..v };
    assert!(
        s.error.as_deref().unwrap().starts_with("hole 0"),
        "{:?}",
        s.error
    );
    assert_eq!(s.region, region);
    // A triangle is the least: deleting a vertex of a triangle is refused.
    assert!(s.delete_hole_vertex(v), "{:?}", s.error);
    assert_eq!(s.region.parts[0].holes[0].len(), 3);
    let three = s.region.clone();
    assert!(!s.delete_hole_vertex(v1));
    assert_eq!(s.region, three);
}

#[test]
fn drawn_holes_are_checked_and_deleting_gives_the_hole_free_plan() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let free = s.plan.clone().unwrap();
    let c = s.area.centroid();
    s.start_drawing_hole();
    for p in square(c, 30.0) {
        s.add_vertex(p, None);
    }
    assert!(s.close_polygon(), "{:?}", s.error);
    assert!(s.draft.is_none());
    assert_eq!(s.region.parts[0].holes.len(), 1);
    let holed = s.plan.clone().unwrap();
    assert_ne!(holed, free);
    assert_eq!(holed, cli_like_plan(&s, s.region.clone()));

    // A second hole overlapping the first is refused, the draft kept open.
    s.start_drawing_hole();
    for p in square([c[0] + 20.0, c[1]], 30.0) {
        s.add_vertex(p, None);
    }
    assert!(!s.close_polygon());
    let e = s.error.clone().unwrap();
    assert!(e.contains("hole 1 overlaps hole 0"), "{e}");
    assert!(s.draft.is_some());
    assert_eq!(s.plan.as_ref(), Some(&holed));
    s.clear_drawing();

    // A vertex added and deleted again: the same plan.
    let v = HoleVertex {
        part: 0,
        hole: 0,
        vertex: 0,
    };
    assert!(
        s.insert_hole_vertex(v, [c[0], c[1] - 40.0]),
        "{:?}",
        s.error
    );
    assert_eq!(s.region.parts[0].holes[0].len(), 5);
    assert_ne!(s.plan.as_ref(), Some(&holed));
    assert!(s.delete_hole_vertex(HoleVertex { vertex: 1, ..v }));
    assert_eq!(s.plan.as_ref(), Some(&holed));

    assert_eq!(s.hole_at(c), Some((0, 0)));
    assert_eq!(s.hole_at([c[0] + 100.0, c[1]]), None);
    assert!(s.delete_hole(0, 0), "{:?}", s.error);
    assert!(s.region.is_simple());
    assert_eq!(s.plan.as_ref(), Some(&free));
    assert!(!s.delete_hole(0, 0));
    assert!(s.error.is_some());
}

#[test]
fn a_hole_goes_into_the_part_it_is_drawn_in() {
    let mut s = ViewerState::bundled().expect("bundled state");
    let c = s.area.centroid();
    let (a, b) = ([c[0] - 50.0, c[1]], [c[0] + 50.0, c[1]]);
    let region = Region::new(vec![
        geo::Part {
            outer: geo::Polygon::new(square(a, 40.0)).unwrap(),
            holes: Vec::new(),
        },
        geo::Part {
            outer: geo::Polygon::new(square(b, 40.0)).unwrap(),
            holes: Vec::new(),
        },
    ])
    .unwrap();
    assert!(s.set_region(region), "{:?}", s.error);
    assert_eq!(s.plan.as_ref().unwrap().area_parts.len(), 1);
    s.start_drawing_hole();
    for p in square(b, 10.0) {
        s.add_vertex(p, None);
    }
    assert!(s.close_polygon(), "{:?}", s.error);
    assert!(s.region.parts[0].holes.is_empty());
    assert_eq!(s.region.parts[1].holes.len(), 1);
    assert_eq!(s.plan.as_ref().unwrap().area_parts[0].holes.len(), 1);
    assert_eq!(s.plan.as_ref(), Some(&cli_like_plan(&s, s.region.clone())));
    // Dragged out of its part: refused, naming the hole and the part.
    let v = HoleVertex {
        part: 1,
        hole: 0,
        vertex: 1,
    };
    let before = s.plan.clone();
    assert!(!s.move_hole_vertex(v, [b[0] + 60.0, b[1] - 10.0]));
    let e = s.error.clone().unwrap();
    assert!(e.contains("hole 0 of part 1"), "{e}");
    assert_eq!(s.plan, before);
    // Between the parts is not in the area: no hole is made there.
    s.start_drawing_hole();
    for p in square(c, 5.0) {
        s.add_vertex(p, None);
    }
    assert!(!s.close_polygon());
    assert!(s.error.as_deref().unwrap().contains("not inside the area"));
    assert_eq!(s.region.parts[1].holes.len(), 1);
}
