//! The CPU side of the scene, without pixels: counts, bounds, every point of
//! the plan in the draw lists, frustum corners on the terrain.

mod render_common;

use render_common::{flat, hill};
use terracover::scene::{self, LayerId, SceneOptions, Visibility};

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
        assert_eq!(s.points_of(LayerId::Centres).len(), plan.waypoints.len());
        assert_eq!(s.points_of(LayerId::Air).len(), plan.waypoints.len());
        for (w, (c, a)) in plan.waypoints.iter().zip(
            s.points_of(LayerId::Centres)
                .iter()
                .zip(s.points_of(LayerId::Air)),
        ) {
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
        assert_eq!(
            s.segments_of(LayerId::Path).len(),
            plan.waypoints.len() - 1 + 2 * lines
        );
        for (seg, pair) in s
            .segments_of(LayerId::Path)
            .iter()
            .zip(plan.waypoints.windows(2))
        {
            assert!(d3(s.to_world(seg.a), pair[0].air) < 1e-3);
            assert!(d3(s.to_world(seg.b), pair[1].air) < 1e-3);
        }
        // Colour runs along the path: the direction reads from the gradient.
        let first = s.segments_of(LayerId::Path).first().unwrap().colour_a;
        let last = s.segments_of(LayerId::Path)[plan.waypoints.len() - 2].colour_b;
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
    assert_eq!(
        s.segments_of(LayerId::Frustums).len(),
        8 * s.frustum_waypoints.len()
    );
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
        assert!(d3(s.to_world(s.segments_of(LayerId::Frustums)[8 * k].a), w.air) < 1e-3);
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
    assert!(
        !s.segments_of(LayerId::Polygon).is_empty() && !s.segments_of(LayerId::Cells).is_empty()
    );
    for seg in s
        .segments_of(LayerId::Polygon)
        .iter()
        .chain(s.segments_of(LayerId::Cells))
        .chain(s.segments_of(LayerId::Footprints))
    {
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
    let a = s.segments_of(LayerId::Polygon).first().unwrap().a;
    let b = s.segments_of(LayerId::Polygon).last().unwrap().b;
    assert!((a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3);
    // A single-cell area draws no cells.
    let (fp, ft) = flat();
    assert!(scene::build(&fp, &ft, &SceneOptions::default())
        .segments_of(LayerId::Cells)
        .is_empty());
}

#[test]
fn toggles_and_frustum_stride() {
    let (plan, terrain) = flat();
    let off = SceneOptions {
        visible: Visibility::default().without(&[
            LayerId::Frustums,
            LayerId::Footprints,
            LayerId::Path,
        ]),
        ..SceneOptions::default()
    };
    let s = scene::build(&plan, &terrain, &off);
    assert!(
        s.segments_of(LayerId::Frustums).is_empty()
            && s.segments_of(LayerId::Footprints).is_empty()
            && s.segments_of(LayerId::Path).is_empty()
    );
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
fn overlay_map_drapes_the_cells_as_a_texture() {
    use terracover::analysis::raster::{colour_for, overlay_values, value_range, OverlayKind};
    let (mut plan, terrain) = hill();
    let opts = SceneOptions {
        mesh_resolution: 64,
        ..SceneOptions::default()
    };
    let mut s = scene::build(&plan, &terrain, &opts);
    let before: Vec<[f32; 4]> = s.terrain.vertices.iter().map(|v| v.colour).collect();
    let plain = s.terrain.clone();
    let a = terracover::analysis::analyze(&terrain, &mut plan, &Default::default()).unwrap();
    let kind = OverlayKind::Overlap;
    let (n, _) = scene::drape_coverage(&mut s, &a.grid, kind);
    let (geom, vals) = overlay_values(&a.grid, kind);
    let range = value_range(kind, &vals);
    assert_eq!(n, a.grid.inside.iter().filter(|&&i| i).count());
    // The vertices keep their height colours (the map is a texture now, so
    // it cannot blur across a mesh cell), and the shared mesh stays plain.
    let after: Vec<[f32; 4]> = s.terrain.vertices.iter().map(|v| v.colour).collect();
    assert_eq!(after, before);
    assert!(plain.drape.is_none());
    let d = s.terrain.drape.as_ref().expect("a draped map");
    assert_eq!((d.cols, d.rows), (geom.cols, geom.rows));
    assert!((d.x0 as f64 - (geom.x_min - s.origin[0])).abs() < 1e-3);
    assert!((d.y1 as f64 - (geom.y_max - s.origin[1])).abs() < 1e-3);
    let (mut edge, mut far) = (0, 0);
    for r in 0..geom.rows {
        for c in 0..geom.cols {
            let k = r * geom.cols + c;
            let px = &d.rgba[4 * k..4 * k + 4];
            if a.grid.inside[k] {
                // Each inside cell is its own colour.
                assert_eq!(px, colour_for(kind, vals[k], range));
                continue;
            }
            let p = geom.centre(c, r);
            let dist = terrain.area.distance_to_boundary(p);
            if dist <= 0.501 * geom.cell_m {
                // Cells the edge crosses paint the polygon's part of them.
                assert_eq!(px[3], 255, "edge cell {c},{r} transparent");
                edge += 1;
            } else if dist > 1.5 * geom.cell_m * std::f64::consts::SQRT_2 {
                assert_eq!(px[3], 0, "far cell {c},{r} coloured");
                far += 1;
            }
        }
    }
    assert!(edge > 0 && far > 0, "edge {edge}, far {far}");
}

#[test]
fn terrain_occlusion_darkens_the_valley_not_the_top() {
    // A valley between two ridges: its floor sees less sky than the ridge tops.
    let (nx, ny) = (61, 20);
    let z: Vec<f32> = (0..nx * ny)
        .map(|k| {
            let x = (k % nx) as f32 - 30.0;
            20.0 * (1.0 - (std::f32::consts::PI * x / 30.0).cos())
        })
        .collect();
    let sky = scene::sky_visibility(&z, nx, ny, 2.0, 2.0);
    let at = |i: usize| sky[10 * nx + i];
    assert!(at(30) < 0.95, "valley floor {}", at(30));
    assert!(at(0) > 0.99 && at(60) > 0.99, "ridges {} {}", at(0), at(60));
    assert!(sky.iter().all(|&v| (0.0..=1.0).contains(&v)));
    let flat = scene::sky_visibility(&[5.0; 100], 10, 10, 1.0, 1.0);
    assert!(flat.iter().all(|&v| v == 1.0));
}

#[test]
fn frustums_thin_to_what_the_screen_shows() {
    let (plan, terrain) = hill();
    let s = scene::build(&plan, &terrain, &SceneOptions::default());
    let n = s.frustum_groups.len();
    assert_eq!(n, plan.waypoints.len(), "every photo is a candidate");
    // Ranges tile the segment lists: 8 frustum edges each, footprints in order.
    for (k, g) in s.frustum_groups.iter().enumerate() {
        assert_eq!(g.frustum, 8 * k..8 * k + 8);
        assert!(!g.footprint.is_empty());
    }
    // A top-down orthographic "screen" at `px_per_m` pixels per metre.
    let ortho = |px_per_m: f32| move |p: [f32; 3]| Some([p[0] * px_per_m, -p[1] * px_per_m]);
    let far = scene::thin_frustums(&s.frustum_groups, ortho(0.5), 28.0, &[]);
    assert!(
        !far.is_empty() && far.len() < n / 4,
        "far: {} of {n}",
        far.len()
    );
    let near = scene::thin_frustums(&s.frustum_groups, ortho(200.0), 28.0, &[]);
    assert_eq!(near.len(), n, "close up every frustum is drawn");
    // The photo looked through and its neighbours stay, even from afar.
    let sel = plan.waypoints.len() / 2 + 1;
    let kept = scene::thin_frustums(&s.frustum_groups, ortho(0.5), 28.0, &[sel]);
    let ways: Vec<usize> = kept.iter().map(|&i| s.frustum_groups[i].waypoint).collect();
    for w in [sel - 1, sel, sel + 1] {
        assert!(ways.contains(&w), "photo {w} dropped");
    }
    // A regular subset: the same strides on every line, so kept photos of
    // one line are evenly spaced; and the same view gives the same subset.
    let strides: std::collections::BTreeSet<usize> = far
        .windows(2)
        .filter(|w| s.frustum_groups[w[0]].line == s.frustum_groups[w[1]].line)
        .map(|w| {
            s.frustum_groups[w[1]]
                .along
                .abs_diff(s.frustum_groups[w[0]].along)
        })
        .collect();
    assert!(strides.len() <= 1, "uneven strides {strides:?}");
    assert_eq!(
        far,
        scene::thin_frustums(&s.frustum_groups, ortho(0.5), 28.0, &[])
    );

    // More photos than max_frustums: every 2nd photo of every 2nd line, in grid units.
    let few = SceneOptions {
        max_frustums: n / 4,
        ..SceneOptions::default()
    };
    let s2 = scene::build(&plan, &terrain, &few);
    let m = s2.frustum_groups.len();
    assert!(
        m >= n / 8 && m <= n / 3,
        "{m} of {n} built with max {}",
        n / 4
    );
    for w in s2.frustum_groups.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            b.line == a.line || b.line == a.line + 1,
            "lines {} → {}",
            a.line,
            b.line
        );
        if a.line == b.line {
            assert_eq!(a.along.abs_diff(b.along), 1, "a gap along line {}", a.line);
        }
    }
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
    assert!(scene::build(&plan, &terrain, &opts)
        .segments_of(LayerId::Obstacles)
        .is_empty());
    let s = scene::build(&plan, &with, &opts);
    assert!(
        s.segments_of(LayerId::Obstacles).len() > 100,
        "{} columns",
        s.segments_of(LayerId::Obstacles).len()
    );
    for seg in s.segments_of(LayerId::Obstacles) {
        let (a, b) = (s.to_world(seg.a), s.to_world(seg.b));
        // Within a post (the highest-of-four read) of the block, 20 m tall.
        assert!(
            (198.0..=242.0).contains(&a[0]) && (198.0..=242.0).contains(&a[1]),
            "a column off the block at {a:?}"
        );
        assert!((b[2] - a[2] - 20.0).abs() < 1.0, "{a:?} → {b:?}");
    }
    let hidden = SceneOptions {
        visible: Visibility::default().without(&[LayerId::Obstacles]),
        ..opts
    };
    assert!(scene::build(&plan, &with, &hidden)
        .segments_of(LayerId::Obstacles)
        .is_empty());
}
