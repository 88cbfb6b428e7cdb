//! Drawing a polygon by clicks: the draft, its vertices, and closing it into
//! the area (or a hole, or a no-fly zone: holes.rs and zones.rs).

use crate::geo::{Polygon, Region};

use super::ViewerState;

/// A polygon being drawn by clicks, in the planning CRS.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Draft {
    pub pts: Vec<[f64; 2]>,
    /// A new hole of the region (see `start_drawing_hole`), not a new area.
    pub hole: bool,
}

impl Draft {
    /// Why the draft is not (yet) a valid polygon; None when it is.
    pub fn problem(&self) -> Option<String> {
        match Polygon::new(self.pts.clone()) {
            Ok(_) => None,
            Err(e) => Some(e.to_string()),
        }
    }
}

impl ViewerState {
    /// Starts drawing a new polygon (the current area stays until it is closed).
    pub fn start_drawing(&mut self) {
        self.draft = Some(Draft::default());
        self.draft_is_zone = false;
    }

    /// Adds a vertex at `p` (planning CRS), after vertex `after` or at the end.
    pub fn add_vertex(&mut self, p: [f64; 2], after: Option<usize>) {
        let d = self.draft.get_or_insert_with(Draft::default);
        match after {
            Some(i) if i < d.pts.len() => d.pts.insert(i + 1, p),
            _ => d.pts.push(p),
        }
    }

    /// Moves vertex `i` to `p`.
    pub fn move_vertex(&mut self, i: usize, p: [f64; 2]) {
        if let Some(v) = self.draft.as_mut().and_then(|d| d.pts.get_mut(i)) {
            *v = p;
        }
    }

    /// Deletes vertex `i`.
    pub fn delete_vertex(&mut self, i: usize) {
        if let Some(d) = self.draft.as_mut() {
            if i < d.pts.len() {
                d.pts.remove(i);
            }
        }
    }

    /// The vertex of the draft nearest `p` within `tol` metres.
    pub fn nearest_vertex(&self, p: [f64; 2], tol: f64) -> Option<usize> {
        let d = self.draft.as_ref()?;
        d.pts
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (q[0] - p[0]).hypot(q[1] - p[1])))
            .filter(|(_, dist)| *dist <= tol)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Closes the draft and plans it as the area. An invalid draft stays
    /// open with its problem in `error`.
    pub fn close_polygon(&mut self) -> bool {
        let Some(d) = self.draft.clone() else {
            return false;
        };
        if d.hole {
            return self.close_hole();
        }
        if self.draft_is_zone {
            return self.close_zone(d);
        }
        // The terrain clears the draft when it is in place (at once, or from
        // the loader thread); on an error the draft stays open.
        match Polygon::new(d.pts) {
            Ok(p) => self.request_region(Region::single(p)),
            Err(e) => {
                self.error = Some(format!("polygon: {e}"));
                false
            }
        }
    }

    /// Throws the draft away.
    pub fn clear_drawing(&mut self) {
        self.draft = None;
        self.draft_is_zone = false;
    }
}
