//! Cells that overlap across their seams (issue 10, item 4).
//!
//! The convex cells of a non-convex area are covered one by one. So that the
//! photos of two neighbouring cells overlap along their seam by at least the
//! side overlap (the block stays connected for the reconstruction), each cell
//! is covered as if it reached `v·w/2` past each of its seam edges: the edge's
//! line is moved outward by that much and the cell is the intersection of
//! its edges' half-planes again (still convex). Both cells then cover a strip
//! `v·w/2` deep on the other's side, so the strip both see is at least `v·w`
//! wide; the analysis measures it (`analysis::seams`).

use glam::DVec2;

use super::{PlanParams, Spacing};
use crate::geo::decompose::{self, Seam};
use crate::geo::Polygon;

/// For each cell, for each edge: whether some seam lies on it.
pub fn seam_edges(cells: &[Polygon], seams: &[Seam]) -> Vec<Vec<bool>> {
    let mut out: Vec<Vec<bool>> = cells.iter().map(|c| vec![false; c.len()]).collect();
    for s in seams {
        for (c, e) in s.cells.iter().zip(s.edges) {
            out[*c][e] = true;
        }
    }
    out
}

/// The seams of `cells` (none for a single cell).
pub fn find(cells: &[Polygon]) -> Vec<Seam> {
    if cells.len() < 2 {
        return Vec::new();
    }
    decompose::seams(cells)
}

/// The polygons the lines of each cell cover: with seam overlap on (and the
/// terrain-corrected spacing), each cell grown by `v·w/2` across its seam
/// edges; otherwise the cells themselves.
pub fn covered_cells(cells: &[Polygon], params: &PlanParams) -> Vec<Polygon> {
    let on = params.seam_overlap && matches!(params.spacing, Spacing::TerrainCorrected { .. });
    if !on || cells.len() < 2 {
        return cells.to_vec();
    }
    let delta = seam_depth(params);
    let seams = find(cells);
    let flags = seam_edges(cells, &seams);
    cells
        .iter()
        .zip(&flags)
        .map(|(c, f)| {
            let shift: Vec<f64> = f.iter().map(|&x| if x { delta } else { 0.0 }).collect();
            grow(c, &shift)
        })
        .collect()
}

/// How far a cell is covered past its seams: half the side overlap's width.
pub fn seam_depth(params: &PlanParams) -> f64 {
    0.5 * params.overlap.side * params.footprint_width()
}

/// `cell` with each edge e's line moved outward by `shift[e]` metres, clipped
/// to the cell's bounding box grown by the largest shift (a sharp corner
/// would otherwise move far out). `cell` itself when nothing moves.
pub fn grow(cell: &Polygon, shift: &[f64]) -> Polygon {
    let g = shift.iter().copied().fold(0.0f64, f64::max);
    if g <= 0.0 {
        return cell.clone();
    }
    let shift = along_lines(cell, shift);
    let b = cell.bbox();
    let (x0, y0, x1, y1) = (b[0] - g, b[1] - g, b[2] + g, b[3] + g);
    let mut ring = vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    for (e, (a, bb)) in cell.edges().enumerate() {
        let (a, ab) = (DVec2::from(a), DVec2::from(bb) - DVec2::from(a));
        let len = ab.x.hypot(ab.y);
        if len == 0.0 {
            continue;
        }
        // CCW: the interior is on the left, the outward normal on the right.
        let n = -ab.perp() / len;
        let h = |p: [f64; 2]| (DVec2::from(p) - a).dot(n) - shift[e];
        ring = clip(&ring, h);
        if ring.len() < 3 {
            return cell.clone();
        }
    }
    Polygon::new(ring).unwrap_or_else(|_| cell.clone())
}

/// Each edge's shift, raised to the largest of the edges on its line: a cell
/// may have a vertex in the middle of a straight side (where a cut of its
/// neighbour ends), and the side moves out as one.
fn along_lines(cell: &Polygon, shift: &[f64]) -> Vec<f64> {
    let edges: Vec<_> = cell.edges().collect();
    let b = cell.bbox();
    let tol = 1e-9 * (b[2] - b[0]).max(b[3] - b[1]);
    let mut out = shift.to_vec();
    for (e, &(a, bb)) in edges.iter().enumerate() {
        let (a, ab) = (DVec2::from(a), DVec2::from(bb) - DVec2::from(a));
        let len = ab.x.hypot(ab.y);
        if len == 0.0 {
            continue;
        }
        let t = ab / len;
        let off = |p: [f64; 2]| (DVec2::from(p) - a).perp_dot(t);
        for (f, &(c, d)) in edges.iter().enumerate() {
            let same_way = (DVec2::from(d) - DVec2::from(c)).dot(t) > 0.0;
            if same_way && off(c).abs() <= tol && off(d).abs() <= tol {
                out[e] = out[e].max(shift[f]);
            }
        }
    }
    out
}

/// Sutherland–Hodgman: the part of a convex ring where `h ≤ 0`.
fn clip(ring: &[[f64; 2]], h: impl Fn([f64; 2]) -> f64) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(ring.len() + 1);
    for i in 0..ring.len() {
        let (p, q) = (ring[i], ring[(i + 1) % ring.len()]);
        let (hp, hq) = (h(p), h(q));
        if hp <= 0.0 {
            out.push(p);
        }
        if (hp < 0.0 && hq > 0.0) || (hp > 0.0 && hq < 0.0) {
            let f = hp / (hp - hq);
            let (p, q) = (DVec2::from(p), DVec2::from(q));
            out.push((p + f * (q - p)).to_array());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_l_has_one_seam_and_its_cells_grow_across_it_only() {
        let l = Polygon::new(vec![
            [0., 0.],
            [100., 0.],
            [100., 40.],
            [40., 40.],
            [40., 100.],
            [0., 100.],
        ])
        .unwrap();
        let cells = decompose::convex_cells(&l);
        assert_eq!(cells.len(), 2);
        let seams = find(&cells);
        assert_eq!(seams.len(), 1, "{seams:?}");
        let s = seams[0];
        let len = (s.b[0] - s.a[0]).hypot(s.b[1] - s.a[1]);
        assert!((len - 40.0).abs() < 1e-9, "{len}");
        let flags = seam_edges(&cells, &seams);
        for (k, (c, f)) in cells.iter().zip(&flags).enumerate() {
            assert_eq!(f.iter().filter(|&&x| x).count(), 1);
            let shift: Vec<f64> = f.iter().map(|&x| if x { 5.0 } else { 0.0 }).collect();
            let g = grow(c, &shift);
            // The cell's whole side along the seam moves out (it may run on
            // past the seam: the seam at y = 40 is 40 m of the 100 m side).
            let side = if c.bbox()[2] > 50.0 { 100.0 } else { 40.0 };
            let added = g.area() - c.area();
            assert!(
                (added - 5.0 * side).abs() < 1e-6,
                "cell {k}: {added} vs {side}"
            );
        }
    }
}
