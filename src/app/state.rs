//! The viewer's state, free of any window: the DEM, the area (loaded or being
//! drawn), the terrain built from them, the planning parameters, the newest
//! plan and its scene, and the messages shown to the user.
//!
//! Every action a panel or a click can take is a method here, so the window
//! only translates input into these calls and tests drive them directly.

use std::path::Path;
use std::sync::Arc;

use crate::dem::{self, Dem};
use crate::geo::{self, Polygon};
use crate::plan::{self, Plan, PlanParams, Terrain};
use crate::scene::{self, Scene, SceneOptions};
use crate::surface::SurfaceOptions;

use super::planner::{PlanOutput, Planner, Request};

/// A polygon being drawn by clicks, in the planning CRS.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Draft {
    pub pts: Vec<[f64; 2]>,
    /// Closed by the user (and then valid: an invalid draft cannot be closed).
    pub closed: bool,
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
    pub area: Polygon,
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
    planner: Option<Planner>,
    /// Generation of the newest request sent, and of the newest result applied.
    sent: u64,
    applied: u64,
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
        let terrain = Terrain::build(&dem, area.clone(), surface).map_err(|e| e.to_string())?;
        let mut s = ViewerState {
            dem: Arc::new(dem),
            area,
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
            planner: None,
            sent: 0,
            applied: 0,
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

    /// Plans off this thread from now on: [`ViewerState::request_replan`]
    /// sends work to a background thread and [`ViewerState::poll`] applies it.
    pub fn start_background(&mut self) {
        if self.planner.is_none() {
            self.planner = Some(Planner::spawn());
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
        match Terrain::build(&self.dem, self.area.clone(), surface) {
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
        let out = super::planner::compute(&Request {
            generation: self.sent,
            terrain: self.terrain.clone(),
            params: self.params.clone(),
            scene: self.scene_options.clone(),
        });
        self.apply(out);
        self.plan_error.is_none()
    }

    /// Asks for a new plan: in the background when started, else at once.
    pub fn request_replan(&mut self) {
        match &self.planner {
            Some(p) => {
                self.sent += 1;
                p.send(Request {
                    generation: self.sent,
                    terrain: self.terrain.clone(),
                    params: self.params.clone(),
                    scene: self.scene_options.clone(),
                });
            }
            None => {
                self.replan();
            }
        }
    }

    /// Applies the newest finished background plan; true when one was applied.
    pub fn poll(&mut self) -> bool {
        let Some(p) = &self.planner else {
            return false;
        };
        let mut newest = None;
        while let Some(out) = p.try_recv() {
            newest = Some(out);
        }
        match newest {
            Some(out) => self.apply(out),
            None => false,
        }
    }

    /// True while a request is out whose result has not come back.
    pub fn busy(&self) -> bool {
        self.applied < self.sent
    }

    fn apply(&mut self, out: PlanOutput) -> bool {
        if out.generation <= self.applied {
            return false; // stale
        }
        self.applied = out.generation;
        match out.result {
            Ok((plan, scene)) => {
                self.plan = Some(plan);
                self.scene = Some(scene);
                self.plan_error = None;
                self.scene_version += 1;
            }
            Err(e) => self.plan_error = Some(e),
        }
        true
    }

    /// Opens another DEM. On any error (unreadable file, area outside it)
    /// the message goes to `error` and the previous DEM stays.
    pub fn load_dem(&mut self, path: &Path) -> bool {
        let new = match dem::load(path) {
            Ok(d) => d,
            Err(e) => {
                self.error = Some(e.to_string());
                return false;
            }
        };
        // Keep the area if it lies on the new DEM, else plan its centre.
        let crs = plan::terrain::planning_crs(&new);
        let area = match Terrain::build(&new, self.area.clone(), self.surface) {
            Ok(t) => return self.take_terrain(new, self.area.clone(), t),
            Err(_) => central_area(&new, &crs),
        };
        let result = area.map_err(|e| e.to_string()).and_then(|a| {
            Terrain::build(&new, a.clone(), self.surface)
                .map(|t| (a, t))
                .map_err(|e| e.to_string())
        });
        match result {
            Ok((a, t)) => self.take_terrain(new, a, t),
            Err(e) => {
                self.error = Some(format!("{}: {e}", path.display()));
                false
            }
        }
    }

    fn take_terrain(&mut self, dem: Dem, area: Polygon, t: Terrain) -> bool {
        self.dem = Arc::new(dem);
        self.area = area;
        self.terrain = Arc::new(t);
        self.error = None;
        self.draft = None;
        self.request_replan();
        true
    }

    /// Loads a polygon file (in any CRS the reader knows) as the area.
    pub fn load_area(&mut self, path: &Path) -> bool {
        let crs = plan::terrain::planning_crs(&self.dem);
        match geo::area_file::read_area(path, &crs) {
            Ok(a) => self.set_area(a),
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Uses `area` (planning CRS); on an error the old area stays.
    pub fn set_area(&mut self, area: Polygon) -> bool {
        match Terrain::build(&self.dem, area.clone(), self.surface) {
            Ok(t) => {
                let dem = (*self.dem).clone();
                self.take_terrain(dem, area, t)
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
    }

    /// Adds a vertex at `p` (planning CRS), after vertex `after` or at the end.
    pub fn add_vertex(&mut self, p: [f64; 2], after: Option<usize>) {
        let d = self.draft.get_or_insert_with(Draft::default);
        d.closed = false;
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
                d.closed = false;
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
                )
            }
            None => format!("error {}\n", self.plan_error.clone().unwrap_or_default()),
        }
    }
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

/// The scene of `plan` on `terrain` (the draw data of one plan).
pub fn build_scene(plan: &Plan, terrain: &Terrain, opts: &SceneOptions) -> Scene {
    scene::build(plan, terrain, opts)
}
