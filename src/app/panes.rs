//! Both panels over the viewer state, without a window: the left panel
//! ([`Panels`]) and the tools panel ([`Tools`]) drawn in one egui pass, and
//! what they ask for applied to the [`ViewerState`]. The window shows these
//! and does the rest (camera, file dialog, screenshot); the UI tests drive
//! the same path through egui.

use crate::render::camera::ViewPreset;
use crate::ui::tools::{Action, PhotoFacts, Tools, ToolsView};
use crate::ui::{Changed, Panels};

use super::{ViewerError, ViewerState};

/// The viewer's state with its two panels.
pub struct Panes {
    pub state: ViewerState,
    pub panels: Panels,
    pub tools: Tools,
    /// The scene version the panels' facts were taken from.
    shown: u64,
}

/// What one pass of [`Panes::show`] left to the caller.
#[derive(Debug, Default)]
pub struct Shown {
    /// What the left panel changed (already applied to the state).
    pub changed: Changed,
    /// The tools panel's actions the state cannot do alone: the camera,
    /// the file dialog, the screenshot.
    pub actions: Vec<Action>,
}

impl Panes {
    /// The panels of `state`'s plan.
    pub fn new(state: ViewerState) -> Result<Panes, ViewerError> {
        let plan = state.plan.as_ref().ok_or(ViewerError::NoFirstPlan)?;
        let panels = Panels::new(plan, &state.scene_options, true, ViewPreset::Iso);
        let tools = Tools::new(plan);
        Ok(Panes {
            shown: state.scene_version,
            state,
            panels,
            tools,
        })
    }

    /// Draws both panels in `ui` (the root Ui of a pass) and applies what
    /// they changed; `photo` is the photo the view looks through.
    pub fn show(&mut self, ui: &mut egui::Ui, photo: Option<PhotoFacts>) -> Shown {
        self.refresh();
        let changed = self.panels.show(ui);
        self.apply_changed(changed);
        let view = self.tools_view(photo);
        let actions = self
            .tools
            .show_panel(ui, &view)
            .into_iter()
            .filter(|a| !self.act(a))
            .collect();
        Shown { changed, actions }
    }

    /// Takes the left panel's facts afresh when the plan shown changed.
    pub fn refresh(&mut self) {
        if self.shown == self.state.scene_version {
            return;
        }
        self.shown = self.state.scene_version;
        if let Some(plan) = &self.state.plan {
            let fresh = Panels::new(plan, &self.state.scene_options, true, self.panels.view);
            self.panels.info = fresh.info;
            self.panels.info.coverage = self.state.coverage.as_ref().map(|c| c.report.clone());
        }
    }

    /// The left panel's changes: a re-plan, the scene's toggles, the heat map.
    fn apply_changed(&mut self, ch: Changed) {
        let s = &mut self.state;
        if ch.plan {
            s.set_params(self.panels.params.clone());
            s.request_replan();
        }
        if ch.scene {
            // Display only: the scene is rebuilt around the same plan.
            s.set_scene_options(self.panels.scene_options(&s.scene_options));
        }
        if ch.overlay {
            s.set_overlay(self.panels.display.overlay);
        }
    }

    /// What the tools panel shows of the state.
    pub fn tools_view(&self, photo: Option<PhotoFacts>) -> ToolsView {
        let s = &self.state;
        // A re-plan of a large area takes a second or more on the planner
        // thread: say so, as the analysis after it does.
        let analysing = if s.busy() {
            Some("planning…")
        } else {
            s.analysis_pending().then_some(if s.overlay().is_some() {
                "analysing coverage for the heat map…"
            } else {
                "analysing coverage…"
            })
        };
        ToolsView {
            error: s.error.clone().or(s.plan_error.clone()),
            analysis_error: s.analysis_error.clone(),
            analysing,
            loading: s.loading().map(|p| p.to_path_buf()),
            fitting: s.fitting(),
            elevation: s.elevation_range(),
            window: s
                .dem
                .window
                .map(|w| [[s.dem.cols, s.dem.rows], w.file_size]),
            fitted: s
                .dem_file()
                .is_some_and(|f| f.grid.is_none())
                .then_some([s.dem.cols, s.dem.rows]),
            photos: s.plan.as_ref().map_or(0, |p| p.waypoints.len()),
            photo,
            draft: s.draft.as_ref().map(|d| crate::ui::tools::DraftFacts {
                vertices: d.pts.len(),
                zone: s.draft_is_zone,
                problem: d.problem(),
            }),
            has_holes: s.region.parts.iter().any(|p| !p.holes.is_empty()),
            zones: s
                .zones
                .iter()
                .map(|z| format!("{}: {}", z.name, super::state::band_text(z)))
                .collect(),
            selected_zone: s.selected_zone,
            margin_m: s.no_fly_margin_m,
            params: s.params.clone(),
            surface: s.surface,
        }
    }

    /// Does `a` on the state; false when it is the window's to do (the
    /// window also leaves the photo view where [`Action::leaves_photo`]).
    pub fn act(&mut self, a: &Action) -> bool {
        let s = &mut self.state;
        match a {
            Action::DismissError => s.error = None,
            Action::StartDrawing => s.start_drawing(),
            Action::StartHole => s.start_drawing_hole(),
            Action::ClosePolygon => {
                s.close_polygon();
            }
            Action::ClearDrawing => s.clear_drawing(),
            Action::SetMargin(m) => {
                s.set_no_fly_margin(*m);
            }
            Action::SelectZone(i) => s.select_zone(Some(*i)),
            Action::StartZone => s.start_zone_drawing(),
            Action::EditZones(on) => {
                if !on {
                    s.select_zone(None);
                }
            }
            Action::DeleteZone(z) => {
                s.delete_zone(*z);
            }
            Action::SetParams(p) => {
                s.set_params(p.clone());
                self.panels.params = p.clone();
                s.request_replan();
            }
            Action::SetSurface(surf) => {
                s.request_surface(*surf);
            }
            Action::SavePlan(out) => self.tools.message = Some(s.save_plan_message(out)),
            Action::Export {
                format,
                frame,
                split,
                path,
            } => {
                self.tools.message = Some(s.export_message(*format, *frame, *split, path));
            }
            Action::View(p) => {
                self.panels.view = *p;
                return false; // and the window frames it afresh
            }
            Action::FrameArea
            | Action::LookThrough(_)
            | Action::Photo(_)
            | Action::Open(_)
            | Action::Screenshot => return false,
        }
        // Leaving the photo view is the window's too.
        !a.leaves_photo()
    }
}
