//! Synthetic photos of a plan: every planned photo rendered headless as the
//! plan's pinhole exactly ([`ViewCamera::through_photo`] at
//! [`Pinhole::for_photo`]'s size), over the terrain alone (no overlays), with
//! a procedural ground texture a feature detector can match.
//!
//! The terrain mesh is the B-spline surface sampled over the photos' ground
//! (all footprints and a margin) finely enough that the drawn triangles stay
//! within [`MESH_TOLERANCE_M`] of the surface the plan aimed at; it is
//! uploaded once and every photo is drawn with the same renderer and target.

use std::sync::Arc;

use crate::colmap::Pinhole;
use crate::plan::{Plan, Terrain};
use crate::render::camera::ViewCamera;
use crate::render::target::RenderTarget;
use crate::render::{
    BackendChoice, FrameOptions, GpuContext, RenderError, Renderer, TerrainColour,
};
use crate::scene::{self, Mesh, Scene, SceneOptions, TerrainVertex};
use crate::surface::Surface;

/// The largest gap the mesh may leave between its triangles and the surface
/// (measured at every cell's centre), metres.
pub const MESH_TOLERANCE_M: f64 = 0.005;
/// The most vertices the photo mesh may have (about 150 MB of vertex data).
const MAX_VERTICES: usize = 4_000_000;
/// The coarsest mesh cell tried first, metres.
const START_CELL_M: f64 = 1.0;

/// How the photo mesh came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshInfo {
    /// Planar x0, y0, x1, y1 the mesh covers (planning CRS).
    pub region: [f64; 4],
    pub cell_m: f64,
    pub vertices: usize,
    /// Largest height gap between the mesh and the surface at cell centres, metres.
    pub max_error_m: f64,
}

/// The ground the photos see: the bounding box of every footprint's corners
/// (where the rays through the image corners meet the surface), grown by half
/// the larger footprint side for rays that meet rising ground beyond a corner,
/// within the surface's domain.
pub fn photo_region(plan: &Plan, terrain: &Terrain) -> [f64; 4] {
    let s = &terrain.surface;
    let [tx, ty] = plan.params.camera.half_fov_tan();
    let mut r = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for w in &plan.waypoints {
        for c in scene::ground_corners(s, w, tx, ty, plan.params.distance_m) {
            r = [
                r[0].min(c[0]),
                r[1].min(c[1]),
                r[2].max(c[0]),
                r[3].max(c[1]),
            ];
        }
    }
    let dom = s.domain_xy();
    if !r.iter().all(|v| v.is_finite()) {
        return dom;
    }
    let m = 0.5
        * plan
            .params
            .footprint_width_m
            .max(plan.params.footprint_length_m);
    [
        (r[0] - m).max(dom[0]),
        (r[1] - m).max(dom[1]),
        (r[2] + m).min(dom[2]),
        (r[3] + m).min(dom[3]),
    ]
}

/// The surface sampled on a regular grid of `cell_m` over `region`, vertices
/// relative to `origin`; with the largest gap at the cell centres.
pub fn region_mesh(
    surface: &Surface,
    region: [f64; 4],
    cell_m: f64,
    origin: [f64; 3],
) -> (Mesh, f64) {
    let [x0, y0, x1, y1] = region;
    let n = |a: f64, b: f64| (((b - a) / cell_m).ceil() as usize + 1).max(2);
    let (nx, ny) = (n(x0, x1), n(y0, y1));
    let xs: Vec<f64> = (0..nx)
        .map(|i| x0 + (x1 - x0) * i as f64 / (nx - 1) as f64)
        .collect();
    let ys: Vec<f64> = (0..ny)
        .map(|j| y0 + (y1 - y0) * j as f64 / (ny - 1) as f64)
        .collect();
    // u depends on x alone and v on y alone (the surface is a tensor product
    // over a regular grid), so each is inverted once per column or row.
    let (ym, xm) = (0.5 * (y0 + y1), 0.5 * (x0 + x1));
    let us: Vec<f64> = xs
        .iter()
        .map(|&x| surface.uv_at(x, ym).map_or(0.0, |p| p.0))
        .collect();
    let vs: Vec<f64> = ys
        .iter()
        .map(|&y| surface.uv_at(xm, y).map_or(0.0, |p| p.1))
        .collect();
    let mut vertices = Vec::with_capacity(nx * ny);
    for (j, &v) in vs.iter().enumerate() {
        for (i, &u) in us.iter().enumerate() {
            let sp = surface.eval(u, v);
            let nrm = sp.normal();
            vertices.push(TerrainVertex {
                pos: [0, 1, 2].map(|k| (sp.p[k] - origin[k]) as f32),
                normal: nrm.map(|c| c as f32),
                colour: [0.5, 0.5, 0.5, 1.0],
                grid: [i as f32, j as f32],
            });
        }
    }
    let mut indices = Vec::with_capacity((nx - 1) * (ny - 1) * 6);
    let mut max_err: f64 = 0.0;
    for j in 0..ny - 1 {
        let vc = 0.5 * (vs[j] + vs[j + 1]);
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let (b, c) = (a + 1, a + nx as u32);
            let d = c + 1;
            // Counter-clockwise seen from above; both triangles share the
            // diagonal a–d, on which the cell's centre lies.
            indices.extend_from_slice(&[a, b, d, a, d, c]);
            let uc = 0.5 * (us[i] + us[i + 1]);
            let centre = surface.eval(uc, vc).p[2] - origin[2];
            let mesh_z =
                0.5 * (vertices[a as usize].pos[2] as f64 + vertices[d as usize].pos[2] as f64);
            max_err = max_err.max((centre - mesh_z).abs());
        }
    }
    (
        Mesh {
            vertices,
            indices,
            size: [nx, ny],
        },
        max_err,
    )
}

/// The scene of the photos: the fine mesh over [`photo_region`] and nothing
/// else drawn. The mesh is halved in cell size until it is within
/// [`MESH_TOLERANCE_M`] of the surface or reaches [`MAX_VERTICES`].
pub fn photo_scene(plan: &Plan, terrain: &Terrain) -> (Scene, MeshInfo) {
    let region = photo_region(plan, terrain);
    let origin = scene::mesh_origin(terrain);
    let area = (region[2] - region[0]).max(0.0) * (region[3] - region[1]).max(0.0);
    let mut cell = START_CELL_M;
    let (mut mesh, mut err) = region_mesh(&terrain.surface, region, cell, origin);
    while err > MESH_TOLERANCE_M && area / (0.25 * cell * cell) <= MAX_VERTICES as f64 {
        cell *= 0.5;
        (mesh, err) = region_mesh(&terrain.surface, region, cell, origin);
    }
    let info = MeshInfo {
        region,
        cell_m: cell,
        vertices: mesh.vertices.len(),
        max_error_m: err,
    };
    let opts = SceneOptions {
        frustums: false,
        footprints: false,
        path: false,
        cells: false,
        wireframe: false,
        polygon: false,
        centres: false,
        air: false,
        ..SceneOptions::default()
    };
    (
        scene::build_with_mesh(plan, terrain, &opts, Arc::new(mesh)),
        info,
    )
}

/// Draws photos of one scene: one device, one upload of the mesh, one target.
pub struct PhotoRenderer {
    pub gpu: GpuContext,
    renderer: Renderer,
    target: RenderTarget,
    pub pinhole: Pinhole,
}

/// The background where a photo sees no terrain (the sky, or off the mesh):
/// pure black, which the textured ground never is.
pub const BACKGROUND: [u8; 4] = [0, 0, 0, 255];

impl PhotoRenderer {
    pub fn new(
        backend: BackendChoice,
        scene: &Scene,
        pinhole: Pinhole,
        colour: TerrainColour,
    ) -> Result<PhotoRenderer, RenderError> {
        let gpu = GpuContext::new(backend, false)?;
        let format = crate::render::target::COLOR_FORMAT;
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format);
        renderer.options = FrameOptions {
            deterministic: false,
            clear: [0.0, 0.0, 0.0, 1.0],
            contours: false,
            terrain_colour: colour,
        };
        renderer.prepare(scene);
        let target = RenderTarget::new(&gpu.device, pinhole.width, pinhole.height)?;
        Ok(PhotoRenderer {
            gpu,
            renderer,
            target,
            pinhole,
        })
    }

    pub fn set_colour(&mut self, colour: TerrainColour) {
        self.renderer.options.terrain_colour = colour;
    }

    /// The RGBA pixels (rows top first) of the photo taken from `camera`.
    pub fn render(&self, camera: &ViewCamera) -> Result<Vec<u8>, RenderError> {
        self.renderer.render(&self.target, camera);
        self.target.read_rgba(&self.gpu.device, &self.gpu.queue)
    }
}

/// The share of `rgba`'s pixels that show no terrain.
pub fn background_share(rgba: &[u8]) -> f64 {
    let n = rgba.len() / 4;
    let bg = rgba.chunks_exact(4).filter(|p| *p == BACKGROUND).count();
    bg as f64 / n.max(1) as f64
}
