//! Why a viewer action failed. The panels show these messages as they are
//! (the state keeps them as text in `error`, `plan_error` and so on).

use std::path::PathBuf;

use crate::analysis::AnalysisError;
use crate::dem::DemError;
use crate::geo::GeoError;
use crate::mission::MissionError;
use crate::plan::PlanError;

/// A failed viewer action: opening, planning, checking or writing a plan,
/// looking through a photo, or starting the window.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error(transparent)]
    Dem(#[from] DemError),
    #[error(transparent)]
    Geo(#[from] GeoError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The DEM at `path` opened, but no terrain could be built on it.
    #[error("{}: {source}", path.display())]
    InFile {
        path: PathBuf,
        source: Box<ViewerError>,
    },
    /// A DEM read by window was asked for another area without its file:
    /// a bug, said rather than a terrain built on the wrong ground.
    #[error(
        "DEM {0}: only a window of it is in memory and its file is not known; open the DEM again"
    )]
    WindowWithoutFile(String),
    #[error("no plan to export")]
    NoPlan,
    /// The parameters set were refused: the plan shown is an older one.
    #[error("the parameters set were refused ({0}); the plan shown is an older one, so it is not written: fix the parameters first")]
    Refused(String),
    #[error("a new plan is being computed; write it once it is shown")]
    Busy,
    #[error("checking the plan on the terrain: {0}")]
    Check(AnalysisError),
    #[error("the plan is not safe to fly, so it is not written: {failures}; {advice}")]
    Unsafe { failures: String, advice: String },
    #[error("the plan: {0}")]
    Json(#[from] serde_json::Error),
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the plan has no photos to look through")]
    NoPhotos,
    #[error("photo {k}: the plan has {n} photos, numbered 0 to {}", n - 1)]
    NoSuchPhoto { k: usize, n: usize },
    /// A hole edit named a vertex the hole does not have.
    #[error("no such vertex")]
    NoSuchVertex,
    #[error("eframe gave no wgpu render state")]
    NoWgpu,
    #[error("the first plan failed")]
    NoFirstPlan,
    #[error("the viewer was started twice")]
    StartedTwice,
}
