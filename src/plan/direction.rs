//! The optimal scan direction of a convex cell (the paper's Algorithm 1).
//!
//! For every edge, the width of the polygon across that edge is the largest
//! perpendicular distance of any vertex from the edge's line; the edge with the
//! smallest such width wins, and its width is `od`. Lines parallel to that edge
//! need the fewest passes, hence the fewest turns.
//!
//! Two slips of the paper's pseudo-code are not copied: it measures a
//! "euclidean distance" (we use the perpendicular distance to the edge's line,
//! which is what the width means), and it never records edge 1 as the optimal
//! edge (we compare every edge, ties going to the lower index).

use glam::DVec2;

use super::{Direction, PlanError};
use crate::geo::Polygon;

/// A scan frame: lines run along `t`, and are offset along `m` from `origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanDirection {
    /// Vertex indices of the optimal edge.
    pub edge: [usize; 2],
    /// The vertex farthest from that edge.
    pub opposite_vertex: usize,
    /// The cell's width across the lines, `od`.
    pub width: f64,
    /// A point on the base line (offset 0).
    pub origin: DVec2,
    /// Unit vector along the lines.
    pub t: DVec2,
    /// Unit vector across the lines, towards the cell's interior.
    pub m: DVec2,
}

impl ScanDirection {
    /// Bearing of the lines (+t), degrees clockwise from grid north, in [0, 180).
    pub fn line_bearing_deg(&self) -> f64 {
        bearing_deg(self.t).rem_euclid(180.0)
    }

    /// Offset of `p` across the lines from the base line.
    pub fn offset(&self, p: [f64; 2]) -> f64 {
        (DVec2::from(p) - self.origin).dot(self.m)
    }

    /// Position of `p` along the lines.
    pub fn along(&self, p: [f64; 2]) -> f64 {
        (DVec2::from(p) - self.origin).dot(self.t)
    }

    /// The planar point at (along, offset).
    pub fn point(&self, along: f64, offset: f64) -> [f64; 2] {
        (self.origin + along * self.t + offset * self.m).to_array()
    }
}

/// Bearing of a planar direction, degrees clockwise from grid north (+y).
pub fn bearing_deg(d: DVec2) -> f64 {
    d.x.atan2(d.y).to_degrees().rem_euclid(360.0)
}

/// Perpendicular distance of `p` from the line through `a` and `b`.
fn line_distance(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    let e = b - a;
    (p - a).perp_dot(e).abs() / e.x.hypot(e.y)
}

/// Chooses the scan direction of a convex cell: Algorithm 1, or a fixed bearing.
pub fn choose(cell: &Polygon, how: Direction) -> Result<ScanDirection, PlanError> {
    match how {
        Direction::Optimal => Ok(optimal(cell)),
        Direction::Bearing(b) => Ok(with_bearing(cell, b)),
    }
}

/// Algorithm 1 over every edge of a convex polygon.
pub fn optimal(cell: &Polygon) -> ScanDirection {
    let pts = &cell.pts;
    let n = pts.len();
    let mut best: Option<(f64, usize, usize)> = None;
    for e in 0..n {
        let (a, b) = (DVec2::from(pts[e]), DVec2::from(pts[(e + 1) % n]));
        if a == b {
            continue;
        }
        let mut d_max = 0.0;
        let mut opposite = e;
        for (v, &p) in pts.iter().enumerate() {
            let d = line_distance(a, b, p.into());
            if d > d_max {
                d_max = d;
                opposite = v;
            }
        }
        // Strictly smaller wins, so ties keep the lower edge index.
        if best.is_none_or(|(w, _, _)| d_max < w) {
            best = Some((d_max, e, opposite));
        }
    }
    let (width, e, opposite_vertex) = best.unwrap_or((0.0, 0, 0));
    let (a, b) = (DVec2::from(pts[e]), DVec2::from(pts[(e + 1) % n]));
    let ab = b - a;
    let t = ab / ab.x.hypot(ab.y);
    // The polygon is CCW, so its interior lies to the left of each edge.
    let m = t.perp();
    ScanDirection {
        edge: [e, (e + 1) % n],
        opposite_vertex,
        width,
        origin: a,
        t,
        m,
    }
}

/// A user-chosen line bearing (degrees clockwise from grid north).
pub fn with_bearing(cell: &Polygon, bearing: f64) -> ScanDirection {
    let r = bearing.to_radians();
    let t = DVec2::new(r.sin(), r.cos());
    let m = t.perp();
    let offs: Vec<f64> = cell.pts.iter().map(|&p| DVec2::from(p).dot(m)).collect();
    let (mut lo, mut hi) = (0, 0);
    for (i, &o) in offs.iter().enumerate() {
        if o < offs[lo] {
            lo = i;
        }
        if o > offs[hi] {
            hi = i;
        }
    }
    ScanDirection {
        edge: [lo, lo],
        opposite_vertex: hi,
        width: offs[hi] - offs[lo],
        origin: cell.pts[lo].into(),
        t,
        m,
    }
}

/// The polygon's width across direction `m` (for brute-force checks).
pub fn width_across(cell: &Polygon, m: [f64; 2]) -> f64 {
    let m = DVec2::from(m);
    let offs = cell.pts.iter().map(|&p| DVec2::from(p).dot(m));
    let (lo, hi) = offs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), o| {
        (l.min(o), h.max(o))
    });
    hi - lo
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(p: &[[f64; 2]]) -> Polygon {
        Polygon::new(p.to_vec()).unwrap()
    }

    #[test]
    fn rectangle_scans_along_its_long_side() {
        let r = poly(&[[0., 0.], [100., 0.], [100., 30.], [0., 30.]]);
        let d = optimal(&r);
        assert!((d.width - 30.0).abs() < 1e-12);
        assert!((d.line_bearing_deg() - 90.0).abs() < 1e-9);
        // Edge 0 (the first) is a valid winner: the paper's slip is not copied.
        assert_eq!(d.edge, [0, 1]);
    }

    #[test]
    fn all_vertices_have_non_negative_offsets() {
        let p = poly(&[[0., 0.], [50., -10.], [80., 20.], [30., 60.], [-5., 30.]]);
        let d = optimal(&p);
        for &v in &p.pts {
            let o = d.offset(v);
            assert!(o >= -1e-9 && o <= d.width + 1e-9, "offset {o}");
        }
    }

    #[test]
    fn bearing_override_sets_line_direction() {
        let p = poly(&[[0., 0.], [100., 0.], [100., 30.], [0., 30.]]);
        let d = with_bearing(&p, 0.0);
        assert!((d.width - 100.0).abs() < 1e-9);
        assert!(d.line_bearing_deg().abs() < 1e-9);
    }
}
