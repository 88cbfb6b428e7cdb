//! Editing the holes of the viewer's region (issue 17): drag, add and delete
//! a hole's vertices, draw a new hole by clicks inside the area, delete a
//! hole. Every edit is validated by [`Region::new`]; an invalid one (a hole
//! crossing its outer ring or another hole) leaves the last good region and
//! plan shown, with the error naming the hole in `error`.

use std::sync::Arc;

use crate::geo::{Part, Polygon, Region};
use crate::plan::Terrain;

use super::{ViewerError, ViewerState};

/// A vertex of a hole: `vertex` of hole `hole` of part `part` (from 0, as
/// [`Region::new`]'s messages count them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HoleVertex {
    pub part: usize,
    pub hole: usize,
    pub vertex: usize,
}

impl ViewerState {
    /// The hole vertex nearest `p` (planning CRS) within `tol` metres.
    pub fn nearest_hole_vertex(&self, p: [f64; 2], tol: f64) -> Option<HoleVertex> {
        let mut best: Option<(HoleVertex, f64)> = None;
        for (pi, part) in self.region.parts.iter().enumerate() {
            for (hi, hole) in part.holes.iter().enumerate() {
                for (vi, q) in hole.pts.iter().enumerate() {
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if d <= tol && best.is_none_or(|b| d < b.1) {
                        let v = HoleVertex {
                            part: pi,
                            hole: hi,
                            vertex: vi,
                        };
                        best = Some((v, d));
                    }
                }
            }
        }
        best.map(|b| b.0)
    }

    /// The hole edge nearest `p` within `tol` metres, as its first vertex
    /// (where [`ViewerState::insert_hole_vertex`] puts a new one after).
    pub fn nearest_hole_edge(&self, p: [f64; 2], tol: f64) -> Option<HoleVertex> {
        let mut best: Option<(HoleVertex, f64)> = None;
        for (pi, part) in self.region.parts.iter().enumerate() {
            for (hi, hole) in part.holes.iter().enumerate() {
                for (vi, (a, b)) in hole.edges().enumerate() {
                    let d = segment_distance(p, a, b);
                    if d <= tol && best.is_none_or(|q| d < q.1) {
                        let v = HoleVertex {
                            part: pi,
                            hole: hi,
                            vertex: vi,
                        };
                        best = Some((v, d));
                    }
                }
            }
        }
        best.map(|b| b.0)
    }

    /// The hole `p` lies in, as (part, hole).
    pub fn hole_at(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        self.region.parts.iter().enumerate().find_map(|(pi, part)| {
            part.holes
                .iter()
                .position(|h| h.contains(p))
                .map(|hi| (pi, hi))
        })
    }

    /// Moves a hole vertex to `p` and re-plans; false (region and plan
    /// kept, the reason in `error`) when the moved hole is invalid.
    pub fn move_hole_vertex(&mut self, v: HoleVertex, p: [f64; 2]) -> bool {
        self.edit_hole(v.part, v.hole, |pts| {
            let q = pts.get_mut(v.vertex).ok_or(ViewerError::NoSuchVertex)?;
            *q = p;
            Ok(())
        })
    }

    /// Deletes a hole vertex (a hole keeps at least three: delete the hole
    /// instead) and re-plans.
    pub fn delete_hole_vertex(&mut self, v: HoleVertex) -> bool {
        self.edit_hole(v.part, v.hole, |pts| {
            if v.vertex >= pts.len() {
                return Err(ViewerError::NoSuchVertex);
            }
            pts.remove(v.vertex);
            Ok(())
        })
    }

    /// Adds a vertex at `p` after vertex `v.vertex` of its hole and re-plans.
    pub fn insert_hole_vertex(&mut self, v: HoleVertex, p: [f64; 2]) -> bool {
        self.edit_hole(v.part, v.hole, |pts| {
            if v.vertex >= pts.len() {
                return Err(ViewerError::NoSuchVertex);
            }
            pts.insert(v.vertex + 1, p);
            Ok(())
        })
    }

    /// Deletes hole `hole` of part `part` and re-plans.
    pub fn delete_hole(&mut self, part: usize, hole: usize) -> bool {
        let mut parts = self.region.parts.clone();
        match parts.get_mut(part) {
            Some(p) if hole < p.holes.len() => {
                p.holes.remove(hole);
            }
            _ => {
                self.error = Some(format!("hole {hole} of part {part}: no such hole"));
                return false;
            }
        }
        self.take_parts(parts)
    }

    /// Starts drawing a new hole: clicks add its vertices (as for the area),
    /// and [`ViewerState::close_polygon`] adds it to the part it lies in.
    pub fn start_drawing_hole(&mut self) {
        self.draft = Some(super::Draft {
            pts: Vec::new(),
            hole: true,
        });
    }

    /// Closes a hole draft into the part whose outer ring holds its first
    /// vertex, and re-plans. An invalid hole keeps the draft open, the
    /// region and plan unchanged, and says why in `error`.
    pub(super) fn close_hole(&mut self) -> bool {
        let Some(d) = self.draft.clone() else {
            return false;
        };
        let ring = match Polygon::new(d.pts) {
            Ok(r) => r,
            Err(e) => {
                self.error = Some(format!("hole: {e}"));
                return false;
            }
        };
        let mut parts = self.region.parts.clone();
        // The part's area, not its outer ring: a hole drawn on an island in
        // a lake belongs to the island, one drawn in the lake to nothing.
        let Some(part) = parts.iter_mut().find(|p| p.contains(ring.pts[0])) else {
            self.error =
                Some("hole: its first vertex is not inside the area; draw a hole inside it".into());
            return false;
        };
        part.holes.push(ring);
        if self.take_parts(parts) {
            self.draft = None;
            true
        } else {
            false
        }
    }

    /// Applies `f` to the vertices of one hole, then validates and plans.
    fn edit_hole(
        &mut self,
        part: usize,
        hole: usize,
        f: impl FnOnce(&mut Vec<[f64; 2]>) -> Result<(), ViewerError>,
    ) -> bool {
        let mut parts = self.region.parts.clone();
        let Some(h) = parts.get_mut(part).and_then(|p| p.holes.get_mut(hole)) else {
            self.error = Some(format!("hole {hole} of part {part}: no such hole"));
            return false;
        };
        let mut pts = h.pts.clone();
        let ring = f(&mut pts).and_then(|()| Ok(Polygon::new(pts)?));
        match ring {
            Ok(r) => *h = r,
            Err(e) => {
                let name = if parts.len() > 1 {
                    format!("hole {hole} of part {part}")
                } else {
                    format!("hole {hole}")
                };
                self.error = Some(format!("{name}: {e}"));
                return false;
            }
        }
        self.take_parts(parts)
    }

    /// Validates `parts` (the outer rings as they are) and plans on them;
    /// on an error the region, terrain and plan shown stay.
    fn take_parts(&mut self, parts: Vec<Part>) -> bool {
        let region = match Region::new(parts) {
            Ok(mut r) => {
                r.removed = self.region.removed.clone();
                r
            }
            Err(e) => {
                self.error = Some(e.to_string());
                return false;
            }
        };
        let t = with_holes(&self.terrain, region);
        let dem = self.dem.clone();
        self.take_terrain(dem, t)
    }
}

/// `terrain` with the holes of `region`, whose outer rings are those of
/// `terrain.region`: the crop, the fitted surface, the no-data check and
/// the obstacles depend on the outer rings only, so they are kept and only
/// the cells are cut again (a drag re-plans without refitting the surface).
fn with_holes(terrain: &Arc<Terrain>, region: Region) -> Terrain {
    debug_assert!(region.parts.iter().map(|p| &p.outer).eq(terrain
        .region
        .parts
        .iter()
        .map(|p| &p.outer)));
    let mut t = Terrain::clone(terrain);
    t.cells = region.cells();
    t.fly_over_cells = region.fly_over_cells();
    t.region = region;
    t
}

/// The distance from `p` to the segment `a`-`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}
