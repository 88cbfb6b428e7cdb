//! Overlap across the seams between cells: is the photo block connected?
//!
//! Each convex cell of a non-convex area has its own lines. Along a seam
//! (a stretch of boundary shared by two cells, [`crate::geo::decompose::seams`])
//! the photos of the two cells must see a common strip, or a reconstruction
//! cannot tie them together. At sample points every half grid cell along each
//! seam (inside the area), we walk across the seam, both ways, while the grid
//! cell under us is seen by at least one photo of each of the two cells; the
//! length walked is the width of the shared strip there. Reported as a
//! fraction of the footprint width w (min and median over the samples), so it
//! compares with the side overlap v.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::coverage::CoverageGrid;
use crate::geo::{decompose, Polygon};
use crate::plan::Plan;

/// The shared strip along the seams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SeamOverlap {
    /// Seams between cells (0 for a convex area).
    pub seams: usize,
    /// Sample points along them.
    pub samples: usize,
    /// Width of the strip both cells' photos see across the seam, as a
    /// fraction of w: the smallest and the median over the samples (absent
    /// without seams). Walks stop at 2w, so values cap near 2.
    pub min: Option<f64>,
    pub median: Option<f64>,
    /// Where the smallest was found (planning CRS).
    pub worst_at: Option<[f64; 2]>,
}

/// Measures the strip along every seam of `plan`'s cells on `grid`.
pub fn measure(plan: &Plan, grid: &CoverageGrid, area: &crate::geo::Region) -> SeamOverlap {
    let cells: Vec<Polygon> = plan
        .cells
        .iter()
        .filter_map(|c| Polygon::new(c.polygon.clone()).ok())
        .collect();
    if cells.len() < 2 || cells.len() != plan.cells.len() {
        return SeamOverlap::default();
    }
    let seams = decompose::seams(&cells);
    if seams.is_empty() {
        return SeamOverlap::default();
    }
    let g = &grid.geom;
    // Per cell, which grid cells its photos see.
    let mut seen_by: Vec<Option<Vec<bool>>> = vec![None; cells.len()];
    let mut mask = |c: usize| {
        if seen_by[c].is_none() {
            let mut m = vec![false; g.len()];
            for (k, w) in plan.waypoints.iter().enumerate() {
                if w.cell == c {
                    for &i in &grid.seen[k] {
                        m[i as usize] = true;
                    }
                }
            }
            seen_by[c] = Some(m);
        }
    };
    for s in &seams {
        mask(s.cells[0]);
        mask(s.cells[1]);
    }
    let w = plan.params.footprint_width_m;
    let step = 0.5 * g.cell_m;
    let both = |a: &[bool], b: &[bool], p: [f64; 2]| {
        g.cell_at(p[0], p[1])
            .is_some_and(|(c, r)| a[r * g.cols + c] && b[r * g.cols + c])
    };
    let mut widths: Vec<(f64, [f64; 2])> = Vec::new();
    for s in &seams {
        let (Some(ma), Some(mb)) = (&seen_by[s.cells[0]], &seen_by[s.cells[1]]) else {
            continue;
        };
        let (a, ab) = (DVec2::from(s.a), DVec2::from(s.b) - DVec2::from(s.a));
        let len = ab.x.hypot(ab.y);
        let t = ab / len;
        let n = t.perp();
        let count = (len / step).floor().max(1.0) as usize;
        for i in 0..count {
            let f = (i as f64 + 0.5) * len / count as f64;
            let q = a + f * t;
            let p = q.to_array();
            if !area.contains(p) {
                continue;
            }
            let mut width = 0.0;
            if both(ma, mb, p) {
                for sgn in [-1.0, 1.0] {
                    let mut x = step;
                    while x <= 2.0 * w && both(ma, mb, (q + sgn * x * n).to_array()) {
                        x += step;
                    }
                    width += x - step;
                }
                width += step;
            }
            widths.push((width / w, p));
        }
    }
    if widths.is_empty() {
        return SeamOverlap {
            seams: seams.len(),
            ..SeamOverlap::default()
        };
    }
    let worst = widths
        .iter()
        .copied()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|x| x.1);
    let mut v: Vec<f64> = widths.iter().map(|x| x.0).collect();
    v.sort_by(f64::total_cmp);
    SeamOverlap {
        seams: seams.len(),
        samples: v.len(),
        min: v.first().copied(),
        median: Some(v[v.len() / 2]),
        worst_at: worst,
    }
}
