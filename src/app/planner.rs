//! Planning off the UI thread: one worker, the newest request wins.
//!
//! The worker drains its channel before each job and plans only the last
//! request; each result carries its request's generation, so the state can
//! drop results older than one it already applied.

use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Arc;

use crate::plan::{self, Plan, PlanParams, Terrain};
use crate::scene::{self, Scene, SceneOptions};

/// One planning job. The terrain is shared, never rebuilt here.
#[derive(Clone)]
pub struct Request {
    pub generation: u64,
    pub terrain: Arc<Terrain>,
    pub params: PlanParams,
    pub scene: SceneOptions,
}

/// A finished job.
pub struct PlanOutput {
    pub generation: u64,
    pub result: Result<(Plan, Scene), String>,
}

/// Plans `req` and builds its scene (the work of one parameter change).
pub fn compute(req: &Request) -> PlanOutput {
    let result = plan::run(&req.terrain, &req.params)
        .map(|p| {
            let s = scene::build(&p, &req.terrain, &req.scene);
            (p, s)
        })
        .map_err(|e| e.to_string());
    PlanOutput {
        generation: req.generation,
        result,
    }
}

/// The background planner thread; it ends when this is dropped.
pub struct Planner {
    tx: Sender<Request>,
    rx: Receiver<PlanOutput>,
}

impl Planner {
    pub fn spawn() -> Planner {
        let (tx, jobs) = mpsc::channel::<Request>();
        let (done, rx) = mpsc::channel();
        std::thread::Builder::new()
            .name("terracover-planner".into())
            .spawn(move || {
                while let Ok(mut req) = jobs.recv() {
                    // Newest wins: skip everything queued behind it.
                    while let Ok(newer) = jobs.try_recv() {
                        req = newer;
                    }
                    if done.send(compute(&req)).is_err() {
                        break;
                    }
                }
            })
            .expect("spawning the planner thread");
        Planner { tx, rx }
    }

    pub fn send(&self, req: Request) {
        // The worker only stops when we are dropped.
        let _ = self.tx.send(req);
    }

    pub fn try_recv(&self) -> Option<PlanOutput> {
        self.rx.try_recv().ok()
    }
}
