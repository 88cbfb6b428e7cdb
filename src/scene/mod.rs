//! Plan → CPU draw lists: the scene is a list of [`Layer`]s (see
//! [`layers`]): the terrain mesh tessellated from the B-spline surface
//! ([`mod@mesh`]), point batches for footprint centres and air points, and line
//! segments for the path, frustums ([`frustums`]), footprints, polygon,
//! cells, obstacles and the no-fly zones (`zones.rs`); plus maps draped on
//! the terrain ([`drape`]) and picking ([`picking`]).
//!
//! Pure CPU and free of GPU types, so every count and bound is testable
//! without pixels. Coordinates are relative to [`Scene::origin`] (the area's
//! centre at the terrain's lowest height) in f32: UTM coordinates (~4e6 m)
//! would lose centimetres in f32.

pub mod drape;
pub mod frustums;
pub mod layers;
pub mod lod;
pub mod mesh;
pub mod path;
pub mod picking;
mod zones;
pub use drape::{drape_coverage, drape_grid, draped_ring, DrapeMap};
pub use frustums::{
    ground_corners, point_level, thin_frustums, FrustumGroup, PhotoOrder, POINT_LEVELS,
};
pub use layers::{Layer, LayerData, LayerId, LayerInfo, LayerKind, Visibility, LAYERS};
pub use lod::{LodView, TerrainLod};
pub use mesh::{height_colour, mesh, mesh_origin, sky_visibility, Mesh, MeshCache, TerrainVertex};
pub use path::PathLevels;
pub use picking::{mesh_point, ray_hit};
pub use zones::{pick_ground, wall_top};

use std::sync::Arc;

use crate::plan::{Plan, Terrain};
pub use mesh::height_bounds;

/// Colour of footprint centres (red) and air points (blue), sRGB, 0–1.
pub const CENTRE_COLOUR: [f32; 4] = [0.90, 0.10, 0.10, 1.0];
pub const AIR_COLOUR: [f32; 4] = [0.10, 0.35, 0.95, 1.0];
const POLYGON_COLOUR: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
const NO_FLY_COLOUR: [f32; 4] = [0.95, 0.1, 0.08, 0.8];
const CELL_COLOUR: [f32; 4] = [0.0, 0.85, 0.85, 1.0];
/// The obstacles layer: columns where the DSM stands this much above the
/// terrain, over the area and this margin around it.
const OBSTACLE_COLOUR: [f32; 4] = [0.1, 0.5, 0.15, 1.0];
const OBSTACLE_MIN_M: f64 = 2.0;
const OBSTACLE_MARGIN_M: f64 = 60.0;
/// The path runs from yellow (first waypoint) to purple (last): the direction
/// reads from the colour, and chevrons mark each line's direction too.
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
    /// Which layers are shown (all by default).
    pub visible: Visibility,
    /// The terrain drawn as a wireframe over its colours.
    pub wireframe: bool,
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
            visible: Visibility::default(),
            wireframe: false,
            centre_px: 6.0,
            air_px: 7.0,
            path_px: 2.5,
            frustum_px: 1.25,
            polygon_px: 3.0,
        }
    }
}

impl SceneOptions {
    /// These options with every layer built and the wireframe off: a scene
    /// built so can be shown as any display options of the same build ask
    /// ([`Scene::show_as`]), so a toggle is a flag and not a rebuild (for
    /// 10⁴ photos a rebuild is a tenth of a second).
    pub fn building_all(&self) -> SceneOptions {
        SceneOptions {
            visible: Visibility::default(),
            wireframe: false,
            ..self.clone()
        }
    }

    /// Whether `self` and `other` differ at most in what is shown (the
    /// layers' toggles, the wireframe).
    pub fn same_build(&self, other: &SceneOptions) -> bool {
        self.building_all() == other.building_all()
    }
}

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
    /// What the terrain's colours mean (heights, or a draped map).
    pub legend: Legend,
    /// What is drawn, in draw order ([`LayerInfo::draw_rank`]), one layer
    /// per [`LayerId`]; hidden ones keep their place with `visible` off.
    pub layers: Vec<Layer>,
    /// Waypoint indices that got a frustum.
    pub frustum_waypoints: Vec<usize>,
    /// Per built frustum (as `frustum_waypoints`), where it sits in the
    /// plan and which of the frustums' and footprints' segments are its own: what the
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
    /// The photos in the order the renderer thins their points by (the
    /// centres' and air points' layers are in waypoint order).
    pub photo_order: PhotoOrder,
    /// The path drawn coarser where the points are thinned (the path
    /// layer's own segments are the whole path).
    pub path_levels: PathLevels,
    pub wireframe: bool,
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

fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// Builds the scene of `plan` over `terrain`, tessellating the terrain.
pub fn build(plan: &Plan, terrain: &Terrain, opts: &SceneOptions) -> Scene {
    let origin = mesh_origin(terrain);
    let zr = height_bounds(&terrain.surface);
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
    let (zmin, zmax) = height_bounds(surface);
    let origin = mesh_origin(terrain);
    let on = |id: LayerId| opts.visible.shows(id);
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
        drape::ring_segments(ring, 0.5 * cell, colour, width, drape_pt, out)
    };

    // The polygon, centres and air points are built even when hidden: the
    // bounds (and so the view presets) stay the same whatever is shown.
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
    let mut zones = if on(LayerId::Zones) {
        zones::volumes(plan, terrain, 0.5 * opts.polygon_px, &local)
    } else {
        Vec::new()
    };
    let mut cells = Vec::new();
    if on(LayerId::Cells) && plan.cells.len() > 1 {
        for c in &plan.cells {
            drape_ring(&c.polygon, CELL_COLOUR, 0.6 * opts.polygon_px, &mut cells);
        }
    }

    let mut obstacles: Vec<Segment> = if on(LayerId::Obstacles) {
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

    let (mut path, path_levels) = if on(LayerId::Path) {
        path::path_segments(
            &plan.waypoints,
            &plan.via,
            opts.path_px,
            &local,
            plan.params.footprint_width_m,
        )
    } else {
        Default::default()
    };

    let mut f = frustums::build(
        plan,
        surface,
        &terrain_mesh,
        opts,
        &local,
        frustums::Lift {
            step_m: (0.5 * cell) as f32,
            drape_m: drape as f32,
        },
    );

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
    let data = |id: LayerId| match id {
        LayerId::Terrain => LayerData::Terrain,
        LayerId::Polygon => LayerData::Segments(std::mem::take(&mut polygon)),
        LayerId::Centres => LayerData::Points(std::mem::take(&mut centres)),
        LayerId::Air => LayerData::Points(std::mem::take(&mut air)),
        LayerId::Path => LayerData::Segments(std::mem::take(&mut path)),
        LayerId::Frustums => LayerData::Segments(std::mem::take(&mut f.frustums)),
        LayerId::Footprints => LayerData::Segments(std::mem::take(&mut f.footprints)),
        LayerId::Cells => LayerData::Segments(std::mem::take(&mut cells)),
        LayerId::Obstacles => LayerData::Segments(std::mem::take(&mut obstacles)),
        LayerId::Zones => LayerData::Segments(std::mem::take(&mut zones)),
    };
    Scene {
        origin,
        terrain: terrain_mesh,
        legend: Legend::Height,
        layers: layers_of(opts.visible, data),
        frustum_waypoints: f.waypoints,
        frustum_groups: f.groups,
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
        frustum_corners: f.corners,
        bounds,
        area_bounds,
        height_range: [zmin, zmax],
        drape_offset_m: drape as f32,
        point_spacing_m: point_spacing(plan),
        photo_order: PhotoOrder::of(&plan.waypoints),
        path_levels,
        wireframe: opts.wireframe,
    }
}

/// One layer per id, with `data`'s primitives and `visible`'s flags, in draw order.
fn layers_of(visible: Visibility, mut data: impl FnMut(LayerId) -> LayerData) -> Vec<Layer> {
    let mut layers: Vec<Layer> = LayerId::ALL
        .into_iter()
        .map(|id| Layer {
            id,
            visible: visible.shows(id),
            data: data(id),
        })
        .collect();
    layers.sort_by_key(|l| l.id.info().draw_rank);
    layers
}

impl Scene {
    /// Layer `id` (every scene has one of each).
    pub fn layer(&self, id: LayerId) -> &Layer {
        self.layers
            .iter()
            .find(|l| l.id == id)
            .expect("a scene has every layer")
    }

    pub fn layer_mut(&mut self, id: LayerId) -> &mut Layer {
        self.layers
            .iter_mut()
            .find(|l| l.id == id)
            .expect("a scene has every layer")
    }

    /// The segments of layer `id`, shown or not.
    pub fn segments_of(&self, id: LayerId) -> &[Segment] {
        self.layer(id).segments()
    }

    /// The points of layer `id`, shown or not.
    pub fn points_of(&self, id: LayerId) -> &[Point] {
        self.layer(id).points()
    }

    /// Shows the layers and the wireframe `opts` asks for; the scene must
    /// have been built with every layer ([`SceneOptions::building_all`]).
    pub fn show_as(&mut self, opts: &SceneOptions) {
        for l in &mut self.layers {
            l.visible = opts.visible.shows(l.id);
        }
        self.wireframe = opts.wireframe;
    }

    /// Whether layer `id` is drawn.
    pub fn shows(&self, id: LayerId) -> bool {
        self.layer(id).visible
    }

    /// The layers drawn, in draw order.
    pub fn shown(&self) -> impl Iterator<Item = &Layer> {
        self.layers.iter().filter(|l| l.visible)
    }

    /// Every drawn segment, in draw order.
    pub fn segments(&self) -> impl Iterator<Item = &Segment> {
        self.shown().flat_map(|l| l.segments())
    }

    /// Every drawn point, in draw order (centres first).
    pub fn points(&self) -> impl Iterator<Item = &Point> {
        self.shown().flat_map(|l| l.points())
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

/// A ring in the scene's local metres.
fn local_ring(ring: &[[f64; 2]], origin: [f64; 3]) -> Vec<[f32; 2]> {
    ring.iter()
        .map(|p| [(p[0] - origin[0]) as f32, (p[1] - origin[1]) as f32])
        .collect()
}
