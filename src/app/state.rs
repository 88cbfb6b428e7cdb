//! The viewer's state, free of any window: the DEM, the area (loaded or being
//! drawn), the terrain built from them, the planning parameters, the newest
//! plan and its scene, and the messages shown to the user.
//!
//! Every action a panel or a click can take is a method here (this file:
//! building and planning; the state/ files: the other rooms), so the window
//! only translates input into these calls and tests drive them directly.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::analysis::coverage::CoverageGrid;
use crate::analysis::profile::{PathPoint, Profile};
use crate::analysis::raster::OverlayKind;
use crate::analysis::CoverageReport;
use crate::dem::Dem;
use crate::geo::zone::NoFlyZone;
use crate::geo::{Polygon, Region};
use crate::plan::dem_file::DemFile;
use crate::plan::{self, Plan, PlanParams, Terrain};
use crate::scene::{self, Legend, Mesh, Scene, SceneOptions};
use crate::surface::SurfaceOptions;

// Each file is one room of actions on the state.
mod analysis;
mod display;
mod drawing;
mod export;
mod files;
mod holes;
mod stats;
mod zones;
pub use drawing::Draft;
pub use files::{load, open_dem, LoadRequest, Loaded, ObstacleSource, Opened};
pub use holes::HoleVertex;
pub use zones::band_text;

pub use super::error::ViewerError;

use super::planner::{self, Analyser, PlanOutput, Planner, Request, SharedCache};

/// How long a plan must stay the newest before it is analysed: the analysis
/// takes up to a second on a large area, so it waits until a drag settles.
pub const SETTLE: Duration = Duration::from_millis(300);

/// The analysis of the plan shown.
#[derive(Clone)]
pub struct Coverage {
    pub report: CoverageReport,
    pub grid: Arc<CoverageGrid>,
}

/// Everything the viewer shows, and the actions on it.
pub struct ViewerState {
    pub dem: Arc<Dem>,
    /// The file `dem` was read from for its area ([`DemFile`]: a grid's
    /// window, the points near the area fitted): each area reads its own
    /// part of it, so memory follows the area, not the file. None when `dem`
    /// is a whole DEM (the bundled one, `.hgt`, a geographic DEM).
    dem_file: Option<Arc<DemFile>>,
    /// The obstacle surface (`--obstacles`), applied to every terrain built
    /// for this DEM; dropped when another DEM is opened (it is of this place).
    pub obstacles: Option<ObstacleSource>,
    /// The first part's outer ring of `region` (the whole area when it has
    /// no holes and one part), as `Terrain::area` is.
    pub area: Polygon,
    /// The survey region: its parts with their holes (issue 17).
    pub region: Region,
    pub surface: SurfaceOptions,
    pub terrain: Arc<Terrain>,
    pub params: PlanParams,
    pub scene_options: SceneOptions,
    /// The newest plan and scene (None when planning failed: see `plan_error`).
    pub plan: Option<Plan>,
    pub scene: Option<Scene>,
    /// Bumped each time `plan`/`scene` change, so the window re-uploads.
    pub scene_version: u64,
    /// The last error of loading a file or drawing an area.
    pub error: Option<String>,
    /// What the last area file's reader warned of (a shapefile without its
    /// `.prj`, say): the area was read, but the user should know.
    pub area_warnings: Vec<String>,
    /// The last planning error (parameters the planner refused).
    pub plan_error: Option<String>,
    /// The polygon being drawn, if drawing.
    pub draft: Option<Draft>,
    /// What the draft becomes when closed: the area, or a new no-fly zone.
    pub draft_is_zone: bool,
    /// The no-fly zones (plan CRS) every plan is cut and routed around
    /// (`--no-fly`, "open no-fly zones…", or drawn), and the margin kept.
    pub zones: Arc<Vec<NoFlyZone>>,
    pub no_fly_margin_m: f64,
    /// The zone whose vertices the view edits.
    pub selected_zone: Option<usize>,
    /// The heat map draped on the terrain, if any (see [`ViewerState::set_overlay`]).
    overlay: Option<OverlayKind>,
    /// The coverage analysis of the plan shown, once it has run.
    pub coverage: Option<Coverage>,
    pub analysis_error: Option<String>,
    planner: Option<Planner>,
    analyser: Option<Analyser>,
    mesh_cache: SharedCache,
    /// Generation of the newest request sent, and of the newest result applied.
    sent: u64,
    applied: u64,
    applied_at: Instant,
    /// The generation of the plan shown, of the last one analysed or asked for.
    plan_generation: u64,
    coverage_of: u64,
    analysis_asked: u64,
    /// The terrain the plan shown was made on.
    shown_terrain: Option<Arc<Terrain>>,
    /// The loader thread (DEMs, and terrains of a new area or surface), its
    /// requests numbered so only the newest one's answer is applied.
    loader: Option<super::worker::Latest<(u64, LoadRequest), (u64, Loaded)>>,
    load_sent: u64,
    /// The region and surface options the newest load request holds.
    load_wanted: Option<(Region, SurfaceOptions)>,
    loading: Option<std::path::PathBuf>,
    fitting: Option<&'static str>,
    /// The shown plan's draped map, kept so display changes need not re-drape.
    map: Option<(OverlayKind, Arc<Mesh>, Legend)>,
    /// The profile panel: the analysed plan's profile, the path point under
    /// the panel's cursor (marked in the 3D view) and the photo the 3D view
    /// points at (marked on the panel).
    profile: Option<Arc<Profile>>,
    profile_cursor: Option<PathPoint>,
    profile_photo: Option<usize>,
    /// `dem`'s height range (see [`ViewerState::elevation_range`]).
    elevation: Derived<Dem, Option<(f64, f64)>>,
    /// The terrain surface's height bounds (see [`ViewerState::ground_heights`]).
    ground_heights: Derived<Terrain, (f64, f64)>,
}

/// A value derived from the object behind an `Arc`, kept with a weak
/// reference to that object so that another one (at any address, even the
/// same) is derived afresh.
struct Derived<T, V>(std::sync::Mutex<Option<(std::sync::Weak<T>, V)>>);

impl<T, V: Clone> Derived<T, V> {
    fn new() -> Self {
        Derived(std::sync::Mutex::new(None))
    }

    fn get(&self, of: &Arc<T>, derive: impl FnOnce(&T) -> V) -> V {
        let mut cache = self.0.lock().unwrap_or_else(|e| e.into_inner());
        match &*cache {
            Some((weak, v)) if std::sync::Weak::ptr_eq(weak, &Arc::downgrade(of)) => v.clone(),
            _ => {
                let v = derive(of);
                *cache = Some((Arc::downgrade(of), v.clone()));
                v
            }
        }
    }
}

impl ViewerState {
    /// The lowest and highest height of `dem`, taken once per DEM: the tools
    /// panel shows it every frame, and a 10⁸-cell DEM took some 100 ms a
    /// scan.
    pub fn elevation_range(&self) -> Option<(f64, f64)> {
        self.elevation.get(&self.dem, Dem::elevation_range)
    }

    /// Bounds of the terrain surface's heights (its control net's, which
    /// hold the surface), taken once per terrain: a pick on the 3D view
    /// clips its ray to them, and on a 10⁷-node surface the scan took
    /// about 10 ms.
    pub fn ground_heights(&self) -> (f64, f64) {
        self.ground_heights
            .get(&self.terrain, |t| crate::scene::height_bounds(&t.surface))
    }

    /// The state for `dem` and `area` (planning CRS), planned once, synchronously.
    pub fn new(
        dem: Dem,
        area: Polygon,
        surface: SurfaceOptions,
        params: PlanParams,
        scene_options: SceneOptions,
    ) -> Result<ViewerState, ViewerError> {
        ViewerState::new_region(dem, Region::single(area), surface, params, scene_options)
    }

    /// The state for `dem` and a region with holes or several parts
    /// (planning CRS), planned once, synchronously, on
    /// [`Terrain::build_region`] as `terracover plan` plans it.
    pub fn new_region(
        dem: Dem,
        region: Region,
        surface: SurfaceOptions,
        params: PlanParams,
        scene_options: SceneOptions,
    ) -> Result<ViewerState, ViewerError> {
        let terrain = Terrain::build_region(&dem, region, surface)?;
        let mut s = ViewerState {
            dem: Arc::new(dem),
            dem_file: None,
            elevation: Derived::new(),
            ground_heights: Derived::new(),
            obstacles: None,
            area: terrain.area.clone(),
            region: terrain.region.clone(),
            surface,
            terrain: Arc::new(terrain),
            params,
            scene_options,
            plan: None,
            scene: None,
            scene_version: 0,
            error: None,
            area_warnings: Vec::new(),
            plan_error: None,
            draft: None,
            draft_is_zone: false,
            zones: Arc::new(Vec::new()),
            no_fly_margin_m: plan::no_fly::DEFAULT_MARGIN_M,
            selected_zone: None,
            overlay: None,
            coverage: None,
            analysis_error: None,
            planner: None,
            analyser: None,
            mesh_cache: SharedCache::default(),
            sent: 0,
            applied: 0,
            applied_at: Instant::now(),
            plan_generation: 0,
            coverage_of: 0,
            analysis_asked: 0,
            shown_terrain: None,
            loader: None,
            load_sent: 0,
            load_wanted: None,
            loading: None,
            fitting: None,
            map: None,
            profile: None,
            profile_cursor: None,
            profile_photo: None,
        };
        s.replan();
        Ok(s)
    }

    /// The bundled DEM and area with default parameters.
    pub fn bundled() -> Result<ViewerState, ViewerError> {
        let dem = crate::assets::dem()?;
        let area = crate::assets::area(&plan::terrain::planning_crs(&dem))?;
        ViewerState::new(
            dem,
            area,
            SurfaceOptions::default(),
            PlanParams::default(),
            SceneOptions::default(),
        )
    }

    /// Plans and analyses off this thread from now on:
    /// [`ViewerState::request_replan`] sends work to background threads and
    /// [`ViewerState::poll`] applies it. If a thread cannot start, that work
    /// stays on this thread (slower, still correct).
    pub fn start_background(&mut self) {
        if self.planner.is_none() {
            self.planner = planner::spawn_planner(self.mesh_cache.clone())
                .map_err(|e| {
                    eprintln!("warning: no planner thread ({e}); planning in the UI thread")
                })
                .ok();
        }
        if self.loader.is_none() {
            self.loader = super::worker::Latest::spawn(
                "terracover-loader",
                |(generation, r): (u64, LoadRequest)| (generation, load(r)),
            )
            .map_err(|e| {
                eprintln!("warning: no loader thread ({e}); opening DEMs in the UI thread")
            })
            .ok();
        }
        if self.analyser.is_none() {
            self.analyser = planner::spawn_analyser()
                .map_err(|e| {
                    eprintln!("warning: no analysis thread ({e}); analysing in the UI thread")
                })
                .ok();
        }
    }

    /// Sets the planning parameters (the terrain stays).
    pub fn set_params(&mut self, params: PlanParams) {
        self.params = params;
    }

    /// Sets the surface options; the terrain is rebuilt when they differ.
    /// Returns whether it was rebuilt; on an error the old surface stays.
    pub fn set_surface(&mut self, surface: SurfaceOptions) -> bool {
        if surface == self.surface {
            return false;
        }
        match self.terrain_for_region(self.region.clone(), surface) {
            Ok((dem, t)) => {
                self.surface = surface;
                self.dem = dem;
                self.terrain = Arc::new(t);
                self.error = None;
                true
            }
            Err(e) => {
                self.error = Some(format!("surface: {e}"));
                false
            }
        }
    }

    /// Re-plans now, on this thread; returns whether it succeeded.
    pub fn replan(&mut self) -> bool {
        self.sent += 1;
        let out = planner::compute(&self.request(), |t, r| {
            planner::cached_mesh(&self.mesh_cache, t, r)
        });
        self.apply(out);
        self.plan_error.is_none()
    }

    fn request(&self) -> Request {
        Request {
            generation: self.sent,
            terrain: self.terrain.clone(),
            params: self.params.clone(),
            scene: self.scene_options.clone(),
            zones: self.zones.clone(),
            margin_m: self.no_fly_margin_m,
        }
    }

    /// Asks for a new plan: in the background when started, else at once.
    /// When only the flight parameters changed, the plan shown is
    /// rescheduled here instead (no geometry to redo).
    pub fn request_replan(&mut self) {
        if self.reschedule() {
            return;
        }
        match &self.planner {
            Some(p) => {
                self.sent += 1;
                p.send(self.request());
            }
            None => {
                self.replan();
            }
        }
    }

    /// Reschedules the plan shown for `self.params.flight` if nothing else
    /// changed; true when it did (or when the new flight was refused, with
    /// the reason in `plan_error`).
    fn reschedule(&mut self) -> bool {
        let (Some(plan), Some(t)) = (&self.plan, &self.shown_terrain) else {
            return false;
        };
        // A plan on its way was made with the old flight parameters: it
        // would overwrite this, so it must be re-planned instead.
        if self.busy() || !Arc::ptr_eq(t, &self.terrain) {
            return false;
        }
        let mut same_geometry = plan.params();
        same_geometry.flight = self.params.flight;
        if same_geometry != self.params {
            return false;
        }
        // Other zones (or margin) move the lines: a new plan, not a new schedule.
        let same_margin =
            self.zones.is_empty() || plan.no_fly_margin_m == Some(self.no_fly_margin_m);
        if plan.no_fly != *self.zones || !same_margin {
            return false;
        }
        let mut p = plan.clone();
        match plan::stats::reschedule(&mut p, self.params.flight) {
            Ok(()) => {
                self.plan = Some(p);
                self.plan_error = None;
                // The same plan (and so the same analysis), new statistics.
                self.scene_version += 1;
            }
            Err(e) => self.plan_error = Some(e.to_string()),
        }
        true
    }

    /// Applies the newest finished background plan and analysis, and asks
    /// for an analysis once the plan shown has settled; true when what is
    /// shown changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = self.take_loaded();
        if let Some(out) = self.planner.as_ref().and_then(|p| p.newest()) {
            changed |= self.apply(out);
        }
        if let Some(out) = self.analyser.as_ref().and_then(|a| a.newest()) {
            changed |= self.apply_analysis(out);
        }
        changed | self.analyse_if_settled(Instant::now())
    }

    /// Blocks until the plan of the newest request is shown (or `timeout`
    /// passed); true when none is out any more. For tests and scripts: the
    /// window polls instead.
    pub fn wait_for_plan(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while self.busy() {
            let left = end.saturating_duration_since(Instant::now());
            match self.planner.as_ref().and_then(|p| p.wait(left)) {
                Some(out) => {
                    self.apply(out);
                }
                None => break,
            }
        }
        !self.busy()
    }

    /// True while a request is out whose result has not come back.
    pub fn busy(&self) -> bool {
        self.applied < self.sent
    }

    /// True while the plan shown still waits for (or is in) its analysis:
    /// the window keeps polling until it has come back.
    pub fn analysis_pending(&self) -> bool {
        self.plan.is_some() && self.coverage_of != self.plan_generation
    }

    fn apply(&mut self, out: PlanOutput) -> bool {
        if out.generation <= self.applied {
            return false; // stale
        }
        self.applied = out.generation;
        match out.result {
            Ok((plan, mut scene)) => {
                // Display options changed while it was planned: its scene
                // is rebuilt with the ones the panels show now.
                if out.scene_options.same_build(&self.scene_options) {
                    scene.show_as(&self.scene_options);
                } else {
                    scene = self.scene_of(&plan, &out.terrain);
                }
                self.plan = Some(plan);
                self.scene = Some(scene);
                self.plan_error = None;
                self.plan_generation = out.generation;
                self.shown_terrain = Some(out.terrain);
                self.applied_at = Instant::now();
                // The old analysis, map and profile describe another plan.
                self.coverage = None;
                self.map = None;
                self.profile = None;
                self.profile_cursor = None;
                self.scene_version += 1;
            }
            Err(e) => self.plan_error = Some(e.to_string()),
        }
        true
    }

    /// The terrain the plan shown was made on: until a newer plan arrives it
    /// can differ from `terrain`, and the plan's scene, map and analysis
    /// belong to it.
    pub fn plan_terrain(&self) -> &Arc<Terrain> {
        self.shown_terrain.as_ref().unwrap_or(&self.terrain)
    }

    /// The cached terrain mesh of `terrain` at the current resolution.
    fn mesh_of(&self, terrain: &Arc<Terrain>) -> Arc<Mesh> {
        planner::cached_mesh(
            &self.mesh_cache,
            terrain,
            self.scene_options.mesh_resolution,
        )
    }

    /// The scene of `plan` on `terrain` with the current display options.
    /// Built with every layer (see [`SceneOptions::building_all`]), shown as the options ask.
    fn scene_of(&self, plan: &Plan, terrain: &Arc<Terrain>) -> Scene {
        let opts = self.scene_options.building_all();
        let mut s = scene::build_with_mesh(plan, terrain, &opts, self.mesh_of(terrain));
        s.show_as(&self.scene_options);
        s
    }
}
