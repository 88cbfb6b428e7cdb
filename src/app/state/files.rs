//! Opening files: another DEM, an area file or drawn area, other surface
//! options (each at once, or with the background started on the loader
//! thread), the obstacle surface; each keeps the old terrain on an error.

use std::path::Path;
use std::sync::Arc;

use crate::dem::{self, Dem};
use crate::geo::{self, Polygon, Region};
use crate::plan::dem_file::DemFile;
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
        if self.loader.is_none() {
            self.load_dem(path);
            return;
        }
        self.loading = Some(path.to_path_buf());
        self.fitting = None;
        let (region, surface) = self.wanted();
        self.send_load(LoadRequest::Dem {
            path: path.to_path_buf(),
            region,
            surface,
        });
    }

    /// The DEM being opened in the background, if any.
    pub fn loading(&self) -> Option<&Path> {
        self.loading.as_deref()
    }

    /// What the terrain is being rebuilt for in the background ("area",
    /// "surface"), if anything: the surface fit of a 10⁷-cell crop takes
    /// seconds, so an area or surface change waits for it off this thread.
    pub fn fitting(&self) -> Option<&'static str> {
        self.fitting
    }

    /// Sends `req` to the loader; the region and surface options it holds
    /// are what the next request builds on (the newest request wins, so it
    /// must hold every change asked for since the last one came back).
    fn send_load(&mut self, req: LoadRequest) {
        let wanted = match &req {
            LoadRequest::Dem {
                region, surface, ..
            }
            | LoadRequest::Terrain {
                region, surface, ..
            } => (region.clone(), *surface),
        };
        if let Some(l) = &self.loader {
            self.load_sent += 1;
            self.load_wanted = Some(wanted);
            l.send((self.load_sent, req));
        }
    }

    /// The region and surface options of the newest load request, or the
    /// ones in place when none is out.
    fn wanted(&self) -> (Region, SurfaceOptions) {
        self.load_wanted
            .clone()
            .unwrap_or_else(|| (self.region.clone(), self.surface))
    }

    /// Uses `region` as the area: with the background started its terrain
    /// is built on the loader thread and [`ViewerState::poll`] puts it in
    /// place (true: asked for; an error shows then and the old area stays);
    /// else at once, as [`ViewerState::set_region`]. While a DEM is being
    /// opened the region goes with it, so the newest request still holds
    /// both.
    pub fn request_region(&mut self, region: Region) -> bool {
        if self.loader.is_none() {
            return self.set_region(region);
        }
        let (_, surface) = self.wanted();
        match self.loading.clone() {
            Some(path) => self.send_load(LoadRequest::Dem {
                path,
                region,
                surface,
            }),
            None => {
                self.fitting = Some("area");
                self.send_load(LoadRequest::Terrain {
                    dem: self.dem.clone(),
                    dem_box: self.region.bbox(),
                    file: self.dem_file.clone(),
                    obstacles: self.obstacles.clone(),
                    region,
                    surface,
                    what: "area",
                });
            }
        }
        true
    }

    /// Uses other surface options, the terrain rebuilt (on the loader thread
    /// when started, see [`ViewerState::request_region`]) and re-planned;
    /// false when nothing changed or (at once) on an error.
    pub fn request_surface(&mut self, surface: SurfaceOptions) -> bool {
        let (region, wanted) = self.wanted();
        if surface == wanted {
            return false;
        }
        if self.loader.is_none() {
            let ok = self.set_surface(surface);
            if ok {
                self.request_replan();
            }
            return ok;
        }
        // While a DEM is being opened the options go with it.
        if let Some(path) = self.loading.clone() {
            self.send_load(LoadRequest::Dem {
                path,
                region,
                surface,
            });
            return true;
        }
        // An area asked for and not back yet keeps its name in an error.
        let what = if self.fitting == Some("area") {
            "area"
        } else {
            "surface"
        };
        self.fitting = Some(what);
        self.send_load(LoadRequest::Terrain {
            dem: self.dem.clone(),
            dem_box: self.region.bbox(),
            file: self.dem_file.clone(),
            obstacles: self.obstacles.clone(),
            region,
            surface,
            what,
        });
        true
    }

    /// Puts the newest finished load in place (older ones, overtaken by a
    /// newer request, are dropped); true when one came back.
    pub(super) fn take_loaded(&mut self) -> bool {
        let Some((generation, loaded)) = self.loader.as_ref().and_then(|l| l.newest()) else {
            return false;
        };
        if generation < self.load_sent {
            return false;
        }
        self.loading = None;
        self.fitting = None;
        self.load_wanted = None;
        match loaded {
            Loaded::Dem { surface, opened } => {
                if opened.is_ok() {
                    self.surface = surface;
                }
                self.take_opened(opened);
            }
            Loaded::Terrain {
                dem,
                surface,
                what,
                result,
            } => match result {
                Ok(t) => {
                    self.surface = surface;
                    self.take_terrain(dem, t);
                }
                Err(e) => self.error = Some(format!("{what}: {e}")),
            },
        }
        true
    }

    /// The terrain of this DEM over `region`, with the obstacle surface if
    /// any, and the DEM it was built on (a new window of the file, where the
    /// region needs one).
    pub(super) fn terrain_for_region(
        &self,
        region: Region,
        surface: SurfaceOptions,
    ) -> Result<(Arc<Dem>, Terrain), ViewerError> {
        let dem = dem_for_region(
            &self.dem,
            self.region.bbox(),
            self.dem_file.as_deref(),
            &region,
        )?;
        let t = terrain_with(&dem, self.obstacles.as_ref(), region, surface)?;
        Ok((dem, t))
    }

    /// The file `dem` was read from for its area, if any (see [`DemFile`]).
    pub fn dem_file(&self) -> Option<&DemFile> {
        self.dem_file.as_deref()
    }

    /// States that `dem` was read from `file` (for its area, or whole): each
    /// new area then reads the part of the file it needs. The view command
    /// reads the first part itself, before the state exists.
    pub fn with_dem_file(mut self, file: Option<impl Into<Arc<DemFile>>>) -> ViewerState {
        self.dem_file = file.map(Into::into);
        self
    }

    /// Sets (or, with None, removes) the obstacle surface and re-plans; on an
    /// error (a DSM of another place) the old terrain stays.
    pub fn set_obstacles(&mut self, dsm: Option<Dem>) -> bool {
        self.use_obstacles(dsm.map(|d| ObstacleSource::Dem(Arc::new(d))))
    }

    /// Uses the obstacle surface in the file at `path` (`--obstacles`) as
    /// [`ViewerState::set_obstacles`] does. A grid in the planning CRS is
    /// read only over each terrain's window ([`plan::dem_file::read_dsm_for`]),
    /// so memory follows the area; any other file is read whole, once.
    pub fn load_obstacles(&mut self, path: &Path) -> bool {
        match ObstacleSource::open(path, &plan::terrain::planning_crs(&self.dem)) {
            Ok(src) => self.use_obstacles(Some(src)),
            Err(e) => {
                self.error = Some(format!("obstacles: {e}"));
                false
            }
        }
    }

    /// Uses the obstacle surface `src` (None: none) as
    /// [`ViewerState::set_obstacles`] does.
    pub fn use_obstacles(&mut self, src: Option<ObstacleSource>) -> bool {
        let old = std::mem::replace(&mut self.obstacles, src);
        match self.terrain_for_region(self.region.clone(), self.surface) {
            Ok((dem, t)) => self.take_terrain(dem, t),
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
                self.dem_file = o.file;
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
    /// region, with holes and several parts where the file has them; its
    /// terrain is built as [`ViewerState::request_region`] builds it.
    pub fn load_area(&mut self, path: &Path) -> bool {
        let crs = plan::terrain::planning_crs(&self.dem);
        self.area_warnings.clear();
        match geo::area_file::read_region_noted(path, &crs) {
            Ok((r, warnings)) => {
                self.area_warnings = warnings;
                self.request_region(r)
            }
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
            Ok((dem, t)) => self.take_terrain(dem, t),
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
    /// Set when `dem` was read from this file for its area.
    pub file: Option<Arc<DemFile>>,
    pub terrain: Terrain,
}

/// What the loader thread is asked for.
pub enum LoadRequest {
    /// Another DEM, its terrain around `region` (see [`open_dem`]).
    Dem {
        path: std::path::PathBuf,
        region: Region,
        surface: SurfaceOptions,
    },
    /// A new terrain of the DEM shown: another region or surface options,
    /// the obstacle surface kept; `what` names the change in an error.
    Terrain {
        dem: Arc<Dem>,
        /// The box of the region whose terrain `dem` holds.
        dem_box: [f64; 4],
        /// The file `dem` was read from: another region reads its own part.
        file: Option<Arc<DemFile>>,
        obstacles: Option<ObstacleSource>,
        region: Region,
        surface: SurfaceOptions,
        what: &'static str,
    },
}

/// What the loader thread gives back.
pub enum Loaded {
    /// The DEM opened (or why not), with the surface options it was fitted with.
    Dem {
        surface: SurfaceOptions,
        opened: Result<Opened, ViewerError>,
    },
    Terrain {
        /// The DEM the terrain was built on (another window of the file
        /// where the region needed one).
        dem: Arc<Dem>,
        surface: SurfaceOptions,
        what: &'static str,
        result: Result<Terrain, ViewerError>,
    },
}

/// The loader thread's job.
pub fn load(req: LoadRequest) -> Loaded {
    match req {
        LoadRequest::Dem {
            path,
            region,
            surface,
        } => Loaded::Dem {
            surface,
            opened: open_dem(&path, &region, surface),
        },
        LoadRequest::Terrain {
            dem,
            dem_box,
            file,
            obstacles,
            region,
            surface,
            what,
        } => match dem_for_region(&dem, dem_box, file.as_deref(), &region) {
            Ok(dem) => {
                let result = terrain_with(&dem, obstacles.as_ref(), region, surface);
                Loaded::Terrain {
                    dem,
                    surface,
                    what,
                    result,
                }
            }
            Err(e) => Loaded::Terrain {
                dem,
                surface,
                what,
                result: Err(e),
            },
        },
    }
}

/// The DEM `region`'s terrain is built on, `dem` holding the terrain of a
/// region of box `dem_box`: `dem` itself, or (where it was read from `file`
/// for its area) the part of the file the region needs
/// ([`DemFile::dem_for`]). A window never serves another region: its terrain
/// would be built on the wrong ground, so without its file that is refused.
fn dem_for_region(
    dem: &Arc<Dem>,
    dem_box: [f64; 4],
    file: Option<&DemFile>,
    region: &Region,
) -> Result<Arc<Dem>, ViewerError> {
    match file {
        Some(f) => {
            // Said from the header: a whole read just to refuse would cost
            // the file's memory.
            f.check_meets(region.bbox())?;
            Ok(f.dem_for(dem, dem_box, region.bbox())?)
        }
        None if dem.window.is_none() => Ok(dem.clone()),
        None => Err(ViewerError::WindowWithoutFile(dem.source.clone())),
    }
}

/// The obstacle surface as the viewer keeps it, for every terrain it builds.
#[derive(Debug, Clone)]
pub enum ObstacleSource {
    /// In memory, whole: a DSM given as data, or a file that is not a grid
    /// in the planning CRS (it is resampled from its whole extent).
    Dem(Arc<Dem>),
    /// A grid in the planning CRS, read over each terrain's window.
    File(Arc<DemFile>),
}

impl ObstacleSource {
    /// The obstacle surface in the file at `path`, for terrains in `crs` (the
    /// planning CRS): kept as its file when it is a grid in that CRS (read
    /// over each terrain's window), else read whole now.
    pub fn open(path: &Path, crs: &geo::Crs) -> Result<ObstacleSource, dem::DemError> {
        match DemFile::open(path)? {
            Some(f) if f.grid.is_some() && f.crs == *crs => Ok(ObstacleSource::File(Arc::new(f))),
            _ => Ok(ObstacleSource::Dem(Arc::new(dem::load(path)?))),
        }
    }
}

/// The terrain of `dem` over `region`, with the obstacle surface `obstacles` if any.
fn terrain_with(
    dem: &Dem,
    obstacles: Option<&ObstacleSource>,
    region: Region,
    surface: SurfaceOptions,
) -> Result<Terrain, ViewerError> {
    let t = Terrain::build_region(dem, region, surface)?;
    Ok(match obstacles {
        None => t,
        Some(ObstacleSource::Dem(d)) => t.with_obstacles(d)?,
        Some(ObstacleSource::File(f)) => {
            let dsm = plan::dem_file::read_dsm_for(&f.path, &t)?;
            t.with_obstacles(&dsm)?
        }
    })
}

/// Reads the DEM at `path` and builds its terrain around `region` if the
/// region lies on it, else around a rectangle over its centre. A file read
/// per area ([`DemFile`]) is read only over that terrain's window, or only
/// its points near the area are fitted. Errors name the file.
pub fn open_dem(
    path: &Path,
    region: &Region,
    surface: SurfaceOptions,
) -> Result<Opened, ViewerError> {
    let in_file = |e: ViewerError| ViewerError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    let file = DemFile::open(path)?.map(Arc::new);
    if let Some(f) = &file {
        // An error (a box off a cloud) is said by the whole read below, or
        // the centre's area is planned.
        if let Ok(Some(dem)) = f.points_window(region.bbox()) {
            // Points near the region fitted, as `terracover plan` fits them.
            if let Ok(terrain) = Terrain::build_region(&dem, region.clone(), surface) {
                return Ok(Opened { dem, file, terrain });
            }
        }
    }
    if let Some((f, g)) = file.as_ref().and_then(|f| Some((f, f.grid.as_ref()?))) {
        let range = f.range_for(region.bbox());
        if let Some(range) = range {
            let dem = dem::load_window(path, range)?;
            if let Ok(terrain) = Terrain::build_region(&dem, region.clone(), surface) {
                return Ok(Opened { dem, file, terrain });
            }
        }
        // A region off the grid (another place's) needs none of the file:
        // the window of its centre is read. One that straddles the grid's
        // edge is tried on the whole grid below, as a whole read always was.
        if range.is_some() || !plan::terrain::boxes_meet(g.bounds(), region.bbox()) {
            let area = central_area(g.bounds(), &g.crs, &g.crs).map_err(|e| in_file(e.into()))?;
            if let Some(range) = f.range_for(area.bbox()) {
                let dem = dem::load_window(path, range)?;
                let terrain = Terrain::build(&dem, area, surface).map_err(|e| in_file(e.into()))?;
                return Ok(Opened { dem, file, terrain });
            }
        }
    }
    let dem = dem::load(path)?;
    if let Ok(terrain) = Terrain::build_region(&dem, region.clone(), surface) {
        return Ok(Opened { dem, file, terrain });
    }
    let crs = plan::terrain::planning_crs(&dem);
    let area = central_area(dem.bounds(), &dem.crs, &crs).map_err(|e| in_file(e.into()))?;
    let terrain = Terrain::build(&dem, area, surface).map_err(|e| in_file(e.into()))?;
    Ok(Opened { dem, file, terrain })
}

/// A rectangle over the central 40 % of a DEM whose node bounds are `b` in
/// its CRS `dem_crs`, in `crs` (its planning CRS).
fn central_area(b: [f64; 4], dem_crs: &geo::Crs, crs: &geo::Crs) -> Result<Polygon, geo::GeoError> {
    let [x0, y0, x1, y1] = b;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.2 * (x1 - x0), 0.2 * (y1 - y0));
    let mut pts = vec![
        [cx - hx, cy - hy],
        [cx + hx, cy - hy],
        [cx + hx, cy + hy],
        [cx - hx, cy + hy],
    ];
    if dem_crs.is_geographic() {
        for p in &mut pts {
            *p = geo::crs::from_lonlat(crs, p[0], p[1])?;
        }
    }
    Polygon::new(pts)
}
