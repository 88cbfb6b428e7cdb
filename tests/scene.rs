//! The CPU side of the scene, without pixels: counts, bounds, every point of
//! the plan in the draw lists, frustum corners on the terrain.

mod render_common;

use render_common::{flat, hill};
use terracover::scene::{self, SceneOptions};

#[test]
fn mesh_counts_and_bounds() {
    let (plan, terrain) = hill();
    let opts = SceneOptions {
        mesh_resolution: 64,
        ..SceneOptions::default()
    };
    let s = scene::build(&plan, &terrain, &opts);
    let [nx, ny] = s.terrain.size;
    assert_eq!(nx.max(ny), 64);
    assert_eq!(s.terrain.vertices.len(), nx * ny);
    assert_eq!(s.terrain.indices.len(), (nx - 1) * (ny - 1) * 6);
    assert!(s
        .terrain
        .indices
        .iter()
        .all(|&i| (i as usize) < s.terrain.vertices.len()));
    // GL guarantees indices only below 2^24.
    assert!(s.terrain.vertices.len() < 1 << 24);
    // Every vertex lies on the B-spline surface, normals are unit and upward.
    for v in s.terrain.vertices.iter().step_by(97) {
        let w = s.to_world(v.pos);
        let h = terrain.surface.height_at(w[0], w[1]).unwrap();
        assert!(
            (h - w[2]).abs() < 1e-2,
            "vertex off the surface by {}",
            h - w[2]
        );
        let n = v.normal;
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-4 && n[2] > 0.0);
    }
    // The mesh spans the surface's domain.
    let dom = terrain.surface.domain_xy();
    let lo = s.to_world(s.bounds.min);
    let hi = s.to_world(s.bounds.max);
    assert!((lo[0] - dom[0]).abs() < 1e-2 && (hi[0] - dom[2]).abs() < 1e-2);
    assert!((lo[1] - dom[1]).abs() < 1e-2 && (hi[1] - dom[3]).abs() < 1e-2);
    assert!(
        s.bounds.min[2] >= -1e-3,
        "origin is at the lowest control height"
    );
}

#[test]
fn every_centre_and_air_point_is_drawn() {
    for (plan, terrain) in [flat(), hill()] {
        let s = scene::build(&plan, &terrain, &SceneOptions::default());
        assert_eq!(s.centres.len(), plan.waypoints.len());
        assert_eq!(s.air.len(), plan.waypoints.len());
        for (w, (c, a)) in plan.waypoints.iter().zip(s.centres.iter().zip(&s.air)) {
            let cw = s.to_world(c.pos);
            let aw = s.to_world(a.pos);
            let d = |p: [f64; 3], q: [f64; 3]| {
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            };
            // Centres float by the drape offset only; air points are exact.
            assert!(d(cw, w.footprint) <= s.drape_offset_m as f64 + 1e-3);
            assert!(d(aw, w.air) < 1e-3);
            assert!(s.bounds.contains(a.pos, 1e-3));
            assert!(s.area_bounds.contains(a.pos, 1e-3) && s.area_bounds.contains(c.pos, 1e-3));
        }
        // The path joins consecutive air points, plus two chevron arms per line.
        let lines = plan.stats.lines;
        assert_eq!(s.path.len(), plan.waypoints.len() - 1 + 2 * lines);
        for (seg, pair) in s.path.iter().zip(plan.waypoints.windows(2)) {
            assert!(d3(s.to_world(seg.a), pair[0].air) < 1e-3);
            assert!(d3(s.to_world(seg.b), pair[1].air) < 1e-3);
        }
        // Colour runs along the path: the direction reads from the gradient.
        let first = s.path.first().unwrap().colour_a;
        let last = s.path[plan.waypoints.len() - 2].colour_b;
        assert_ne!(first, last);
    }
}

fn d3(p: [f64; 3], q: [f64; 3]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

#[test]
fn frustum_corners_lie_on_the_terrain() {
    let (plan, terrain) = hill();
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    assert!(!s.frustum_waypoints.is_empty());
    assert!(s.frustum_waypoints.len() <= SceneOptions::default().max_frustums);
    // Four side edges and four base edges per frustum.
    assert_eq!(s.frustums.len(), 8 * s.frustum_waypoints.len());
    for (k, corners) in s.frustum_corners.iter().enumerate() {
        let w = &plan.waypoints[s.frustum_waypoints[k]];
        for c in corners {
            let p = s.to_world(*c);
            let h = terrain.surface.height_at(p[0], p[1]).unwrap();
            assert!(
                (p[2] - h).abs() < 0.05,
                "corner {:.3} m off the terrain",
                p[2] - h
            );
        }
        // The frustum's apex is the air point.
        assert!(d3(s.to_world(s.frustums[8 * k].a), w.air) < 1e-3);
        // The corners surround the centre: the image's diagonals cross near it.
        let mid = [0, 1].map(|i| corners.iter().map(|c| c[i]).sum::<f32>() / 4.0);
        let cw = s.to_local(w.footprint);
        let dist = ((mid[0] - cw[0]).powi(2) + (mid[1] - cw[1]).powi(2)).sqrt();
        assert!(
            dist < 0.25 * plan.params.footprint_width_m as f32,
            "corners off-centre by {dist} m"
        );
    }
}

#[test]
fn polygon_and_cells_are_draped_above_the_terrain() {
    let (plan, terrain) = hill();
    assert!(plan.cells.len() > 1, "the L-shape decomposes");
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    assert!(!s.polygon.is_empty() && !s.cells.is_empty());
    for seg in s.polygon.iter().chain(&s.cells).chain(&s.footprints) {
        let p = s.to_world(seg.a);
        let h = terrain.surface.height_at(p[0], p[1]).unwrap();
        let above = p[2] - h;
        // Offset along the normal: vertically that is about drape / cos(slope),
        // under three times the offset on these slopes.
        let drape = s.drape_offset_m as f64;
        assert!(
            above > 0.2 * drape && above <= 3.0 * drape,
            "{above} m above, drape {drape} m"
        );
    }
    // The polygon's ring is closed.
    let a = s.polygon.first().unwrap().a;
    let b = s.polygon.last().unwrap().b;
    assert!((a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3);
    // A single-cell area draws no cells.
    let (fp, ft) = flat();
    assert!(scene::build(&fp, &ft, &SceneOptions::default())
        .cells
        .is_empty());
}

#[test]
fn toggles_and_frustum_stride() {
    let (plan, terrain) = flat();
    let off = SceneOptions {
        frustums: false,
        footprints: false,
        path: false,
        ..SceneOptions::default()
    };
    let s = scene::build(&plan, &terrain, &off);
    assert!(s.frustums.is_empty() && s.footprints.is_empty() && s.path.is_empty());
    let every = SceneOptions {
        frustum_every: 1,
        ..SceneOptions::default()
    };
    let s = scene::build(&plan, &terrain, &every);
    assert_eq!(s.frustum_waypoints.len(), plan.waypoints.len());
}

#[test]
fn height_ramp_is_ordered_in_lightness() {
    let lum = |c: [f32; 4]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let l: Vec<f32> = (0..=10)
        .map(|i| lum(scene::height_colour(i as f64 / 10.0)))
        .collect();
    assert!(l[10] > l[0] + 0.4, "top lighter than bottom: {l:?}");
    assert_eq!(scene::height_colour(f64::NAN), scene::height_colour(0.0));
}

#[test]
fn overlay_map_recolours_the_terrain_inside_the_area() {
    use terracover::analysis::raster::{colour_for, overlay_values, value_range, OverlayKind};
    let (mut plan, terrain) = hill();
    let opts = SceneOptions {
        mesh_resolution: 64,
        ..SceneOptions::default()
    };
    let mut s = scene::build(&plan, &terrain, &opts);
    let before: Vec<[f32; 4]> = s.terrain.vertices.iter().map(|v| v.colour).collect();
    let a = terracover::analysis::analyze(&terrain, &mut plan, &Default::default()).unwrap();
    let kind = OverlayKind::Overlap;
    let (geom, vals) = overlay_values(&a.grid, kind);
    let range = value_range(kind, &vals);
    let n = scene::drape_overlay(&mut s, |x, y| {
        geom.cell_at(x, y)
            .map(|(c, r)| colour_for(kind, vals[r * geom.cols + c], range))
    });
    assert!(n > 0, "no vertex took the map");
    for (v, old) in s.terrain.vertices.iter().zip(&before) {
        let w = s.to_world(v.pos);
        let inside = terrain.area.contains([w[0], w[1]]);
        // Far from the area the height colours are untouched.
        let far = !inside && terrain.area.distance_to_boundary([w[0], w[1]]) > 2.0 * geom.cell_m;
        if far {
            assert_eq!(&v.colour, old);
        }
    }
    let changed = s
        .terrain
        .vertices
        .iter()
        .zip(&before)
        .filter(|(v, o)| v.colour != **o)
        .count();
    assert_eq!(changed.min(n), changed, "only draped vertices change");
}

/// The view through a photo is the plan's pinhole: its footprint centre projects to the
/// image centre, and a ground point off the axis lands where the pinhole model puts it.
#[cfg(feature = "gpu")]
#[test]
fn view_through_a_photo_is_the_plans_pinhole() {
    use terracover::plan::gimbal::camera_frame;
    use terracover::render::camera::{photo_aspect, ViewCamera};
    let (plan, terrain) = hill();
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    let (w, h) = (600u32, 400u32);
    let aspect = photo_aspect(&plan.params.camera);
    assert!((aspect - 1.5).abs() < 1e-3, "Phantom 4 Pro images are 3:2");
    let [tx, ty] = plan.params.camera.half_fov_tan();
    let mut tilted = 0;
    for wp in plan.waypoints.iter().step_by(7) {
        let cam = ViewCamera::through_photo(&s, wp, &plan.params.camera);
        let m = cam.matrices(aspect, &s.bounds);
        let c = m.project(s.to_local(wp.footprint), w, h).unwrap();
        assert!(
            (c[0] - 300.0).abs() < 0.5 && (c[1] - 200.0).abs() < 0.5,
            "photo {}: centre at {c:?}",
            wp.index
        );
        // A point at image coordinates (0.6, 0.3) of the half-size, in front of the camera.
        let f = camera_frame(wp.heading_deg, wp.gimbal_pitch_deg, wp.gimbal_roll_deg);
        let p: [f64; 3] = [0, 1, 2]
            .map(|k| wp.air[k] + 10.0 * (f.axis[k] + 0.6 * tx * f.right[k] + 0.3 * ty * f.up[k]));
        let q = m.project(s.to_local(p), w, h).unwrap();
        let want = [300.0 * (1.0 + 0.6), 200.0 * (1.0 - 0.3)];
        assert!(
            (q[0] - want[0]).abs() < 0.5 && (q[1] - want[1]).abs() < 0.5,
            "photo {}: {q:?} against {want:?}",
            wp.index
        );
        if wp.gimbal_roll_deg.abs() > 1.0 {
            tilted += 1;
        }
    }
    assert!(tilted > 0, "the hill's plan has rolled photos to check");
}

/// The obstacles layer: columns from the ground to the DSM's top where it
/// stands above the terrain, only with a DSM and only when shown.
#[test]
fn obstacle_columns_stand_on_the_ground_up_to_the_dsm() {
    let (plan, terrain) = hill();
    // A 2 m DSM: the terrain's own ground, and a 20 m block at x, y in [200, 240].
    let (x0, y0, cell, n) = (0.0, 600.0, 2.0, 301);
    let block = |x: f64, y: f64| (200.0..=240.0).contains(&x) && (200.0..=240.0).contains(&y);
    let mut z = Vec::new();
    for r in 0..n {
        for c in 0..n {
            let (x, y) = (x0 + c as f64 * cell, y0 - r as f64 * cell);
            let g = terrain.ground_at(x, y).unwrap_or(0.0);
            z.push(g + if block(x, y) { 20.0 } else { 0.0 });
        }
    }
    let dsm = terracover::dem::Dem::new(
        "dsm",
        terracover::geo::Crs::Local,
        n,
        n,
        x0,
        y0,
        cell,
        cell,
        z,
    )
    .unwrap();
    let with = terrain.clone().with_obstacles(&dsm).unwrap();
    let opts = SceneOptions {
        mesh_resolution: 32,
        ..SceneOptions::default()
    };
    assert!(scene::build(&plan, &terrain, &opts).obstacles.is_empty());
    let s = scene::build(&plan, &with, &opts);
    assert!(s.obstacles.len() > 100, "{} columns", s.obstacles.len());
    for seg in &s.obstacles {
        let (a, b) = (s.to_world(seg.a), s.to_world(seg.b));
        // Within a post (the highest-of-four read) of the block, 20 m tall.
        assert!(
            (198.0..=242.0).contains(&a[0]) && (198.0..=242.0).contains(&a[1]),
            "a column off the block at {a:?}"
        );
        assert!((b[2] - a[2] - 20.0).abs() < 1.0, "{a:?} → {b:?}");
    }
    let hidden = SceneOptions {
        obstacles: false,
        ..opts
    };
    assert!(scene::build(&plan, &with, &hidden).obstacles.is_empty());
}
