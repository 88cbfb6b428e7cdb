//! Which part of a DEM file a terrain reads: a grid's window around the area
//! (the tiles, strips or rows that meet it), the points or ground returns
//! near the area fitted, an obstacle surface over the terrain's window. One
//! policy for `terracover plan`, the viewer's areas and a plan's reload, so
//! each builds its terrain on the same nodes and memory follows the area.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::terrain::{area_misses, bounds_text, box_inside, boxes_meet, read_window_for, Terrain};
use super::PlanError;
use crate::dem::{self, Dem, DemError, Grid, NodeRange};
use crate::geo::Crs;

/// A DEM file in a projected CRS that is read per area: its path, CRS and,
/// for a grid, its header.
#[derive(Debug, Clone, PartialEq)]
pub struct DemFile {
    pub path: PathBuf,
    pub crs: Crs,
    /// A GeoTIFF or ESRI ASCII grid's geometry; None for XYZ points and
    /// LAS/LAZ clouds, whose extent is known only once streamed.
    pub grid: Option<Grid>,
}

impl DemFile {
    /// The file at `path` when it is read per area; None for `.hgt` and the
    /// bundled DEM, and for any file in a geographic CRS (reprojected whole).
    /// Errors are those of its header (or its `.prj`).
    pub fn open(path: &Path) -> Result<Option<DemFile>, DemError> {
        if let Some(g) = dem::read_grid(path)? {
            return Ok((!g.crs.is_geographic()).then(|| DemFile {
                path: path.to_path_buf(),
                crs: g.crs.clone(),
                grid: Some(g),
            }));
        }
        let crs = match dem::extension(path).as_str() {
            "xyz" | "csv" | "txt" => dem::prj::crs_beside(path)?,
            "las" | "laz" => dem::las::read_crs(path)?,
            _ => return Ok(None),
        };
        Ok((!crs.is_geographic()).then(|| DemFile {
            path: path.to_path_buf(),
            crs,
            grid: None,
        }))
    }

    /// A grid's nodes that the terrain of an area with box `b` keeps; None
    /// for points, or where the box leaves the grid (then the file is read
    /// whole, so the messages about an area off the DEM stay those of a
    /// whole read).
    pub fn range_for(&self, b: [f64; 4]) -> Option<NodeRange> {
        read_window_for(self.grid.as_ref()?, b)
    }

    /// Refuses an area with box `b` that does not meet a grid at all, as the
    /// planner refuses it on the whole file, without reading it.
    pub fn check_meets(&self, b: [f64; 4]) -> Result<(), PlanError> {
        match &self.grid {
            Some(g) if !boxes_meet(g.bounds(), b) => Err(area_misses(
                &self.path.display().to_string(),
                b,
                &bounds_text(g.bounds(), &g.crs),
            )),
            _ => Ok(()),
        }
    }

    /// Whether `dem` is exactly the window `range` of a grid.
    pub fn holds(dem: &Dem, range: NodeRange) -> bool {
        dem.window.is_some_and(|w| w.offset == [range.c0, range.r0])
            && dem.cols == range.c1 - range.c0
            && dem.rows == range.r1 - range.r0
    }

    /// The DEM to build the terrain of an area with box `b` on, `current`
    /// being the one the terrain of an area of box `current_box` was built
    /// on: `current` again for the same box, or where it already is the
    /// window `b` needs (or the whole grid, for a box off it); else read:
    /// the grid's window, or the points near `b` fitted (the whole file
    /// where `b` leaves them), as `terracover plan` reads them.
    pub fn dem_for(
        &self,
        current: &Arc<Dem>,
        current_box: [f64; 4],
        b: [f64; 4],
    ) -> Result<Arc<Dem>, DemError> {
        let reuse = b == current_box
            || match (&self.grid, self.range_for(b)) {
                // Points are fitted afresh for another box.
                (None, _) => false,
                (Some(_), Some(r)) => Self::holds(current, r),
                (Some(_), None) => current.window.is_none(),
            };
        if reuse {
            return Ok(current.clone());
        }
        Ok(Arc::new(self.read_for(b)?))
    }

    /// The DEM of an area with box `b` read as `terracover plan` reads it:
    /// a grid's window, an XYZ file's points within
    /// [`dem::xyz::WINDOW_MARGIN_M`] fitted, a cloud's ground points there
    /// gridded; the whole file where `b` leaves a grid or the points.
    pub fn read_for(&self, b: [f64; 4]) -> Result<Dem, DemError> {
        if self.grid.is_none() {
            return self.read_points(b);
        }
        match self.range_for(b) {
            Some(r) => dem::load_window(&self.path, r),
            None => dem::load(&self.path),
        }
    }

    fn read_points(&self, b: [f64; 4]) -> Result<Dem, DemError> {
        match self.points_window(b)? {
            Some(d) => Ok(d),
            None => dem::load(&self.path),
        }
    }

    /// Points or a cloud: those near `b` fitted or gridded; None where `b`
    /// leaves the points of an XYZ file, and for a grid. A box that does not
    /// meet a cloud is an error naming both extents.
    pub fn points_window(&self, b: [f64; 4]) -> Result<Option<Dem>, DemError> {
        if self.grid.is_some() {
            return Ok(None);
        }
        if matches!(dem::extension(&self.path).as_str(), "las" | "laz") {
            return dem::las::read_window(&self.path, b).map(Some);
        }
        let opts = dem::xyz::FitOptions::default();
        dem::xyz::read_window(&self.path, &opts, b)
    }
}

/// The obstacle surface (`--obstacles`) at `p` for `terrain`, read only over
/// the terrain's window (plus two posts) where it is a GeoTIFF or ASC grid in
/// the planning CRS that covers the window; otherwise whole (resampling needs
/// its whole extent).
pub fn read_dsm_for(p: &Path, terrain: &Terrain) -> Result<Dem, DemError> {
    if let Some(g) = dem::read_grid(p)? {
        let w = terrain.dem.bounds();
        if g.crs == *terrain.crs() && box_inside(w, g.bounds()) {
            // The posts plan::obstacles crops to, and one more each side so
            // its crop of the window is the same.
            let range = super::obstacles::posts_around(&g, w, 1.0);
            let mut d = dem::load_window(p, range)?;
            // A plain grid to plan::obstacles, which crops it itself.
            d.window = None;
            return Ok(d);
        }
    }
    dem::load(p)
}
