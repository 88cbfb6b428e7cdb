//! Convex cells of an area with holes (issue 17): a boustrophedon sweep.
//!
//! The decomposers of [`super::decompose`] cut simple rings only. A region
//! with holes (and areas taken out of it, which may cross its rings) is cut
//! by a sweep instead: every vertex, and every point where two rings cross,
//! starts a slab; inside a slab no edge ends or crosses another, so the part
//! of the slab inside the region is a stack of trapezoids, each bounded
//! below and above by one edge. Sweeping left to right, a trapezoid is glued
//! to the cell on its left when the two meet along the same whole side and
//! the union stays convex (the lower chain turns left, the upper right), as
//! in Choset's boustrophedon decomposition. A hole therefore splits the
//! cells at its leftmost and rightmost points only, and a cut elsewhere
//! (through a vertex far from the hole) leaves the cells whole.
//!
//! Why a sweep rather than bridging the holes into the outer ring and
//! cutting the result with Hertel–Mehlhorn: a bridged ring touches itself
//! along the bridge, which every ring check and ear clip in `decompose`
//! refuses; the sweep needs no such special case, works as well for areas
//! taken out that cross the rings (a no-fly zone across the boundary),
//! which bridging cannot express, and is exact (cells tile the region).
//! Hole-free single areas keep the existing decomposition, unchanged.
//! The sweep runs in a few directions (the axes and the longest edges) and
//! the one with the fewest cells, then the fattest thinnest cell, is kept.

use super::Polygon;

/// A ring as a list of points, either orientation.
type Ring = Vec<[f64; 2]>;

/// Convex cells tiling the even-odd interior of `rings` minus the union of
/// the even-odd interiors of each of `minus` (each taken alone, so the
/// rings of `minus` may overlap each other and cross `rings`).
pub fn cells(rings: &[Ring], minus: &[Ring]) -> Vec<Polygon> {
    let mut best: Option<(usize, f64, Vec<Polygon>)> = None;
    for angle in directions(rings) {
        let cells = cells_at(rings, minus, angle);
        let thinnest = cells
            .iter()
            .map(|c| {
                let p = c.perimeter();
                if p > 0.0 {
                    c.area() / (p * p)
                } else {
                    0.0
                }
            })
            .fold(f64::INFINITY, f64::min);
        let better = match &best {
            None => true,
            Some((n, t, _)) => cells.len() < *n || (cells.len() == *n && thinnest > *t),
        };
        if better {
            best = Some((cells.len(), thinnest, cells));
        }
    }
    best.map(|b| b.2).unwrap_or_default()
}

/// Sweep directions to try: the two axes and the three longest edges of
/// the rings (survey boundaries and buildings are mostly rectilinear along
/// some bearing, and sweeping along it leaves rectangles).
fn directions(rings: &[Ring]) -> Vec<f64> {
    let mut edges: Vec<(f64, f64)> = rings
        .iter()
        .flat_map(|r| {
            let n = r.len();
            (0..n).map(move |i| {
                let (a, b) = (r[i], r[(i + 1) % n]);
                (
                    (b[0] - a[0]).hypot(b[1] - a[1]),
                    (b[1] - a[1]).atan2(b[0] - a[0]),
                )
            })
        })
        .collect();
    edges.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut out = vec![0.0, std::f64::consts::FRAC_PI_2];
    for (_, a) in edges.into_iter().take(3) {
        // Sweep lines across the edge, so the edge is a cell side.
        let a = (a + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI);
        let near = |b: &f64| {
            let d = (a - b).rem_euclid(std::f64::consts::PI);
            d.min(std::f64::consts::PI - d) < 1e-6
        };
        if !out.iter().any(near) {
            out.push(a);
        }
    }
    out
}

/// An edge of the sweep frame, left end first, and which set it belongs to
/// (0: the region's rings; k ≥ 1: the k-th ring of `minus`).
#[derive(Clone, Copy)]
struct Edge {
    a: [f64; 2],
    b: [f64; 2],
    set: usize,
}

impl Edge {
    fn y_at(&self, x: f64) -> f64 {
        let t = (x - self.a[0]) / (self.b[0] - self.a[0]);
        self.a[1] + t * (self.b[1] - self.a[1])
    }
}

/// A cell being grown left to right: its lower and upper chains (left to
/// right, sharing neither end) in the sweep frame.
struct Open {
    lower: Vec<[f64; 2]>,
    upper: Vec<[f64; 2]>,
    /// Still touching the current slab line (else it is closed).
    alive: bool,
}

impl Open {
    fn right(&self) -> ([f64; 2], [f64; 2]) {
        (
            self.lower[self.lower.len() - 1],
            self.upper[self.upper.len() - 1],
        )
    }
}

fn cells_at(rings: &[Ring], minus: &[Ring], angle: f64) -> Vec<Polygon> {
    let (s, c) = angle.sin_cos();
    // Into the frame where the sweep lines are vertical: rotate by -angle.
    let fwd = |p: [f64; 2]| [p[0] * c + p[1] * s, -p[0] * s + p[1] * c];
    let back = |p: [f64; 2]| [p[0] * c - p[1] * s, p[0] * s + p[1] * c];
    // Work relative to the first vertex: UTM-sized numbers lose precision.
    let o = rings
        .first()
        .and_then(|r| r.first())
        .copied()
        .unwrap_or([0.0, 0.0]);
    let to = |p: [f64; 2]| fwd([p[0] - o[0], p[1] - o[1]]);
    let from = |p: [f64; 2]| {
        let q = back(p);
        [q[0] + o[0], q[1] + o[1]]
    };
    let mut edges = Vec::new();
    let mut scale = 0.0f64;
    let sets = std::iter::once((0, rings)).chain(
        minus
            .iter()
            .enumerate()
            .map(|(k, r)| (k + 1, std::slice::from_ref(r))),
    );
    for (set, rs) in sets {
        for r in rs {
            let n = r.len();
            for i in 0..n {
                let (a, b) = (to(r[i]), to(r[(i + 1) % n]));
                scale = scale.max(a[0].abs()).max(a[1].abs());
                let (a, b) = if a[0] <= b[0] { (a, b) } else { (b, a) };
                edges.push(Edge { a, b, set });
            }
        }
    }
    // Points within `tol` are merged, which moves a vertex by up to `tol`
    // and the area by `tol` times an edge's length: at 1e-9 of the span that
    // was 23 m² on a 383 km sliver (fuzzing, 2026-12-24). 1e-12 of the span
    // is still some 10⁴ ulps of coordinates taken relative to `o`.
    let tol = 1e-12 * scale.max(1e-9);
    // Slab boundaries: every vertex, and every crossing between a ring of
    // `minus` and another ring (the region's own rings do not cross).
    let mut xs: Vec<f64> = edges.iter().flat_map(|e| [e.a[0], e.b[0]]).collect();
    if !minus.is_empty() {
        for (i, e) in edges.iter().enumerate() {
            for f in &edges[i + 1..] {
                if (e.set != 0 || f.set != 0) && e.set != f.set {
                    if let Some(x) = crossing_x(e, f, tol) {
                        xs.push(x);
                    }
                }
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|b, a| *b - *a <= tol);
    let mut done: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut open: Vec<Open> = Vec::new();
    // Edges sorted by their left end, swept with a moving start index.
    let mut order: Vec<usize> = (0..edges.len()).collect();
    order.sort_by(|&i, &j| edges[i].a[0].total_cmp(&edges[j].a[0]));
    let mut active: Vec<usize> = Vec::new();
    let mut next = 0;
    let nsets = minus.len() + 1;
    for w in xs.windows(2) {
        let (x0, x1) = (w[0], w[1]);
        let xm = 0.5 * (x0 + x1);
        while next < order.len() && edges[order[next]].a[0] <= xm {
            active.push(order[next]);
            next += 1;
        }
        active.retain(|&i| edges[i].b[0] > xm && edges[i].b[0] - edges[i].a[0] > tol);
        let mut at: Vec<(f64, usize)> = active.iter().map(|&i| (edges[i].y_at(xm), i)).collect();
        at.sort_by(|p, q| p.0.total_cmp(&q.0));
        // Walk up the slab line; inside = odd in the region, even in every
        // ring of `minus`.
        let mut parity = vec![false; nsets];
        let mut inside = false;
        let mut lo: Option<usize> = None;
        let mut traps: Vec<[[f64; 2]; 4]> = Vec::new();
        for &(_, i) in &at {
            let e = edges[i];
            parity[e.set] = !parity[e.set];
            let now = parity[0] && parity[1..].iter().all(|p| !p);
            if now && !inside {
                lo = Some(i);
            } else if !now && inside {
                if let Some(l) = lo {
                    let l = edges[l];
                    traps.push([
                        [x0, l.y_at(x0)],
                        [x1, l.y_at(x1)],
                        [x1, e.y_at(x1)],
                        [x0, e.y_at(x0)],
                    ]);
                }
            }
            inside = now;
        }
        // Glue each trapezoid to the open cell whose right side is its
        // left side, when the union stays convex.
        for o in &mut open {
            o.alive = false;
        }
        let mut fresh = Vec::new();
        for t in traps {
            let (bl, br, tr, tl) = (t[0], t[1], t[2], t[3]);
            if (tl[1] - bl[1]).max(tr[1] - br[1]) <= tol {
                continue; // a sliver of zero width
            }
            let glued = open.iter_mut().find(|o| {
                let (l, u) = o.right();
                !o.alive
                    && (l[0] - x0).abs() <= tol
                    && (l[1] - bl[1]).abs() <= tol
                    && (u[1] - tl[1]).abs() <= tol
                    && u[1] - l[1] > tol
                    && turns(&o.lower, br, tol) >= 0
                    && turns(&o.upper, tr, tol) <= 0
            });
            match glued {
                Some(o) => {
                    push_straight(&mut o.lower, br, tol);
                    push_straight(&mut o.upper, tr, tol);
                    o.alive = true;
                }
                None => fresh.push(Open {
                    lower: vec![bl, br],
                    upper: vec![tl, tr],
                    alive: true,
                }),
            }
        }
        let (keep, closed): (Vec<Open>, Vec<Open>) = open.into_iter().partition(|o| o.alive);
        done.extend(closed.into_iter().map(ring_of));
        open = keep;
        open.extend(fresh);
    }
    done.extend(open.into_iter().map(ring_of));
    done.into_iter()
        .filter_map(|r| {
            let pts: Vec<[f64; 2]> = r.into_iter().map(from).collect();
            Polygon::new(drop_straight(&pts, tol)).ok()
        })
        .collect()
}

/// The sign of the turn at the chain's last point towards `p`: 1 left, -1
/// right, 0 straight (within `tol` of the line).
fn turns(chain: &[[f64; 2]], p: [f64; 2], tol: f64) -> i32 {
    let n = chain.len();
    let (a, b) = (chain[n - 2], chain[n - 1]);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(tol);
    let o = super::polygon::orient(a, b, p) / len;
    if o > tol {
        1
    } else if o < -tol {
        -1
    } else {
        0
    }
}

/// Appends `p`, replacing the last point when the chain goes straight on.
fn push_straight(chain: &mut Vec<[f64; 2]>, p: [f64; 2], tol: f64) {
    if chain.len() >= 2 && turns(chain, p, tol) == 0 {
        chain.pop();
    }
    chain.push(p);
}

/// The cell's ring, counter-clockwise: lower chain left to right, upper
/// chain right to left.
fn ring_of(o: Open) -> Vec<[f64; 2]> {
    let mut r = o.lower;
    r.extend(o.upper.into_iter().rev());
    r
}

/// The ring without repeated points and without vertices on a straight line
/// between their neighbours.
fn drop_straight(pts: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    for &p in pts {
        if v.last()
            .is_none_or(|q: &[f64; 2]| (q[0] - p[0]).hypot(q[1] - p[1]) > tol)
        {
            v.push(p);
        }
    }
    while v.len() > 1 && (v[0][0] - v[v.len() - 1][0]).hypot(v[0][1] - v[v.len() - 1][1]) <= tol {
        v.pop();
    }
    let mut changed = true;
    while changed && v.len() > 3 {
        changed = false;
        let n = v.len();
        for i in 0..n {
            let (a, b, c) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
            let len = (c[0] - a[0]).hypot(c[1] - a[1]).max(tol);
            if (super::polygon::orient(a, b, c) / len).abs() <= tol {
                v.remove(i);
                changed = true;
                break;
            }
        }
    }
    v
}

/// The x of the point where edges e and f cross strictly inside both, if
/// they do.
fn crossing_x(e: &Edge, f: &Edge, tol: f64) -> Option<f64> {
    let (p, r) = (e.a, [e.b[0] - e.a[0], e.b[1] - e.a[1]]);
    let (q, s) = (f.a, [f.b[0] - f.a[0], f.b[1] - f.a[1]]);
    let den = r[0] * s[1] - r[1] * s[0];
    if den.abs() <= tol * tol {
        return None;
    }
    let w = [q[0] - p[0], q[1] - p[1]];
    let t = (w[0] * s[1] - w[1] * s[0]) / den;
    let u = (w[0] * r[1] - w[1] * r[0]) / den;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then(|| p[0] + t * r[0])
}
