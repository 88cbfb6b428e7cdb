//! A survey region: one or more parts, each an outer ring with holes
//! (issue 17). A lake or a private plot inside the area is a hole; several
//! fields flown in one plan are parts.
//!
//! [`Region::new`] is the one place that refuses a region the planner cannot
//! use (a hole outside its ring or crossing it, holes overlapping, parts
//! overlapping), as [`Polygon::new`] is for a ring. Areas that must not be
//! covered but may cross the rings (the inside of a no-fly zone) are taken
//! out by [`Region::subtract`] and kept beside the rings as `removed`.

use super::polygon::{bbox_union, segments_intersect};
use super::{GeoError, Polygon};

/// The largest extent of a survey area, metres (see [`Region::new`]).
pub const MAX_SPAN_M: f64 = 1.0e6;

/// One connected piece of the region: an outer ring and the holes in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub outer: Polygon,
    pub holes: Vec<Polygon>,
}

/// The area to survey: the union of the parts, less their holes, less the
/// `removed` polygons.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub parts: Vec<Part>,
    /// Polygons taken out by [`Region::subtract`] that are not clean holes
    /// (they cross a ring or each other); may be empty.
    pub removed: Vec<Polygon>,
}

fn bad(msg: String) -> GeoError {
    GeoError::BadArea { path: None, msg }
}

/// Names ring `k` of part `p` in messages (the outer ring is k = None).
fn ring_name(p: usize, hole: Option<usize>, parts: usize) -> String {
    let part = if parts > 1 {
        format!(" of part {p}")
    } else {
        String::new()
    };
    match hole {
        None if parts > 1 => format!("the outer ring of part {p}"),
        None => "the outer ring".to_string(),
        Some(h) => format!("hole {h}{part}"),
    }
}

/// The first pair of edges of `a` and `b` that meet: (edge of a, edge of b).
fn first_contact(a: &Polygon, b: &Polygon) -> Option<(usize, usize, [f64; 2])> {
    let [ax0, ay0, ax1, ay1] = a.bbox();
    let [bx0, by0, bx1, by1] = b.bbox();
    let scale = (ax1 - ax0).max(ay1 - ay0).max(bx1 - bx0).max(by1 - by0);
    let eps = 1e-12 * scale.max(f64::MIN_POSITIVE);
    if ax1 + eps < bx0 || bx1 + eps < ax0 || ay1 + eps < by0 || by1 + eps < ay0 {
        return None;
    }
    for (i, (p, q)) in a.edges().enumerate() {
        for (j, (r, s)) in b.edges().enumerate() {
            if segments_intersect(p, q, r, s, eps) {
                return Some((i, j, p));
            }
        }
    }
    None
}

/// How near a vertex may come to a non-adjacent edge of its own ring, in
/// metres: closer is a boundary that touches itself or folds back on itself
/// (a needle spike out and back along one line), which a survey boundary
/// never needs and which leaves the convex cells not tiling the area (found
/// by fuzzing: a spike 10⁻⁶ m wide put the cells' area 6 % off).
pub const MIN_SELF_GAP_M: f64 = 1e-3;

/// The first vertex of `ring` within [`MIN_SELF_GAP_M`] of an edge not
/// adjacent to it: (vertex, edge).
fn self_contact(ring: &Polygon) -> Option<(usize, usize)> {
    let n = ring.pts.len();
    for (k, &v) in ring.pts.iter().enumerate() {
        for (e, (a, b)) in ring.edges().enumerate() {
            // Edge e runs from vertex e to vertex e + 1: skip the two at v.
            if e == k || (e + 1) % n == k {
                continue;
            }
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let t = if len2 > 0.0 {
                (((v[0] - a[0]) * d[0] + (v[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let gap = (a[0] + t * d[0] - v[0]).hypot(a[1] + t * d[1] - v[1]);
            if gap < MIN_SELF_GAP_M {
                return Some((k, e));
            }
        }
    }
    None
}

impl Part {
    /// Whether `q` is in the part: inside (or on) the outer ring and not
    /// strictly inside a hole (a hole's edge belongs to the area, so the
    /// photos must see it).
    pub fn contains(&self, q: [f64; 2]) -> bool {
        self.outer.contains(q)
            && !self
                .holes
                .iter()
                .any(|h| h.contains(q) && h.distance_to_boundary(q) > 1e-9 * scale_of(h))
    }

    pub fn area(&self) -> f64 {
        self.outer.area() - self.holes.iter().map(Polygon::area).sum::<f64>()
    }
}

fn scale_of(p: &Polygon) -> f64 {
    let b = p.bbox();
    (b[2] - b[0]).max(b[3] - b[1])
}

impl Region {
    /// A region of one simple polygon (what every hole-free input is).
    pub fn single(outer: Polygon) -> Region {
        Region {
            parts: vec![Part {
                outer,
                holes: Vec::new(),
            }],
            removed: Vec::new(),
        }
    }

    /// Validates `parts`: every hole lies inside its outer ring without
    /// touching it, holes neither touch nor nest in each other, and parts do
    /// not overlap (a part may lie in another's hole: an island in a lake).
    /// Messages name the rings by their position (part p, hole h, from 0).
    pub fn new(parts: Vec<Part>) -> Result<Region, GeoError> {
        if parts.is_empty() {
            return Err(bad("no polygon".into()));
        }
        // A survey lies inside one DEM; an extent of over 1000 km is a typo
        // or coordinates in another CRS, and would only give cells whose
        // areas no longer add up in f64 (found by fuzzing: spans of 10⁹ m).
        let [x0, y0, x1, y1] = bbox_union(parts.iter().map(|p| p.outer.bbox()));
        let span = (x1 - x0).max(y1 - y0);
        if span > MAX_SPAN_M {
            return Err(bad(format!(
                "it spans {:.0} km (x {x0:.0} to {x1:.0}, y {y0:.0} to {y1:.0}); a survey area spans at most {:.0} km: check the coordinates for a typo, or that they are in the DEM's CRS",
                span / 1000.0,
                MAX_SPAN_M / 1000.0
            )));
        }
        let np = parts.len();
        for (p, part) in parts.iter().enumerate() {
            for (h, ring) in std::iter::once(None)
                .chain(part.holes.iter().enumerate().map(Some))
                .map(|x| (x.map(|(h, _)| h), x.map_or(&part.outer, |(_, r)| r)))
            {
                if let Some((k, e)) = self_contact(ring) {
                    return Err(bad(format!(
                        "{}: vertex {k} ({}, {}) comes within {} mm of edge {e}: the boundary touches or folds back on itself there; remove the spike or the duplicated stretch",
                        ring_name(p, h, np),
                        ring.pts[k][0],
                        ring.pts[k][1],
                        MIN_SELF_GAP_M * 1000.0
                    )));
                }
            }
            for (h, hole) in part.holes.iter().enumerate() {
                let name = ring_name(p, Some(h), np);
                if let Some((i, j, _)) = first_contact(hole, &part.outer) {
                    return Err(bad(format!(
                        "{name} crosses or touches {}: its edge {i} meets edge {j} of the outer ring; a hole must lie wholly inside its outer ring",
                        ring_name(p, None, np)
                    )));
                }
                if !part.outer.contains(hole.pts[0]) {
                    return Err(bad(format!(
                        "{name} lies outside {} (its vertex 0 ({}, {}) is not inside it); a hole must lie inside its outer ring{}",
                        ring_name(p, None, np),
                        hole.pts[0][0],
                        hole.pts[0][1],
                        if np > 1 { "" } else { ": give it as another part instead" }
                    )));
                }
                for (g, other) in part.holes.iter().enumerate().take(h) {
                    if first_contact(hole, other).is_some()
                        || other.contains(hole.pts[0])
                        || hole.contains(other.pts[0])
                    {
                        return Err(bad(format!(
                            "{name} overlaps {}; merge the two holes into one ring",
                            ring_name(p, Some(g), np)
                        )));
                    }
                }
            }
            for (q, other) in parts.iter().enumerate().take(p) {
                // Rings meeting (an island across a lake's shore meets the
                // hole), or one part's ring inside the other's area.
                let meet = |a: &Part, b: &Part| {
                    std::iter::once(&b.outer)
                        .chain(&b.holes)
                        .any(|r| first_contact(&a.outer, r).is_some())
                };
                let overlap = meet(part, other)
                    || meet(other, part)
                    || other.contains(part.outer.pts[0])
                    || part.contains(other.outer.pts[0]);
                if overlap {
                    return Err(bad(format!(
                        "part {p} overlaps part {q}; parts must be apart (merge them into one ring, or make one a hole)"
                    )));
                }
            }
        }
        Ok(Region {
            parts,
            removed: Vec::new(),
        })
    }

    /// Sorts rings given one after another (a CSV's blocks) into parts: the
    /// first is an outer ring; each later one is a hole of the part whose
    /// area it starts in, or else the outer ring of a new part. Then
    /// validated as [`Region::new`].
    pub fn from_rings(rings: Vec<Polygon>) -> Result<Region, GeoError> {
        let mut parts: Vec<Part> = Vec::new();
        for r in rings {
            let v = r.pts[0];
            match parts.iter_mut().find(|p| p.contains(v)) {
                Some(p) => p.holes.push(r),
                None => parts.push(Part {
                    outer: r,
                    holes: Vec::new(),
                }),
            }
        }
        Region::new(parts)
    }

    /// The region less `zones` (each a simple polygon): the area inside a
    /// zone is not to be covered (the inside of a no-fly zone). Unlike a
    /// hole, which may be flown over, a zone is kept in `removed` (the
    /// decomposition, the area and [`Region::contains`] honour it), except
    /// that a zone wholly outside every part is dropped and a part wholly
    /// inside a zone is dropped with it. An error only if nothing is left.
    pub fn subtract(&self, zones: &[Polygon]) -> Result<Region, GeoError> {
        let mut out = self.clone();
        for z in zones {
            let touches = out
                .parts
                .iter()
                .flat_map(|p| std::iter::once(&p.outer).chain(&p.holes))
                .any(|r| first_contact(z, r).is_some());
            if !touches {
                // Apart from every ring: it holds whole parts, or lies in
                // one part, or in a hole or outside (then it takes nothing).
                out.parts.retain(|p| !z.contains(p.outer.pts[0]));
                if !out.parts.iter().any(|p| p.contains(z.pts[0])) {
                    continue;
                }
            }
            out.removed.push(z.clone());
        }
        if out.parts.is_empty() || out.area() <= 0.0 {
            return Err(bad(
                "nothing of the area is left once the given polygons are taken out".into(),
            ));
        }
        Ok(out)
    }

    /// Whether this is one ring without holes (the planner's original case).
    pub fn is_simple(&self) -> bool {
        self.parts.len() == 1 && self.parts[0].holes.is_empty() && self.removed.is_empty()
    }

    /// The first part's outer ring (the whole area when [`Self::is_simple`]).
    pub fn first_outer(&self) -> &Polygon {
        &self.parts[0].outer
    }

    /// Whether `q` is in the region (hole and removed edges included).
    pub fn contains(&self, q: [f64; 2]) -> bool {
        self.parts.iter().any(|p| p.contains(q))
            && !self
                .removed
                .iter()
                .any(|r| r.contains(q) && r.distance_to_boundary(q) > 1e-9 * scale_of(r))
    }

    /// The area in m²: exact from the cells when anything was removed (the
    /// removed polygons may overlap each other and the rings).
    pub fn area(&self) -> f64 {
        if self.removed.is_empty() {
            self.parts.iter().map(Part::area).sum()
        } else {
            self.cells().iter().map(Polygon::area).sum()
        }
    }

    /// `[xmin, ymin, xmax, ymax]` of the outer rings.
    pub fn bbox(&self) -> [f64; 4] {
        bbox_union(self.parts.iter().map(|p| p.outer.bbox()))
    }

    /// Every ring: outer rings and holes, then the removed polygons.
    pub fn rings(&self) -> impl Iterator<Item = &Polygon> + '_ {
        self.parts
            .iter()
            .flat_map(|p| std::iter::once(&p.outer).chain(&p.holes))
            .chain(&self.removed)
    }

    /// Total number of vertices of all rings.
    pub fn vertex_count(&self) -> usize {
        self.rings().map(Polygon::len).sum()
    }

    /// Convex cells of the outer rings less `removed`, holes ignored: to plan
    /// flying over the holes. Empty when there are no holes.
    pub fn fly_over_cells(&self) -> Vec<Polygon> {
        if self.parts.iter().all(|p| p.holes.is_empty()) {
            return Vec::new();
        }
        Region {
            parts: self
                .parts
                .iter()
                .map(|p| Part {
                    outer: p.outer.clone(),
                    holes: Vec::new(),
                })
                .collect(),
            removed: self.removed.clone(),
        }
        .cells()
    }

    /// Convex cells tiling the region, part by part in the given order.
    /// A part without holes (with nothing removed from it) is cut by
    /// [`super::decompose::convex_cells`] as before; a part with holes by the
    /// sweep of [`super::sweep`].
    pub fn cells(&self) -> Vec<Polygon> {
        let mut out = Vec::new();
        for part in &self.parts {
            let [x0, y0, x1, y1] = part.outer.bbox();
            let minus: Vec<Vec<[f64; 2]>> = self
                .removed
                .iter()
                .filter(|r| {
                    let b = r.bbox();
                    b[0] <= x1 && b[2] >= x0 && b[1] <= y1 && b[3] >= y0
                })
                .map(|r| r.pts.clone())
                .collect();
            if part.holes.is_empty() && minus.is_empty() {
                if part.outer.is_convex() {
                    out.push(part.outer.clone());
                } else {
                    out.extend(super::decompose::convex_cells(&part.outer));
                }
            } else {
                let rings: Vec<Vec<[f64; 2]>> = std::iter::once(&part.outer)
                    .chain(&part.holes)
                    .map(|r| r.pts.clone())
                    .collect();
                out.extend(super::sweep::cells(&rings, &minus));
            }
        }
        out
    }
}
