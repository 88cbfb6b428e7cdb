//! What leaves the viewer: the plan JSON and the mission exports, each
//! checked on the terrain first, and the messages the panel shows for them.

use std::path::Path;

use crate::plan::{self, Plan};

use super::{ViewerError, ViewerState};

impl ViewerState {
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
    ) -> Result<crate::mission::export::Written, ViewerError> {
        use crate::mission::{export, items, MissionOptions};
        let checked = self.checked()?;
        let plan = &checked.plan;
        if !export::has_latlon(plan) && format == export::Format::Csv {
            return Ok(export::xy_csv(plan, out)?);
        }
        let home = items::home_below_first(plan)?;
        let mut opt = MissionOptions::new(home);
        opt.frame = frame;
        opt.split = split;
        // The legs on the ground (the higher of surface and DEM), as the CLI does.
        let terrain = self.plan_terrain();
        let height = |x: f64, y: f64| terrain.ground_at(x, y);
        opt.terrain = Some(&height);
        opt.terrain_step_m = terrain.clearance_step();
        Ok(export::export(plan, format, out, opt)?)
    }

    /// The plan shown, if it is the plan of the parameters set: a mission
    /// must be what the panels say, so nothing is written while a newer plan
    /// is being computed or after the parameters were refused.
    pub(super) fn exportable(&self) -> Result<&Plan, ViewerError> {
        let plan = self.plan.as_ref().ok_or(ViewerError::NoPlan)?;
        if let Some(e) = &self.plan_error {
            return Err(ViewerError::Refused(e.clone()));
        }
        if self.busy() {
            return Err(ViewerError::Busy);
        }
        Ok(plan)
    }

    /// The plan shown, checked on its terrain as `terracover plan` does: the
    /// analysis inserts the clearance via points the mission must fly (the
    /// plan on screen has none), and a plan that still fails clearance or the
    /// AGL limit is refused. It runs here, not on the analysis thread, so
    /// what is written is always checked (tens of ms on the bundled plan, a
    /// few hundred at 1 km² with d = 15 m).
    pub(super) fn checked(&self) -> Result<crate::analysis::PlanFile, ViewerError> {
        let mut plan = self.exportable()?.clone();
        // The clearance vias are the analysis' to insert again; the detours
        // round the no-fly zones are part of the plan itself.
        plan.via
            .retain(|v| v.reason.starts_with(plan::no_fly::DETOUR_WHY));
        let a = crate::analysis::analyze(self.plan_terrain(), &mut plan, &Default::default())
            .map_err(ViewerError::Check)?;
        if !a.report.safe() {
            return Err(ViewerError::Unsafe {
                failures: a.report.clearance.failures().join("; "),
                advice: a.report.clearance.advice().join("; "),
            });
        }
        Ok(crate::analysis::PlanFile::new(plan, Some(a.report)))
    }

    /// Writes the plan shown as a plan JSON (the shape of `terracover plan -o`,
    /// which `export` and `upload --plan` read), with its coverage analysis
    /// when it has run. Atomic.
    pub fn save_plan(&self, out: &Path) -> Result<(), ViewerError> {
        let plan = self.checked()?;
        let json = serde_json::to_string_pretty(&plan)?;
        crate::atomic::write(out, json.as_bytes()).map_err(|source| ViewerError::Write {
            path: out.to_path_buf(),
            source,
        })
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
}
