//! Planning and analysis off the UI thread, each on a [`Latest`] worker
//! (the newest request wins). Each result carries its request's plan
//! generation, so the state can drop results older than the plan it shows.

use std::sync::{Arc, Mutex};

use super::worker::Latest;
use crate::analysis::coverage::CoverageGrid;
use crate::analysis::profile::{self, Profile};
use crate::analysis::raster::OverlayKind;
use crate::analysis::{self, CoverageReport};
use crate::geo::zone::NoFlyZone;
use crate::plan::{self, Plan, PlanParams, Terrain};
use crate::scene::{self, Legend, Mesh, MeshCache, Scene, SceneOptions};

/// One planning job. The terrain is shared, never rebuilt here.
#[derive(Clone)]
pub struct Request {
    pub generation: u64,
    pub terrain: Arc<Terrain>,
    pub params: PlanParams,
    pub scene: SceneOptions,
    /// The no-fly zones (plan CRS) the plan is cut and routed around, and
    /// the margin kept from them (`--no-fly-margin`).
    pub zones: Arc<Vec<NoFlyZone>>,
    pub margin_m: f64,
}

/// A finished job.
pub struct PlanOutput {
    pub generation: u64,
    /// The terrain it was planned on, and the display options its scene has.
    pub terrain: Arc<Terrain>,
    pub scene_options: SceneOptions,
    pub result: Result<(Plan, Scene), plan::PlanError>,
}

/// Plans `req` and builds its scene (the work of one parameter change),
/// around the terrain mesh `mesh_for(terrain, resolution)` gives (a
/// [`MeshCache`] lookup, so an unchanged terrain is not re-tessellated).
pub fn compute(
    req: &Request,
    mesh_for: impl FnOnce(&Arc<Terrain>, usize) -> Arc<Mesh>,
) -> PlanOutput {
    // The CLI's path (`PlanArgs::make_plan`): plan, then cut and route
    // around the zones; a zone over home or one that cuts a photo off is
    // an error, and the state keeps the plan it shows.
    let result = plan::run(&req.terrain, &req.params)
        .and_then(|mut p| {
            if !req.zones.is_empty() {
                plan::no_fly::apply(
                    &req.terrain,
                    &mut p,
                    (*req.zones).clone(),
                    req.margin_m,
                    None,
                )?;
            }
            Ok(p)
        })
        .map(|p| {
            let mesh = mesh_for(&req.terrain, req.scene.mesh_resolution);
            // Every layer built, the hidden ones flagged off: the panel's
            // toggles then need no rebuild on the UI thread.
            let mut s = scene::build_with_mesh(&p, &req.terrain, &req.scene.building_all(), mesh);
            s.show_as(&req.scene);
            (p, s)
        });
    PlanOutput {
        generation: req.generation,
        terrain: req.terrain.clone(),
        scene_options: req.scene.clone(),
        result,
    }
}

/// The background planner thread.
pub type Planner = Latest<Request, PlanOutput>;

/// The terrain mesh cache, shared by the UI thread and the planner.
pub type SharedCache = Arc<Mutex<MeshCache>>;

/// The mesh of `terrain` from the shared cache.
pub fn cached_mesh(cache: &SharedCache, terrain: &Arc<Terrain>, resolution: usize) -> Arc<Mesh> {
    // A panic in another holder cannot leave the cache half-written (it only
    // swaps whole Arcs), so a poisoned lock is still good.
    let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
    c.get(terrain, resolution)
}

pub fn spawn_planner(cache: SharedCache) -> std::io::Result<Planner> {
    Latest::spawn("terracover-planner", move |req: Request| {
        compute(&req, |t, r| cached_mesh(&cache, t, r))
    })
}

/// One analysis job: the coverage of a plan and, when a heat map is on, its
/// map draped on a copy of the plan's terrain mesh.
pub struct AnalysisRequest {
    pub generation: u64,
    pub terrain: Arc<Terrain>,
    pub plan: Plan,
    /// The scene whose mesh (and origin) the map is draped on.
    pub scene: Scene,
    pub overlay: Option<OverlayKind>,
}

/// What an analysis job gives back.
pub struct Analysed {
    pub report: CoverageReport,
    pub grid: Arc<CoverageGrid>,
    /// The recoloured mesh and its legend, when a heat map was asked for.
    pub map: Option<(OverlayKind, Arc<Mesh>, Legend)>,
    /// The elevation and clearance profile of the path checked (with the
    /// via points the analysis inserted), parts split as `export --split`.
    pub profile: Arc<Profile>,
}

pub struct AnalysisOutput {
    pub generation: u64,
    pub result: Result<Analysed, analysis::AnalysisError>,
}

/// Analyses `req.plan` (on a copy: the via points it inserts are not shown;
/// export and save check the plan again and carry them) and drapes the
/// requested map.
pub fn analyse(req: AnalysisRequest) -> AnalysisOutput {
    let AnalysisRequest {
        generation,
        terrain,
        mut plan,
        mut scene,
        overlay,
    } = req;
    // What each coverage rule added (two re-plans: here, off the slider's
    // path, as `terracover plan` does). A failure leaves the figure out; the
    // plan itself was already made with these parameters.
    let params = plan.params();
    let _ = plan::rules::added_by_rules(&terrain, &params, &mut plan);
    let result = analysis::analyze(&terrain, &mut plan, &Default::default()).map(|a| {
        let map = overlay.map(|kind| {
            scene::drape_coverage(&mut scene, &a.grid, kind);
            (kind, scene.terrain.clone(), scene.legend.clone())
        });
        // No latitude/longitude or no mission: no part boundaries.
        let parts =
            crate::mission::parts::export_parts(&terrain, &plan, None).unwrap_or_else(|_| vec![0]);
        let profile = Arc::new(profile::profile(
            &terrain,
            &plan,
            &a.report.clearance,
            &parts,
        ));
        Analysed {
            report: a.report,
            grid: Arc::new(a.grid),
            map,
            profile,
        }
    });
    AnalysisOutput { generation, result }
}

/// The background analysis thread.
pub type Analyser = Latest<AnalysisRequest, AnalysisOutput>;

pub fn spawn_analyser() -> std::io::Result<Analyser> {
    Latest::spawn("terracover-analysis", analyse)
}
