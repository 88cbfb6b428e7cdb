//! The viewer's right-hand tools panel: status, view, camera view, terrain,
//! area, no-fly zones, camera, scan direction, surface and export.
//!
//! Like the left panel ([`super::Panels`]) it is a pure egui function: it
//! draws what a [`ToolsView`] says and returns the [`Action`]s clicked, and
//! the viewer (or `render --ui`, or a test) decides what they do. Its own
//! choices (the export format, the photo number typed) live in [`Tools`].

use std::path::PathBuf;

use egui::Color32;

use crate::mission::export::Format;
use crate::mission::AltFrame;
use crate::plan::{Camera, Direction, Plan, PlanParams};
use crate::render::camera::ViewPreset;
use crate::surface::{SurfaceMode, SurfaceOptions};

/// Width of the tools panel, in points.
pub const TOOLS_WIDTH: f32 = 260.0;

const WARN: Color32 = Color32::from_rgb(255, 110, 90);
const GOOD: Color32 = Color32::from_rgb(120, 220, 120);

/// What the tools panel shows: facts of the viewer's state, read each frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolsView {
    /// The last loading, drawing or planning error.
    pub error: Option<String>,
    pub analysis_error: Option<String>,
    /// A re-plan or the analysis is on its way (the spinner's text).
    pub analysing: Option<&'static str>,
    /// The DEM being opened in the background.
    pub loading: Option<PathBuf>,
    /// The terrain being fitted in the background for a new "area" or "surface".
    pub fitting: Option<&'static str>,
    /// The DEM's elevation range, metres (of the window read, if one was).
    pub elevation: Option<(f64, f64)>,
    /// Where only a window of the DEM file is read: its nodes and the
    /// file's, `[[cols, rows], [file_cols, file_rows]]`.
    pub window: Option<[[usize; 2]; 2]>,
    /// Where the DEM is points or a cloud fitted near the area: the
    /// fitted grid's [cols, rows].
    pub fitted: Option<[usize; 2]>,
    /// How many photos the plan shown has.
    pub photos: usize,
    /// The photo looked through, if any.
    pub photo: Option<PhotoFacts>,
    /// The polygon being drawn, if any.
    pub draft: Option<DraftFacts>,
    /// The area has holes (their editing hint shows).
    pub has_holes: bool,
    /// The no-fly zones, each "name: band".
    pub zones: Vec<String>,
    pub selected_zone: Option<usize>,
    pub margin_m: f64,
    pub params: PlanParams,
    pub surface: SurfaceOptions,
}

/// The photo looked through, as the panel lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoFacts {
    pub rows: Vec<(&'static str, String)>,
    pub neighbours: usize,
}

/// The polygon being drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DraftFacts {
    pub vertices: usize,
    /// It becomes a no-fly zone (not the area).
    pub zone: bool,
    /// Why it is not a valid polygon yet.
    pub problem: Option<String>,
}

impl ToolsView {
    /// The panel of a plan as the viewer first shows it (no state around it:
    /// `render --ui`).
    pub fn of_plan(plan: &Plan) -> ToolsView {
        ToolsView {
            error: None,
            analysis_error: None,
            analysing: None,
            loading: None,
            fitting: None,
            elevation: None,
            window: None,
            fitted: None,
            photos: plan.waypoints.len(),
            photo: None,
            draft: None,
            has_holes: !plan.area_holes.is_empty()
                || plan.area_parts.iter().any(|p| !p.holes.is_empty()),
            zones: Vec::new(),
            selected_zone: None,
            margin_m: plan
                .no_fly_margin_m
                .unwrap_or(crate::plan::no_fly::DEFAULT_MARGIN_M),
            params: plan.params(),
            surface: SurfaceOptions {
                degree: plan.surface.degree,
                mode: plan.surface.mode,
            },
        }
    }
}

/// A step of the photo view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhotoStep {
    Previous,
    Next,
    Leave,
}

/// Which file the dialog opens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenWhat {
    Dem,
    Area,
    Zones,
}

/// What the user asked of the tools panel this frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    DismissError,
    View(ViewPreset),
    FrameArea,
    LookThrough(usize),
    Photo(PhotoStep),
    Open(OpenWhat),
    StartDrawing,
    StartHole,
    ClosePolygon,
    ClearDrawing,
    SetMargin(f64),
    SelectZone(usize),
    StartZone,
    /// Zone editing turned on (true) or off.
    EditZones(bool),
    DeleteZone(usize),
    /// New planning parameters: re-plan.
    SetParams(PlanParams),
    /// New surface options: rebuild the terrain and re-plan.
    SetSurface(SurfaceOptions),
    SavePlan(PathBuf),
    Export {
        format: Format,
        frame: AltFrame,
        split: bool,
        path: PathBuf,
    },
    Screenshot,
}

impl Action {
    /// Whether the view must leave the photo for the orbit camera (drawing
    /// and zone editing pick on the orbit view).
    pub fn leaves_photo(&self) -> bool {
        matches!(
            self,
            Action::StartDrawing
                | Action::StartHole
                | Action::StartZone
                | Action::SelectZone(_)
                | Action::EditZones(true)
        )
    }
}

/// The export panel's choices.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportChoice {
    pub format: Format,
    pub frame: AltFrame,
    pub split: bool,
    pub path: String,
}

/// The tools panel's own state.
#[derive(Debug, Clone, PartialEq)]
pub struct Tools {
    /// The photo number in the camera view's field.
    pub photo_pick: usize,
    /// The manual bearing's slider (kept while the bearing is optimal).
    pub bearing_deg: f64,
    /// Zone editing: clicks select zones and edit the selected one's vertices.
    pub zone_edit: bool,
    pub export: ExportChoice,
    /// The last thing done (opened, saved, exported), shown under the errors.
    pub message: Option<String>,
}

impl Tools {
    /// The panel for `plan`: its bearing on the slider.
    pub fn new(plan: &Plan) -> Tools {
        let bearing_deg = match plan.params().direction {
            Direction::Bearing(b) => b,
            Direction::Optimal => plan.cells.first().map_or(0.0, |c| c.line_bearing_deg),
        };
        Tools {
            photo_pick: 0,
            bearing_deg,
            zone_edit: false,
            export: ExportChoice {
                format: Format::Waypoints,
                frame: AltFrame::Amsl,
                split: false,
                path: "mission.waypoints".into(),
            },
            message: None,
        }
    }

    /// Draws the panel's sections in `ui`; returns what was clicked.
    pub fn show(&mut self, ui: &mut egui::Ui, v: &ToolsView) -> Vec<Action> {
        let mut out = Vec::new();
        self.status(ui, v, &mut out);
        view_buttons(ui, &mut out);
        self.photo(ui, v, &mut out);
        terrain(ui, v, &mut out);
        area(ui, v, &mut out);
        self.zones(ui, v, &mut out);
        if let Some(p) = self.camera(ui, v) {
            out.push(Action::SetParams(p));
        }
        surface(ui, v, &mut out);
        ui.separator();
        self.export(ui, &mut out);
        ui.separator();
        if ui.button("screenshot").clicked() {
            out.push(Action::Screenshot);
        }
        out
    }

    /// Shows the panel docked on the right of `ui` (the root Ui of a pass).
    pub fn show_panel(&mut self, ui: &mut egui::Ui, v: &ToolsView) -> Vec<Action> {
        let mut out = Vec::new();
        egui::Panel::right("terracover-tools")
            .exact_size(TOOLS_WIDTH)
            .resizable(false)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| out = self.show(ui, v));
            });
        out
    }

    /// The errors, the last message and what is running.
    fn status(&self, ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
        ui.heading("view");
        if let Some(e) = &v.error {
            ui.colored_label(WARN, format!("⚠ {e}"));
            if ui.small_button("dismiss").clicked() {
                out.push(Action::DismissError);
            }
        }
        if let Some(m) = &self.message {
            ui.label(m.as_str());
        }
        if let Some(e) = &v.analysis_error {
            ui.colored_label(WARN, format!("⚠ {e}"));
        }
        if let Some(text) = v.analysing {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(text);
            });
        }
        if let Some(p) = &v.loading {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("opening {}", p.display()));
            });
        }
        if let Some(what) = v.fitting {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("fitting the terrain of the new {what}…"));
            });
        }
    }

    /// The photo view's section: pick a photo, or step and leave.
    fn photo(&mut self, ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
        ui.separator();
        ui.label("Camera view");
        let n = v.photos;
        if n == 0 {
            ui.label("no photos");
            return;
        }
        let Some(p) = &v.photo else {
            let mut k = self.photo_pick.min(n - 1);
            ui.horizontal(|ui| {
                ui.add(
                    egui::DragValue::new(&mut k)
                        .range(0..=n - 1)
                        .prefix("photo "),
                );
                if ui.button("look through").clicked() {
                    out.push(Action::LookThrough(k));
                }
            });
            self.photo_pick = k;
            ui.label("(or click an air point in the view)");
            return;
        };
        egui::Grid::new("photo-view")
            .num_columns(2)
            .spacing([8.0, 2.0])
            .show(ui, |ui| {
                for (a, b) in &p.rows {
                    ui.label(egui::RichText::new(*a).weak());
                    ui.add(egui::Label::new(b.as_str()).wrap());
                    ui.end_row();
                }
            });
        ui.label(format!("{} neighbouring frustums shown", p.neighbours));
        ui.horizontal(|ui| {
            if ui.button("previous (P)").clicked() {
                out.push(Action::Photo(PhotoStep::Previous));
            }
            if ui.button("next (N)").clicked() {
                out.push(Action::Photo(PhotoStep::Next));
            }
        });
        if ui.button("back to the orbit view (Esc)").clicked() {
            out.push(Action::Photo(PhotoStep::Leave));
        }
    }

    /// The no-fly zones section: open, draw, select, edit, delete.
    fn zones(&mut self, ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
        ui.separator();
        ui.label("No-fly zones");
        if ui.button("open no-fly zones…").clicked() {
            out.push(Action::Open(OpenWhat::Zones));
        }
        ui.label("(or drop a zone file with Shift held)");
        let mut margin = v.margin_m;
        ui.horizontal(|ui| {
            ui.label("margin");
            let r = ui.add(
                egui::DragValue::new(&mut margin)
                    .range(1.0..=200.0)
                    .suffix(" m")
                    .speed(0.5),
            );
            if r.changed() {
                out.push(Action::SetMargin(margin));
            }
        });
        for (i, text) in v.zones.iter().enumerate() {
            if ui
                .selectable_label(v.selected_zone == Some(i), text.as_str())
                .clicked()
            {
                self.zone_edit = true;
                out.push(Action::SelectZone(i));
            }
        }
        ui.horizontal_wrapped(|ui| {
            if v.draft.is_none() && ui.button("draw zone").clicked() {
                out.push(Action::StartZone);
            }
            if !v.zones.is_empty() {
                let label = if self.zone_edit {
                    "done editing"
                } else {
                    "edit zones"
                };
                if ui.button(label).clicked() {
                    self.zone_edit = !self.zone_edit;
                    out.push(Action::EditZones(self.zone_edit));
                }
            }
            if let Some(z) = v.selected_zone {
                if ui.button("delete zone").clicked() {
                    out.push(Action::DeleteZone(z));
                }
            }
        });
        if self.zone_edit {
            ui.label(if v.selected_zone.is_some() {
                "drag moves a vertex, click near an edge adds one, right-click deletes one; click another zone to select it"
            } else {
                "click a zone to select it"
            });
        }
    }

    /// The camera and scan direction sections; the new parameters when
    /// something changed.
    fn camera(&mut self, ui: &mut egui::Ui, v: &ToolsView) -> Option<PlanParams> {
        ui.separator();
        let heading = ui.label("Camera");
        let mut p = v.params.clone();
        let mut changed = camera_preset(ui, &mut p.camera, heading.id);
        changed |= camera_sliders(ui, &mut p.camera);
        let mut gsd = p.camera.gsd_cm(p.distance_m);
        if ui
            .add(
                egui::Slider::new(&mut gsd, 0.1..=10.0)
                    .logarithmic(true)
                    .text("GSD cm/px"),
            )
            .changed()
        {
            p.distance_m = p.camera.distance_for_gsd(gsd);
            changed = true;
        }
        ui.separator();
        ui.label("Scan direction");
        let mut manual = matches!(p.direction, Direction::Bearing(_));
        if ui.checkbox(&mut manual, "manual bearing").changed() {
            changed = true;
        }
        if manual {
            changed |= ui
                .add(
                    egui::Slider::new(&mut self.bearing_deg, 0.0..=180.0)
                        .suffix("°")
                        .text("bearing"),
                )
                .changed();
            p.direction = Direction::Bearing(self.bearing_deg);
        } else {
            p.direction = Direction::Optimal;
        }
        changed.then_some(p)
    }

    /// Mission export: format, altitude frame, split, file.
    fn export(&mut self, ui: &mut egui::Ui, out: &mut Vec<Action>) {
        let heading = ui.label("Export mission");
        let e = &mut self.export;
        let before = e.format;
        egui::ComboBox::from_id_salt("export-format")
            .selected_text(e.format.name())
            .show_ui(ui, |ui| {
                for f in Format::ALL {
                    ui.selectable_value(&mut e.format, f, f.name());
                }
            })
            .response
            .labelled_by(heading.id);
        if e.format != before {
            // Keep the file name, change its extension.
            let p = PathBuf::from(e.path.trim()).with_extension(e.format.extension());
            e.path = p.display().to_string();
        }
        ui.horizontal(|ui| {
            ui.selectable_value(&mut e.frame, AltFrame::Amsl, "AMSL");
            ui.selectable_value(&mut e.frame, AltFrame::RelativeHome, "relative to home");
        });
        ui.checkbox(&mut e.split, "split over the item limit");
        ui.horizontal(|ui| {
            let file = ui.label("file");
            ui.text_edit_singleline(&mut e.path).labelled_by(file.id);
        });
        let mut save = false;
        ui.horizontal(|ui| {
            save = ui
                .button("save plan JSON")
                .on_hover_text("the plan itself, for `terracover export --plan` or `upload --plan`")
                .clicked();
        });
        if save {
            out.push(Action::SavePlan(
                PathBuf::from(e.path.trim()).with_extension("json"),
            ));
        }
        if ui.button("export").clicked() {
            out.push(Action::Export {
                format: e.format,
                frame: e.frame,
                split: e.split,
                path: PathBuf::from(e.path.trim()),
            });
        }
    }
}

/// The view presets and "frame the area".
fn view_buttons(ui: &mut egui::Ui, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        for p in ViewPreset::ALL {
            if ui.button(p.name()).clicked() {
                out.push(Action::View(p));
            }
        }
        if ui.button("frame the area").clicked() {
            out.push(Action::FrameArea);
        }
    });
}

/// The terrain section: its heights and the open buttons.
fn terrain(ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
    ui.separator();
    ui.label("Terrain");
    if let Some((lo, hi)) = v.elevation {
        ui.label(format!("elevation {lo:.1}–{hi:.1} m"));
    }
    if let Some([[c, r], [fc, fr]]) = v.window {
        // Says why the range above is not the file's, and what is in memory.
        ui.label(format!("read {c} × {r} of the file's {fc} × {fr} nodes"))
            .on_hover_text("only the window around the area is read; another area reads its own");
    }
    if let Some([c, r]) = v.fitted {
        ui.label(format!("fitted {c} × {r} nodes from the file's points"))
            .on_hover_text(
                "each area fits the points near it (the whole file where it leaves them)",
            );
    }
    ui.horizontal(|ui| {
        if ui.button("open DEM…").clicked() {
            out.push(Action::Open(OpenWhat::Dem));
        }
        if ui.button("open area…").clicked() {
            out.push(Action::Open(OpenWhat::Area));
        }
    });
    ui.label("(or drop a file onto the window)");
}

/// The area section: draw an area or a hole, close or clear the draft.
fn area(ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
    ui.separator();
    ui.label("Area");
    ui.horizontal_wrapped(|ui| {
        let buttons = if v.draft.is_none() {
            [
                ("draw", Action::StartDrawing),
                ("draw hole", Action::StartHole),
            ]
        } else {
            [
                ("close", Action::ClosePolygon),
                ("clear", Action::ClearDrawing),
            ]
        };
        for (label, a) in buttons {
            if ui.button(label).clicked() {
                out.push(a);
            }
        }
    });
    if let Some(d) = &v.draft {
        ui.label(format!(
            "{} {} vertices: click adds, drag moves, right-click deletes",
            d.vertices,
            if d.zone { "no-fly zone" } else { "area" }
        ));
        match &d.problem {
            Some(p) if d.vertices >= 3 => {
                ui.colored_label(WARN, format!("invalid: {p}"));
            }
            Some(_) => {
                ui.label("needs at least 3 vertices");
            }
            None => {
                ui.colored_label(GOOD, "valid");
            }
        }
    } else if v.has_holes {
        ui.label("holes: drag a vertex, right-click deletes it (inside a hole: the hole), ctrl-click an edge adds one");
    }
}

/// The camera preset list; true when another was chosen.
/// (The list is named by the section's heading `label` for screen readers.)
fn camera_preset(ui: &mut egui::Ui, camera: &mut Camera, label: egui::Id) -> bool {
    let mut changed = false;
    egui::ComboBox::from_id_salt("camera-preset")
        .selected_text(camera.name.clone())
        .show_ui(ui, |ui| {
            for (name, ..) in crate::plan::camera::PRESETS {
                if ui.selectable_label(camera.name == *name, *name).clicked() {
                    if let Ok(c) = Camera::preset(name) {
                        *camera = c;
                        changed = true;
                    }
                }
            }
        })
        .response
        .labelled_by(label);
    changed
}

/// The sensor sliders; a change makes the camera "custom".
fn camera_sliders(ui: &mut egui::Ui, c: &mut Camera) -> bool {
    let before = c.clone();
    ui.add(egui::Slider::new(&mut c.sensor_width_mm, 1.0..=50.0).text("sensor w mm"));
    ui.add(egui::Slider::new(&mut c.sensor_height_mm, 1.0..=40.0).text("sensor h mm"));
    ui.add(egui::Slider::new(&mut c.focal_length_mm, 2.0..=100.0).text("focal mm"));
    ui.add(egui::Slider::new(&mut c.image_width_px, 320..=12000).text("width px"));
    ui.add(egui::Slider::new(&mut c.image_height_px, 240..=9000).text("height px"));
    if *c != before {
        c.name = "custom".into();
        return true;
    }
    false
}

/// The surface section: mode and degree.
fn surface(ui: &mut egui::Ui, v: &ToolsView, out: &mut Vec<Action>) {
    ui.separator();
    ui.label("Surface");
    let mut surf = v.surface;
    ui.horizontal(|ui| {
        ui.selectable_value(&mut surf.mode, SurfaceMode::ControlNet, "control net");
        ui.selectable_value(&mut surf.mode, SurfaceMode::Interpolate, "interpolate");
    });
    let mut deg = surf.degree[0];
    ui.add(egui::Slider::new(&mut deg, 1..=crate::surface::MAX_DEGREE).text("degree"));
    surf.degree = [deg, deg];
    if surf != v.surface {
        out.push(Action::SetSurface(surf));
    }
}
