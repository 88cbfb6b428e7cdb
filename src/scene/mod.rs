//! Plan → CPU draw lists: the terrain mesh tessellated from the B-spline
//! surface, point batches for footprint centres and air points, and line
//! segments for the path, frustums, footprints, polygon and cells.
//!
//! Pure CPU and free of GPU types, so every count and bound is testable
//! without pixels. Coordinates are relative to [`Scene::origin`] (the area's
//! centre at the terrain's lowest height) in f32: UTM coordinates (~4e6 m)
//! would lose centimetres in f32.

mod zones;
pub use zones::{pick_ground, wall_top};

use std::sync::Arc;

use crate::plan::gimbal::camera_frame;
use crate::plan::{Plan, Terrain, Waypoint};
use crate::surface::{normalize, Surface};

/// Colour of footprint centres (red) and air points (blue), sRGB, 0–1.
pub const CENTRE_COLOUR: [f32; 4] = [0.90, 0.10, 0.10, 1.0];
pub const AIR_COLOUR: [f32; 4] = [0.10, 0.35, 0.95, 1.0];
const POLYGON_COLOUR: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
const NO_FLY_COLOUR: [f32; 4] = [0.95, 0.1, 0.08, 0.8];
const CELL_COLOUR: [f32; 4] = [0.0, 0.85, 0.85, 1.0];
const FRUSTUM_COLOUR: [f32; 4] = [0.85, 0.87, 0.92, 1.0];
const FOOTPRINT_COLOUR: [f32; 4] = [1.0, 0.93, 0.55, 1.0];
/// The path runs from yellow (first waypoint) to purple (last): the direction
/// reads from the colour, and chevrons mark each line's direction too.
/// The obstacles layer: columns where the DSM stands this much above the
/// terrain, over the area and this margin around it.
const OBSTACLE_COLOUR: [f32; 4] = [0.1, 0.5, 0.15, 1.0];
const OBSTACLE_MIN_M: f64 = 2.0;
const OBSTACLE_MARGIN_M: f64 = 60.0;
const PATH_START: [f32; 4] = [1.0, 0.85, 0.15, 1.0];
const PATH_END: [f32; 4] = [0.55, 0.15, 0.75, 1.0];

/// What to build and how finely.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneOptions {
    /// Vertices along the longer side of the terrain mesh (≥ 2).
    pub mesh_resolution: usize,
    /// Build a frustum for every k-th air point; 0 builds one for every
    /// photo (beyond [`SceneOptions::max_frustums`], every k-th photo of
    /// every k-th line)
    /// and lets the renderer thin them to what the screen can show
    /// ([`thin_frustums`]). A fixed k > 0 is drawn as built, unthinned.
    pub frustum_every: usize,
    /// About the most frustums built: each costs some 12 µs (its four
    /// corner rays and its footprint on the mesh), and the viewer rebuilds
    /// them on every re-plan (1 km² at d = 15 m is some 12 000 photos).
    pub max_frustums: usize,
    pub frustums: bool,
    /// Footprint outlines on the ground, for the waypoints that get a frustum.
    pub footprints: bool,
    pub path: bool,
    pub cells: bool,
    pub wireframe: bool,
    /// The terrain mesh is drawn (it is built either way: bounds and picking use it).
    pub terrain: bool,
    /// The survey polygon draped on the terrain.
    pub polygon: bool,
    /// The obstacle surface (`--obstacles`) as green columns where it stands
    /// above the terrain.
    pub obstacles: bool,
    /// Footprint centres (red) and air points (blue).
    pub centres: bool,
    pub air: bool,
    /// Disc diameters in pixels.
    pub centre_px: f32,
    pub air_px: f32,
    /// Line widths in pixels.
    pub path_px: f32,
    pub frustum_px: f32,
    pub polygon_px: f32,
}

impl Default for SceneOptions {
    fn default() -> Self {
        SceneOptions {
            mesh_resolution: 256,
            frustum_every: 0,
            max_frustums: 500,
            frustums: true,
            footprints: true,
            path: true,
            cells: true,
            wireframe: false,
            terrain: true,
            polygon: true,
            obstacles: true,
            centres: true,
            air: true,
            centre_px: 6.0,
            air_px: 7.0,
            path_px: 2.5,
            frustum_px: 1.25,
            polygon_px: 3.0,
        }
    }
}

/// One terrain vertex, local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainVertex {
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    /// sRGB colour, and in alpha the sky visibility (ambient occlusion:
    /// 1 open sky, less in valleys; see [`sky_visibility`]).
    pub colour: [f32; 4],
    /// Mesh grid coordinates (column, row), for the wireframe.
    pub grid: [f32; 2],
}

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub vertices: Vec<TerrainVertex>,
    pub indices: Vec<u32>,
    /// Vertices per row and per column.
    pub size: [usize; 2],
    /// A map draped on the terrain as a texture of cells (see [`drape_grid`]);
    /// it travels with the mesh, so a viewer that keeps the draped mesh keeps
    /// its map.
    pub drape: Option<Arc<DrapeMap>>,
}

/// A screen-space disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub pos: [f32; 3],
    pub diameter_px: f32,
    pub colour: [f32; 4],
}

/// A segment drawn as a quad `width_px` wide, coloured from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub colour_a: [f32; 4],
    pub colour_b: [f32; 4],
    pub width_px: f32,
}

/// Everything the renderer draws for one plan.
#[derive(Debug, Clone)]
pub struct Scene {
    /// World (planning CRS) coordinates of the local origin.
    pub origin: [f64; 3],
    /// Shared between the scenes of one terrain (see [`MeshCache`]), so a
    /// re-plan neither re-tessellates nor re-uploads it.
    pub terrain: Arc<Mesh>,
    /// Whether the renderer draws the terrain.
    pub show_terrain: bool,
    /// What the terrain's colours mean (heights, or a draped map).
    pub legend: Legend,
    pub centres: Vec<Point>,
    pub air: Vec<Point>,
    pub path: Vec<Segment>,
    pub frustums: Vec<Segment>,
    pub footprints: Vec<Segment>,
    /// Obstacle columns, ground to top (empty without `--obstacles`).
    pub obstacles: Vec<Segment>,
    pub polygon: Vec<Segment>,
    /// The no-fly zones' translucent volumes (drawn last: see [`zones`]).
    pub zones: Vec<Segment>,
    pub cells: Vec<Segment>,
    /// Waypoint indices that got a frustum.
    pub frustum_waypoints: Vec<usize>,
    /// Per built frustum (as `frustum_waypoints`), where it sits in the
    /// plan and which of `frustums` and `footprints` are its own: what the
    /// renderer thins by. Empty when the frustums were replaced (the photo
    /// view's neighbours) or built at a fixed stride: then all are drawn.
    pub frustum_groups: Vec<FrustumGroup>,
    /// The survey polygon's ring (local x, y), whatever is shown.
    pub area: Vec<[f32; 2]>,
    /// Every ring of the area (the outer rings of all parts and their
    /// holes, local x, y): a draped map is clipped to them, even-odd.
    pub area_rings: Vec<Vec<[f32; 2]>>,
    /// The four ground corners of each drawn frustum, local metres.
    pub frustum_corners: Vec<[[f32; 3]; 4]>,
    /// Local bounds of everything drawn.
    pub bounds: Bounds,
    /// Local bounds of the survey area (its polygon on the terrain, and its air points).
    pub area_bounds: Bounds,
    /// Terrain height range (world metres) that the colour ramp spans.
    pub height_range: [f64; 2],
    /// Distance the draped lines float above the terrain along its normal.
    pub drape_offset_m: f32,
    /// The closest spacing of the plan's photos (along or across the lines),
    /// metres: the renderer keeps discs narrower than it on screen.
    pub point_spacing_m: f32,
    pub wireframe: bool,
}

/// One built frustum: its photo, its place on the lines (for a regular
/// subset) and its segments.
#[derive(Debug, Clone, PartialEq)]
pub struct FrustumGroup {
    pub waypoint: usize,
    /// Rank of the photo's line among the plan's lines (0, 1, ...).
    pub line: usize,
    /// Position along its line, counted from the line's west (or south) end
    /// so neighbouring lines, flown in opposite directions, keep the same
    /// columns.
    pub along: usize,
    /// Ranges in [`Scene::frustums`] and [`Scene::footprints`].
    pub frustum: std::ops::Range<usize>,
    pub footprint: std::ops::Range<usize>,
    /// Footprint centre and air point (local): where it shows on screen.
    pub ground: [f32; 3],
    pub apex: [f32; 3],
}

/// A per-cell map draped on the terrain: RGBA cells, rows from the north,
/// over the local rectangle with west edge `x0` and north edge `y1`.
/// Transparent cells show the terrain's own colour.
#[derive(Debug, Clone, PartialEq)]
pub struct DrapeMap {
    pub x0: f32,
    pub y1: f32,
    pub cell_m: f32,
    pub cols: usize,
    pub rows: usize,
    pub rgba: Vec<u8>,
}

/// The terrain colour key the overlay paints.
#[derive(Debug, Clone, PartialEq)]
pub enum Legend {
    /// The height ramp ([`height_colour`]) over [`Scene::height_range`].
    Height,
    /// A draped map: its title, the values at the ends of the ramp, and the
    /// ramp sampled bottom to top; `below` is the colour of values under
    /// the range (e.g. unseen cells), with its label.
    Map {
        title: String,
        range: [f32; 2],
        ramp: Vec<[u8; 4]>,
        below: Option<([u8; 4], String)>,
    },
}

/// The terrain mesh of the last terrain asked for: every plan on one terrain
/// (a slider drag) shares it.
#[derive(Default)]
pub struct MeshCache {
    key: Option<(Arc<Terrain>, usize)>,
    mesh: Option<Arc<Mesh>>,
}

impl MeshCache {
    /// The mesh of `terrain` at `resolution`, tessellated only when either changed.
    /// The key holds the `Arc`, so a freed terrain's address is never mistaken for it.
    pub fn get(&mut self, terrain: &Arc<Terrain>, resolution: usize) -> Arc<Mesh> {
        if let (Some((t, r)), Some(m)) = (&self.key, &self.mesh) {
            if Arc::ptr_eq(t, terrain) && *r == resolution {
                return m.clone();
            }
        }
        let origin = mesh_origin(terrain);
        let m = Arc::new(mesh(
            &terrain.surface,
            resolution,
            origin,
            height_extent(&terrain.surface),
        ));
        self.key = Some((terrain.clone(), resolution));
        self.mesh = Some(m.clone());
        m
    }
}

/// The local origin of `terrain`'s scenes: the area's centre at the lowest height.
pub fn mesh_origin(terrain: &Terrain) -> [f64; 3] {
    let ab = terrain.area.bbox();
    let (zmin, _) = height_extent(&terrain.surface);
    [0.5 * (ab[0] + ab[2]), 0.5 * (ab[1] + ab[3]), zmin]
}

/// An axis-aligned box in local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: [f32::INFINITY; 3],
        max: [f32::NEG_INFINITY; 3],
    };

    pub fn add(&mut self, p: [f32; 3]) {
        for (k, v) in p.into_iter().enumerate() {
            self.min[k] = self.min[k].min(v);
            self.max[k] = self.max[k].max(v);
        }
    }

    pub fn contains(&self, p: [f32; 3], tol: f32) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] - tol && p[k] <= self.max[k] + tol)
    }

    pub fn centre(&self) -> [f32; 3] {
        [0, 1, 2].map(|k| 0.5 * (self.min[k] + self.max[k]))
    }

    /// The eight corners.
    pub fn corners(&self) -> [[f32; 3]; 8] {
        let (a, b) = (self.min, self.max);
        [0, 1, 2, 3, 4, 5, 6, 7].map(|i| {
            [
                if i & 1 == 0 { a[0] } else { b[0] },
                if i & 2 == 0 { a[1] } else { b[1] },
                if i & 4 == 0 { a[2] } else { b[2] },
            ]
        })
    }

    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| self.min[k] > self.max[k])
    }
}

/// The legend-friendly height ramp (sRGB): muted green lowlands through ochre
/// and brown to pale grey tops, ordered in lightness so it reads in greyscale
/// and leaves red and blue to the plan's points.
pub fn height_colour(t: f64) -> [f32; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [0.22, 0.38, 0.25],
        [0.42, 0.52, 0.32],
        [0.66, 0.60, 0.40],
        [0.70, 0.62, 0.50],
        [0.88, 0.86, 0.82],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } as f32;
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
        1.0,
    ]
}

fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// Builds the scene of `plan` over `terrain`, tessellating the terrain.
pub fn build(plan: &Plan, terrain: &Terrain, opts: &SceneOptions) -> Scene {
    let origin = mesh_origin(terrain);
    let zr = height_extent(&terrain.surface);
    let m = mesh(&terrain.surface, opts.mesh_resolution, origin, zr);
    build_with_mesh(plan, terrain, opts, Arc::new(m))
}

/// Builds the scene of `plan` over `terrain` around an already tessellated
/// terrain mesh (from [`MeshCache::get`] for this terrain and
/// `opts.mesh_resolution`).
pub fn build_with_mesh(
    plan: &Plan,
    terrain: &Terrain,
    opts: &SceneOptions,
    terrain_mesh: Arc<Mesh>,
) -> Scene {
    let surface = &terrain.surface;
    let dom = surface.domain_xy();
    let (zmin, zmax) = height_extent(surface);
    let origin = mesh_origin(terrain);
    let local = |p: [f64; 3]| {
        [
            (p[0] - origin[0]) as f32,
            (p[1] - origin[1]) as f32,
            (p[2] - origin[2]) as f32,
        ]
    };

    // Lines float this far along the normal so they never z-fight the mesh:
    // a little above the mesh's chordal error, which grows with its cell size.
    let cell =
        ((dom[2] - dom[0]).max(dom[3] - dom[1]) / opts.mesh_resolution.max(2) as f64).max(1e-3);
    let drape = (0.05 * cell).clamp(0.05, 2.0);
    let drape_pt = |x: f64, y: f64| -> Option<[f32; 3]> {
        let sp = surface.at_xy(x, y)?;
        let n = sp.normal();
        Some(local([
            sp.p[0] + drape * n[0],
            sp.p[1] + drape * n[1],
            sp.p[2] + drape * n[2],
        ]))
    };
    // A polyline on the terrain, sampled finer than the mesh.
    let drape_ring = |ring: &[[f64; 2]], colour: [f32; 4], width: f32, out: &mut Vec<Segment>| {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let steps = ((len / (0.5 * cell)).ceil() as usize).clamp(1, 4096);
            let mut prev: Option<[f32; 3]> = None;
            for s in 0..=steps {
                let t = s as f64 / steps as f64;
                let p = drape_pt(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
                if let (Some(p0), Some(p1)) = (prev, p) {
                    out.push(Segment {
                        a: p0,
                        b: p1,
                        colour_a: colour,
                        colour_b: colour,
                        width_px: width,
                    });
                }
                prev = p;
            }
        }
    };

    let mut polygon = Vec::new();
    drape_ring(&plan.area, POLYGON_COLOUR, opts.polygon_px, &mut polygon);
    // Holes, further parts and removed polygons bound the area as well (issue 17).
    let more = plan
        .area_parts
        .iter()
        .flat_map(|p| std::iter::once(&p.area).chain(&p.holes));
    for ring in plan.area_holes.iter().chain(more).chain(&plan.area_removed) {
        drape_ring(ring, POLYGON_COLOUR, opts.polygon_px, &mut polygon);
    }
    // No-fly zones: red outlines on the terrain (docs/no_fly.md).
    for z in &plan.no_fly {
        drape_ring(&z.ring, NO_FLY_COLOUR, opts.polygon_px, &mut polygon);
    }
    // The zones' volumes go with the outlines (the "polygon" toggle).
    let zones = if opts.polygon {
        zones::volumes(plan, terrain, 0.5 * opts.polygon_px, &local)
    } else {
        Vec::new()
    };
    let mut cells = Vec::new();
    if opts.cells && plan.cells.len() > 1 {
        for c in &plan.cells {
            drape_ring(&c.polygon, CELL_COLOUR, 0.6 * opts.polygon_px, &mut cells);
        }
    }

    let obstacles: Vec<Segment> = if opts.obstacles {
        crate::plan::obstacles::columns(terrain, OBSTACLE_MARGIN_M, OBSTACLE_MIN_M)
            .into_iter()
            .map(|[a, b]| Segment {
                a: local(a),
                b: local(b),
                colour_a: OBSTACLE_COLOUR,
                colour_b: OBSTACLE_COLOUR,
                width_px: opts.frustum_px,
            })
            .collect()
    } else {
        Vec::new()
    };

    let lift = |p: [f64; 3], n: [f64; 3]| {
        local([
            p[0] + drape * n[0],
            p[1] + drape * n[1],
            p[2] + drape * n[2],
        ])
    };
    let mut centres: Vec<Point> = plan
        .waypoints
        .iter()
        .map(|w| Point {
            pos: lift(w.footprint, w.normal),
            diameter_px: opts.centre_px,
            colour: CENTRE_COLOUR,
        })
        .collect();
    let mut air: Vec<Point> = plan
        .waypoints
        .iter()
        .map(|w| Point {
            pos: local(w.air),
            diameter_px: opts.air_px,
            colour: AIR_COLOUR,
        })
        .collect();

    let mut path = Vec::new();
    if opts.path {
        path = path_segments(
            &plan.waypoints,
            &plan.via,
            opts.path_px,
            &local,
            plan.params.footprint_width_m,
        );
    }

    let mut frustums = Vec::new();
    let mut footprints = Vec::new();
    let mut frustum_waypoints = Vec::new();
    let mut frustum_corners = Vec::new();
    let mut frustum_groups = Vec::new();
    if opts.frustums || opts.footprints {
        let n = plan.waypoints.len();
        let slots = line_slots(&plan.waypoints);
        // A fixed stride in flight order; or every photo, unless there are
        // more than `max_frustums`: then every k-th of every k-th line (a
        // regular grid the renderer thins further), in grid units.
        let k = if opts.frustum_every > 0 {
            1
        } else {
            ((n as f64 / opts.max_frustums.max(1) as f64).sqrt().ceil() as usize).max(1)
        };
        let chosen: Vec<usize> = if opts.frustum_every > 0 {
            (0..n).step_by(opts.frustum_every).collect()
        } else {
            (0..n)
                .filter(|&i| slots[i].0 % k == 0 && slots[i].1 % k == 0)
                .collect()
        };
        let k_grid = k;
        let [tx, ty] = plan.params.camera.half_fov_tan();
        for (k, w) in chosen.iter().map(|&i| (i, &plan.waypoints[i])) {
            let corners = ground_corners(surface, w, tx, ty, plan.params.distance_m);
            frustum_waypoints.push(w.index);
            frustum_corners.push(corners.map(local));
            let (f0, p0) = (frustums.len(), footprints.len());
            if opts.frustums {
                let o = local(w.air);
                for k in 0..4 {
                    let c = local(corners[k]);
                    let c2 = local(corners[(k + 1) % 4]);
                    for (a, b) in [(o, c), (c, c2)] {
                        frustums.push(Segment {
                            a,
                            b,
                            colour_a: FRUSTUM_COLOUR,
                            colour_b: FRUSTUM_COLOUR,
                            width_px: opts.frustum_px,
                        });
                    }
                }
            }
            if opts.footprints {
                // On the drawn mesh, not the surface: every photo has one, so
                // this must be cheap (the viewer rebuilds them per re-plan).
                let ring: Vec<[f32; 2]> = corners
                    .iter()
                    .map(|&c| {
                        let l = local(c);
                        [l[0], l[1]]
                    })
                    .collect();
                mesh_ring(
                    &terrain_mesh,
                    &ring,
                    (0.5 * cell) as f32,
                    drape as f32,
                    FOOTPRINT_COLOUR,
                    opts.frustum_px,
                    &mut footprints,
                );
            }
            frustum_groups.push(FrustumGroup {
                waypoint: w.index,
                line: slots[k].0 / k_grid,
                along: slots[k].1 / k_grid,
                frustum: f0..frustums.len(),
                footprint: p0..footprints.len(),
                ground: local(w.footprint),
                apex: local(w.air),
            });
        }
        // A fixed stride is drawn as asked: nothing for the renderer to thin.
        if opts.frustum_every > 0 {
            frustum_groups.clear();
        }
    }

    let mut bounds = Bounds::EMPTY;
    for v in &terrain_mesh.vertices {
        bounds.add(v.pos);
    }
    for p in &air {
        bounds.add(p.pos);
    }
    let mut area_bounds = Bounds::EMPTY;
    for s in &polygon {
        area_bounds.add(s.a);
    }
    for p in air.iter().chain(&centres) {
        area_bounds.add(p.pos);
    }
    // Hidden layers are dropped only now: the bounds (and so the view
    // presets) stay the same whatever is shown.
    if !opts.polygon {
        polygon.clear();
    }
    if !opts.centres {
        centres.clear();
    }
    if !opts.air {
        air.clear();
    }
    Scene {
        origin,
        terrain: terrain_mesh,
        show_terrain: opts.terrain,
        legend: Legend::Height,
        centres,
        air,
        path,
        frustums,
        footprints,
        obstacles,
        polygon,
        zones,
        cells,
        frustum_waypoints,
        frustum_groups,
        area: local_ring(&plan.area, origin),
        area_rings: std::iter::once(&plan.area)
            .chain(&plan.area_holes)
            .chain(
                plan.area_parts
                    .iter()
                    .flat_map(|p| std::iter::once(&p.area).chain(&p.holes)),
            )
            .map(|r| local_ring(r, origin))
            .collect(),
        frustum_corners,
        bounds,
        area_bounds,
        height_range: [zmin, zmax],
        drape_offset_m: drape as f32,
        point_spacing_m: point_spacing(plan),
        wireframe: opts.wireframe,
    }
}

impl Scene {
    /// Every segment, in draw order.
    pub fn segments(&self) -> impl Iterator<Item = &Segment> {
        self.polygon
            .iter()
            .chain(&self.cells)
            .chain(&self.footprints)
            .chain(&self.obstacles)
            .chain(&self.frustums)
            .chain(&self.path)
            // Translucent, so after everything they may cover.
            .chain(&self.zones)
    }

    /// Every point, centres first.
    pub fn points(&self) -> impl Iterator<Item = &Point> {
        self.centres.iter().chain(&self.air)
    }

    /// Local coordinates of a world point.
    pub fn to_local(&self, p: [f64; 3]) -> [f32; 3] {
        [0, 1, 2].map(|k| (p[k] - self.origin[k]) as f32)
    }

    /// World coordinates of a local point.
    pub fn to_world(&self, p: [f32; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| p[k] as f64 + self.origin[k])
    }
}

/// min(l·(1 − h), w·(1 − v)): the photo spacing along and across the lines.
fn point_spacing(plan: &Plan) -> f32 {
    let p = &plan.params;
    let along = p.footprint_length_m * (1.0 - p.front_overlap);
    let across = p.footprint_width_m * (1.0 - p.side_overlap);
    let s = along.min(across);
    if s.is_finite() && s > 0.0 {
        s as f32
    } else {
        0.0
    }
}

/// The control heights bound the surface (convex hull property).
fn height_extent(s: &Surface) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &z in &s.z {
        lo = lo.min(z);
        hi = hi.max(z);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-6 {
        hi = lo + 1.0;
    }
    (lo, hi)
}

/// Drapes a per-cell map on the terrain as a texture (the renderer samples it
/// per fragment, nearest cell, and clips it to [`Scene::area`]), so cells keep
/// their crisp edges and nothing shows past the polygon. `rgba` holds
/// `cols × rows` cells, rows from the north, with west edge `x_min` and north
/// edge `y_max` (world). A transparent cell next to an opaque one takes its
/// colour: a cell whose centre lies outside the polygon still paints the
/// polygon's part of it. Returns the number of opaque cells.
pub fn drape_grid(
    scene: &mut Scene,
    x_min: f64,
    y_max: f64,
    cell_m: f64,
    cols: usize,
    rows: usize,
    rgba: &[u8],
) -> usize {
    if rgba.len() != cols * rows * 4 || cols == 0 || rows == 0 {
        Arc::make_mut(&mut scene.terrain).drape = None;
        return 0;
    }
    let mut out = rgba.to_vec();
    let opaque = |c: usize, r: usize| rgba[(r * cols + c) * 4 + 3] > 0;
    // Edge neighbours first, then corners: the same choice every time.
    const NB: [(isize, isize); 8] = [
        (-1, 0),
        (1, 0),
        (0, -1),
        (0, 1),
        (-1, -1),
        (1, -1),
        (-1, 1),
        (1, 1),
    ];
    for r in 0..rows {
        for c in 0..cols {
            if opaque(c, r) {
                continue;
            }
            let from = NB.iter().find_map(|&(dc, dr)| {
                let (cc, rr) = (c as isize + dc, r as isize + dr);
                (cc >= 0 && rr >= 0 && (cc as usize) < cols && (rr as usize) < rows)
                    .then_some((cc as usize, rr as usize))
                    .filter(|&(cc, rr)| opaque(cc, rr))
            });
            if let Some((cc, rr)) = from {
                let (i, j) = ((r * cols + c) * 4, (rr * cols + cc) * 4);
                out[i..i + 4].copy_from_slice(&rgba[j..j + 4]);
            }
        }
    }
    let count = rgba.chunks(4).filter(|p| p[3] > 0).count();
    // Copy-on-write: the cached plain mesh other scenes share stays plain.
    Arc::make_mut(&mut scene.terrain).drape = Some(Arc::new(DrapeMap {
        x0: (x_min - scene.origin[0]) as f32,
        y1: (y_max - scene.origin[1]) as f32,
        cell_m: cell_m as f32,
        cols,
        rows,
        rgba: out,
    }));
    count
}

/// Each waypoint's line rank and position along its line, counted from the
/// line's west end (south end for a line running more north–south), so the
/// columns of a regular subset line up across back-and-forth lines.
fn line_slots(wps: &[Waypoint]) -> Vec<(usize, usize)> {
    let mut out = vec![(0, 0); wps.len()];
    let (mut start, mut rank) = (0, 0);
    while start < wps.len() {
        let mut end = start;
        while end + 1 < wps.len() && wps[end + 1].line == wps[start].line {
            end += 1;
        }
        let (a, b) = (wps[start].air, wps[end].air);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let reversed = if dx.abs() >= dy.abs() {
            dx < 0.0
        } else {
            dy < 0.0
        };
        for (k, slot) in out.iter_mut().enumerate().take(end + 1).skip(start) {
            *slot = (rank, if reversed { end - k } else { k - start });
        }
        rank += 1;
        start = end + 1;
    }
    out
}

/// Frustums and footprints of neighbouring photos overlap by design (that is
/// the overlap), so from afar they pile into a hatch where no single one can
/// be told apart. This picks what the screen can show: a regular subset,
/// every `k_along`-th photo of every `k_across`-th line, with the strides the
/// smallest that put kept neighbours at least `min_px` apart on screen
/// (median spacing of the footprint centres and of the air points, whichever
/// is closer); all of them once zoomed in that far. The photos in `keep` and
/// their neighbours in flight order are always drawn (the one looked
/// through). `project` maps a local point to screen pixels (None behind the
/// eye). Deterministic: the same view gives the same subset, so snapshots
/// are stable. Returns indices into `groups`, ascending.
pub fn thin_frustums(
    groups: &[FrustumGroup],
    project: impl Fn([f32; 3]) -> Option<[f32; 2]>,
    min_px: f32,
    keep: &[usize],
) -> Vec<usize> {
    let screen: Vec<Option<[[f32; 2]; 2]>> = groups
        .iter()
        .map(|g| Some([project(g.ground)?, project(g.apex)?]))
        .collect();
    let dist = |i: usize, j: usize| -> Option<f32> {
        let (a, b) = (screen[i]?, screen[j]?);
        let d = |p: [f32; 2], q: [f32; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        Some(d(a[0], b[0]).min(d(a[1], b[1])))
    };
    let median = |mut v: Vec<f32>| -> Option<f32> {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return None;
        }
        v.sort_by(f32::total_cmp);
        Some(v[v.len() / 2])
    };
    // Along: consecutive photos of one line.
    let mut along = Vec::new();
    for i in 1..groups.len() {
        let (a, b) = (&groups[i - 1], &groups[i]);
        if a.line == b.line && a.along.abs_diff(b.along) == 1 {
            along.extend(dist(i - 1, i));
        }
    }
    // Across: each photo's nearest on the next line.
    let mut across = Vec::new();
    let mut line_start = 0;
    while line_start < groups.len() {
        let l = groups[line_start].line;
        let line_end = (line_start..groups.len())
            .find(|&k| groups[k].line != l)
            .unwrap_or(groups.len());
        let next_end = (line_end..groups.len())
            .find(|&k| groups[k].line != l + 1)
            .unwrap_or(groups.len());
        for i in line_start..line_end {
            let nearest = (line_end..next_end)
                .filter_map(|j| dist(i, j))
                .fold(f32::INFINITY, f32::min);
            if nearest.is_finite() {
                across.push(nearest);
            }
        }
        line_start = line_end;
    }
    let stride = |s: Option<f32>| -> usize {
        match s {
            Some(s) if s > 1e-3 => ((min_px / s).ceil() as usize).clamp(1, 1 << 16),
            Some(_) => 1 << 16,
            None => 1,
        }
    };
    let (ka, kc) = (stride(median(along)), stride(median(across)));
    let kept = |w: usize| keep.iter().any(|&k| w.abs_diff(k) <= 1);
    (0..groups.len())
        .filter(|&i| {
            let g = &groups[i];
            (g.line % kc == 0 && g.along % ka == 0) || kept(g.waypoint)
        })
        .collect()
}

/// Sky visibility of each vertex of a `nx × ny` height grid (row-major,
/// spacing `dx`, `dy`): 1 − the mean over 8 directions of sin² of the
/// horizon's elevation, marching out to about 40 cells. sin² is the
/// cosine-weighted share of the sky a horizontal patch loses below that
/// horizon, so open ground and ridges stay at 1 and valleys and foot slopes
/// darken: the ambient occlusion the terrain shader multiplies in.
pub fn sky_visibility(z: &[f32], nx: usize, ny: usize, dx: f32, dy: f32) -> Vec<f32> {
    const DIRS: [(isize, isize); 8] = [
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
    ];
    const STEPS: [isize; 9] = [1, 2, 3, 5, 8, 12, 18, 27, 40];
    // 1 / the distance of each step in each direction: the horizon's slope
    // is a product in the loop, and sin² = tan² / (1 + tan²) once per direction.
    let inv_r: Vec<[f32; 9]> = DIRS
        .iter()
        .map(|&(di, dj)| STEPS.map(|s| 1.0 / ((di * s) as f32 * dx).hypot((dj * s) as f32 * dy)))
        .collect();
    let mut out = vec![1.0; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let z0 = z[j * nx + i];
            let mut lost = 0.0;
            for (d, &(di, dj)) in DIRS.iter().enumerate() {
                let mut tan: f32 = 0.0;
                for (k, s) in STEPS.into_iter().enumerate() {
                    let (ii, jj) = (i as isize + di * s, j as isize + dj * s);
                    if ii < 0 || jj < 0 || ii >= nx as isize || jj >= ny as isize {
                        break;
                    }
                    tan = tan.max((z[jj as usize * nx + ii as usize] - z0) * inv_r[d][k]);
                }
                lost += tan * tan / (1.0 + tan * tan);
            }
            out[j * nx + i] = 1.0 - lost / DIRS.len() as f32;
        }
    }
    out
}

/// The terrain mesh: a regular grid in plan, each vertex on the surface.
/// x and y are separable in the surface's parameters, so each column's u and
/// each row's v are inverted once.
pub fn mesh(surface: &Surface, resolution: usize, origin: [f64; 3], zr: (f64, f64)) -> Mesh {
    let [x0, y0, x1, y1] = surface.domain_xy();
    let res = resolution.clamp(2, 4096);
    let (w, h) = ((x1 - x0).max(1e-9), (y1 - y0).max(1e-9));
    let (nx, ny) = if w >= h {
        (res, ((res as f64 * h / w).round() as usize).max(2))
    } else {
        (((res as f64 * w / h).round() as usize).max(2), res)
    };
    let ym = 0.5 * (y0 + y1);
    let xm = 0.5 * (x0 + x1);
    let us: Vec<f64> = (0..nx)
        .map(|i| {
            let x = x0 + w * i as f64 / (nx - 1) as f64;
            surface
                .uv_at(x, ym)
                .map_or(i as f64 / (nx - 1) as f64, |p| p.0)
        })
        .collect();
    let vs: Vec<f64> = (0..ny)
        .map(|j| {
            let y = y0 + h * j as f64 / (ny - 1) as f64;
            surface
                .uv_at(xm, y)
                .map_or(j as f64 / (ny - 1) as f64, |p| p.1)
        })
        .collect();
    let mut vertices = Vec::with_capacity(nx * ny);
    for (j, &v) in vs.iter().enumerate() {
        for (i, &u) in us.iter().enumerate() {
            let sp = surface.eval(u, v);
            let n = sp.normal();
            let t = (sp.p[2] - zr.0) / (zr.1 - zr.0);
            vertices.push(TerrainVertex {
                pos: [
                    (sp.p[0] - origin[0]) as f32,
                    (sp.p[1] - origin[1]) as f32,
                    (sp.p[2] - origin[2]) as f32,
                ],
                normal: [n[0] as f32, n[1] as f32, n[2] as f32],
                colour: height_colour(t),
                grid: [i as f32, j as f32],
            });
        }
    }
    // Ambient occlusion, precomputed once per mesh (cached with it), in the
    // colour's alpha: the shader darkens valleys by it.
    let zs: Vec<f32> = vertices.iter().map(|v| v.pos[2]).collect();
    let sky = sky_visibility(
        &zs,
        nx,
        ny,
        (w / (nx - 1) as f64) as f32,
        (h / (ny - 1) as f64) as f32,
    );
    for (v, s) in vertices.iter_mut().zip(sky) {
        v.colour[3] = s;
    }
    let mut indices = Vec::with_capacity((nx - 1) * (ny - 1) * 6);
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let b = a + 1;
            let c = a + nx as u32;
            let d = c + 1;
            // Counter-clockwise seen from above (+z).
            indices.extend_from_slice(&[a, b, d, a, d, c]);
        }
    }
    Mesh {
        vertices,
        indices,
        size: [nx, ny],
        drape: None,
    }
}

/// The path through the air points, yellow to purple, with a chevron in the
/// middle of each line pointing the way it is flown.
fn path_segments(
    wps: &[Waypoint],
    via: &[crate::analysis::ViaPoint],
    width: f32,
    local: &impl Fn([f64; 3]) -> [f32; 3],
    footprint_w: f64,
) -> Vec<Segment> {
    let n = wps.len();
    let mut out = Vec::with_capacity(n + 2 * n / 4);
    let t = |i: usize| i as f32 / (n.max(2) - 1) as f32;
    for i in 1..n {
        // Through the vias flown between the two photos (clearance, no-fly detours).
        let mut pts = vec![wps[i - 1].air];
        pts.extend(
            via.iter()
                .filter(|v| v.after_index == Some(i - 1))
                .map(|v| v.position),
        );
        pts.push(wps[i].air);
        let m = (pts.len() - 1) as f32;
        for (k, w) in pts.windows(2).enumerate() {
            let f = |j: f32| lerp4(PATH_START, PATH_END, t(i - 1) + (t(i) - t(i - 1)) * j / m);
            out.push(Segment {
                a: local(w[0]),
                b: local(w[1]),
                colour_a: f(k as f32),
                colour_b: f(k as f32 + 1.0),
                width_px: width,
            });
        }
    }
    // Chevrons: one per line, at its middle waypoint.
    let mut start = 0;
    while start < n {
        let mut end = start;
        while end + 1 < n && wps[end + 1].line == wps[start].line {
            end += 1;
        }
        let mid = (start + end) / 2;
        let w = &wps[mid];
        let (s, c) = w.heading_deg.to_radians().sin_cos();
        let fwd = [s, c];
        let right = [c, -s];
        let arm = 0.35 * footprint_w.max(0.1);
        let tip = [
            w.air[0] + 0.5 * arm * fwd[0],
            w.air[1] + 0.5 * arm * fwd[1],
            w.air[2],
        ];
        let colour = lerp4(PATH_START, PATH_END, t(mid));
        for side in [-1.0, 1.0] {
            let tail = [
                tip[0] - arm * fwd[0] + side * 0.6 * arm * right[0],
                tip[1] - arm * fwd[1] + side * 0.6 * arm * right[1],
                tip[2],
            ];
            out.push(Segment {
                a: local(tail),
                b: local(tip),
                colour_a: colour,
                colour_b: colour,
                width_px: width,
            });
        }
        start = end + 1;
    }
    out
}

/// Where the rays through the image's corners meet the terrain (front-right,
/// front-left, back-left, back-right, as in
/// [`crate::analysis::projection::footprint_corners`]); the tangent-plane
/// corner where a ray leaves the surface's domain.
pub fn ground_corners(
    surface: &Surface,
    w: &Waypoint,
    tx: f64,
    ty: f64,
    distance_m: f64,
) -> [[f64; 3]; 4] {
    let f = camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg);
    let signs = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    signs.map(|(sx, sy)| {
        let d = normalize([
            f.axis[0] + sx * tx * f.right[0] + sy * ty * f.up[0],
            f.axis[1] + sx * tx * f.right[1] + sy * ty * f.up[1],
            f.axis[2] + sx * tx * f.right[2] + sy * ty * f.up[2],
        ]);
        ray_hit(surface, w.air, d, 20.0 * distance_m).unwrap_or_else(|| {
            // Tangent plane at the centre: (p − C)·n = 0.
            let r = 1.0 + tx * tx + ty * ty;
            let t = distance_m * r.sqrt();
            [0, 1, 2].map(|k| w.air[k] + t * d[k])
        })
    })
}

/// First point where `o + t·d` goes below the surface, by marching then
/// bisecting; None if it leaves the domain first.
pub fn ray_hit(surface: &Surface, o: [f64; 3], d: [f64; 3], max_t: f64) -> Option<[f64; 3]> {
    let above = |t: f64| -> Option<f64> {
        let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
        surface.height_at(p[0], p[1]).map(|h| p[2] - h)
    };
    let steps = 200;
    let dt = max_t / steps as f64;
    let mut t0 = 0.0;
    if above(0.0)? <= 0.0 {
        return Some(o);
    }
    for k in 1..=steps {
        let t1 = k as f64 * dt;
        let g1 = above(t1)?;
        if g1 <= 0.0 {
            let (mut a, mut b) = (t0, t1);
            // To a tenth of a millimetre (d is a unit vector): 60 halvings
            // were most of the cost of a frustum, and every photo has one.
            for _ in 0..60 {
                if b - a < 1e-4 {
                    break;
                }
                let m = 0.5 * (a + b);
                if above(m)? > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let t = 0.5 * (a + b);
            return Some([o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]);
        }
        t0 = t1;
    }
    None
}

/// The point of the drawn mesh at local (x, y) (on its triangles, split
/// along each cell's a–d diagonal as [`mesh`] splits them), lifted `lift`
/// along the interpolated normal; None off the mesh.
pub fn mesh_point(m: &Mesh, x: f32, y: f32, lift: f32) -> Option<[f32; 3]> {
    let [nx, ny] = m.size;
    if nx < 2 || ny < 2 || m.vertices.len() != nx * ny {
        return None;
    }
    let (x0, x1) = (m.vertices[0].pos[0], m.vertices[nx - 1].pos[0]);
    let (y0, y1) = (m.vertices[0].pos[1], m.vertices[(ny - 1) * nx].pos[1]);
    let fi = (x - x0) / (x1 - x0) * (nx - 1) as f32;
    let fj = (y - y0) / (y1 - y0) * (ny - 1) as f32;
    if !(fi >= 0.0 && fj >= 0.0 && fi <= (nx - 1) as f32 && fj <= (ny - 1) as f32) {
        return None;
    }
    let (i, j) = ((fi as usize).min(nx - 2), (fj as usize).min(ny - 2));
    let (u, v) = (fi - i as f32, fj - j as f32);
    let at = |di: usize, dj: usize| &m.vertices[(j + dj) * nx + i + di];
    let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
    // Barycentric on triangle a-b-d (u ≥ v) or a-d-c.
    let (wa, wb, wc, wd) = if u >= v {
        (1.0 - u, u - v, 0.0, v)
    } else {
        (1.0 - v, 0.0, v - u, u)
    };
    let mix = |f: fn(&TerrainVertex) -> [f32; 3]| {
        let (pa, pb, pc, pd) = (f(a), f(b), f(c), f(d));
        [0, 1, 2].map(|k| wa * pa[k] + wb * pb[k] + wc * pc[k] + wd * pd[k])
    };
    let z = mix(|v| v.pos)[2];
    let n = mix(|v| v.normal);
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-6);
    Some([
        x + lift * n[0] / len,
        y + lift * n[1] / len,
        z + lift * n[2] / len,
    ])
}

/// The closed ring `ring` (local x, y) on the drawn mesh, in segments of at
/// most `step_m`, lifted `lift` along the normal.
fn mesh_ring(
    m: &Mesh,
    ring: &[[f32; 2]],
    step_m: f32,
    lift: f32,
    colour: [f32; 4],
    width_px: f32,
    out: &mut Vec<Segment>,
) {
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = ((len / step_m.max(1e-3)).ceil() as usize).clamp(1, 4096);
        let mut prev = None;
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let p = mesh_point(m, a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, lift);
            if let (Some(p0), Some(p1)) = (prev, p) {
                out.push(Segment {
                    a: p0,
                    b: p1,
                    colour_a: colour,
                    colour_b: colour,
                    width_px,
                });
            }
            prev = p;
        }
    }
}

/// The closed ring `ring` (world x, y) draped on `surface` as segments of at
/// most `step_m`, floating [`Scene::drape_offset_m`] above it along the
/// normal as the scene's own draped lines do (the photo view's neighbours'
/// footprints use it).
pub fn draped_ring(
    scene: &Scene,
    surface: &Surface,
    ring: &[[f64; 2]],
    step_m: f64,
    colour: [f32; 4],
    width_px: f32,
) -> Vec<Segment> {
    let lift = scene.drape_offset_m as f64;
    let at = |x: f64, y: f64| {
        surface.at_xy(x, y).map(|sp| {
            let n = sp.normal();
            scene.to_local([0, 1, 2].map(|k| sp.p[k] + lift * n[k]))
        })
    };
    let mut out = Vec::new();
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = ((len / step_m.max(1e-3)).ceil() as usize).clamp(1, 4096);
        let mut prev = None;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let p = at(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            if let (Some(p0), Some(p1)) = (prev, p) {
                out.push(Segment {
                    a: p0,
                    b: p1,
                    colour_a: colour,
                    colour_b: colour,
                    width_px,
                });
            }
            prev = p;
        }
    }
    out
}

/// A ring in the scene's local metres.
fn local_ring(ring: &[[f64; 2]], origin: [f64; 3]) -> Vec<[f32; 2]> {
    ring.iter()
        .map(|p| [(p[0] - origin[0]) as f32, (p[1] - origin[1]) as f32])
        .collect()
}
