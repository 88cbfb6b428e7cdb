//! Opening files: another DEM (at once or on the loader thread), an area
//! file, the obstacle surface; each keeps the old terrain on an error.

use std::path::Path;
use std::sync::Arc;

use crate::dem::{self, Dem};
use crate::geo::{self, Polygon, Region};
use crate::plan::{self, Terrain};
use crate::surface::SurfaceOptions;

use super::{ViewerError, ViewerState};

impl ViewerState {
    /// Opens another DEM. On any error (unreadable file, area outside it)
    /// the message goes to `error` and the previous DEM stays.
    pub fn load_dem(&mut self, path: &Path) -> bool {
        let opened = open_dem(path, &self.region, self.surface);
        self.take_opened(opened)
    }

    /// Opens another DEM off this thread when the background is started (a
    /// large DEM takes seconds to read and fit); [`ViewerState::poll`] puts
    /// it in place. Without the background, as [`ViewerState::load_dem`].
    pub fn load_dem_in_background(&mut self, path: &Path) {
        match &self.loader {
            Some(l) => {
                self.loading = Some(path.to_path_buf());
                l.send(LoadRequest {
                    path: path.to_path_buf(),
                    region: self.region.clone(),
                    surface: self.surface,
                });
            }
            None => {
                self.load_dem(path);
            }
        }
    }

    /// The DEM being opened in the background, if any.
    pub fn loading(&self) -> Option<&Path> {
        self.loading.as_deref()
    }

    /// The terrain of this DEM over `region`, with the obstacle surface if any.
    pub(super) fn terrain_for_region(
        &self,
        region: Region,
        surface: SurfaceOptions,
    ) -> Result<Terrain, plan::PlanError> {
        let t = Terrain::build_region(&self.dem, region, surface)?;
        match &self.obstacles {
            Some(d) => t.with_obstacles(d),
            None => Ok(t),
        }
    }

    /// Sets (or, with None, removes) the obstacle surface and re-plans; on an
    /// error (a DSM of another place) the old terrain stays.
    pub fn set_obstacles(&mut self, dsm: Option<Dem>) -> bool {
        let old = std::mem::replace(&mut self.obstacles, dsm.map(Arc::new));
        match self.terrain_for_region(self.region.clone(), self.surface) {
            Ok(t) => {
                let dem = self.dem.clone();
                self.take_terrain(dem, t)
            }
            Err(e) => {
                self.obstacles = old;
                self.error = Some(format!("obstacles: {e}"));
                false
            }
        }
    }

    pub(super) fn take_opened(&mut self, opened: Result<Opened, ViewerError>) -> bool {
        match opened {
            Ok(o) => {
                self.obstacles = None;
                self.take_terrain(Arc::new(o.dem), o.terrain)
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Puts `t` in place with its area and region (a terrain holds both).
    pub(super) fn take_terrain(&mut self, dem: Arc<Dem>, t: Terrain) -> bool {
        self.dem = dem;
        self.area = t.area.clone();
        self.region = t.region.clone();
        self.terrain = Arc::new(t);
        self.error = None;
        self.draft = None;
        self.draft_is_zone = false;
        self.request_replan();
        true
    }

    /// Loads a polygon file (in any CRS the reader knows) as the area: a
    /// region, with holes and several parts where the file has them.
    pub fn load_area(&mut self, path: &Path) -> bool {
        let crs = plan::terrain::planning_crs(&self.dem);
        match geo::area_file::read_region(path, &crs) {
            Ok(r) => self.set_region(r),
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Uses `area` (planning CRS), without holes; on an error the old area stays.
    pub fn set_area(&mut self, area: Polygon) -> bool {
        self.set_region(Region::single(area))
    }

    /// Uses `region` (planning CRS, validated by [`Region::new`]); on an
    /// error the old region stays.
    pub fn set_region(&mut self, region: Region) -> bool {
        match self.terrain_for_region(region, self.surface) {
            Ok(t) => {
                let dem = self.dem.clone();
                self.take_terrain(dem, t)
            }
            Err(e) => {
                self.error = Some(format!("area: {e}"));
                false
            }
        }
    }
}

/// A DEM read and fitted; the terrain holds the region it will be planned on.
pub struct Opened {
    pub dem: Dem,
    pub terrain: Terrain,
}

/// What the DEM loader thread is asked to open.
pub struct LoadRequest {
    pub path: std::path::PathBuf,
    pub region: Region,
    pub surface: SurfaceOptions,
}

/// Reads the DEM at `path` and builds its terrain around `region` if the
/// region lies on it, else around a rectangle over its centre. Errors name
/// the file.
pub fn open_dem(
    path: &Path,
    region: &Region,
    surface: SurfaceOptions,
) -> Result<Opened, ViewerError> {
    let dem = dem::load(path)?;
    if let Ok(terrain) = Terrain::build_region(&dem, region.clone(), surface) {
        return Ok(Opened { dem, terrain });
    }
    let crs = plan::terrain::planning_crs(&dem);
    let in_file = |e: ViewerError| ViewerError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    let area = central_area(&dem, &crs).map_err(|e| in_file(e.into()))?;
    let terrain = Terrain::build(&dem, area, surface).map_err(|e| in_file(e.into()))?;
    Ok(Opened { dem, terrain })
}

/// A rectangle over the central 40 % of `dem`, in `crs` (its planning CRS).
fn central_area(dem: &Dem, crs: &geo::Crs) -> Result<Polygon, geo::GeoError> {
    let [x0, y0, x1, y1] = dem.bounds();
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.2 * (x1 - x0), 0.2 * (y1 - y0));
    let mut pts = vec![
        [cx - hx, cy - hy],
        [cx + hx, cy - hy],
        [cx + hx, cy + hy],
        [cx - hx, cy + hy],
    ];
    if dem.crs.is_geographic() {
        for p in &mut pts {
            *p = geo::crs::from_lonlat(crs, p[0], p[1])?;
        }
    }
    Polygon::new(pts)
}
