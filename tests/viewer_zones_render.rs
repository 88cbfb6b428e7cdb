//! The no-fly zones' volumes in the scene (issue 17 item 5): a zone closed
//! at all altitudes is a wall from the ground to above the flight, a banded
//! zone a prism between its floor and ceiling; and, rendered headless, the
//! zone tints the picture red where it stands.

#[cfg(feature = "gpu")]
mod render_common;

use std::path::Path;

use terracover::geo::zone::{AltitudeBand, NoFlyZone};
use terracover::geo::zone_file::read_zones;
use terracover::geo::zone_geom;
use terracover::plan::{self, no_fly, Plan, PlanParams, Terrain};
use terracover::scene::{self, LayerId, Scene, SceneOptions, Visibility};
use terracover::surface::SurfaceOptions;

/// The bundled plan around the road zone (all altitudes) and a "mast" zone
/// banded at 1070–1120 m AMSL, across the flown altitudes (≈1050–1100 m).
fn planned() -> (Plan, Terrain, Vec<NoFlyZone>) {
    let dem = terracover::assets::dem().unwrap();
    let area = terracover::assets::area(&dem.crs).unwrap();
    let t = Terrain::build(&dem, area, SurfaceOptions::default()).unwrap();
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/geo/nofly_road.geojson");
    let mut zones = read_zones(&f, t.crs()).unwrap();
    zones[1].name = "mast".into();
    zones[1].band = Some(AltitudeBand {
        floor_amsl_m: 1070.0,
        ceiling_amsl_m: 1120.0,
    });
    let mut p = plan::run(&t, &PlanParams::default()).unwrap();
    no_fly::apply(&t, &mut p, zones.clone(), no_fly::DEFAULT_MARGIN_M, None).unwrap();
    (p, t, zones)
}

fn world_points(s: &Scene) -> Vec<[f64; 3]> {
    s.segments_of(LayerId::Zones)
        .iter()
        .flat_map(|g| [s.to_world(g.a), s.to_world(g.b)])
        .collect()
}

#[test]
fn zones_stand_as_walls_and_banded_prisms() {
    let (plan, t, zones) = planned();
    let s = scene::build(&plan, &t, &SceneOptions::default());
    assert!(!s.segments_of(LayerId::Zones).is_empty());
    let top = scene::wall_top(&plan, 0.0);
    let air = plan
        .waypoints
        .iter()
        .map(|w| w.air[2])
        .fold(f64::MIN, f64::max);
    assert!(top > air + 30.0, "the wall stands well above the flight");
    let near = |z: &NoFlyZone, p: [f64; 3]| {
        zone_geom::contains(&z.ring, [p[0], p[1]])
            || zone_geom::seg_ring_dist(&z.ring, [p[0], p[1]], [p[0], p[1]]) < 0.5
    };
    let pts = world_points(&s);
    let (mut at_top, mut at_floor, mut at_ceiling) = (0, 0, 0);
    for p in &pts {
        let (road, mast) = (near(&zones[0], *p), near(&zones[1], *p));
        assert!(road || mast, "a zone segment off every zone at {p:?}");
        if mast && !road {
            assert!(
                (1069.9..=1120.1).contains(&p[2]),
                "mast out of its band: {p:?}"
            );
            at_floor += usize::from((p[2] - 1070.0).abs() < 0.05);
            at_ceiling += usize::from((p[2] - 1120.0).abs() < 0.05);
        }
        if road && !mast {
            let g = t.surface.height_at(p[0], p[1]).unwrap();
            assert!(
                p[2] >= g - 0.5 && p[2] <= top + 0.05,
                "road wall: {p:?}, ground {g}"
            );
            at_top += usize::from((p[2] - top).abs() < 0.05);
        }
    }
    assert!(
        at_top > 50 && at_floor > 20 && at_ceiling > 20,
        "{at_top} {at_floor} {at_ceiling}"
    );
    // The "polygon" toggle hides the volumes with the outlines.
    let off = SceneOptions {
        visible: Visibility::default().without(&[LayerId::Polygon]),
        ..SceneOptions::default()
    };
    let hidden = scene::build(&plan, &t, &off);
    assert!(!hidden.shows(LayerId::Zones));
    assert!(hidden.segments_of(LayerId::Zones).is_empty());
}

#[cfg(feature = "gpu")]
#[test]
fn a_rendered_zone_tints_the_view_red() {
    use terracover::headless::{CameraSpec, HeadlessOptions};
    use terracover::render::{FrameOptions, ViewPreset};
    let Some(mut hl) = render_common::snapshot::headless() else {
        return;
    };
    let (plan, t, zones) = planned();
    let opts = HeadlessOptions {
        width: 480,
        height: 320,
        camera: CameraSpec::Preset(ViewPreset::Top),
        ui: false,
        overlay: false,
        frame: FrameOptions {
            deterministic: true,
            ..Default::default()
        },
        scene: SceneOptions {
            mesh_resolution: 96,
            ..SceneOptions::default()
        },
    };
    let with = scene::build(&plan, &t, &opts.scene);
    let mut without = with.clone();
    without.layer_mut(LayerId::Zones).visible = false;
    let a = hl.render(&plan, &with, &opts).unwrap();
    let b = hl.render(&plan, &without, &opts).unwrap();
    let red = |p: [u8; 4]| i32::from(p[0]) - i32::from(p[1]).max(i32::from(p[2]));
    // The mast's top, seen from above: redder than the same pixel without it.
    let c = zones[1]
        .ring
        .iter()
        .fold([0.0, 0.0], |m, q| [m[0] + q[0], m[1] + q[1]]);
    let n = zones[1].ring.len() as f64;
    let centre = with.to_local([c[0] / n, c[1] / n, 1120.0]);
    let q = a
        .matrices
        .project(centre, 480, 320)
        .expect("the mast in view");
    let (x, y) = (q[0].round() as u32, q[1].round() as u32);
    let (pa, pb) = (a.image.pixel(x, y), b.image.pixel(x, y));
    assert!(red(pa) > red(pb) + 20, "at ({x}, {y}): {pa:?} vs {pb:?}");
    // And over the whole picture.
    let count = |img: &terracover::headless::Image| {
        (0..img.height)
            .flat_map(|y| (0..img.width).map(move |x| (x, y)))
            .filter(|&(x, y)| red(img.pixel(x, y)) > 40)
            .count()
    };
    let (ca, cb) = (count(&a.image), count(&b.image));
    assert!(ca > cb + 2000, "red pixels {ca} with zones, {cb} without");
}

#[test]
fn the_pointer_picks_the_ground_from_a_camera_outside_the_terrain() {
    let (_, t, zones) = planned();
    let s = &t.surface;
    let c = zones[0].ring[0];
    let g = [c[0], c[1], s.height_at(c[0], c[1]).unwrap()];
    let dom = s.domain_xy();
    // An eye far south-west of and above the domain, as the iso camera is.
    let eye = [dom[0] - 800.0, dom[1] - 900.0, g[2] + 700.0];
    let d = [g[0] - eye[0], g[1] - eye[1], g[2] - eye[2]];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let heights = scene::height_bounds(s);
    let hit = scene::pick_ground(s, heights, eye, d.map(|v| v / n)).expect("a hit");
    let err = ((hit[0] - g[0]).powi(2) + (hit[1] - g[1]).powi(2) + (hit[2] - g[2]).powi(2)).sqrt();
    assert!(err < 0.5, "hit {hit:?}, ground {g:?}");
    // A ray into the sky meets nothing.
    assert_eq!(scene::pick_ground(s, heights, eye, [0.0, 0.0, 1.0]), None);
}
