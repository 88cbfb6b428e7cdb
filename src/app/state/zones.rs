//! The viewer's no-fly zones: loaded from a file, drawn by clicks, edited
//! vertex by vertex like the area. Every change re-plans through the CLI's
//! path (plan, then [`crate::plan::no_fly::apply`]); a change the planner
//! refuses (home inside a zone, a photo no route reaches) leaves its error
//! in `plan_error` and the last good plan on screen.

use std::path::Path;
use std::sync::Arc;

use super::{Draft, ViewerState};
use crate::geo::zone::NoFlyZone;
use crate::geo::{self, zone_geom, Polygon};
use crate::plan;

impl ViewerState {
    /// Uses `zones` (plan CRS) and re-plans.
    pub fn set_zones(&mut self, zones: Vec<NoFlyZone>) {
        if self.selected_zone.is_some_and(|z| z >= zones.len()) {
            self.selected_zone = None;
        }
        self.zones = Arc::new(zones);
        self.request_replan();
    }

    /// Reads a zone file (`--no-fly`'s formats, any CRS the reader knows)
    /// and uses its zones instead of those shown. On an error (it names the
    /// file) the zones and plan stay.
    pub fn load_zones(&mut self, path: &Path) -> bool {
        let crs = plan::terrain::planning_crs(&self.dem);
        match geo::zone_file::read_zones(path, &crs) {
            Ok(z) => {
                self.error = None;
                self.selected_zone = None;
                self.set_zones(z);
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Sets `--no-fly-margin`; a margin that is not a positive number of
    /// metres is refused (error set, old margin kept).
    pub fn set_no_fly_margin(&mut self, m: f64) -> bool {
        if !(m.is_finite() && m > 0.0) {
            self.error = Some(format!(
                "--no-fly-margin: must be a positive number of metres, got {m}"
            ));
            return false;
        }
        if m != self.no_fly_margin_m {
            self.no_fly_margin_m = m;
            if !self.zones.is_empty() {
                self.request_replan();
            }
        }
        true
    }

    /// The zone whose outline contains `p` (the last one, drawn on top).
    pub fn zone_at(&self, p: [f64; 2]) -> Option<usize> {
        (0..self.zones.len())
            .rev()
            .find(|&z| zone_geom::contains(&self.zones[z].ring, p))
    }

    /// Selects zone `z` for editing (None: no zone).
    pub fn select_zone(&mut self, z: Option<usize>) {
        self.selected_zone = z.filter(|&z| z < self.zones.len());
    }

    /// The vertex of zone `z` nearest `p` within `tol` metres.
    pub fn nearest_zone_vertex(&self, z: usize, p: [f64; 2], tol: f64) -> Option<usize> {
        let zone = self.zones.get(z)?;
        zone.ring
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (q[0] - p[0]).hypot(q[1] - p[1])))
            .filter(|(_, d)| *d <= tol)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The edge of zone `z` nearest `p` (its first vertex), for inserting.
    pub fn nearest_zone_edge(&self, z: usize, p: [f64; 2]) -> Option<usize> {
        let ring = &self.zones.get(z)?.ring;
        let n = ring.len();
        (0..n)
            .map(|i| {
                (
                    i,
                    zone_geom::seg_ring_dist(&[ring[i], ring[(i + 1) % n]], p, p),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Replaces the outline of zone `z` with `ring` if it is a valid
    /// polygon, and re-plans; else the error says why and nothing changes.
    fn edit_ring(&mut self, z: usize, ring: Vec<[f64; 2]>) -> bool {
        let Some(zone) = self.zones.get(z) else {
            return false;
        };
        match Polygon::new(ring) {
            Ok(p) => {
                let mut zones = (*self.zones).clone();
                zones[z].ring = p.pts;
                self.error = None;
                self.set_zones(zones);
                true
            }
            Err(e) => {
                // Polygon's message speaks of the survey area.
                let e = e.to_string();
                let e = e.trim_start_matches("survey area: ");
                self.error = Some(format!("no-fly zone {:?}: {e}", zone.name));
                false
            }
        }
    }

    /// Moves vertex `i` of zone `z` to `p`.
    pub fn move_zone_vertex(&mut self, z: usize, i: usize, p: [f64; 2]) -> bool {
        let Some(mut ring) = self.zones.get(z).map(|zn| zn.ring.clone()) else {
            return false;
        };
        let Some(v) = ring.get_mut(i) else {
            return false;
        };
        *v = p;
        self.edit_ring(z, ring)
    }

    /// Inserts `p` into zone `z` after vertex `after`.
    pub fn insert_zone_vertex(&mut self, z: usize, after: usize, p: [f64; 2]) -> bool {
        let Some(mut ring) = self.zones.get(z).map(|zn| zn.ring.clone()) else {
            return false;
        };
        ring.insert((after + 1).min(ring.len()), p);
        self.edit_ring(z, ring)
    }

    /// Deletes vertex `i` of zone `z`; a triangle keeps its vertices (delete
    /// the zone instead).
    pub fn delete_zone_vertex(&mut self, z: usize, i: usize) -> bool {
        let Some(mut ring) = self.zones.get(z).map(|zn| zn.ring.clone()) else {
            return false;
        };
        if i >= ring.len() {
            return false;
        }
        if ring.len() <= 3 {
            self.error = Some(format!(
                "no-fly zone {:?}: a zone needs at least 3 vertices; delete the zone instead",
                self.zones[z].name
            ));
            return false;
        }
        ring.remove(i);
        self.edit_ring(z, ring)
    }

    /// Deletes zone `z` and re-plans.
    pub fn delete_zone(&mut self, z: usize) -> bool {
        if z >= self.zones.len() {
            return false;
        }
        let mut zones = (*self.zones).clone();
        zones.remove(z);
        self.selected_zone = None;
        self.set_zones(zones);
        true
    }

    /// Starts drawing a new zone (closed at all altitudes) by clicks.
    pub fn start_zone_drawing(&mut self) {
        self.draft = Some(Draft::default());
        self.draft_is_zone = true;
        self.selected_zone = None;
    }

    /// Closes a zone draft: a valid outline becomes a zone over all
    /// altitudes and is selected; an invalid one stays open, its problem in
    /// `error`.
    pub(super) fn close_zone(&mut self, d: Draft) -> bool {
        match Polygon::new(d.pts) {
            Ok(p) => {
                let mut zones = (*self.zones).clone();
                let name = format!("drawn zone {}", zones.len() + 1);
                zones.push(NoFlyZone {
                    name,
                    ring: p.pts,
                    band: None,
                });
                self.draft = None;
                self.draft_is_zone = false;
                self.error = None;
                let z = zones.len() - 1;
                self.set_zones(zones);
                self.selected_zone = Some(z);
                true
            }
            Err(e) => {
                let e = e.to_string();
                let e = e.trim_start_matches("survey area: ");
                self.error = Some(format!("no-fly zone: {e}"));
                false
            }
        }
    }

    /// The hover label of zone `z`: its name and altitude band.
    pub fn zone_label(&self, z: usize) -> Option<String> {
        let zone = self.zones.get(z)?;
        Some(format!("no-fly zone {:?}\n{}", zone.name, band_text(zone)))
    }
}

/// "all altitudes", or the band in metres AMSL (the DEM's vertical datum).
pub fn band_text(zone: &NoFlyZone) -> String {
    match zone.band {
        None => "all altitudes (closed from the ground up)".to_string(),
        Some(b) => format!("{:.1}–{:.1} m AMSL", b.floor_amsl_m, b.ceiling_amsl_m),
    }
}
