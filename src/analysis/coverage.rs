//! What each photo sees of the terrain, on a grid over the survey area.
//!
//! Every photo is a pinhole camera at its air point looking along its optical
//! axis ([`crate::plan::gimbal::camera_frame`]). A grid cell's surface point is
//! seen by a photo when it projects inside the image, faces the camera, and
//! the straight ray from the air point to it stays above the surface
//! (occlusion by the terrain itself, marched at half a DEM cell).
//!
//! Speed: each photo tests only the cells inside the plan-view bounding box of
//! its footprint, found by casting the rays through the image's corners and
//! edge midpoints onto the terrain, so the cost is the sum of the footprints'
//! areas, not photos × cells.

use glam::DVec3;

use crate::plan::gimbal::{camera_frame, CameraFrame};
use crate::plan::side_check::occluded;
use crate::plan::{Plan, Terrain};
use crate::surface::Surface;

use super::AnalysisError;

/// The largest grid we agree to allocate; a finer `--cell` is refused.
pub const MAX_GRID_CELLS: usize = 25_000_000;

/// Default cell size as a fraction of the footprint's smaller side.
pub const DEFAULT_CELL_FRACTION: f64 = 0.1;

/// The most cells a grid of the default cell may have: over it (surveys of
/// tens of km² at a small d) the default cell is coarsened until the grid fits,
/// which keeps the analysis's memory (~50 bytes a cell) and time bounded; the
/// summary names the cell, and `--cell` still sets any size up to [`MAX_GRID_CELLS`].
pub const DEFAULT_MAX_GRID_CELLS: usize = 4_000_000;

/// The cell [`DEFAULT_CELL_FRACTION`] of the footprint gives, before any coarsening.
pub fn default_cell(plan: &Plan) -> f64 {
    let p = plan.params();
    DEFAULT_CELL_FRACTION * p.footprint_width().min(p.footprint_length()).max(1e-3)
}

/// A regular north-up grid: cell (col, row) spans
/// `[x_min + col·cell, x_min + (col+1)·cell] × [y_max − (row+1)·cell, y_max − row·cell]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GridGeom {
    /// West edge of column 0.
    pub x_min: f64,
    /// North edge of row 0.
    pub y_max: f64,
    pub cell_m: f64,
    pub cols: usize,
    pub rows: usize,
}

impl GridGeom {
    /// Planar centre of cell `(col, row)`.
    pub fn centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.x_min + (col as f64 + 0.5) * self.cell_m,
            self.y_max - (row as f64 + 0.5) * self.cell_m,
        ]
    }

    /// The cell containing planar (x, y), if any.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = ((x - self.x_min) / self.cell_m).floor();
        let r = ((self.y_max - y) / self.cell_m).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then_some((c as usize, r as usize))
    }

    /// Column and row ranges `[c0, r0, c1, r1]` (inclusive) of the cells
    /// meeting the planar box `[xmin, ymin, xmax, ymax]`, or None if it misses the grid.
    pub fn cells_in(&self, bb: [f64; 4]) -> Option<[usize; 4]> {
        let c0 = ((bb[0] - self.x_min) / self.cell_m).floor().max(0.0);
        let c1 = ((bb[2] - self.x_min) / self.cell_m).floor();
        let r0 = ((self.y_max - bb[3]) / self.cell_m).floor().max(0.0);
        let r1 = ((self.y_max - bb[1]) / self.cell_m).floor();
        if !(c1 >= c0 && r1 >= r0) || c0 >= self.cols as f64 || r0 >= self.rows as f64 {
            return None;
        }
        let c1 = c1.min(self.cols as f64 - 1.0);
        let r1 = r1.min(self.rows as f64 - 1.0);
        Some([c0 as usize, r0 as usize, c1 as usize, r1 as usize])
    }

    pub fn len(&self) -> usize {
        self.cols * self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Options of the coverage analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverageOptions {
    /// Grid cell size, metres; None: [`DEFAULT_CELL_FRACTION`] of the footprint.
    pub cell_m: Option<f64>,
    /// Test occlusion by the terrain (off only to compare with the image-only test).
    pub occlusion: bool,
    /// Threads for the per-photo work; 0: the machine's (up to 8) once there
    /// are 200 photos or more. The grid is the same on any count.
    pub threads: usize,
    /// With `cell_m` None: the most cells before the default cell is coarsened
    /// ([`DEFAULT_MAX_GRID_CELLS`]).
    pub max_default_cells: usize,
}

impl Default for CoverageOptions {
    fn default() -> Self {
        CoverageOptions {
            cell_m: None,
            occlusion: true,
            threads: 0,
            max_default_cells: DEFAULT_MAX_GRID_CELLS,
        }
    }
}

/// Per-cell results. Cells outside the surface have `z` = NaN and are never seen.
#[derive(Debug, Clone, PartialEq)]
pub struct CoverageGrid {
    pub geom: GridGeom,
    /// Cell centre inside the survey polygon (the cells the statistics count).
    pub inside: Vec<bool>,
    /// Surface height at the cell centre.
    pub z: Vec<f64>,
    /// Number of photos that see the cell.
    pub count: Vec<u16>,
    /// GSD of the best (finest) photo, cm/px; NaN where unseen.
    pub gsd_cm: Vec<f32>,
    /// The smallest angle between a view ray of a photo that sees the cell and
    /// the surface normal (the most frontal view), degrees; NaN where unseen.
    pub view_angle_deg: Vec<f32>,
    /// For each photo (waypoint index), the cells it sees, ascending.
    pub seen: Vec<Vec<u32>>,
}

/// One photo's camera, precomputed.
struct Shot {
    o: DVec3,
    f: CameraFrame,
}

/// Computes what every photo of `plan` sees of `terrain`.
pub fn compute(
    terrain: &Terrain,
    plan: &Plan,
    opts: &CoverageOptions,
) -> Result<CoverageGrid, AnalysisError> {
    let params = plan.params();
    let (w, l) = (params.footprint_width(), params.footprint_length());
    let cell_m = opts.cell_m.unwrap_or_else(|| default_cell(plan));
    if !(cell_m.is_finite() && cell_m > 0.0) {
        return Err(AnalysisError::Option {
            param: "cell_m",
            msg: format!("must be a positive number of metres, got {cell_m}"),
        });
    }
    if plan.waypoints.is_empty() {
        return Err(AnalysisError::Empty);
    }
    let surface = &terrain.surface;
    let geom = if opts.cell_m.is_some() {
        grid_geom(terrain, plan, cell_m, w.hypot(l))?
    } else {
        default_geom(
            terrain,
            plan,
            cell_m,
            w.hypot(l),
            opts.max_default_cells.max(1),
        )?
    };
    let cell_m = geom.cell_m;
    let n = geom.len();
    // Photos are independent: each chunk of them runs on its own thread and
    // the hits are merged in photo order, so the grid is the same on any
    // thread count.
    let threads = match opts.threads {
        0 if plan.waypoints.len() >= 200 => crate::plan::par::default_threads(),
        0 => 1,
        t => t,
    };
    let grid_stage = crate::progress::Stage::new("coverage grid", geom.rows as u64);
    let rows: Vec<usize> = (0..geom.rows).collect();
    let mut inside = Vec::with_capacity(n);
    let mut z = Vec::with_capacity(n);
    let mut normal = Vec::with_capacity(n);
    for chunk in crate::plan::par::map_chunks(&rows, threads, |rs| {
        let mut out = Vec::with_capacity(rs.len() * geom.cols);
        for &r in rs {
            for c in 0..geom.cols {
                let q = geom.centre(c, r);
                out.push(match surface.at_xy(q[0], q[1]) {
                    Some(sp) => (terrain.region.contains(q), sp.p.z, sp.normal()),
                    None => (false, f64::NAN, DVec3::ZERO),
                });
            }
            grid_stage.inc(1);
        }
        out
    }) {
        for (i, h, nv) in chunk {
            inside.push(i);
            z.push(h);
            normal.push(nv);
        }
    }
    drop(grid_stage);
    let photo_stage = crate::progress::Stage::new("coverage", plan.waypoints.len() as u64);
    let cam = &params.camera;
    let [tx, ty] = cam.half_fov_tan();
    // Coarser pixel pitch over focal length: GSD = depth · this on a plane
    // facing the camera, the same convention as `Camera::gsd_cm`.
    let pitch_over_f = (cam.sensor_width_mm / cam.image_width_px as f64)
        .max(cam.sensor_height_mm / cam.image_height_px as f64)
        / cam.focal_length_mm;
    let step = march_step(terrain);
    // Every ray runs from an air point to a grid cell, so it stays in their
    // bounding box (convex), and one slope bound there serves all rays.
    let (slope_box, slope) = {
        let mut bb = [
            geom.x_min,
            geom.y_max - geom.rows as f64 * geom.cell_m,
            geom.x_min + geom.cols as f64 * geom.cell_m,
            geom.y_max,
        ];
        for w in &plan.waypoints {
            bb = [
                bb[0].min(w.air[0]),
                bb[1].min(w.air[1]),
                bb[2].max(w.air[0]),
                bb[3].max(w.air[1]),
            ];
        }
        (bb, surface.slope_bound(bb))
    };
    // What one photo sees: (cell, GSD cm/px, view angle °) per visible cell.
    let sees = |wp: &crate::plan::Waypoint| -> Vec<(u32, f32, f32)> {
        let shot = Shot {
            o: wp.air.into(),
            f: camera_frame(wp.heading_deg, wp.gimbal_pitch_deg, wp.gimbal_roll_deg),
        };
        let bb = footprint_bbox(
            surface,
            &shot,
            wp.footprint,
            [tx, ty],
            step,
            params.distance_m,
            cell_m,
            Some((slope_box, slope)),
        );
        photo_stage.inc(1);
        let mut mine = Vec::new();
        let Some([c0, r0, c1, r1]) = geom.cells_in(bb) else {
            return mine;
        };
        for r in r0..=r1 {
            for c in c0..=c1 {
                let k = r * geom.cols + c;
                if z[k].is_nan() {
                    continue;
                }
                let q = geom.centre(c, r);
                let p = DVec3::new(q[0], q[1], z[k]);
                let ray = p - shot.o;
                let Some((depth, q)) = shot.f.image(ray, [tx, ty]) else {
                    continue;
                };
                if q.x.abs() > 1.0 || q.y.abs() > 1.0 {
                    continue;
                }
                let range = ray.length();
                let cos_theta = -ray.dot(normal[k]) / range;
                if cos_theta <= 0.0 {
                    continue; // the back of the terrain
                }
                if opts.occlusion && occluded(surface, shot.o, ray, range, step, slope) {
                    continue;
                }
                let cos_phi = depth / range;
                let g = (pitch_over_f * depth * (cos_phi / cos_theta).sqrt() * 100.0) as f32;
                let a = cos_theta.min(1.0).acos().to_degrees() as f32;
                mine.push((k as u32, g, a));
            }
        }
        mine
    };
    let hits = crate::plan::par::map_chunks(&plan.waypoints, threads, |wps| {
        wps.iter().map(&sees).collect::<Vec<_>>()
    });
    drop(photo_stage);
    let mut count = vec![0u16; n];
    let mut gsd = vec![f32::NAN; n];
    let mut angle = vec![f32::NAN; n];
    let mut seen = Vec::with_capacity(plan.waypoints.len());
    for photo in hits.into_iter().flatten() {
        let mut mine = Vec::with_capacity(photo.len());
        for (k, g, a) in photo {
            let k = k as usize;
            count[k] = count[k].saturating_add(1);
            if gsd[k].is_nan() || g < gsd[k] {
                gsd[k] = g;
            }
            if angle[k].is_nan() || a < angle[k] {
                angle[k] = a;
            }
            mine.push(k as u32);
        }
        seen.push(mine);
    }
    Ok(CoverageGrid {
        geom,
        inside,
        z,
        count,
        gsd_cm: gsd,
        view_angle_deg: angle,
        seen,
    })
}

/// The grid: the area's bounding box grown by a footprint diagonal (so whole
/// footprints of edge photos are measured, for the overlaps), clipped to the surface.
fn grid_geom(
    terrain: &Terrain,
    plan: &Plan,
    cell_m: f64,
    diag: f64,
) -> Result<GridGeom, AnalysisError> {
    let b = terrain.region.bbox();
    let dom = terrain.surface.domain_xy();
    let mut ext = [b[0] - diag, b[1] - diag, b[2] + diag, b[3] + diag];
    for w in &plan.waypoints {
        ext[0] = ext[0].min(w.footprint[0] - diag);
        ext[1] = ext[1].min(w.footprint[1] - diag);
        ext[2] = ext[2].max(w.footprint[0] + diag);
        ext[3] = ext[3].max(w.footprint[1] + diag);
    }
    // Snap to the cell size from the area's south-west corner, so grids of one
    // area line up between runs.
    let snap_lo = |v: f64, o: f64| o + ((v - o) / cell_m).floor() * cell_m;
    let x_min = snap_lo(ext[0].max(dom[0]), b[0]);
    let y_min = snap_lo(ext[1].max(dom[1]), b[1]);
    let cols = ((ext[2].min(dom[2]) - x_min) / cell_m).ceil().max(1.0);
    let rows = ((ext[3].min(dom[3]) - y_min) / cell_m).ceil().max(1.0);
    if cols * rows > MAX_GRID_CELLS as f64 {
        return Err(AnalysisError::Option {
            param: "cell_m",
            msg: format!(
                "a {cell_m} m cell makes a {cols}×{rows} grid, over the limit of {MAX_GRID_CELLS} cells; use a larger cell"
            ),
        });
    }
    Ok(GridGeom {
        x_min,
        y_max: y_min + rows * cell_m,
        cell_m,
        cols: cols as usize,
        rows: rows as usize,
    })
}

/// The grid of the default cell, coarsened (by the square root of the excess,
/// so in one or two steps) while it has over `max_cells` cells.
fn default_geom(
    terrain: &Terrain,
    plan: &Plan,
    cell_m: f64,
    diag: f64,
    max_cells: usize,
) -> Result<GridGeom, AnalysisError> {
    let mut c = cell_m;
    for _ in 0..60 {
        match grid_geom(terrain, plan, c, diag) {
            Ok(g) if g.len() <= max_cells => return Ok(g),
            Ok(g) => c *= (g.len() as f64 / max_cells as f64).sqrt() * 1.001,
            Err(_) => c *= 2.0,
        }
    }
    grid_geom(terrain, plan, c, diag)
}

/// The ray-marching step is the terrain's (the planner's clearance step uses it too).
pub use crate::plan::terrain::march_step;

/// Plan-view bounding box `[xmin, ymin, xmax, ymax]` of a photo's footprint:
/// the rays through the image's corners and edge midpoints cast onto the
/// terrain, grown by 15 % and a cell for the bulge of curved terrain between them.
/// `bound`: the slope bound the casts may skip by ([`Surface::first_hit_bounded`]).
#[allow(clippy::too_many_arguments)]
fn footprint_bbox(
    surface: &Surface,
    shot: &Shot,
    centre: [f64; 3],
    tan: [f64; 2],
    step: f64,
    d: f64,
    cell_m: f64,
    bound: Option<([f64; 4], [f64; 2])>,
) -> [f64; 4] {
    // The footprint centre is inside by construction.
    let mut bb = [centre[0], centre[1], centre[0], centre[1]];
    for (a, b) in crate::plan::camera::RIM {
        let f = &shot.f;
        let dir = f.axis + a * tan[0] * f.right + b * tan[1] * f.up;
        let hit = surface.first_hit_bounded(
            shot.o,
            dir,
            step.min(0.25 * d),
            20.0 * d,
            0.2 * cell_m,
            bound,
        );
        bb[0] = bb[0].min(hit.x);
        bb[1] = bb[1].min(hit.y);
        bb[2] = bb[2].max(hit.x);
        bb[3] = bb[3].max(hit.y);
    }
    let gx = 0.15 * (bb[2] - bb[0]) + cell_m;
    let gy = 0.15 * (bb[3] - bb[1]) + cell_m;
    [bb[0] - gx, bb[1] - gy, bb[2] + gx, bb[3] + gy]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ridges between camera and ground, so many rays are occluded.
    fn ridges() -> Surface {
        let n = 60usize;
        let xs: Vec<f64> = (0..n).map(|i| 2.0 * i as f64).collect();
        let ys = xs.clone();
        let mut z = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64, j as f64);
                z[i * n + j] = 8.0 * (0.5 * x).sin().abs() + 3.0 * (0.3 * y).cos();
            }
        }
        Surface::from_control(xs, ys, z, [3, 3]).unwrap()
    }

    #[test]
    fn skipping_samples_gives_the_plain_march_answer() {
        let s = ridges();
        let step = 1.0;
        let slope = s.slope_bound(s.domain_xy());
        let (mut hidden, mut total) = (0, 0);
        for k in 0..3000 {
            let fx = (k as f64 * 0.618_034).fract();
            let fy = (k as f64 * 0.414_214).fract();
            let (x, y) = (5.0 + 100.0 * fx, 5.0 + 100.0 * fy);
            let Some(h) = s.height_at(x, y) else { continue };
            let o = DVec3::new(60.0 + 10.0 * fy, 60.0 - 10.0 * fx, 14.0 + 30.0 * fx);
            let ray = DVec3::new(x, y, h) - o;
            let range = ray.length();
            let plain = occluded(&s, o, ray, range, step, [f64::INFINITY; 2]);
            assert_eq!(occluded(&s, o, ray, range, step, slope), plain, "ray {k}");
            hidden += plain as usize;
            total += 1;
        }
        // Both answers occur, so the comparison means something.
        assert!(
            hidden > total / 10 && hidden < total * 9 / 10,
            "{hidden}/{total}"
        );
    }

    #[test]
    fn bounded_casts_hit_where_the_plain_march_hits() {
        // Casts from above the ridges in every direction, some leaving the
        // bound's box or the domain before they land: bit for bit the same
        // first hits, with a bound over the whole domain and over part of it.
        let s = ridges();
        let whole = s.domain_xy();
        let part = [20.0, 30.0, 90.0, 100.0];
        let (mut left, mut hit) = (0, 0);
        for k in 0..3000 {
            let fx = (k as f64 * 0.618_034).fract();
            let fy = (k as f64 * 0.414_214).fract();
            let o = DVec3::new(10.0 + 100.0 * fx, 10.0 + 100.0 * fy, 15.0 + 40.0 * fy);
            let a = std::f64::consts::TAU * fx * 7.0;
            let dir = DVec3::new(a.cos(), a.sin(), -0.2 - 2.0 * fy);
            let plain = s.first_hit(o, dir, 0.7, 200.0, 0.01);
            for bb in [whole, part] {
                let b = Some((bb, s.slope_bound(bb)));
                let fast = s.first_hit_bounded(o, dir, 0.7, 200.0, 0.01, b);
                assert_eq!(fast.to_array(), plain.to_array(), "ray {k}, box {bb:?}");
            }
            match s.height_at(plain.x, plain.y) {
                Some(h) if (plain.z - h).abs() < 0.05 => hit += 1,
                _ => left += 1,
            }
        }
        // Both kinds of ray occur: landing ones and ones that leave.
        assert!(hit > 300 && left > 300, "{hit} hit, {left} left");
    }
}
