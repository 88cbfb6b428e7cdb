//! The terrain mesh: the B-spline surface tessellated on a regular grid in
//! plan, with the height ramp and the sky visibility (ambient occlusion) in
//! its vertex colours; cached per terrain so a re-plan re-uses it.

use std::sync::Arc;

use super::DrapeMap;
use crate::plan::Terrain;
use crate::surface::Surface;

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
    /// A map draped on the terrain as a texture of cells (see [`super::drape_grid`]);
    /// it travels with the mesh, so a viewer that keeps the draped mesh keeps
    /// its map.
    pub drape: Option<Arc<DrapeMap>>,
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
            height_bounds(&terrain.surface),
        ));
        self.key = Some((terrain.clone(), resolution));
        self.mesh = Some(m.clone());
        m
    }
}

/// The local origin of `terrain`'s scenes: the area's centre at the lowest height.
pub fn mesh_origin(terrain: &Terrain) -> [f64; 3] {
    let ab = terrain.area.bbox();
    let (zmin, _) = height_bounds(&terrain.surface);
    [0.5 * (ab[0] + ab[2]), 0.5 * (ab[1] + ab[3]), zmin]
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

/// The control heights bound the surface (convex hull property).
pub fn height_bounds(s: &Surface) -> (f64, f64) {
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
