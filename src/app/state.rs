//! The viewer's state, free of any window: the DEM, the area (loaded or being
//! drawn), the terrain built from them, the planning parameters, the newest
//! plan and its scene, and the messages shown to the user.
//!
//! Every action a panel or a click can take is a method here, so the window
//! only translates input into these calls and tests drive them directly.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::analysis::coverage::CoverageGrid;
use crate::analysis::profile::{PathPoint, Profile, ProfileMark};
use crate::analysis::raster::OverlayKind;
use crate::analysis::CoverageReport;
use crate::dem::{self, Dem};
use crate::geo::zone::NoFlyZone;
use crate::geo::{self, Polygon, Region};
use crate::plan::{self, Plan, PlanParams, Terrain};
use crate::scene::{self, Legend, Mesh, Scene, SceneOptions};
use crate::surface::SurfaceOptions;

mod holes;
pub use holes::HoleVertex;
mod zones;
pub use zones::band_text;

use super::planner::{
    self, Analyser, AnalysisOutput, AnalysisRequest, PlanOutput, Planner, Request, SharedCache,
};

/// How long a plan must stay the newest before it is analysed: the analysis
/// takes up to a second on a large area, so it waits until a drag settles.
pub const SETTLE: Duration = Duration::from_millis(300);

/// The analysis of the plan shown.
#[derive(Clone)]
pub struct Coverage {
    pub report: CoverageReport,
    pub grid: Arc<CoverageGrid>,
}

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

/// Everything the viewer shows, and the actions on it.
pub struct ViewerState {
    pub dem: Arc<Dem>,
    /// The obstacle surface (`--obstacles`), applied to every terrain built
    /// for this DEM; dropped when another DEM is opened (it is of this place).
    pub obstacles: Option<Arc<Dem>>,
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
    loader: Option<super::worker::Latest<LoadRequest, Result<Opened, String>>>,
    loading: Option<std::path::PathBuf>,
    /// The shown plan's draped map, kept so display changes need not re-drape.
    map: Option<(OverlayKind, Arc<Mesh>, Legend)>,
    /// The profile panel: the analysed plan's profile, the path point under
    /// the panel's cursor (marked in the 3D view) and the photo the 3D view
    /// points at (marked on the panel).
    profile: Option<Arc<Profile>>,
    profile_cursor: Option<PathPoint>,
    profile_photo: Option<usize>,
}

impl ViewerState {
    /// The state for `dem` and `area` (planning CRS), planned once, synchronously.
    pub fn new(
        dem: Dem,
        area: Polygon,
        surface: SurfaceOptions,
        params: PlanParams,
        scene_options: SceneOptions,
    ) -> Result<ViewerState, String> {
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
    ) -> Result<ViewerState, String> {
        let terrain = Terrain::build_region(&dem, region, surface).map_err(|e| e.to_string())?;
        let mut s = ViewerState {
            dem: Arc::new(dem),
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
            loading: None,
            map: None,
            profile: None,
            profile_cursor: None,
            profile_photo: None,
        };
        s.replan();
        Ok(s)
    }

    /// The bundled DEM and area with default parameters.
    pub fn bundled() -> Result<ViewerState, String> {
        let dem = crate::assets::dem().map_err(|e| e.to_string())?;
        let area =
            crate::assets::area(&plan::terrain::planning_crs(&dem)).map_err(|e| e.to_string())?;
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
            self.loader = super::worker::Latest::spawn("terracover-loader", |r: LoadRequest| {
                open_dem(&r.path, &r.region, r.surface)
            })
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
            Ok(t) => {
                self.surface = surface;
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
        let mut changed = false;
        if let Some(opened) = self.loader.as_ref().and_then(|l| l.newest()) {
            self.loading = None;
            self.take_opened(opened);
            changed = true;
        }
        if let Some(out) = self.planner.as_ref().and_then(|p| p.newest()) {
            changed |= self.apply(out);
        }
        if let Some(out) = self.analyser.as_ref().and_then(|a| a.newest()) {
            changed |= self.apply_analysis(out);
        }
        changed | self.analyse_if_settled(Instant::now())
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
                if out.scene_options != self.scene_options {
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
            Err(e) => self.plan_error = Some(e),
        }
        true
    }

    /// Starts the analysis of the plan shown once no newer plan is on its way
    /// and it has been shown for [`SETTLE`]; in the background when started,
    /// else at once. True when something shown changed (only when at once).
    pub fn analyse_if_settled(&mut self, now: Instant) -> bool {
        let asked = self.analysis_asked == self.plan_generation;
        if asked || self.plan.is_none() || self.busy() || now < self.applied_at + SETTLE {
            return false;
        }
        self.analyse()
    }

    /// Starts the analysis of the plan shown now, whether or not it settled.
    pub fn analyse(&mut self) -> bool {
        let (Some(plan), Some(scene)) = (&self.plan, &self.scene) else {
            return false;
        };
        self.analysis_asked = self.plan_generation;
        let req = AnalysisRequest {
            generation: self.plan_generation,
            terrain: self.plan_terrain().clone(),
            plan: plan.clone(),
            scene: scene.clone(),
            overlay: self.overlay,
        };
        match &self.analyser {
            Some(a) => {
                a.send(req);
                false
            }
            None => {
                let out = planner::analyse(req);
                self.apply_analysis(out)
            }
        }
    }

    fn apply_analysis(&mut self, out: AnalysisOutput) -> bool {
        if out.generation != self.plan_generation {
            return false; // of a plan no longer shown
        }
        match out.result {
            Ok(a) => {
                self.coverage = Some(Coverage {
                    report: a.report,
                    grid: a.grid,
                });
                self.coverage_of = out.generation;
                self.analysis_error = None;
                self.map = a.map;
                self.profile = Some(a.profile);
                self.profile_cursor = None;
                self.show_overlay();
                true
            }
            Err(e) => {
                // Not asked again for this plan: the error would repeat.
                self.analysis_error = Some(format!("analysis: {e}"));
                self.coverage = None;
                self.coverage_of = out.generation;
                true
            }
        }
    }

    /// The profile of the plan shown, once analysed.
    pub fn profile(&self) -> Option<&Arc<Profile>> {
        self.profile.as_ref()
    }

    /// The panel's cursor at plan-view distance `d` along the path (None: off
    /// the panel): puts the 3D marker at that path point. True when it moved.
    pub fn hover_profile(&mut self, d: Option<f64>) -> bool {
        let p = d.and_then(|d| self.profile.as_ref()?.point_at(d));
        let changed = p != self.profile_cursor;
        self.profile_cursor = p;
        changed
    }

    /// The path point the 3D view marks (the panel's cursor), if any.
    pub fn profile_marker(&self) -> Option<PathPoint> {
        self.profile_cursor
    }

    /// The photo the 3D view points at (hovered or looked through), which
    /// the panel marks; None for none.
    pub fn set_profile_photo(&mut self, k: Option<usize>) {
        self.profile_photo = k;
    }

    /// Where the photo the 3D view points at lies on the profile.
    pub fn profile_photo(&self) -> Option<ProfileMark> {
        let k = self.profile_photo?;
        self.profile.as_ref()?.photo(k).copied()
    }

    /// The heat map draped on the terrain (None: heights).
    pub fn overlay(&self) -> Option<OverlayKind> {
        self.overlay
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
    fn scene_of(&self, plan: &Plan, terrain: &Arc<Terrain>) -> Scene {
        scene::build_with_mesh(plan, terrain, &self.scene_options, self.mesh_of(terrain))
    }

    /// Chooses the heat map draped on the terrain (None: heights).
    pub fn set_overlay(&mut self, overlay: Option<OverlayKind>) {
        if overlay != self.overlay {
            self.overlay = overlay;
            self.show_overlay();
        }
    }

    /// Sets the display options and rebuilds the scene of the plan shown
    /// (no re-plan: the mesh comes from the cache, the map is re-used).
    pub fn set_scene_options(&mut self, opts: SceneOptions) {
        if opts == self.scene_options {
            return;
        }
        self.scene_options = opts;
        let Some(plan) = &self.plan else {
            return;
        };
        let scene = self.scene_of(plan, self.plan_terrain());
        if self
            .map
            .as_ref()
            .is_some_and(|m| m.1.size != scene.terrain.size)
        {
            self.map = None; // another resolution: drape again
        }
        self.scene = Some(scene);
        self.show_overlay();
        self.scene_version += 1;
    }

    /// Puts the chosen map (or the heights) on the scene's terrain: the kept
    /// map if it is the one, else draped now from the kept coverage grid.
    fn show_overlay(&mut self) {
        if self.scene.is_none() {
            return;
        }
        let plain = self.mesh_of(self.plan_terrain());
        let Some(scene) = self.scene.as_mut() else {
            return;
        };
        let kept = self
            .map
            .as_ref()
            .filter(|m| Some(m.0) == self.overlay)
            .map(|m| (m.1.clone(), m.2.clone()));
        match (self.overlay, kept, &self.coverage) {
            (Some(_), Some((mesh, legend)), _) => {
                scene.terrain = mesh;
                scene.legend = legend;
            }
            (Some(kind), None, Some(c)) => {
                scene.terrain = plain;
                scene::drape_coverage(scene, &c.grid, kind);
                self.map = Some((kind, scene.terrain.clone(), scene.legend.clone()));
            }
            // No map, or not analysed yet: heights (until the analysis is back).
            _ => {
                scene.terrain = plain;
                scene.legend = Legend::Height;
            }
        }
        self.scene_version += 1;
    }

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
    fn terrain_for_region(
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

    fn take_opened(&mut self, opened: Result<Opened, String>) -> bool {
        match opened {
            Ok(o) => {
                self.obstacles = None;
                self.take_terrain(Arc::new(o.dem), o.terrain)
            }
            Err(e) => {
                self.error = Some(e);
                false
            }
        }
    }

    /// Puts `t` in place with its area and region (a terrain holds both).
    fn take_terrain(&mut self, dem: Arc<Dem>, t: Terrain) -> bool {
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
        match Polygon::new(d.pts) {
            Ok(p) => {
                if self.set_area(p) {
                    self.draft = None;
                    true
                } else {
                    false
                }
            }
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

    /// Exports the plan shown as `format` to `out`, in altitude `frame`,
    /// with home on the ground below the first waypoint and the climb and
    /// return checked on the terrain. A mission over the item limit is
    /// refused, or with `split` written as `-partN` files.
    pub fn export(
        &self,
        format: crate::mission::export::Format,
        frame: crate::mission::AltFrame,
        split: bool,
        out: &Path,
    ) -> Result<crate::mission::export::Written, String> {
        use crate::mission::{export, items, MissionOptions};
        let checked = self.checked()?;
        let plan = &checked.plan;
        if !export::has_latlon(plan) && format == export::Format::Csv {
            return export::xy_csv(plan, out).map_err(|e| e.to_string());
        }
        let home = items::home_below_first(plan).map_err(|e| e.to_string())?;
        let mut opt = MissionOptions::new(home);
        opt.frame = frame;
        opt.split = split;
        // The legs on the ground (the higher of surface and DEM), as the CLI does.
        let terrain = self.plan_terrain();
        let height = |x: f64, y: f64| terrain.ground_at(x, y);
        opt.terrain = Some(&height);
        opt.terrain_step_m = terrain.clearance_step();
        export::export(plan, format, out, opt).map_err(|e| e.to_string())
    }

    /// The plan shown, if it is the plan of the parameters set: a mission
    /// must be what the panels say, so nothing is written while a newer plan
    /// is being computed or after the parameters were refused.
    fn exportable(&self) -> Result<&Plan, String> {
        let plan = self.plan.as_ref().ok_or("no plan to export")?;
        if let Some(e) = &self.plan_error {
            return Err(format!(
                "the parameters set were refused ({e}); the plan shown is an older one, so it is not written: fix the parameters first"
            ));
        }
        if self.busy() {
            return Err("a new plan is being computed; write it once it is shown".into());
        }
        Ok(plan)
    }

    /// The plan shown, checked on its terrain as `terracover plan` does: the
    /// analysis inserts the clearance via points the mission must fly (the
    /// plan on screen has none), and a plan that still fails clearance or the
    /// AGL limit is refused. It runs here, not on the analysis thread, so
    /// what is written is always checked (tens of ms on the bundled plan, a
    /// few hundred at 1 km² with d = 15 m).
    fn checked(&self) -> Result<crate::analysis::PlanFile, String> {
        let mut plan = self.exportable()?.clone();
        // The clearance vias are the analysis' to insert again; the detours
        // round the no-fly zones are part of the plan itself.
        plan.via
            .retain(|v| v.reason.starts_with(plan::no_fly::DETOUR_WHY));
        let a = crate::analysis::analyze(self.plan_terrain(), &mut plan, &Default::default())
            .map_err(|e| format!("checking the plan on the terrain: {e}"))?;
        if !a.report.safe() {
            return Err(format!(
                "the plan is not safe to fly, so it is not written: {}; {}",
                a.report.clearance.failures().join("; "),
                a.report.clearance.advice().join("; ")
            ));
        }
        Ok(crate::analysis::PlanFile::new(plan, Some(a.report)))
    }

    /// Writes the plan shown as a plan JSON (the shape of `terracover plan -o`,
    /// which `export` and `upload --plan` read), with its coverage analysis
    /// when it has run. Atomic.
    pub fn save_plan(&self, out: &Path) -> Result<(), String> {
        let plan = self.checked()?;
        let json = serde_json::to_string_pretty(&plan).map_err(|e| format!("the plan: {e}"))?;
        crate::atomic::write(out, json.as_bytes())
            .map_err(|e| format!("writing {}: {e}", out.display()))
    }

    /// "save plan JSON" as the viewer shows it: the file written, or "⚠ save:"
    /// and why not. A failed save changes nothing: the plan stays shown and
    /// an old file at `out` is kept (the write is atomic).
    pub fn save_plan_message(&self, out: &Path) -> String {
        match self.save_plan(out) {
            Ok(()) => format!("saved {}", out.display()),
            Err(err) => format!("⚠ save: {err}"),
        }
    }

    /// "export" as the viewer shows it: the files written (with their item
    /// counts and altitude frame), or "⚠ export:" and why not; like
    /// [`ViewerState::save_plan_message`], a failure changes nothing.
    pub fn export_message(
        &self,
        format: crate::mission::export::Format,
        frame: crate::mission::AltFrame,
        split: bool,
        out: &Path,
    ) -> String {
        match self.export(format, frame, split, out) {
            Ok(w) => {
                let files: Vec<String> = w
                    .files
                    .iter()
                    .map(|(p, n)| format!("{} ({n})", p.display()))
                    .collect();
                let frame = w.mission.as_ref().map_or(String::new(), |m| {
                    format!(", altitudes {}", m.frame.label())
                });
                format!("exported {}{frame}", files.join(", "))
            }
            Err(err) => format!("⚠ export: {err}"),
        }
    }

    /// The coverage lines of [`ViewerState::stats_text`], once analysed.
    fn coverage_text(&self) -> String {
        let Some(c) = &self.coverage else {
            return String::new();
        };
        let r = &c.report;
        let mut t = String::new();
        for k in ["1", "2", "3", "4"] {
            let f = r.seen_by_at_least.get(k).copied().unwrap_or(0.0);
            t.push_str(&format!("seen_by_{k} {f:.4}\n"));
        }
        t.push_str(&format!("min_clearance_m {:.3}\n", r.min_clearance_m));
        if let Some(n) = &r.no_fly {
            t.push_str(&format!(
                "no_fly_zones {}\nno_fly_ok {}\nno_fly_violations {}\nnot_coverable_m2 {:.1}\n",
                n.zones,
                n.ok,
                n.violations.len(),
                n.not_coverable_m2
            ));
        }
        t
    }

    /// The statistics as text, one `key value` per line (the viewer's test
    /// hook writes this to `TERRACOVER_STATS_FILE`).
    pub fn stats_text(&self) -> String {
        match &self.plan {
            Some(p) => {
                let s = &p.stats;
                format!(
                    "lines {}\nwaypoints {}\nphotos {}\npath_length_m {:.3}\nflight_time_s {:.3}\ngsd_cm {:.4}\nmin_agl_m {:.3}\nmax_agl_m {:.3}\nfront_overlap {:.4}\nside_overlap {:.4}\ndistance_m {:.4}\n",
                    s.lines,
                    s.waypoints,
                    s.photos,
                    s.path_length_m,
                    s.flight_time_s,
                    p.params.gsd_cm,
                    s.min_agl_m,
                    s.max_agl_m,
                    p.params.front_overlap,
                    p.params.side_overlap,
                    p.params.distance_m
                ) + &self.coverage_text()
            }
            None => format!("error {}\n", self.plan_error.clone().unwrap_or_default()),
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
pub fn open_dem(path: &Path, region: &Region, surface: SurfaceOptions) -> Result<Opened, String> {
    let dem = dem::load(path).map_err(|e| e.to_string())?;
    if let Ok(terrain) = Terrain::build_region(&dem, region.clone(), surface) {
        return Ok(Opened { dem, terrain });
    }
    let crs = plan::terrain::planning_crs(&dem);
    let area = central_area(&dem, &crs).map_err(|e| format!("{}: {e}", path.display()))?;
    let terrain =
        Terrain::build(&dem, area, surface).map_err(|e| format!("{}: {e}", path.display()))?;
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
