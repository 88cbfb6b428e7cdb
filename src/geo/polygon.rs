//! Planar polygons: validation and basic geometry.
//!
//! A survey area arrives from a file written by hand or by a GIS, so
//! [`Polygon::new`] is the one place that refuses what the planner cannot use
//! (too few vertices, NaNs, zero area, a ring that crosses itself) and
//! normalises the rest (duplicates dropped, counter-clockwise), so that every
//! later stage can rely on a simple CCW ring.

use super::GeoError;

/// The box `[xmin, ymin, xmax, ymax]` around `boxes` (all infinite and
/// inverted for none).
pub fn bbox_union(boxes: impl IntoIterator<Item = [f64; 4]>) -> [f64; 4] {
    boxes.into_iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, q| {
            [
                b[0].min(q[0]),
                b[1].min(q[1]),
                b[2].max(q[2]),
                b[3].max(q[3]),
            ]
        },
    )
}

/// The box `[xmin, ymin, xmax, ymax]` around the points `pts` (the
/// [`bbox_union`] of the points as boxes).
pub fn bbox_of(pts: &[[f64; 2]]) -> [f64; 4] {
    bbox_union(pts.iter().map(|p| [p[0], p[1], p[0], p[1]]))
}

/// A simple polygon, counter-clockwise, without a repeated closing vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub pts: Vec<[f64; 2]>,
}

/// Twice the signed area of triangle (a, b, c): > 0 when c is left of a→b.
#[inline]
pub(crate) fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Distance from `p` to the segment a–b.
pub(crate) fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let (vx, vy) = (p[0] - a[0], p[1] - a[1]);
    let len2 = ux * ux + uy * uy;
    let t = if len2 > 0.0 {
        ((vx * ux + vy * uy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (vx - t * ux, vy - t * uy);
    (dx * dx + dy * dy).sqrt()
}

/// Whether closed segments p1–p2 and q1–q2 share at least one point, with
/// `eps` as the tolerance for "on the line" (scaled to the coordinates).
pub(crate) fn segments_intersect(
    p1: [f64; 2],
    p2: [f64; 2],
    q1: [f64; 2],
    q2: [f64; 2],
    eps: f64,
) -> bool {
    // Bounding boxes first: cheap and rules out most pairs.
    if p1[0].max(p2[0]) + eps < q1[0].min(q2[0])
        || q1[0].max(q2[0]) + eps < p1[0].min(p2[0])
        || p1[1].max(p2[1]) + eps < q1[1].min(q2[1])
        || q1[1].max(q2[1]) + eps < p1[1].min(p2[1])
    {
        return false;
    }
    let sign = |v: f64, len: f64| {
        if v.abs() <= eps * len {
            0
        } else if v > 0.0 {
            1
        } else {
            -1
        }
    };
    let lp = ((p2[0] - p1[0]).powi(2) + (p2[1] - p1[1]).powi(2)).sqrt();
    let lq = ((q2[0] - q1[0]).powi(2) + (q2[1] - q1[1]).powi(2)).sqrt();
    let d1 = sign(orient(q1, q2, p1), lq);
    let d2 = sign(orient(q1, q2, p2), lq);
    let d3 = sign(orient(p1, p2, q1), lp);
    let d4 = sign(orient(p1, p2, q2), lp);
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    // Touching or collinear: an endpoint lies on the other segment.
    (d1 == 0 && point_segment_distance(p1, q1, q2) <= eps)
        || (d2 == 0 && point_segment_distance(p2, q1, q2) <= eps)
        || (d3 == 0 && point_segment_distance(q1, p1, p2) <= eps)
        || (d4 == 0 && point_segment_distance(q2, p1, p2) <= eps)
}

fn bad(msg: String) -> GeoError {
    GeoError::BadArea { path: None, msg }
}

fn fmt_pt(p: [f64; 2]) -> String {
    format!("({}, {})", p[0], p[1])
}

impl Polygon {
    /// Validates and normalises: drops repeated consecutive vertices and a
    /// closing duplicate, orients CCW, and refuses < 3 distinct vertices, zero
    /// area, non-finite coordinates and self-intersection (naming the edges).
    ///
    /// Vertex and edge numbers in messages are 0-based positions in the input,
    /// so they can be found in the file; edge i runs from vertex i to the next.
    pub fn new(pts: Vec<[f64; 2]>) -> Result<Polygon, GeoError> {
        if let Some((i, p)) = pts
            .iter()
            .enumerate()
            .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(bad(format!(
                "vertex {i} has a non-finite coordinate {}",
                fmt_pt(*p)
            )));
        }
        // Keep the input index of each kept vertex for the messages.
        let mut kept: Vec<([f64; 2], usize)> = Vec::with_capacity(pts.len());
        for (i, p) in pts.iter().enumerate() {
            if kept.last().map(|k| k.0) != Some(*p) {
                kept.push((*p, i));
            }
        }
        while kept.len() > 1 && kept.first().map(|k| k.0) == kept.last().map(|k| k.0) {
            kept.pop();
        }
        if kept.len() < 3 {
            return Err(bad(format!(
                "{} distinct vertices; a polygon needs at least 3",
                kept.len()
            )));
        }
        let idx: Vec<usize> = kept.iter().map(|k| k.1).collect();
        let mut p = Polygon {
            pts: kept.into_iter().map(|k| k.0).collect(),
        };
        let [x0, y0, x1, y1] = p.bbox();
        let scale = (x1 - x0).max(y1 - y0);
        let area = p.signed_area();
        if area.abs() <= 1e-10 * scale * scale {
            // A symmetric bow-tie also has zero area: report the crossing,
            // which is the real fault, unless the points are all on a line.
            if !p.is_collinear(scale) {
                p.check_simple(&idx, scale)?;
            }
            return Err(bad(format!(
                "zero area ({area:e} for a {}×{} bounding box): the vertices are (nearly) collinear",
                x1 - x0,
                y1 - y0
            )));
        }
        p.check_simple(&idx, scale)?;
        if area < 0.0 {
            p.pts.reverse();
        }
        Ok(p)
    }

    /// Whether all vertices lie within 1e-9·scale of one line.
    fn is_collinear(&self, scale: f64) -> bool {
        let a = self.pts[0];
        let d2 = |q: &[f64; 2]| (q[0] - a[0]).powi(2) + (q[1] - a[1]).powi(2);
        let Some(b) = self
            .pts
            .iter()
            .copied()
            .max_by(|p, q| d2(p).total_cmp(&d2(q)))
        else {
            return true;
        };
        let len = d2(&b).sqrt();
        len == 0.0
            || self
                .pts
                .iter()
                .all(|&q| orient(a, b, q).abs() <= 1e-9 * scale * len)
    }

    /// Refuses a ring where two edges meet anywhere but at their shared vertex.
    /// O(n²) with a bounding-box filter: survey areas have tens to a few
    /// thousand vertices.
    fn check_simple(&self, idx: &[usize], scale: f64) -> Result<(), GeoError> {
        let n = self.pts.len();
        let eps = 1e-12 * scale.max(f64::MIN_POSITIVE);
        let e = |i: usize| (self.pts[i], self.pts[(i + 1) % n]);
        let name = |i: usize| {
            let (a, b) = e(i);
            format!("edge {} {}→{}", idx[i], fmt_pt(a), fmt_pt(b))
        };
        for i in 0..n {
            let (a, b) = e(i);
            for j in i + 1..n {
                let (c, d) = e(j);
                let adjacent_next = j == i + 1;
                let adjacent_prev = i == 0 && j == n - 1;
                if adjacent_next || adjacent_prev {
                    // Neighbours share a vertex; they only fail if they fold
                    // back over each other (a spike).
                    let (shared, u, v) = if adjacent_next { (b, a, d) } else { (a, b, c) };
                    let cross = orient(shared, u, v);
                    let dot = (u[0] - shared[0]) * (v[0] - shared[0])
                        + (u[1] - shared[1]) * (v[1] - shared[1]);
                    let lu = ((u[0] - shared[0]).hypot(u[1] - shared[1])).max(f64::MIN_POSITIVE);
                    let lv = ((v[0] - shared[0]).hypot(v[1] - shared[1])).max(f64::MIN_POSITIVE);
                    if cross.abs() <= 1e-12 * lu * lv && dot > 0.0 {
                        return Err(bad(format!(
                            "{} and {} fold back over each other at {} (a zero-width spike)",
                            name(i),
                            name(j),
                            fmt_pt(shared)
                        )));
                    }
                    continue;
                }
                if segments_intersect(a, b, c, d, eps) {
                    return Err(bad(format!(
                        "the boundary crosses itself: {} meets {}",
                        name(i),
                        name(j)
                    )));
                }
            }
        }
        Ok(())
    }

    /// Shoelace area, positive for CCW. Coordinates are taken relative to the
    /// first vertex so that UTM-sized numbers (10⁶ m) keep their precision.
    pub fn signed_area(&self) -> f64 {
        shoelace2(&self.pts) * 0.5
    }

    pub fn area(&self) -> f64 {
        self.signed_area().abs()
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.pts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    /// `[xmin, ymin, xmax, ymax]`.
    pub fn bbox(&self) -> [f64; 4] {
        bbox_of(&self.pts)
    }

    /// The edges as (start, end) pairs, edge i from vertex i to vertex i+1
    /// (the last one closes the ring).
    pub fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let n = self.pts.len();
        (0..n).map(move |i| (self.pts[i], self.pts[(i + 1) % n]))
    }

    /// Length of the boundary.
    pub fn perimeter(&self) -> f64 {
        self.edges()
            .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
            .sum()
    }

    /// Area centroid (the centre of mass of the filled polygon, not the mean
    /// of the vertices, which drifts towards densely sampled stretches).
    pub fn centroid(&self) -> [f64; 2] {
        let Some(&o) = self.pts.first() else {
            return [f64::NAN, f64::NAN];
        };
        let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
        for (a, b) in self.edges() {
            let (ax, ay, bx, by) = (a[0] - o[0], a[1] - o[1], b[0] - o[0], b[1] - o[1]);
            let w = ax * by - bx * ay;
            a2 += w;
            cx += (ax + bx) * w;
            cy += (ay + by) * w;
        }
        if a2 == 0.0 {
            let n = self.pts.len() as f64;
            let s = self
                .pts
                .iter()
                .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
            return [s[0] / n, s[1] / n];
        }
        [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)]
    }

    /// Unsigned distance from `p` to the nearest point of the boundary.
    pub fn distance_to_boundary(&self, p: [f64; 2]) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Point-in-polygon test, even-odd rule. Points on the boundary (within
    /// 1e-12 of the polygon's size) count as inside, so that a point on the
    /// edge shared by two convex cells is in both rather than in neither.
    pub fn contains(&self, q: [f64; 2]) -> bool {
        let n = self.pts.len();
        if n < 3 {
            return false;
        }
        let [x0, y0, x1, y1] = self.bbox();
        let tol = 1e-12 * (x1 - x0).max(y1 - y0);
        if q[0] < x0 - tol || q[0] > x1 + tol || q[1] < y0 - tol || q[1] > y1 + tol {
            return false;
        }
        let mut inside = false;
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (self.pts[i], self.pts[j]);
            if point_segment_distance(q, a, b) <= tol {
                return true;
            }
            if (a[1] > q[1]) != (b[1] > q[1]) {
                let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if q[0] < x {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// Whether every interior angle is ≤ 180° (collinear vertices allowed),
    /// with a tolerance relative to the edge lengths.
    pub fn is_convex(&self) -> bool {
        let n = self.pts.len();
        (0..n).all(|i| {
            let (a, b, c) = (self.pts[i], self.pts[(i + 1) % n], self.pts[(i + 2) % n]);
            let la = (b[0] - a[0]).hypot(b[1] - a[1]);
            let lc = (c[0] - b[0]).hypot(c[1] - b[1]);
            (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) >= -1e-9 * la * lc
        })
    }

    /// Indices of the reflex vertices (interior angle > 180°).
    pub fn reflex_vertices(&self) -> Vec<usize> {
        let n = self.pts.len();
        (0..n)
            .filter(|&i| {
                let (a, b, c) = (
                    self.pts[(i + n - 1) % n],
                    self.pts[i],
                    self.pts[(i + 1) % n],
                );
                let la = (b[0] - a[0]).hypot(b[1] - a[1]);
                let lc = (c[0] - b[0]).hypot(c[1] - b[1]);
                orient(a, b, c) < -1e-9 * la * lc
            })
            .collect()
    }
}

/// Twice the signed area of the ring `pts` (closed or not; positive for
/// counter-clockwise), by the shoelace formula relative to the first vertex
/// so that UTM-sized numbers (10⁶ m) keep their precision. Readers use it on
/// rings not yet validated into a [`Polygon`].
pub(crate) fn shoelace2(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len();
    let Some(&o) = pts.first() else {
        return 0.0;
    };
    (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1])
        })
        .sum::<f64>()
}
