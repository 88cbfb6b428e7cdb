//! Geometry of no-fly zones: which part of a straight 3D segment lies in a
//! zone, distances to a zone's outline, and the shortest plan-view route
//! around zones grown by a margin (a visibility graph, Dijkstra).
//!
//! The router's free space is the plane minus every zone grown by the margin
//! (points nearer than the margin to a zone, or inside it), optionally
//! bounded by a rectangle (the DEM). Shortest paths among polygonal
//! obstacles bend only at obstacle corners; with the obstacles grown by a
//! round margin, they bend on the arcs around convex corners. Each arc is
//! replaced by the corners of a polygon circumscribing it (at most 45° per
//! corner, so at most 8 % longer than the arc), so every edge of the route
//! keeps at least the margin from the zone.

use glam::{DVec2, DVec3};

use super::zone::NoFlyZone;

/// Whether `p` is inside the ring (even-odd; a point on the outline counts
/// either way).
pub fn contains(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn point_seg_dist(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let l2 = d.dot(d);
    let t = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = a + t * d;
    (p.x - q.x).hypot(p.y - q.y)
}

/// Whether the closed segments ab and cd cross or touch.
fn segs_meet(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let d1 = (b - a).perp_dot(c - a);
    let d2 = (b - a).perp_dot(d - a);
    let d3 = (d - c).perp_dot(a - c);
    let d4 = (d - c).perp_dot(b - c);
    (d1 * d2 < 0.0) && (d3 * d4 < 0.0)
}

/// Distance between the segments ab and cd (0 when they cross).
fn seg_seg_dist(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> f64 {
    if segs_meet(a, b, c, d) {
        return 0.0;
    }
    point_seg_dist(a, c, d)
        .min(point_seg_dist(b, c, d))
        .min(point_seg_dist(c, a, b))
        .min(point_seg_dist(d, a, b))
}

/// Plan-view distance from the segment ab to the zone outline `ring`: 0 when
/// the segment enters it.
pub fn seg_ring_dist(ring: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> f64 {
    if contains(ring, a) || contains(ring, b) {
        return 0.0;
    }
    let n = ring.len();
    let (a, b) = (DVec2::from(a), DVec2::from(b));
    (0..n)
        .map(|i| seg_seg_dist(a, b, ring[i].into(), ring[(i + 1) % n].into()))
        .fold(f64::INFINITY, f64::min)
}

/// The parameter intervals [t0, t1] ⊂ [0, 1] of the plan-view segment ab that
/// lie inside `ring`.
pub fn inside_intervals(ring: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
    let a = DVec2::from(a);
    let d = DVec2::from(b) - a;
    let n = ring.len();
    let mut ts = vec![0.0, 1.0];
    for i in 0..n {
        let (c, e) = (DVec2::from(ring[i]), DVec2::from(ring[(i + 1) % n]));
        let f = e - c;
        let den = d.perp_dot(f);
        if den.abs() < 1e-15 {
            continue;
        }
        let t = (c - a).perp_dot(f) / den;
        let u = (c - a).perp_dot(d) / den;
        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
            ts.push(t);
        }
    }
    ts.sort_by(f64::total_cmp);
    let mut out: Vec<[f64; 2]> = Vec::new();
    for w in ts.windows(2) {
        if w[1] - w[0] < 1e-12 {
            continue;
        }
        let m = 0.5 * (w[0] + w[1]);
        if contains(ring, (a + m * d).to_array()) {
            match out.last_mut() {
                Some(last) if (last[1] - w[0]).abs() < 1e-12 => last[1] = w[1],
                _ => out.push([w[0], w[1]]),
            }
        }
    }
    out
}

/// A point of the straight 3D segment a→b inside `zone` (within its band),
/// if there is one: the first such point along the segment.
pub fn segment_enters(zone: &NoFlyZone, a: [f64; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let (a3, ab) = (DVec3::from(a), DVec3::from(b) - DVec3::from(a));
    let at = |t: f64| (a3 + t * ab).to_array();
    let (a2, b2) = ([a[0], a[1]], [b[0], b[1]]);
    let vertical = (a2[0] - b2[0]).hypot(a2[1] - b2[1]) < 1e-9;
    let spans: Vec<[f64; 2]> = if vertical {
        if contains(&zone.ring, a2) {
            vec![[0.0, 1.0]]
        } else {
            Vec::new()
        }
    } else {
        inside_intervals(&zone.ring, a2, b2)
    };
    for [t0, t1] in spans {
        let Some(band) = zone.band else {
            return Some(at(0.5 * (t0 + t1)));
        };
        // z is linear in t: the part of [t0, t1] where z is in the band.
        let (z0, z1) = (at(t0)[2], at(t1)[2]);
        let (lo, hi) = (z0.min(z1), z0.max(z1));
        if hi >= band.floor_amsl_m && lo <= band.ceiling_amsl_m {
            let z = band.floor_amsl_m.max(lo).min(band.ceiling_amsl_m.min(hi));
            let t = if (z1 - z0).abs() < 1e-12 {
                0.5 * (t0 + t1)
            } else {
                (t0 + (z - z0) / (z1 - z0) * (t1 - t0)).clamp(t0, t1)
            };
            return Some(at(t));
        }
    }
    None
}

/// Whether the zone's band reaches into the altitudes [lo, hi] grown by
/// `margin` (a zone without a band reaches every altitude).
pub fn band_reaches(zone: &NoFlyZone, lo: f64, hi: f64, margin: f64) -> bool {
    zone.band
        .is_none_or(|b| b.floor_amsl_m - margin <= hi && b.ceiling_amsl_m + margin >= lo)
}

/// The shortest plan-view routes through the free space around some zones.
pub struct Router {
    rings: Vec<Vec<[f64; 2]>>,
    /// Each ring's bounding box [xmin, ymin, xmax, ymax].
    boxes: Vec<[f64; 4]>,
    margin: f64,
    bounds: Option<[f64; 4]>,
    nodes: Vec<[f64; 2]>,
    /// Node-to-node visibility, `nodes.len()²`.
    sees: Vec<bool>,
}

/// Node corners per radian of arc: one per 45° at most.
const ARC_STEP: f64 = std::f64::consts::FRAC_PI_4;
/// Corner nodes sit this much beyond the margin, so edges between them pass
/// the margin test with room for rounding.
const NODE_SLACK: f64 = 1.01;

impl Router {
    /// A router around `rings` (CCW outlines) grown by `margin` (> 0), inside
    /// `bounds` = [xmin, ymin, xmax, ymax] when given.
    pub fn new(rings: Vec<Vec<[f64; 2]>>, margin: f64, bounds: Option<[f64; 4]>) -> Router {
        let boxes = rings.iter().map(|r| super::polygon::bbox_of(r)).collect();
        let mut r = Router {
            rings,
            boxes,
            margin,
            bounds,
            nodes: Vec::new(),
            sees: Vec::new(),
        };
        let mut nodes = Vec::new();
        for ring in &r.rings {
            nodes.extend(corner_nodes(ring, margin * NODE_SLACK));
        }
        nodes.retain(|&p| r.free_point(p));
        let n = nodes.len();
        let mut sees = vec![false; n * n];
        for i in 0..n {
            for j in i + 1..n {
                let s = r.free_segment(nodes[i], nodes[j]);
                sees[i * n + j] = s;
                sees[j * n + i] = s;
            }
        }
        r.nodes = nodes;
        r.sees = sees;
        r
    }

    fn in_bounds(&self, p: [f64; 2]) -> bool {
        self.bounds
            .is_none_or(|b| p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3])
    }

    /// Whether `p` keeps the margin from every zone (and lies in the bounds).
    pub fn free_point(&self, p: [f64; 2]) -> bool {
        self.in_bounds(p)
            && self.rings.iter().all(|r| {
                !contains(r, p) && {
                    let n = r.len();
                    (0..n).all(|i| {
                        point_seg_dist(p.into(), r[i].into(), r[(i + 1) % n].into()) >= self.margin
                    })
                }
            })
    }

    /// Whether the straight segment ab keeps the margin from every zone (and,
    /// both ends in the rectangular bounds, lies in them).
    pub fn free_segment(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let m = self.margin;
        self.in_bounds(a)
            && self.in_bounds(b)
            && self.rings.iter().zip(&self.boxes).all(|(r, bb)| {
                // Boxes apart by more than the margin: no need to look closer.
                a[0].max(b[0]) < bb[0] - m
                    || a[0].min(b[0]) > bb[2] + m
                    || a[1].max(b[1]) < bb[1] - m
                    || a[1].min(b[1]) > bb[3] + m
                    || seg_ring_dist(r, a, b) >= m * (1.0 - 1e-9)
            })
    }

    /// The corners of the shortest route from `a` to `b` through the free
    /// space (empty: the straight segment is free), or None when no route
    /// exists (an end is enclosed, or the zones and the bounds cut them apart).
    pub fn route(&self, a: [f64; 2], b: [f64; 2]) -> Option<Vec<[f64; 2]>> {
        if self.free_segment(a, b) {
            return Some(Vec::new());
        }
        let n = self.nodes.len();
        // Dijkstra on the dense graph: a = n, b = n + 1.
        let pos = |i: usize| match i {
            i if i < n => self.nodes[i],
            i if i == n => a,
            _ => b,
        };
        let from_a: Vec<bool> = self
            .nodes
            .iter()
            .map(|&p| self.free_segment(a, p))
            .collect();
        let to_b: Vec<bool> = self
            .nodes
            .iter()
            .map(|&p| self.free_segment(p, b))
            .collect();
        let sees = |i: usize, j: usize| -> bool {
            match (i, j) {
                (i, j) if i < n && j < n => self.sees[i * n + j],
                (i, j) if i == n && j < n => from_a[j],
                (i, j) if j == n && i < n => from_a[i],
                (i, j) if i == n + 1 && j < n => to_b[j],
                (i, j) if j == n + 1 && i < n => to_b[i],
                _ => false, // a–b: not free (checked above)
            }
        };
        let total = n + 2;
        let mut dist = vec![f64::INFINITY; total];
        let mut prev = vec![usize::MAX; total];
        let mut done = vec![false; total];
        dist[n] = 0.0;
        loop {
            let u = (0..total)
                .filter(|&i| !done[i] && dist[i].is_finite())
                .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))?;
            if u == n + 1 {
                break;
            }
            done[u] = true;
            let pu = pos(u);
            for v in 0..total {
                if done[v] || v == u || !sees(u, v) {
                    continue;
                }
                let pv = pos(v);
                let d = dist[u] + (pu[0] - pv[0]).hypot(pu[1] - pv[1]);
                if d < dist[v] {
                    dist[v] = d;
                    prev[v] = u;
                }
            }
        }
        let mut out = Vec::new();
        let mut k = prev[n + 1];
        while k != n {
            out.push(self.nodes[k]);
            k = prev[k];
        }
        out.reverse();
        Some(out)
    }
}

/// The nodes around each convex corner of a CCW ring: the corners of a
/// polygon circumscribing the arc of radius `r` around the corner, from the
/// normal of the incoming edge to that of the outgoing one.
fn corner_nodes(ring: &[[f64; 2]], r: f64) -> Vec<[f64; 2]> {
    let n = ring.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (p, v, q) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
        let (d1, d2) = (
            DVec2::from(v) - DVec2::from(p),
            DVec2::from(q) - DVec2::from(v),
        );
        let turn = d1.perp_dot(d2);
        if turn <= 0.0 {
            continue; // reflex (or straight): a shortest path never bends here
        }
        // Outward (right-hand) normals of a CCW ring's edges.
        let a1 = d1[1].atan2(d1[0]) - std::f64::consts::FRAC_PI_2;
        let sweep = (d2[1].atan2(d2[0]) - d1[1].atan2(d1[0])).rem_euclid(std::f64::consts::TAU);
        let k = ((sweep / ARC_STEP).ceil() as usize).max(1);
        let delta = sweep / k as f64;
        let radius = r / (0.5 * delta).cos();
        for j in 0..k {
            let ang = a1 + (j as f64 + 0.5) * delta;
            out.push([v[0] + radius * ang.cos(), v[1] + radius * ang.sin()]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::zone::AltitudeBand;

    fn square(x0: f64, y0: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]]
    }

    #[test]
    fn intervals_of_a_crossing_segment() {
        let r = square(0.0, 0.0, 10.0);
        let iv = inside_intervals(&r, [-10.0, 5.0], [20.0, 5.0]);
        assert_eq!(iv.len(), 1);
        assert!((iv[0][0] - 1.0 / 3.0).abs() < 1e-9 && (iv[0][1] - 2.0 / 3.0).abs() < 1e-9);
        assert!(inside_intervals(&r, [-10.0, 15.0], [20.0, 15.0]).is_empty());
    }

    #[test]
    fn band_limits_the_entry() {
        let mut z = NoFlyZone {
            name: "z".into(),
            ring: square(0.0, 0.0, 10.0),
            band: Some(AltitudeBand {
                floor_amsl_m: 100.0,
                ceiling_amsl_m: 200.0,
            }),
        };
        assert!(segment_enters(&z, [-5.0, 5.0, 50.0], [15.0, 5.0, 50.0]).is_none());
        // Climbing from 50 to 250 across it: in the band in the middle.
        let p = segment_enters(&z, [-5.0, 5.0, 50.0], [15.0, 5.0, 250.0]).unwrap();
        assert!((100.0..=200.0).contains(&p[2]) && (0.0..=10.0).contains(&p[0]));
        z.band = None;
        assert!(segment_enters(&z, [-5.0, 5.0, 50.0], [15.0, 5.0, 50.0]).is_some());
        // A vertical climb inside the outline.
        assert!(segment_enters(&z, [5.0, 5.0, 0.0], [5.0, 5.0, 9.0]).is_some());
    }

    #[test]
    fn route_goes_round_and_keeps_the_margin() {
        let r = square(0.0, 0.0, 10.0);
        let router = Router::new(vec![r.clone()], 2.0, None);
        let (a, b) = ([-10.0, 5.0], [20.0, 5.0]);
        let corners = router.route(a, b).expect("a route exists");
        assert!(!corners.is_empty());
        let mut pts = vec![a];
        pts.extend(corners);
        pts.push(b);
        let mut len = 0.0;
        for w in pts.windows(2) {
            assert!(seg_ring_dist(&r, w[0], w[1]) >= 2.0 - 1e-9, "{w:?}");
            len += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        }
        // Round the square at margin 2: 2·√(10² + 7²)…; at least the straight 30 m
        // plus the detour, and no more than over the top with a 45° polygon.
        let arc = 10.0 + 2.0 * (10.0f64.powi(2) + 7.0f64.powi(2)).sqrt();
        assert!(len > 30.0 && len < arc * 1.1, "{len}");
    }

    #[test]
    fn enclosed_point_has_no_route() {
        // A point inside a ring of four overlapping bars.
        let bars = vec![square(-20.0, -20.0, 40.0)[..].to_vec()];
        let router = Router::new(bars, 1.0, None);
        // Inside the zone itself: not free, no route out.
        assert!(router.route([0.0, 0.0], [50.0, 0.0]).is_none());
        // Bounds that the zone fills from side to side cut the plane in two.
        let wall = vec![vec![
            [0.0, -100.0],
            [10.0, -100.0],
            [10.0, 100.0],
            [0.0, 100.0],
        ]];
        let r = Router::new(wall, 1.0, Some([-50.0, -50.0, 50.0, 50.0]));
        assert!(r.route([-20.0, 0.0], [30.0, 0.0]).is_none());
        let r = Router::new(
            vec![vec![[0.0, -40.0], [10.0, -40.0], [10.0, 40.0], [0.0, 40.0]]],
            1.0,
            Some([-50.0, -50.0, 50.0, 50.0]),
        );
        assert!(r.route([-20.0, 0.0], [30.0, 0.0]).is_some());
    }
}
