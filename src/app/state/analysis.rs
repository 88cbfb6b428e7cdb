//! The coverage analysis of the plan shown: started once the plan settles,
//! applied when it comes back, and the profile panel's links to it.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::analysis::profile::{PathPoint, Profile, ProfileMark};

use super::super::planner::{self, AnalysisOutput, AnalysisRequest};
use super::{Coverage, ViewerState, SETTLE};

impl ViewerState {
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

    pub(super) fn apply_analysis(&mut self, out: AnalysisOutput) -> bool {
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

    /// Analyses the plan shown now and blocks until the analysis is back (or
    /// `timeout` passed); true when it is. For tests, as
    /// [`ViewerState::wait_for_plan`].
    pub fn wait_for_analysis(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        if self.analysis_pending() && self.analysis_asked != self.plan_generation {
            self.analyse();
        }
        while self.analysis_pending() {
            let left = end.saturating_duration_since(Instant::now());
            match self.analyser.as_ref().and_then(|a| a.wait(left)) {
                Some(out) => {
                    self.apply_analysis(out);
                }
                None => break,
            }
        }
        !self.analysis_pending()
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
}
