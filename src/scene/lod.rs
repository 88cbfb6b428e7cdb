//! The terrain's level of detail: the mesh grid cut into square tiles, each
//! with its triangles at strides 1, 2, 4 and 8 of the grid, and per view the
//! stride that keeps its triangles about a target size on screen, tiles
//! outside the view left out. On a CPU rasteriser the cost of a frame grows
//! with the triangles set up as much as with the pixels shaded: the whole
//! 256² mesh seen from afar is some 120 000 triangles of 2–4 pixels.
//!
//! Neighbouring tiles at different strides do not share their edge's
//! vertices (a T-junction), so each tile hangs a skirt from its inner edges:
//! a vertical strip down to below anything the coarser side can be off by.
//! Tile edges are grid lines, so both tiles' edges lie in one vertical
//! plane and the skirt closes the crack exactly. The mesh's own vertices and
//! indices are kept as they are (picking and draping use them); the LOD adds
//! the skirts' vertices after them and its own index list.

use std::ops::Range;

use super::{Bounds, Mesh, TerrainVertex};

/// Grid cells along a tile's side at stride 1.
pub const TILE_CELLS: usize = 32;
/// The strides of the levels, finest first.
pub const STRIDES: [usize; 4] = [1, 2, 4, 8];

/// One tile: its box (local metres, skirts included) and, per level, its
/// range of [`TerrainLod::indices`].
#[derive(Debug, Clone, PartialEq)]
pub struct Tile {
    pub bounds: Bounds,
    /// Index ranges per level, as [`STRIDES`].
    pub levels: [Range<u32>; 4],
}

/// The tiles of a mesh and their triangles at each level.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TerrainLod {
    /// Vertices added after the mesh's own: the skirts' lowered copies.
    pub skirt_vertices: Vec<TerrainVertex>,
    /// Every tile's triangles at every level, level-major (all tiles at
    /// stride 1, then at 2, ...), so a view that keeps every tile at one
    /// level draws one range.
    pub indices: Vec<u32>,
    pub tiles: Vec<Tile>,
    /// The grid's cell size, metres (the larger of x and y).
    pub cell_m: f32,
}

/// What a view needs to pick levels: the eye, the matrix to clip space, and
/// the pixels per metre at unit distance (half the target's height over the
/// tangent of half the vertical field of view).
pub struct LodView {
    pub eye: [f32; 3],
    pub clip_from_world: glam::Mat4,
    pub px_per_m_at_1m: f32,
    /// The triangle edge aimed at on screen, pixels.
    pub target_px: f32,
}

impl TerrainLod {
    /// The tiles and levels of `mesh` (a regular grid of `mesh.size` vertices, row-major).
    pub fn build(mesh: &Mesh) -> TerrainLod {
        let [nx, ny] = mesh.size;
        if nx < 2 || ny < 2 || mesh.vertices.len() != nx * ny {
            return TerrainLod::default();
        }
        let v = &mesh.vertices;
        let z = |i: usize, j: usize| v[j * nx + i].pos[2];
        let (cx, cy) = (nx - 1, ny - 1);
        let cell_m = {
            let dx = (v[cx].pos[0] - v[0].pos[0]).abs() / cx as f32;
            let dy = (v[cy * nx].pos[1] - v[0].pos[1]).abs() / cy as f32;
            dx.max(dy).max(1e-6)
        };
        let tiles_x = cx.div_ceil(TILE_CELLS);
        let tiles_y = cy.div_ceil(TILE_CELLS);
        let max_stride = STRIDES[STRIDES.len() - 1];
        // One lowered copy of each vertex on an inner tile edge, as deep as
        // the edge can be off within the coarsest stride either side (where
        // a coarser neighbour's edge interpolates), plus a margin.
        let mut skirt_of = vec![u32::MAX; nx * ny];
        let mut skirt_vertices = Vec::new();
        let inner = |k: usize, cells: usize| k.is_multiple_of(TILE_CELLS) && k > 0 && k < cells;
        for j in 0..ny {
            for i in 0..nx {
                let (on_col, on_row) = (inner(i, cx), inner(j, cy));
                if !on_col && !on_row {
                    continue;
                }
                let z0 = z(i, j);
                let mut depth: f32 = 0.0;
                for d in 1..=max_stride {
                    if on_col {
                        if j >= d {
                            depth = depth.max((z0 - z(i, j - d)).abs());
                        }
                        if j + d < ny {
                            depth = depth.max((z0 - z(i, j + d)).abs());
                        }
                    }
                    if on_row {
                        if i >= d {
                            depth = depth.max((z0 - z(i - d, j)).abs());
                        }
                        if i + d < nx {
                            depth = depth.max((z0 - z(i + d, j)).abs());
                        }
                    }
                }
                let mut s = v[j * nx + i];
                s.pos[2] -= depth + 0.05 * cell_m;
                skirt_of[j * nx + i] = (mesh.vertices.len() + skirt_vertices.len()) as u32;
                skirt_vertices.push(s);
            }
        }
        let mut indices = Vec::new();
        let mut ranges = vec![[0u32; 4 * 2]; tiles_x * tiles_y];
        for (l, &s) in STRIDES.iter().enumerate() {
            for ty in 0..tiles_y {
                for tx in 0..tiles_x {
                    let start = indices.len() as u32;
                    let (i0, i1) = (tx * TILE_CELLS, ((tx + 1) * TILE_CELLS).min(cx));
                    let (j0, j1) = (ty * TILE_CELLS, ((ty + 1) * TILE_CELLS).min(cy));
                    let cols = stops(i0, i1, s);
                    let rows = stops(j0, j1, s);
                    let at = |i: usize, j: usize| (j * nx + i) as u32;
                    for w in rows.windows(2) {
                        for u in cols.windows(2) {
                            let (a, b) = (at(u[0], w[0]), at(u[1], w[0]));
                            let (c, d) = (at(u[0], w[1]), at(u[1], w[1]));
                            // Counter-clockwise seen from above, as the mesh.
                            indices.extend_from_slice(&[a, b, d, a, d, c]);
                        }
                    }
                    // The skirts of the inner edges: (edge, its skirt) pairs.
                    let mut strip = |pts: Vec<(usize, usize)>| {
                        for p in pts.windows(2) {
                            let (a, b) = (at(p[0].0, p[0].1), at(p[1].0, p[1].1));
                            let (sa, sb) = (skirt_of[a as usize], skirt_of[b as usize]);
                            indices.extend_from_slice(&[a, sb, b, a, sa, sb]);
                        }
                    };
                    if j0 > 0 {
                        strip(cols.iter().map(|&i| (i, j0)).collect());
                    }
                    if j1 < cy {
                        strip(cols.iter().map(|&i| (i, j1)).collect());
                    }
                    if i0 > 0 {
                        strip(rows.iter().map(|&j| (i0, j)).collect());
                    }
                    if i1 < cx {
                        strip(rows.iter().map(|&j| (i1, j)).collect());
                    }
                    let r = &mut ranges[ty * tiles_x + tx];
                    r[2 * l] = start;
                    r[2 * l + 1] = indices.len() as u32;
                }
            }
        }
        let tiles = (0..tiles_y)
            .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
            .zip(ranges)
            .map(|((tx, ty), r)| {
                let mut b = Bounds::EMPTY;
                for j in ty * TILE_CELLS..=((ty + 1) * TILE_CELLS).min(cy) {
                    for i in tx * TILE_CELLS..=((tx + 1) * TILE_CELLS).min(cx) {
                        b.add(v[j * nx + i].pos);
                        if let Some(s) = skirt_vertices
                            .get((skirt_of[j * nx + i] as usize).wrapping_sub(v.len()))
                        {
                            b.add(s.pos);
                        }
                    }
                }
                Tile {
                    bounds: b,
                    levels: [0, 1, 2, 3].map(|l| r[2 * l]..r[2 * l + 1]),
                }
            })
            .collect();
        TerrainLod {
            skirt_vertices,
            indices,
            tiles,
            cell_m,
        }
    }

    /// The level of each tile seen from `view`: the coarsest whose triangle
    /// edge, at the tile's nearest point to the eye, stays under the target
    /// on screen; None for a tile wholly outside the view.
    pub fn levels(&self, view: &LodView) -> Vec<Option<usize>> {
        self.tiles
            .iter()
            .map(|t| {
                if outside(&t.bounds, &view.clip_from_world) {
                    return None;
                }
                let e = view.eye;
                let d = (0..3)
                    .map(|k| {
                        (t.bounds.min[k] - e[k])
                            .max(e[k] - t.bounds.max[k])
                            .max(0.0)
                    })
                    .map(|x| x * x)
                    .sum::<f32>()
                    .sqrt()
                    .max(1e-3);
                let cell_px = self.cell_m * view.px_per_m_at_1m / d;
                Some(
                    STRIDES
                        .iter()
                        .rposition(|&s| s as f32 * cell_px <= view.target_px)
                        .unwrap_or(0),
                )
            })
            .collect()
    }

    /// The index ranges to draw for `levels` (as [`TerrainLod::levels`]),
    /// level-major and ascending, neighbours merged into one range.
    pub fn ranges(&self, levels: &[Option<usize>]) -> Vec<Range<u32>> {
        let mut out: Vec<Range<u32>> = Vec::new();
        for l in 0..STRIDES.len() {
            for (t, lv) in self.tiles.iter().zip(levels) {
                if *lv != Some(l) {
                    continue;
                }
                let r = t.levels[l].clone();
                match out.last_mut() {
                    Some(last) if last.end == r.start => last.end = r.end,
                    _ => out.push(r),
                }
            }
        }
        out
    }
}

/// Grid lines from `a` to `b` every `s`, `b` always the last.
fn stops(a: usize, b: usize, s: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (a..b).step_by(s.max(1)).collect();
    v.push(b);
    v
}

/// True when all eight corners of `b` lie beyond one clip plane.
fn outside(b: &Bounds, clip_from_world: &glam::Mat4) -> bool {
    let c = b
        .corners()
        .map(|p| *clip_from_world * glam::Vec3::from(p).extend(1.0));
    let all = |f: &dyn Fn(&glam::Vec4) -> bool| c.iter().all(f);
    all(&|q| q.x < -q.w)
        || all(&|q| q.x > q.w)
        || all(&|q| q.y < -q.w)
        || all(&|q| q.y > q.w)
        || all(&|q| q.z < 0.0)
        || all(&|q| q.z > q.w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `n × m` grid of 1 m cells with heights from `f`.
    fn grid(n: usize, m: usize, f: impl Fn(f32, f32) -> f32) -> Mesh {
        let mut vertices = Vec::new();
        for j in 0..m {
            for i in 0..n {
                let (x, y) = (i as f32, j as f32);
                vertices.push(TerrainVertex {
                    pos: [x, y, f(x, y)],
                    normal: [0.0, 0.0, 1.0],
                    colour: [1.0; 4],
                    grid: [x, y],
                });
            }
        }
        Mesh {
            vertices,
            indices: Vec::new(),
            size: [n, m],
            drape: None,
        }
    }

    #[test]
    fn finest_level_is_the_whole_grid_and_coarser_ones_fewer() {
        let m = grid(70, 41, |x, y| (x * 0.3).sin() * 3.0 + y * 0.1);
        let lod = TerrainLod::build(&m);
        assert_eq!(lod.tiles.len(), 3 * 2);
        let tri = |l: usize| -> u32 { lod.tiles.iter().map(|t| t.levels[l].len() as u32).sum() };
        // The grid's own triangles at stride 1, plus two per skirt segment.
        let skirt_segments = 2 * 40 + 69; // two inner columns of 40 cells, one inner row of 69
        assert_eq!(tri(0) / 3, (69 * 40 * 2 + 2 * 2 * skirt_segments) as u32);
        assert!(tri(1) < tri(0) / 2 && tri(2) < tri(1) && tri(3) < tri(2));
        // Every index is a vertex of the mesh or a skirt.
        let n = (m.vertices.len() + lod.skirt_vertices.len()) as u32;
        assert!(lod.indices.iter().all(|&i| i < n));
        // Skirts hang below their edge, at least as far as the edge varies
        // over the coarsest stride.
        assert!(lod.skirt_vertices.iter().all(|s| {
            let top = m.vertices[s.grid[1] as usize * 70 + s.grid[0] as usize].pos[2];
            s.pos[2] < top
        }));
    }

    #[test]
    fn every_grid_cell_is_covered_at_every_level() {
        // Each level's grid triangles (skirts aside) tile the whole domain:
        // their areas in plan sum to the grid's.
        let m = grid(50, 37, |_, _| 0.0);
        let lod = TerrainLod::build(&m);
        let nv = m.vertices.len() as u32;
        for l in 0..STRIDES.len() {
            let mut area = 0.0f64;
            for t in &lod.tiles {
                for tri in
                    lod.indices[t.levels[l].start as usize..t.levels[l].end as usize].chunks(3)
                {
                    if tri.iter().any(|&i| i >= nv) {
                        continue;
                    }
                    let p: Vec<[f32; 3]> =
                        tri.iter().map(|&i| m.vertices[i as usize].pos).collect();
                    let cross = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                        - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
                    assert!(
                        cross > 0.0,
                        "level {l}: a triangle is not counter-clockwise"
                    );
                    area += 0.5 * cross as f64;
                }
            }
            assert!((area - 49.0 * 36.0).abs() < 1e-6, "level {l}: area {area}");
        }
    }

    /// Right-handed view and projection (depth 0 to 1), as render::camera's.
    fn look_at(eye: glam::Vec3, target: glam::Vec3) -> glam::Mat4 {
        let f = (target - eye).normalize();
        let s = f.cross(glam::Vec3::Z).normalize();
        let u = s.cross(f);
        glam::Mat4::from_cols(
            glam::Vec4::new(s.x, u.x, -f.x, 0.0),
            glam::Vec4::new(s.y, u.y, -f.y, 0.0),
            glam::Vec4::new(s.z, u.z, -f.z, 0.0),
            glam::Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
        )
    }

    fn perspective(fov_y: f32, near: f32, far: f32) -> glam::Mat4 {
        let f = 1.0 / (0.5 * fov_y).tan();
        glam::Mat4::from_cols(
            glam::Vec4::new(f, 0.0, 0.0, 0.0),
            glam::Vec4::new(0.0, f, 0.0, 0.0),
            glam::Vec4::new(0.0, 0.0, far / (near - far), -1.0),
            glam::Vec4::new(0.0, 0.0, near * far / (near - far), 0.0),
        )
    }

    #[test]
    fn far_tiles_get_coarser_and_tiles_behind_are_left_out() {
        let m = grid(129, 129, |_, _| 0.0);
        let lod = TerrainLod::build(&m);
        // Low over the south-west corner, looking north-east along the ground.
        let eye = glam::Vec3::new(-5.0, -5.0, 3.0);
        let view = look_at(eye, glam::Vec3::new(64.0, 64.0, 0.0));
        let proj = perspective(40f32.to_radians(), 0.1, 1000.0);
        let lv = LodView {
            eye: eye.to_array(),
            clip_from_world: proj * view,
            px_per_m_at_1m: 360.0 / (20f32.to_radians()).tan(),
            target_px: 60.0,
        };
        let levels = lod.levels(&lv);
        let at = |tx: usize, ty: usize| levels[ty * 4 + tx];
        assert_eq!(at(0, 0), Some(0), "the nearest tile is the finest");
        assert_eq!(
            at(3, 3),
            Some(3),
            "the farthest is the coarsest: {levels:?}"
        );
        // Looking the other way, nothing is in view.
        let back = look_at(eye, glam::Vec3::new(-50.0, -50.0, 0.0));
        let lv = LodView {
            clip_from_world: proj * back,
            ..lv
        };
        assert!(lod.levels(&lv).iter().all(Option::is_none));
        // Ranges: all tiles at level 0 are one run.
        let all0 = vec![Some(0); lod.tiles.len()];
        let r = lod.ranges(&all0);
        assert_eq!(r, vec![0..lod.tiles.last().unwrap().levels[0].end]);
    }
}
