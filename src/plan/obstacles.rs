//! The obstacle surface (`--obstacles DSM`): a surface model with trees and
//! buildings, which clearance and the AGL limit are measured against (with
//! the terrain), while the camera keeps aiming at the DEM's surface.
//!
//! The DSM is kept at its own resolution, cropped to the terrain's window: a
//! 1 m DSM over a 30 m DEM keeps a 25 m tree block whole. A DSM in another
//! CRS is resampled once into the planning CRS at about its native spacing,
//! each new post taking the *highest* of the four DSM posts around it, so
//! resampling never lowers an obstacle.
//!
//! A lookup is the highest of the four posts around the point, not their
//! bilinear blend: between posts the top of a mast or a roof edge is unknown,
//! and a blend can read a one-post mast at a quarter of its height. This
//! over-reads by at most one DSM cell sideways, a margin on the safe side.
//! Outside the DSM, or next to one of its nodata posts, the obstacle height is
//! unknown ([`Obstacles::height_at`] gives None): the clearance check refuses
//! a path that crosses such a place rather than assume nothing stands there.

use serde::{Deserialize, Serialize};

use super::PlanError;
use crate::dem::{Dem, Grid, NodeRange};
use crate::geo::crs::Transformer;
use crate::geo::Crs;

/// The most posts a resampled obstacle grid may have (a 0.2 m DSM over a
/// 1.4 km window): past it the user is asked to coarsen the DSM.
pub const MAX_OBSTACLE_POSTS: usize = 50_000_000;

/// What the plan JSON and the summary say about the obstacle surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleInfo {
    /// The DSM file as given.
    pub path: String,
    /// Its own CRS.
    pub crs: Crs,
    /// Post spacing in the planning CRS, metres.
    pub cell_m: [f64; 2],
    /// Whether it was resampled into the planning CRS (another CRS).
    pub resampled: bool,
}

/// A DSM ready for lookups in the planning CRS.
#[derive(Debug, Clone)]
pub struct Obstacles {
    /// Posts in the planning CRS (NaN: unknown).
    pub grid: Dem,
    pub info: ObstacleInfo,
}

impl Obstacles {
    /// The DSM `dsm` over `window` ([xmin, ymin, xmax, ymax] in `crs`, the
    /// planning CRS): cropped when in that CRS, else resampled.
    pub fn build(dsm: &Dem, crs: &Crs, window: [f64; 4]) -> Result<Obstacles, PlanError> {
        let (grid, resampled) = if dsm.crs == *crs {
            (crop(dsm, window)?, false)
        } else {
            (resample(dsm, crs, window)?, true)
        };
        Ok(Obstacles {
            info: ObstacleInfo {
                path: dsm.source.clone(),
                crs: dsm.crs.clone(),
                cell_m: [grid.dx, grid.dy],
                resampled,
            },
            grid,
        })
    }

    /// The obstacle height at planar (x, y): the highest of the four posts
    /// around it; None outside the grid or next to a nodata post.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        highest_around(&self.grid, x, y)
    }

    /// The finer post spacing, metres.
    pub fn cell(&self) -> f64 {
        self.grid.dx.min(self.grid.dy)
    }
}

/// The most columns [`columns`] gives (it coarsens its spacing to stay under).
pub const MAX_COLUMNS: usize = 40_000;

/// Vertical columns (ground point, obstacle top), planning CRS, where the
/// obstacle surface stands more than `min_m` above the terrain, on a grid
/// over the survey area and `margin_m` around it, at the DSM's spacing or
/// coarser (at most [`MAX_COLUMNS`]). For drawing the obstacles layer.
pub fn columns(terrain: &super::Terrain, margin_m: f64, min_m: f64) -> Vec<[[f64; 3]; 2]> {
    let Some(o) = &terrain.obstacles else {
        return Vec::new();
    };
    let b = terrain.area.bbox();
    let (x0, y0) = (b[0] - margin_m, b[1] - margin_m);
    let (w, h) = (b[2] - b[0] + 2.0 * margin_m, b[3] - b[1] + 2.0 * margin_m);
    let step = o.cell().max((w * h / MAX_COLUMNS as f64).sqrt());
    let (nx, ny) = ((w / step) as usize + 1, (h / step) as usize + 1);
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = (x0 + i as f64 * step, y0 + j as f64 * step);
            let (Some(top), Some(g)) = (o.height_at(x, y), terrain.surface.height_at(x, y)) else {
                continue;
            };
            let g = terrain.dem_height_at(x, y).map_or(g, |d| d.max(g));
            if top - g > min_m {
                out.push([[x, y, g], [x, y, top]]);
            }
        }
    }
    out
}

fn uncovered(dsm: &Dem, window: [f64; 4]) -> PlanError {
    PlanError::Obstacles {
        dsm: dsm.source.clone(),
        msg: format!(
            "it does not meet the terrain around the survey area, [{:.1}, {:.1}]–[{:.1}, {:.1}]; is this the DSM of that place, and is its CRS ({}) right?",
            window[0], window[1], window[2], window[3], dsm.crs
        ),
    }
}

/// The posts of a grid `g` that [`crop`] keeps over `window` (one post
/// each side of it), and `extra` more posts each side; clamped to the grid.
pub(super) fn posts_around(g: &Grid, window: [f64; 4], extra: f64) -> NodeRange {
    let col = |x: f64| ((x - g.x0) / g.dx).floor();
    let row = |y: f64| ((g.y0 - y) / g.dy).floor();
    let cc = |v: f64| v.clamp(0.0, g.cols as f64) as usize;
    let cr = |v: f64| v.clamp(0.0, g.rows as f64) as usize;
    NodeRange {
        c0: cc(col(window[0]) - 1.0 - extra),
        c1: cc(col(window[2]) + 2.0 + extra),
        r0: cr(row(window[3]) - 1.0 - extra),
        r1: cr(row(window[1]) + 2.0 + extra),
    }
}

/// The DSM's posts over `window` (plus one post each side), in its own CRS.
fn crop(dsm: &Dem, window: [f64; 4]) -> Result<Dem, PlanError> {
    let b = dsm.bounds();
    if window[2] < b[0] || window[0] > b[2] || window[3] < b[1] || window[1] > b[3] {
        return Err(uncovered(dsm, window));
    }
    let NodeRange { c0, r0, c1, r1 } = posts_around(&dsm.grid(), window, 0.0);
    dsm.crop(c0, r0, c1, r1).map_err(|e| PlanError::Obstacles {
        dsm: dsm.source.clone(),
        msg: e.to_string(),
    })
}

/// The DSM resampled into `crs` over the part of `window` it covers, at about
/// its native spacing, each post the highest of the four DSM posts around it.
fn resample(dsm: &Dem, crs: &Crs, window: [f64; 4]) -> Result<Dem, PlanError> {
    let fail = |msg: String| PlanError::Obstacles {
        dsm: dsm.source.clone(),
        msg,
    };
    let geo = |e: crate::geo::GeoError| fail(format!("bringing it into {crs}: {e}"));
    let fwd = Transformer::new(&dsm.crs, crs).map_err(geo)?;
    let inv = Transformer::new(crs, &dsm.crs).map_err(geo)?;
    // The DSM's extent in the planning CRS: its boundary, sampled.
    let b = dsm.bounds();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for k in 0..=32 {
        let t = k as f64 / 32.0;
        let (x, y) = (b[0] + t * (b[2] - b[0]), b[1] + t * (b[3] - b[1]));
        for (px, py) in [(x, b[1]), (x, b[3]), (b[0], y), (b[2], y)] {
            if let Ok(p) = fwd.convert(px, py) {
                lo = [lo[0].min(p[0]), lo[1].min(p[1])];
                hi = [hi[0].max(p[0]), hi[1].max(p[1])];
            }
        }
    }
    let w = [
        window[0].max(lo[0]),
        window[1].max(lo[1]),
        window[2].min(hi[0]),
        window[3].min(hi[1]),
    ];
    if !(w[0] < w[2] && w[1] < w[3]) {
        return Err(uncovered(dsm, window));
    }
    // Native spacing in metres: one post step at the middle of the window.
    let mid = inv
        .convert(0.5 * (w[0] + w[2]), 0.5 * (w[1] + w[3]))
        .map_err(geo)?;
    let at = |x: f64, y: f64| fwd.convert(x, y).map_err(geo);
    let p0 = at(mid[0], mid[1])?;
    let px = at(mid[0] + dsm.dx, mid[1])?;
    let py = at(mid[0], mid[1] + dsm.dy)?;
    let dist = |p: [f64; 2]| (p[0] - p0[0]).hypot(p[1] - p0[1]);
    let cell = dist(px).min(dist(py));
    if !(cell.is_finite() && cell > 0.0) {
        return Err(fail(format!(
            "cannot find its post spacing in metres from ({}, {})",
            dsm.dx, dsm.dy
        )));
    }
    let cols = ((w[2] - w[0]) / cell).floor() as usize + 1;
    let rows = ((w[3] - w[1]) / cell).floor() as usize + 1;
    if cols < 2 || rows < 2 {
        return Err(uncovered(dsm, window));
    }
    if cols.saturating_mul(rows) > MAX_OBSTACLE_POSTS {
        return Err(fail(format!(
            "resampled at its {cell:.2} m spacing over the terrain's window it makes {cols}×{rows} posts, over the limit of {MAX_OBSTACLE_POSTS}; coarsen it or crop it to the survey first (gdalwarp -tr, -te)"
        )));
    }
    let mut z = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        let y = w[3] - r as f64 * cell;
        for c in 0..cols {
            let x = w[0] + c as f64 * cell;
            let v = match inv.convert(x, y) {
                Ok(p) => highest_around(dsm, p[0], p[1]).unwrap_or(f64::NAN),
                Err(_) => f64::NAN,
            };
            z.push(v);
        }
    }
    Dem::new(
        dsm.source.clone(),
        crs.clone(),
        cols,
        rows,
        w[0],
        w[3],
        cell,
        cell,
        z,
    )
    .map_err(|e| fail(e.to_string()))
}

/// The highest of the four posts of `g` around (x, y) (in `g`'s CRS); None
/// outside the posts or when one of the four is nodata.
fn highest_around(g: &Dem, x: f64, y: f64) -> Option<f64> {
    let fc = (x - g.x0) / g.dx;
    let fr = (g.y0 - y) / g.dy;
    let (cmax, rmax) = ((g.cols - 1) as f64, (g.rows - 1) as f64);
    if !(fc >= 0.0 && fr >= 0.0 && fc <= cmax && fr <= rmax) {
        return None;
    }
    let c0 = (fc.floor() as usize).min(g.cols - 2);
    let r0 = (fr.floor() as usize).min(g.rows - 2);
    let v = [
        g.at(c0, r0),
        g.at(c0 + 1, r0),
        g.at(c0, r0 + 1),
        g.at(c0 + 1, r0 + 1),
    ];
    if v.iter().any(|z| !z.is_finite()) {
        return None;
    }
    Some(v.into_iter().fold(f64::NEG_INFINITY, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(crs: Crs, x0: f64, y0: f64, cell: f64, n: usize, f: impl Fn(f64, f64) -> f64) -> Dem {
        let mut z = Vec::new();
        for r in 0..n {
            for c in 0..n {
                z.push(f(x0 + c as f64 * cell, y0 - r as f64 * cell));
            }
        }
        Dem::new("dsm", crs, n, n, x0, y0, cell, cell, z).unwrap()
    }

    #[test]
    fn a_one_post_mast_reads_its_full_height_around_it() {
        let g = grid(Crs::Local, 0.0, 10.0, 1.0, 11, |x, y| {
            if x == 5.0 && y == 5.0 {
                40.0
            } else {
                0.0
            }
        });
        let o = Obstacles::build(&g, &Crs::Local, [0.0, 0.0, 10.0, 10.0]).unwrap();
        assert_eq!(o.height_at(5.3, 4.6), Some(40.0));
        assert_eq!(o.height_at(4.1, 5.9), Some(40.0));
        assert_eq!(o.height_at(2.5, 2.5), Some(0.0));
        assert_eq!(o.height_at(-0.5, 2.5), None);
    }

    #[test]
    fn nodata_next_to_a_point_makes_it_unknown() {
        let g = grid(Crs::Local, 0.0, 10.0, 1.0, 11, |x, _| {
            if x == 3.0 {
                f64::NAN
            } else {
                1.0
            }
        });
        let o = Obstacles::build(&g, &Crs::Local, [0.0, 0.0, 10.0, 10.0]).unwrap();
        assert_eq!(o.height_at(2.5, 5.0), None);
        assert_eq!(o.height_at(3.5, 5.0), None);
        assert_eq!(o.height_at(6.5, 5.0), Some(1.0));
    }

    #[test]
    fn a_dsm_elsewhere_is_refused() {
        let g = grid(Crs::Local, 1000.0, 1010.0, 1.0, 11, |_, _| 1.0);
        let e = Obstacles::build(&g, &Crs::Local, [0.0, 0.0, 10.0, 10.0]).unwrap_err();
        assert!(e.to_string().contains("does not meet"), "{e}");
    }

    #[test]
    fn a_lonlat_dsm_resampled_to_utm_keeps_its_block_height() {
        // ~1 m posts in lon/lat near Big Tujunga, a 20 m block in the middle.
        let (lon0, lat0, d) = (-118.28, 34.375, 1e-5);
        let g = grid(Crs::Epsg(4326), lon0, lat0, d, 200, |lon, lat| {
            let inside = (lon - (lon0 + 100.0 * d)).abs() < 10.0 * d
                && (lat - (lat0 - 100.0 * d)).abs() < 10.0 * d;
            1000.0 + if inside { 20.0 } else { 0.0 }
        });
        let utm = Crs::Epsg(32611);
        let c = crate::geo::crs::from_lonlat(&utm, lon0 + 100.0 * d, lat0 - 100.0 * d).unwrap();
        let win = [c[0] - 50.0, c[1] - 50.0, c[0] + 50.0, c[1] + 50.0];
        let o = Obstacles::build(&g, &utm, win).unwrap();
        assert!(o.info.resampled);
        assert!(o.cell() > 0.8 && o.cell() < 1.0, "{}", o.cell());
        assert_eq!(o.height_at(c[0], c[1]), Some(1020.0));
        assert_eq!(o.height_at(c[0] + 40.0, c[1]), Some(1000.0));
    }

    #[test]
    fn the_terrain_clears_from_the_canopy_and_limits_agl_from_the_ground() {
        use crate::geo::Polygon;
        use crate::plan::Terrain;
        let dem = Dem::from_fn(41, 41, 5.0, |x, _| 100.0 + 0.1 * x).unwrap();
        let area = Polygon::new(vec![
            [60.0, 60.0],
            [140.0, 60.0],
            [140.0, 140.0],
            [60.0, 140.0],
        ])
        .unwrap();
        let bare = Terrain::build(&dem, area, Default::default()).unwrap();
        // A 1 m DSM over the middle: the ground plus a 25 m block at x, y in [95, 105].
        let dsm = grid(Crs::Local, 40.0, 160.0, 1.0, 121, |x, y| {
            let block = (95.0..=105.0).contains(&x) && (95.0..=105.0).contains(&y);
            100.0 + 0.1 * x + if block { 25.0 } else { 0.0 }
        });
        let t = bare.clone().with_obstacles(&dsm).unwrap();
        let [lo0, hi0] = bare.ground_range(100.0, 100.0).unwrap();
        let [lo, hi] = t.ground_range(100.0, 100.0).unwrap();
        assert!(
            (hi - (110.0 + 25.0)).abs() < 0.2,
            "clearance from the tree top: {hi}"
        );
        assert_eq!(lo, lo0, "AGL from the bare ground");
        assert!(hi > hi0 + 24.0);
        // Away from the block the DSM is the ground: no change.
        let [_, hi_off] = t.ground_range(70.0, 70.0).unwrap();
        assert!((hi_off - bare.ground_range(70.0, 70.0).unwrap()[1]).abs() < 0.2);
        // Outside the DSM (but on the DEM): unknown, not bare terrain.
        assert!(bare.ground_range(20.0, 100.0).is_some());
        assert_eq!(t.ground_range(20.0, 100.0), None);
        assert!(!t.obstacle_known(20.0, 100.0));
        assert!(t.clearance_step() <= 1.0);
    }

    #[test]
    fn a_nodata_hole_under_the_path_fails_the_clearance_check() {
        use crate::analysis::clearance::{self, ClearanceOptions};
        use crate::geo::{GeoError, Polygon};
        use crate::plan::{PlanParams, Terrain};
        let dem = Dem::from_fn(61, 61, 5.0, |x, y| 100.0 + 0.05 * x + 0.02 * y).unwrap();
        let area = Polygon::new(vec![
            [80.0, 80.0],
            [220.0, 80.0],
            [220.0, 220.0],
            [80.0, 220.0],
        ])
        .unwrap();
        let bare = Terrain::build(&dem, area, Default::default()).unwrap();
        let ground = |x: f64, y: f64| 100.0 + 0.05 * x + 0.02 * y;
        // A 1 m DSM = the ground, with a nodata hole over the area's middle.
        let hole = |x: f64, y: f64| (140.0..=160.0).contains(&x) && (140.0..=160.0).contains(&y);
        let dsm = grid(Crs::Local, 0.0, 300.0, 1.0, 301, |x, y| {
            if hole(x, y) {
                f64::NAN
            } else {
                ground(x, y)
            }
        });
        let params = PlanParams {
            distance_m: 20.0,
            ..Default::default()
        };
        let mut plan = crate::plan::run(&bare, &params).unwrap();
        let ok = clearance::check(&bare, &mut plan.clone(), &ClearanceOptions::default()).unwrap();
        assert!(ok.ok && ok.obstacles.is_none());
        let t = bare.with_obstacles(&dsm).unwrap();
        match clearance::check(&t, &mut plan, &ClearanceOptions::default()) {
            Err(GeoError::ObstaclesUncovered { count, x, y, .. }) => {
                assert!(count > 0);
                assert!(
                    (138.0..=162.0).contains(&x) && (138.0..=162.0).contains(&y),
                    "({x}, {y})"
                );
            }
            other => panic!("expected the hole to be refused, got {other:?}"),
        }
    }
}
