//! Decomposition of a non-convex survey area into convex cells.
//!
//! The scan planner covers each convex cell with parallel lines, so every cell
//! costs turns and a transit: few, wide cells are what we want. The paper
//! points at a recursive greedy decomposition [17] or a heuristic one [18].
//! Our baseline is **Hertel–Mehlhorn** ([`HertelMehlhorn`]): triangulate by
//! ear clipping, then delete every diagonal whose removal leaves the merged
//! piece convex. It is simple and robust (it only cuts along diagonals between
//! existing vertices, so cells tile the area exactly with no new points to
//! round), O(n²) at worst, and its result is provably at most 4× the optimal
//! number of convex pieces (at most 2r + 1 pieces for r reflex vertices). The
//! order of diagonal removal is free; we try a greedy "fattest merge first"
//! order (isoperimetric quotient of the merged piece) and two length orders,
//! keeping the fewest cells, ties to the fattest thinnest cell. Once no
//! diagonal is removable, no two adjacent cells have a convex union (removing
//! a diagonal only widens angles at other vertices), so a further merge pass
//! along diagonals would find nothing.
//!
//! Vertex-only diagonals cannot cut an L into two rectangles, though, nor a
//! notched square into two pieces. So [`convex_cells`] also runs a recursive
//! greedy decomposition in the spirit of [17] ([`ExtensionCuts`]): cut from a
//! reflex vertex along the extension of one of its edges to the boundary,
//! shortest cut first, and recurse. Each cut resolves at least one reflex
//! vertex and creates none, so it gives at most r + 1 cells, usually
//! rectangles or fat quadrilaterals on man-made boundaries. Its cut points are
//! computed, so each piece is re-validated; if anything is off it gives up and
//! Hertel–Mehlhorn's answer is used. Of the two, the one with fewer cells wins
//! (ties: the fatter thinnest cell).

use std::collections::HashMap;

use super::polygon::orient;
use super::Polygon;

/// A way of cutting a polygon into convex cells that tile it exactly.
pub trait Decomposer {
    fn decompose(&self, p: &Polygon) -> Vec<Polygon>;
}

/// Hertel–Mehlhorn: ear-clipping triangulation, then removal of inessential
/// diagonals (see the module documentation).
#[derive(Debug, Clone, Copy, Default)]
pub struct HertelMehlhorn;

impl Decomposer for HertelMehlhorn {
    fn decompose(&self, p: &Polygon) -> Vec<Polygon> {
        hertel_mehlhorn(p)
    }
}

/// Recursive greedy cuts along edge extensions at reflex vertices (see the
/// module documentation). Falls back to Hertel–Mehlhorn when a computed cut
/// fails validation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExtensionCuts;

impl Decomposer for ExtensionCuts {
    fn decompose(&self, p: &Polygon) -> Vec<Polygon> {
        if p.is_convex() {
            return vec![p.clone()];
        }
        let limit = p.reflex_vertices().len() + 1;
        let mut out = Vec::new();
        // Backtracking only happens when a computed cut fails validation;
        // the budget keeps a pathological ring from taking exponential time.
        let mut budget = 4 * p.len() + 64;
        if extension_cuts(p, limit, &mut out, &mut budget) {
            out
        } else {
            hertel_mehlhorn(p)
        }
    }
}

/// The default decomposition: the better of [`HertelMehlhorn`] and
/// [`ExtensionCuts`] for the planner (fewer cells, then fatter).
#[derive(Debug, Clone, Copy, Default)]
pub struct BestOf;

impl Decomposer for BestOf {
    fn decompose(&self, p: &Polygon) -> Vec<Polygon> {
        if p.is_convex() {
            return vec![p.clone()];
        }
        let hm = HertelMehlhorn.decompose(p);
        let cuts = ExtensionCuts.decompose(p);
        let key = |cells: &[Polygon]| {
            let thinnest = cells
                .iter()
                .map(|c| quotient(c.area(), c.perimeter()))
                .fold(f64::INFINITY, f64::min);
            (cells.len(), thinnest)
        };
        let (kh, kc) = (key(&hm), key(&cuts));
        // Cuts only when they give fewer cells, or as many but fatter ones.
        if kc.0 < kh.0 || (kc.0 == kh.0 && kc.1 > kh.1) {
            cuts
        } else {
            hm
        }
    }
}

/// Convex cells covering `poly` exactly, without overlap. A convex polygon is
/// returned as its only cell (vertex order preserved).
pub fn convex_cells(poly: &Polygon) -> Vec<Polygon> {
    BestOf.decompose(poly)
}

/// A seam: a stretch of boundary shared by two cells of a decomposition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Seam {
    /// The two cells (indices into the cell list), lower first.
    pub cells: [usize; 2],
    /// The shared segment's end points.
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// The edge of each cell the seam lies on (edge i runs from vertex i).
    pub edges: [usize; 2],
}

/// Every seam between `cells`: pairs of edges of two cells that lie on one
/// line and overlap by more than a hair (cuts may end at a vertex of one cell
/// in the middle of the other's edge, so edges are compared as segments).
pub fn seams(cells: &[Polygon]) -> Vec<Seam> {
    let scale = cells
        .iter()
        .map(|c| scale_of(&c.pts))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let tol = 1e-7 * scale;
    let mut out = Vec::new();
    for i in 0..cells.len() {
        for j in i + 1..cells.len() {
            for (ei, (a, b)) in cells[i].edges().enumerate() {
                let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                if len <= tol {
                    continue;
                }
                let t = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
                let off = |p: [f64; 2]| ((p[0] - a[0]) * t[1] - (p[1] - a[1]) * t[0]).abs();
                let along = |p: [f64; 2]| (p[0] - a[0]) * t[0] + (p[1] - a[1]) * t[1];
                for (ej, (c, d)) in cells[j].edges().enumerate() {
                    if off(c) > tol || off(d) > tol {
                        continue;
                    }
                    let (sc, sd) = (along(c), along(d));
                    let lo = sc.min(sd).max(0.0);
                    let hi = sc.max(sd).min(len);
                    if hi - lo > tol {
                        out.push(Seam {
                            cells: [i, j],
                            a: [a[0] + lo * t[0], a[1] + lo * t[1]],
                            b: [a[0] + hi * t[0], a[1] + hi * t[1]],
                            edges: [ei, ej],
                        });
                    }
                }
            }
        }
    }
    out
}

/// Where a ray from a vertex first meets the boundary.
enum Hit {
    /// At vertex j.
    Vertex(usize),
    /// Inside edge j (from vertex j to j+1), at the point.
    Edge(usize, [f64; 2]),
}

/// First boundary point hit by the ray from vertex `i` in direction `d`
/// (excluding the two edges at `i`): distance along the ray and the hit.
fn ray_hit(pts: &[[f64; 2]], i: usize, d: [f64; 2]) -> Option<(f64, Hit)> {
    let n = pts.len();
    let v = pts[i];
    let dl = d[0].hypot(d[1]);
    if dl == 0.0 {
        return None;
    }
    let d = [d[0] / dl, d[1] / dl];
    let scale = scale_of(pts);
    let eps = 1e-10 * scale;
    let mut best: Option<(f64, Hit)> = None;
    for j in 0..n {
        let k = (j + 1) % n;
        if j == i || k == i {
            continue;
        }
        let (a, b) = (pts[j], pts[k]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let denom = d[0] * e[1] - d[1] * e[0];
        let w = [a[0] - v[0], a[1] - v[1]];
        let el = e[0].hypot(e[1]);
        if denom.abs() <= 1e-12 * el {
            continue; // parallel: its endpoints are hit through the neighbours
        }
        let t = (w[0] * e[1] - w[1] * e[0]) / denom;
        let s = (w[0] * d[1] - w[1] * d[0]) / denom;
        let tol_s = eps / el;
        if t <= eps || s < -tol_s || s > 1.0 + tol_s {
            continue;
        }
        if best.as_ref().is_some_and(|(bt, _)| *bt <= t) {
            continue;
        }
        let hit = if s * el <= eps {
            Hit::Vertex(j)
        } else if (1.0 - s) * el <= eps {
            Hit::Vertex(k)
        } else {
            Hit::Edge(j, [v[0] + t * d[0], v[1] + t * d[1]])
        };
        best = Some((t, hit));
    }
    best
}

/// Splits `p` by extension cuts into at most `limit` convex cells, pushing
/// them to `out`. False when a cut cannot be made or validated.
fn extension_cuts(p: &Polygon, limit: usize, out: &mut Vec<Polygon>, budget: &mut usize) -> bool {
    if p.is_convex() {
        out.push(p.clone());
        return true;
    }
    if limit <= 1 {
        return false;
    }
    let pts = &p.pts;
    let n = pts.len();
    let reflex = p.reflex_vertices();
    let is_reflex = |j: usize| reflex.binary_search(&j).is_ok();
    // Candidate cuts: from each reflex vertex along both edge extensions.
    let mut cands: Vec<(bool, f64, usize, Hit)> = Vec::new();
    for &i in &reflex {
        let (a, v, b) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
        for d in [[v[0] - a[0], v[1] - a[1]], [v[0] - b[0], v[1] - b[1]]] {
            if let Some((t, hit)) = ray_hit(pts, i, d) {
                let two = matches!(hit, Hit::Vertex(j) if is_reflex(j));
                cands.push((!two, t, i, hit));
            }
        }
    }
    // Cuts that land on another reflex vertex first (they may resolve two),
    // then the shortest: short cuts leave fat pieces.
    cands.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
    for (_, _, i, hit) in cands {
        if *budget == 0 {
            return false;
        }
        *budget -= 1;
        let Some((a, b)) = split(pts, i, &hit) else {
            continue;
        };
        let (Ok(pa), Ok(pb)) = (Polygon::new(a), Polygon::new(b)) else {
            continue;
        };
        // The pieces must tile p: guard against a cut that left the polygon.
        if (pa.area() + pb.area() - p.area()).abs() > 1e-9 * p.area() {
            continue;
        }
        let ra = pa.reflex_vertices().len();
        let rb = pb.reflex_vertices().len();
        if ra + rb >= reflex.len() {
            continue; // resolved nothing (rounding): try another cut
        }
        let mark = out.len();
        if extension_cuts(&pa, ra + 1, out, budget) && extension_cuts(&pb, rb + 1, out, budget) {
            return out.len() - mark <= limit || {
                out.truncate(mark);
                false
            };
        }
        out.truncate(mark);
    }
    false
}

type Ring = Vec<[f64; 2]>;

/// The two rings on either side of the cut from vertex `i` to `hit`.
fn split(pts: &[[f64; 2]], i: usize, hit: &Hit) -> Option<(Ring, Ring)> {
    let n = pts.len();
    let walk = |from: usize, to: usize| {
        let mut v = Vec::new();
        let mut k = from;
        loop {
            v.push(pts[k]);
            if k == to {
                break;
            }
            k = (k + 1) % n;
        }
        v
    };
    match *hit {
        Hit::Vertex(j) => {
            if j == i || (j + 1) % n == i || (i + 1) % n == j {
                return None;
            }
            Some((walk(i, j), walk(j, i)))
        }
        Hit::Edge(j, h) => {
            let k = (j + 1) % n;
            let mut a = walk(i, j);
            a.push(h);
            let mut b = vec![h];
            b.extend(walk(k, i));
            Some((a, b))
        }
    }
}

/// Order in which Hertel–Mehlhorn tries diagonals.
#[derive(Clone, Copy)]
enum Order {
    /// Repeatedly remove the diagonal whose merged piece is fattest.
    Fattest,
    LongestFirst,
    ShortestFirst,
}

fn hertel_mehlhorn(poly: &Polygon) -> Vec<Polygon> {
    if poly.pts.len() <= 3 || poly.is_convex() {
        return vec![poly.clone()];
    }
    let pts = drop_straight_vertices(&poly.pts);
    if pts.len() < 3 {
        return vec![poly.clone()];
    }
    let tris = ear_clip(&pts);
    let mut best: Option<(usize, f64, Vec<Vec<usize>>)> = None;
    for order in [Order::Fattest, Order::LongestFirst, Order::ShortestFirst] {
        let pieces = merge_pieces(&pts, &tris, order);
        let thinnest = pieces
            .iter()
            .map(|c| {
                let (a, p) = area_perimeter(&pts, c);
                quotient(a, p)
            })
            .fold(f64::INFINITY, f64::min);
        let better = match &best {
            None => true,
            Some((n, q, _)) => pieces.len() < *n || (pieces.len() == *n && thinnest > *q),
        };
        if better {
            best = Some((pieces.len(), thinnest, pieces));
        }
    }
    let pieces = best.map(|b| b.2).unwrap_or_default();
    pieces
        .into_iter()
        .map(|c| Polygon {
            pts: c.into_iter().map(|i| pts[i]).collect(),
        })
        .collect()
}

/// Size of the ring, for relative tolerances.
fn scale_of(pts: &[[f64; 2]]) -> f64 {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    (x1 - x0).max(y1 - y0).max(f64::MIN_POSITIVE)
}

/// Removes vertices where the boundary goes straight on (180°): they would
/// give zero-area ears. The region is unchanged; cells just lack the point.
fn drop_straight_vertices(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = pts.to_vec();
    let mut changed = true;
    while changed && v.len() > 3 {
        changed = false;
        let n = v.len();
        for i in 0..n {
            let (a, b, c) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
            let la = (b[0] - a[0]).hypot(b[1] - a[1]);
            let lc = (c[0] - b[0]).hypot(c[1] - b[1]);
            let dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
            if orient(a, b, c).abs() <= 1e-12 * la * lc && dot > 0.0 {
                v.remove(i);
                changed = true;
                break;
            }
        }
    }
    v
}

/// Twice the area over the squared longest edge: 0 for a sliver, √3/2 for an
/// equilateral triangle. Used to pick well-shaped ears.
fn triangle_quality(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let l2 = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    let m = l2(a, b).max(l2(b, c)).max(l2(c, a));
    if m > 0.0 {
        orient(a, b, c) / m
    } else {
        0.0
    }
}

/// Ear-clipping triangulation of a simple CCW ring. Returns CCW index
/// triangles. Among the current ears, the best-shaped is clipped first, which
/// avoids long slivers that Hertel–Mehlhorn would then keep as thin cells.
fn ear_clip(pts: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let n = pts.len();
    let scale = scale_of(pts);
    let tol = 1e-12 * scale * scale;
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut alive = vec![true; n];
    let mut left = n;
    let is_ear = |v: usize, prev: &[usize], next: &[usize], alive: &[bool]| -> bool {
        let (a, b, c) = (pts[prev[v]], pts[v], pts[next[v]]);
        if orient(a, b, c) <= tol {
            return false;
        }
        // No other remaining vertex in the closed triangle (so the diagonal
        // a–c neither crosses nor touches the boundary).
        (0..n).all(|w| {
            !alive[w]
                || w == v
                || w == prev[v]
                || w == next[v]
                || !(orient(a, b, pts[w]) >= -tol
                    && orient(b, c, pts[w]) >= -tol
                    && orient(c, a, pts[w]) >= -tol)
        })
    };
    let mut ear: Vec<bool> = (0..n).map(|v| is_ear(v, &prev, &next, &alive)).collect();
    let mut tris = Vec::with_capacity(n.saturating_sub(2));
    while left > 3 {
        let best_ear = |ear: &[bool], prev: &[usize], next: &[usize]| {
            (0..n).filter(|&v| alive[v] && ear[v]).max_by(|&u, &v| {
                let q = |w: usize| triangle_quality(pts[prev[w]], pts[w], pts[next[w]]);
                q(u).total_cmp(&q(v))
            })
        };
        let mut pick = best_ear(&ear, &prev, &next);
        if pick.is_none() {
            // Only neighbours are rechecked after a clip (enough in exact
            // arithmetic); before giving up, recheck everything once.
            for w in 0..n {
                ear[w] = alive[w] && is_ear(w, &prev, &next, &alive);
            }
            pick = best_ear(&ear, &prev, &next);
        }
        // No ear at all can only be rounding on a nearly degenerate ring:
        // clip the most convex vertex so that we still terminate.
        let pick = pick.or_else(|| {
            (0..n).filter(|&v| alive[v]).max_by(|&u, &v| {
                let o = |w: usize| orient(pts[prev[w]], pts[w], pts[next[w]]);
                o(u).total_cmp(&o(v))
            })
        });
        let Some(v) = pick else { break };
        let (p, q) = (prev[v], next[v]);
        tris.push([p, v, q]);
        alive[v] = false;
        ear[v] = false;
        next[p] = q;
        prev[q] = p;
        left -= 1;
        // Only the neighbours' triangles changed. (A vertex blocked by v is
        // also blocked by a reflex vertex, which is still there.)
        ear[p] = is_ear(p, &prev, &next, &alive);
        ear[q] = is_ear(q, &prev, &next, &alive);
    }
    if let Some(v) = (0..n).find(|&v| alive[v]) {
        tris.push([prev[v], v, next[v]]);
    }
    tris
}

/// Area and perimeter of a piece given by vertex indices.
fn area_perimeter(pts: &[[f64; 2]], c: &[usize]) -> (f64, f64) {
    let m = c.len();
    let o = pts[c[0]];
    let (mut a2, mut per) = (0.0, 0.0);
    for k in 0..m {
        let (p, q) = (pts[c[k]], pts[c[(k + 1) % m]]);
        a2 += (p[0] - o[0]) * (q[1] - o[1]) - (q[0] - o[0]) * (p[1] - o[1]);
        per += (q[0] - p[0]).hypot(q[1] - p[1]);
    }
    (0.5 * a2, per)
}

/// Isoperimetric quotient 4πA/P²: 1 for a disc, → 0 for a sliver.
fn quotient(a: f64, p: f64) -> f64 {
    if p > 0.0 {
        4.0 * std::f64::consts::PI * a / (p * p)
    } else {
        0.0
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The union of convex CCW pieces `a` and `b` across their shared edge u–v,
/// if it is convex; None otherwise.
fn try_merge(pts: &[[f64; 2]], a: &[usize], b: &[usize], u: usize, v: usize) -> Option<Vec<usize>> {
    let has_edge = |c: &[usize], s: usize, t: usize| {
        (0..c.len()).find(|&k| c[k] == s && c[(k + 1) % c.len()] == t)
    };
    // Name the endpoints so that `a` holds the directed edge u→v.
    let (u, v) = if has_edge(a, u, v).is_some() {
        (u, v)
    } else {
        (v, u)
    };
    let ka = has_edge(a, u, v)?;
    let kb = has_edge(b, v, u)?;
    // a from v round to u, then b from u round to v (shared ends once).
    let (ma, mb) = (a.len(), b.len());
    let mut out: Vec<usize> = (0..ma).map(|k| a[(ka + 1 + k) % ma]).collect(); // v … u
    out.extend((1..mb - 1).map(|k| b[(kb + 1 + k) % mb])); // after u … before v
    let m = out.len();
    let convex_at = |k: usize| {
        let (p, q, r) = (
            pts[out[(k + m - 1) % m]],
            pts[out[k]],
            pts[out[(k + 1) % m]],
        );
        let lp = (q[0] - p[0]).hypot(q[1] - p[1]);
        let lr = (r[0] - q[0]).hypot(r[1] - q[1]);
        orient(p, q, r) >= -1e-12 * lp * lr
    };
    // Only the two junctions change; every other angle is one piece's own.
    if convex_at(0) && convex_at(ma - 1) {
        Some(out)
    } else {
        None
    }
}

/// Hertel–Mehlhorn merging of the triangles in the given diagonal order.
fn merge_pieces(pts: &[[f64; 2]], tris: &[[usize; 3]], order: Order) -> Vec<Vec<usize>> {
    let mut edge_tris: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edge_tris.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut diags: Vec<(usize, usize, usize, usize)> = edge_tris
        .iter()
        .filter(|(_, ts)| ts.len() == 2)
        .map(|(&(u, v), ts)| (u, v, ts[0], ts[1]))
        .collect();
    diags.sort_unstable(); // HashMap order is random; keep results reproducible.
    let len = |d: &(usize, usize, usize, usize)| {
        let (p, q) = (pts[d.0], pts[d.1]);
        (q[0] - p[0]).hypot(q[1] - p[1])
    };
    let mut pieces: Vec<Vec<usize>> = tris.iter().map(|t| t.to_vec()).collect();
    let mut ap: Vec<(f64, f64)> = pieces.iter().map(|c| area_perimeter(pts, c)).collect();
    let mut parent: Vec<usize> = (0..pieces.len()).collect();
    let merge = |d: &(usize, usize, usize, usize),
                 pieces: &mut Vec<Vec<usize>>,
                 ap: &mut Vec<(f64, f64)>,
                 parent: &mut Vec<usize>,
                 apply: bool|
     -> Option<f64> {
        let (ra, rb) = (find(parent, d.2), find(parent, d.3));
        if ra == rb {
            return None;
        }
        let m = try_merge(pts, &pieces[ra], &pieces[rb], d.0, d.1)?;
        let a = ap[ra].0 + ap[rb].0;
        let p = ap[ra].1 + ap[rb].1 - 2.0 * len(d);
        if apply {
            pieces[ra] = m;
            pieces[rb].clear();
            ap[ra] = (a, p);
            parent[rb] = ra;
        }
        Some(quotient(a, p))
    };
    match order {
        Order::LongestFirst | Order::ShortestFirst => {
            diags.sort_by(|x, y| len(x).total_cmp(&len(y)));
            if matches!(order, Order::LongestFirst) {
                diags.reverse();
            }
            for d in &diags {
                merge(d, &mut pieces, &mut ap, &mut parent, true);
            }
        }
        Order::Fattest => {
            let mut live = vec![true; diags.len()];
            loop {
                let mut best: Option<(usize, f64)> = None;
                for (k, d) in diags.iter().enumerate() {
                    if !live[k] {
                        continue;
                    }
                    match merge(d, &mut pieces, &mut ap, &mut parent, false) {
                        Some(q) if best.is_none_or(|b| q > b.1) => best = Some((k, q)),
                        Some(_) => {}
                        // Essential now, so essential for good: merges only
                        // widen the angles at its ends.
                        None => live[k] = false,
                    }
                }
                let Some((k, _)) = best else { break };
                merge(&diags[k], &mut pieces, &mut ap, &mut parent, true);
                live[k] = false;
            }
        }
    }
    pieces.into_iter().filter(|c| !c.is_empty()).collect()
}
