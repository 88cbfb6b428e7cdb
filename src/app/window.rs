//! The viewer window: eframe on wgpu. The 3D view is the renderer's offscreen
//! target shown as an egui image (the same draw path as headless mode); the
//! panels are [`crate::ui::Panels`] on the left and the viewer's own tools on
//! the right. Planning runs on the background planner.
//!
//! Test hook: with `TERRACOVER_STATS_FILE` set, the statistics
//! ([`ViewerState::stats_text`]) are written to that file, atomically, each
//! time a new plan is shown, with the rectangles of a slider and a button
//! the window test drives and the photo the camera view looks through.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Vec2};

use crate::analysis::profile::{Profile, ProfileSeries};
use crate::plan::{Camera, Direction};
use crate::render::camera::ViewPreset;
use crate::render::target::{RenderTarget, COLOR_FORMAT};
use crate::render::Renderer;
use crate::scene::Scene;
use crate::surface::SurfaceMode;
use crate::ui::profile as profile_ui;
use crate::ui::Panels;

pub use super::orbit::Orbit;
use super::photo_view::{self, PhotoKey, ViewerCamera};
use super::ViewerState;

/// The title the window goes by (the CI test searches for it).
pub const TITLE: &str = "terracover";

/// Why the window could not open.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    #[error("no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so the viewer window cannot open; render a PNG instead with `terracover render --out view.png` (add --ui for the panels), or print the plan with `terracover plan`")]
    NoDisplay,
    #[error("the viewer window failed: {0}")]
    Eframe(String),
}

/// True when a window system is reachable by its environment variables.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the window on `state` and returns when it is closed.
pub fn run(state: ViewerState) -> Result<(), WindowError> {
    if !display_available() {
        return Err(WindowError::NoDisplay);
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(TITLE)
            .with_inner_size([1280.0, 760.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let mut state = Some(state);
    eframe::run_native(
        TITLE,
        options,
        Box::new(move |cc| {
            let st = state.take().ok_or("the viewer was started twice")?;
            Ok(Box::new(ViewerApp::new(cc, st)?))
        }),
    )
    .map_err(|e| {
        let msg = e.to_string();
        if msg.contains("WAYLAND_DISPLAY") || msg.contains("DISPLAY") {
            WindowError::NoDisplay
        } else {
            WindowError::Eframe(msg)
        }
    })
}

/// The in-window file dialog: a path field and the folder's listing.
struct FileDialog {
    dir: PathBuf,
    path: String,
    for_area: bool,
    /// Opens no-fly zones (the zone reader, whatever the extension).
    for_zones: bool,
}

struct ViewerApp {
    state: ViewerState,
    panels: Panels,
    render_state: egui_wgpu::RenderState,
    renderer: Renderer,
    target: Option<RenderTarget>,
    texture: Option<egui::TextureId>,
    uploaded: u64,
    /// The orbit camera, or the view through a photo.
    cam: ViewerCamera,
    /// Whether the renderer holds the photo view's scene (not the plan's own).
    photo_uploaded: bool,
    /// The photo number in the tools panel's field.
    photo_pick: usize,
    /// Take the keyboard focus off the panels on the next frame.
    focus_view: bool,
    dirty: bool,
    stats_file: Option<PathBuf>,
    dialog: Option<FileDialog>,
    message: Option<String>,
    bearing_deg: f64,
    drag_vertex: Option<usize>,
    /// The hole vertex being dragged (not drawing): re-planned as it moves.
    drag_hole: Option<super::HoleVertex>,
    /// Zone editing: clicks select zones and edit the selected one's vertices.
    zone_edit: bool,
    /// The vertex of the selected zone being dragged.
    drag_zone_vertex: Option<usize>,
    /// The zone under the pointer (its footprint on the ground), for the label.
    hover_zone: Option<usize>,
    /// Where a point of the first zone (on the ground) is on screen: the
    /// test hook's, so the window test knows where to hover.
    zone_px: Option<Pos2>,
    last_view: ViewPreset,
    stats_written: String,
    /// The local origin of the scene shown: it moves with the terrain and area.
    origin: Option<[f64; 3]>,
    export: ExportChoice,
    /// The profile panel's series, of the profile they were made from.
    profile_series: Option<(Arc<Profile>, ProfileSeries)>,
}

/// The export panel's choices.
struct ExportChoice {
    format: crate::mission::export::Format,
    frame: crate::mission::AltFrame,
    split: bool,
    path: String,
}

impl ViewerApp {
    fn new(cc: &eframe::CreationContext<'_>, mut state: ViewerState) -> Result<ViewerApp, String> {
        let rs = cc
            .wgpu_render_state
            .clone()
            .ok_or("eframe gave no wgpu render state")?;
        let renderer = Renderer::new(&rs.device, &rs.queue, COLOR_FORMAT);
        let plan = state.plan.clone().ok_or("the first plan failed")?;
        let panels = Panels::new(&plan, &state.scene_options, true, ViewPreset::Iso);
        state.start_background();
        let bearing_deg = match state.params.direction {
            Direction::Bearing(b) => b,
            Direction::Optimal => plan.cells.first().map_or(0.0, |c| c.line_bearing_deg),
        };
        let app = ViewerApp {
            state,
            panels,
            render_state: rs,
            renderer,
            target: None,
            texture: None,
            uploaded: 0,
            cam: ViewerCamera::default(),
            photo_uploaded: false,
            photo_pick: 0,
            focus_view: false,
            dirty: true,
            stats_file: std::env::var_os("TERRACOVER_STATS_FILE").map(PathBuf::from),
            dialog: None,
            message: None,
            bearing_deg,
            drag_vertex: None,
            drag_hole: None,
            zone_edit: false,
            drag_zone_vertex: None,
            hover_zone: None,
            zone_px: None,
            last_view: ViewPreset::Iso,
            stats_written: String::new(),
            origin: None,
            export: ExportChoice {
                format: crate::mission::export::Format::Waypoints,
                frame: crate::mission::AltFrame::Amsl,
                split: false,
                path: "mission.waypoints".into(),
            },
            profile_series: None,
        };
        Ok(app)
    }

    /// The test hook: statistics and the side overlap slider's rectangle
    /// (window pixels), written when they change.
    fn write_stats(&mut self, ppp: f32) {
        let Some(p) = &self.stats_file else {
            return;
        };
        let mut text = self.state.stats_text();
        for (key, name) in [
            ("side overlap", "side_overlap_slider"),
            ("look through", "look_through_button"),
            ("profile plot", "profile_plot"),
            ("view", "view_rect"),
        ] {
            if let Some(r) = self.panels.rects.get(key) {
                text.push_str(&format!(
                    "{name} {:.0} {:.0} {:.0} {:.0}\n",
                    r.min.x * ppp,
                    r.min.y * ppp,
                    r.max.x * ppp,
                    r.max.y * ppp
                ));
            }
        }
        if let Some(p) = self.zone_px {
            text.push_str(&format!("zone0_px {:.0} {:.0}\n", p.x * ppp, p.y * ppp));
        }
        let hovered = self.hover_zone.and_then(|z| self.state.zones.get(z));
        text.push_str(&format!(
            "hover_zone {}\n",
            hovered.map_or("none".to_string(), |z| z.name.clone())
        ));
        // The profile panel: the distance under its cursor and the photo it
        // marks (hovered or looked through in 3D).
        let m = |v: Option<f64>| v.map_or("none".to_string(), |d| format!("{d:.1}"));
        text.push_str(&format!(
            "profile_length_m {}\nprofile_cursor_m {}\nprofile_photo_m {}\n",
            m(self.state.profile().map(|p| p.length_m)),
            m(self.state.profile_marker().map(|c| c.distance_m)),
            m(self.state.profile_photo().map(|p| p.distance_m))
        ));
        // The camera view: the photo looked through.
        match self.cam.photo() {
            Some(p) => text.push_str(&format!("photo_view {}\n", p.k)),
            None => text.push_str("photo_view none\n"),
        }
        if text == self.stats_written {
            return;
        }
        match crate::atomic::write(p, text.as_bytes()) {
            Ok(()) => self.stats_written = text,
            Err(e) => eprintln!("warning: writing {}: {e}", p.display()),
        }
    }

    /// Uploads a new scene and refreshes the panels' read-only facts.
    fn sync_scene(&mut self) {
        if self.uploaded == self.state.scene_version {
            return;
        }
        self.uploaded = self.state.scene_version;
        if let (Some(scene), Some(plan)) = (&self.state.scene, &self.state.plan) {
            // Another terrain or area: frame it afresh.
            if self.origin != Some(scene.origin) {
                self.origin = Some(scene.origin);
                self.cam.reset();
            }
            // A re-plan keeps the photo number looked through.
            self.cam.refresh(plan, self.state.plan_terrain(), scene);
            let fresh = Panels::new(plan, &self.state.scene_options, true, self.panels.view);
            self.panels.info = fresh.info;
            self.panels.info.coverage = self.state.coverage.as_ref().map(|c| c.report.clone());
            self.upload();
        }
    }

    /// Uploads what the view shows: the plan's scene, or the photo view's.
    fn upload(&mut self) {
        let Some(scene) = &self.state.scene else {
            return;
        };
        match self.cam.photo() {
            Some(p) => self.renderer.prepare(&p.scene(scene)),
            None => self.renderer.prepare(scene),
        }
        self.photo_uploaded = self.cam.photo().is_some();
        self.dirty = true;
    }

    /// Looks through photo `k` of the plan shown.
    fn look_through(&mut self, k: usize) {
        let (Some(plan), Some(scene)) = (&self.state.plan, &self.state.scene) else {
            return;
        };
        match self
            .cam
            .look_through(plan, self.state.plan_terrain(), scene, k)
        {
            Ok(()) => {
                // The keys step photos now, whichever widget was focused.
                self.focus_view = true;
                self.upload();
            }
            Err(e) => self.message = Some(e),
        }
    }

    /// A key of the photo view; re-uploads when the view changed.
    fn photo_key(&mut self, key: PhotoKey) {
        let (Some(plan), Some(scene)) = (&self.state.plan, &self.state.scene) else {
            return;
        };
        if self.cam.key(key, plan, self.state.plan_terrain(), scene) {
            self.upload();
        }
    }

    /// The photo view's part of the tools panel.
    fn photo_tools(&mut self, ui: &mut egui::Ui) {
        ui.separator();
        ui.label("Camera view");
        let n = self.state.plan.as_ref().map_or(0, |p| p.waypoints.len());
        if n == 0 {
            ui.label("no photos");
            return;
        }
        let mut key = None;
        match self.cam.photo() {
            None => {
                let mut k = self.photo_pick.min(n - 1);
                ui.horizontal(|ui| {
                    ui.add(
                        egui::DragValue::new(&mut k)
                            .range(0..=n - 1)
                            .prefix("photo "),
                    );
                    let b = ui.button("look through");
                    self.panels.rects.insert("look through", b.rect);
                    if b.clicked() {
                        key = Some(None);
                    }
                });
                self.photo_pick = k;
                ui.label("(or click an air point in the view)");
            }
            Some(p) => {
                egui::Grid::new("photo-view")
                    .num_columns(2)
                    .spacing([8.0, 2.0])
                    .show(ui, |ui| {
                        for (a, b) in p.rows() {
                            ui.label(egui::RichText::new(a).weak());
                            ui.add(egui::Label::new(b).wrap());
                            ui.end_row();
                        }
                    });
                ui.label(format!(
                    "{} neighbouring frustums shown",
                    p.neighbours.len()
                ));
                ui.horizontal(|ui| {
                    if ui.button("previous (P)").clicked() {
                        key = Some(Some(PhotoKey::Previous));
                    }
                    if ui.button("next (N)").clicked() {
                        key = Some(Some(PhotoKey::Next));
                    }
                });
                if ui.button("back to the orbit view (Esc)").clicked() {
                    key = Some(Some(PhotoKey::Leave));
                }
            }
        }
        match key {
            Some(None) => self.look_through(self.photo_pick),
            Some(Some(k)) => self.photo_key(k),
            None => {}
        }
    }

    fn open(&mut self, path: &Path, for_area: bool) {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let area = for_area || matches!(ext.as_str(), "geojson" | "json" | "kml");
        self.cam.reset();
        // A CSV is an area (x,y) or a DEM of points: try the area first.
        if area || (ext == "csv" && self.state.load_area(path)) {
            let ok = ext == "csv" || self.state.load_area(path);
            self.message = ok.then(|| format!("opened {}", path.display()));
            return;
        }
        // DEMs open in the background: a large one takes seconds.
        self.state.error = None;
        self.state.load_dem_in_background(path);
        self.message = None;
    }

    /// Opens a zone file; the error (naming the file) stays in the panel.
    fn open_zones(&mut self, path: &Path) {
        self.message = self
            .state
            .load_zones(path)
            .then(|| format!("opened no-fly zones {}", path.display()));
    }

    /// The no-fly zones section: open, draw, select, edit, delete.
    fn zone_tools(&mut self, ui: &mut egui::Ui) {
        ui.separator();
        ui.label("No-fly zones");
        if ui.button("open no-fly zones…").clicked() {
            let mut d = FileDialog::new(false);
            d.for_zones = true;
            self.dialog = Some(d);
        }
        ui.label("(or drop a zone file with Shift held)");
        let s = &mut self.state;
        let mut margin = s.no_fly_margin_m;
        ui.horizontal(|ui| {
            ui.label("margin");
            let r = ui.add(
                egui::DragValue::new(&mut margin)
                    .range(1.0..=200.0)
                    .suffix(" m")
                    .speed(0.5),
            );
            if r.changed() {
                s.set_no_fly_margin(margin);
            }
        });
        let mut select = None;
        for (i, z) in s.zones.iter().enumerate() {
            let text = format!("{}: {}", z.name, super::state::band_text(z));
            if ui
                .selectable_label(s.selected_zone == Some(i), text)
                .clicked()
            {
                select = Some(i);
            }
        }
        if let Some(i) = select {
            s.select_zone(Some(i));
            self.zone_edit = true;
            self.cam.leave();
        }
        ui.horizontal_wrapped(|ui| {
            if s.draft.is_none() && ui.button("draw zone").clicked() {
                s.start_zone_drawing();
                self.cam.leave();
            }
            if !s.zones.is_empty() {
                let label = if self.zone_edit {
                    "done editing"
                } else {
                    "edit zones"
                };
                if ui.button(label).clicked() {
                    self.zone_edit = !self.zone_edit;
                    if self.zone_edit {
                        self.cam.leave();
                    } else {
                        s.select_zone(None);
                    }
                }
            }
            if let Some(z) = s.selected_zone {
                if ui.button("delete zone").clicked() {
                    s.delete_zone(z);
                }
            }
        });
        if self.zone_edit {
            ui.label(if s.selected_zone.is_some() {
                "drag moves a vertex, click near an edge adds one, right-click deletes one; click another zone to select it"
            } else {
                "click a zone to select it"
            });
        }
    }

    fn tools(&mut self, ui: &mut egui::Ui) {
        let s = &mut self.state;
        ui.heading("view");
        if let Some(e) = s.error.clone().or(s.plan_error.clone()) {
            ui.colored_label(Color32::from_rgb(255, 110, 90), format!("⚠ {e}"));
            if ui.small_button("dismiss").clicked() {
                s.error = None;
            }
        }
        if let Some(m) = &self.message {
            ui.label(m.as_str());
        }
        if let Some(e) = &s.analysis_error {
            ui.colored_label(Color32::from_rgb(255, 110, 90), format!("⚠ {e}"));
        }
        if s.analysis_pending() && !s.busy() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(if s.overlay().is_some() {
                    "analysing coverage for the heat map…"
                } else {
                    "analysing coverage…"
                });
            });
        }
        if let Some(p) = s.loading() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("opening {}", p.display()));
            });
        }
        ui.horizontal_wrapped(|ui| {
            for p in ViewPreset::ALL {
                if ui.button(p.name()).clicked() {
                    self.panels.view = p;
                    self.cam.reset();
                }
            }
            if ui.button("frame the area").clicked() {
                self.cam.reset();
            }
        });
        self.photo_tools(ui);
        let s = &mut self.state;
        ui.separator();
        ui.label("Terrain");
        if let Some((lo, hi)) = s.dem.elevation_range() {
            ui.label(format!("elevation {lo:.1}–{hi:.1} m"));
        }
        ui.horizontal(|ui| {
            if ui.button("open DEM…").clicked() {
                self.dialog = Some(FileDialog::new(false));
            }
            if ui.button("open area…").clicked() {
                self.dialog = Some(FileDialog::new(true));
            }
        });
        ui.label("(or drop a file onto the window)");
        ui.separator();
        ui.label("Area");
        ui.horizontal_wrapped(|ui| {
            if s.draft.is_none() {
                if ui.button("draw").clicked() {
                    s.start_drawing();
                    // Drawing picks on the orbit view.
                    self.cam.leave();
                }
                if ui.button("draw hole").clicked() {
                    s.start_drawing_hole();
                    self.cam.leave();
                }
            } else {
                if ui.button("close").clicked() {
                    s.close_polygon();
                }
                if ui.button("clear").clicked() {
                    s.clear_drawing();
                }
            }
        });
        if let Some(d) = &s.draft {
            ui.label(format!(
                "{} {} vertices: click adds, drag moves, right-click deletes",
                d.pts.len(),
                if s.draft_is_zone {
                    "no-fly zone"
                } else {
                    "area"
                }
            ));
            match d.problem() {
                Some(p) if d.pts.len() >= 3 => {
                    ui.colored_label(Color32::from_rgb(255, 110, 90), format!("invalid: {p}"));
                }
                Some(_) => {
                    ui.label("needs at least 3 vertices");
                }
                None => {
                    ui.colored_label(Color32::from_rgb(120, 220, 120), "valid");
                }
            }
        } else if s.region.parts.iter().any(|p| !p.holes.is_empty()) {
            ui.label("holes: drag a vertex, right-click deletes it (inside a hole: the hole), ctrl-click an edge adds one");
        }
        self.zone_tools(ui);
        let s = &mut self.state;
        ui.separator();
        ui.label("Camera");
        let mut plan_changed = false;
        let mut p = s.params.clone();
        egui::ComboBox::from_id_salt("camera-preset")
            .selected_text(p.camera.name.clone())
            .show_ui(ui, |ui| {
                for (name, ..) in crate::plan::camera::PRESETS {
                    if ui.selectable_label(p.camera.name == *name, *name).clicked() {
                        if let Ok(c) = Camera::preset(name) {
                            p.camera = c;
                            plan_changed = true;
                        }
                    }
                }
            });
        let c = &mut p.camera;
        let before = c.clone();
        ui.add(egui::Slider::new(&mut c.sensor_width_mm, 1.0..=50.0).text("sensor w mm"));
        ui.add(egui::Slider::new(&mut c.sensor_height_mm, 1.0..=40.0).text("sensor h mm"));
        ui.add(egui::Slider::new(&mut c.focal_length_mm, 2.0..=100.0).text("focal mm"));
        ui.add(egui::Slider::new(&mut c.image_width_px, 320..=12000).text("width px"));
        ui.add(egui::Slider::new(&mut c.image_height_px, 240..=9000).text("height px"));
        if *c != before {
            c.name = "custom".into();
            plan_changed = true;
        }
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
            plan_changed = true;
        }
        ui.separator();
        ui.label("Scan direction");
        let mut manual = matches!(p.direction, Direction::Bearing(_));
        if ui.checkbox(&mut manual, "manual bearing").changed() {
            plan_changed = true;
        }
        if manual {
            plan_changed |= ui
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
        if plan_changed {
            s.set_params(p.clone());
            self.panels.params = p;
            s.request_replan();
        }
        ui.separator();
        ui.label("Surface");
        let mut surf = s.surface;
        ui.horizontal(|ui| {
            ui.selectable_value(&mut surf.mode, SurfaceMode::ControlNet, "control net");
            ui.selectable_value(&mut surf.mode, SurfaceMode::Interpolate, "interpolate");
        });
        let mut deg = surf.degree[0];
        ui.add(egui::Slider::new(&mut deg, 1..=crate::surface::MAX_DEGREE).text("degree"));
        surf.degree = [deg, deg];
        if surf != s.surface && s.set_surface(surf) {
            s.request_replan();
        }
        ui.separator();
        self.export_tools(ui);
        ui.separator();
        if ui.button("screenshot").clicked() {
            let path = PathBuf::from(format!(
                "terracover-{}.png",
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs())
            ));
            let out = path.clone();
            ui.ctx()
                .send_viewport_cmd(egui::ViewportCommand::Screenshot(
                    egui::ScreenshotCallback::new(move |img| {
                        let image = crate::headless::Image {
                            width: img.size[0] as u32,
                            height: img.size[1] as u32,
                            rgba: img.pixels.iter().flat_map(|c| c.to_array()).collect(),
                        };
                        if let Err(e) = crate::headless::write_png(&out, &image) {
                            eprintln!("screenshot: {e}");
                        }
                    }),
                ));
            self.message = Some(format!("screenshot → {}", path.display()));
        }
    }

    /// Mission export: format, altitude frame, split, file; written atomically.
    fn export_tools(&mut self, ui: &mut egui::Ui) {
        use crate::mission::export::Format;
        use crate::mission::AltFrame;
        ui.label("Export mission");
        let e = &mut self.export;
        let before = e.format;
        egui::ComboBox::from_id_salt("export-format")
            .selected_text(e.format.name())
            .show_ui(ui, |ui| {
                for f in Format::ALL {
                    ui.selectable_value(&mut e.format, f, f.name());
                }
            });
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
        ui.text_edit_singleline(&mut e.path);
        let mut save = false;
        ui.horizontal(|ui| {
            save = ui
                .button("save plan JSON")
                .on_hover_text("the plan itself, for `terracover export --plan` or `upload --plan`")
                .clicked();
        });
        if save {
            let out = PathBuf::from(e.path.trim()).with_extension("json");
            self.message = Some(self.state.save_plan_message(&out));
        }
        if ui.button("export").clicked() {
            let out = PathBuf::from(e.path.trim());
            self.message = Some(self.state.export_message(e.format, e.frame, e.split, &out));
        }
    }

    fn dialog(&mut self, ctx: &egui::Context) {
        let Some(d) = &mut self.dialog else {
            return;
        };
        let mut open = true;
        let mut chosen = None;
        let mut close = false;
        let title = match (d.for_zones, d.for_area) {
            (true, _) => "Open no-fly zones",
            (false, true) => "Open area",
            (false, false) => "Open DEM",
        };
        egui::Window::new(title)
            .open(&mut open)
            .default_width(420.0)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    ui.text_edit_singleline(&mut d.path);
                    if ui.button("open").clicked() {
                        chosen = Some(PathBuf::from(d.path.trim()));
                    }
                    if ui.button("cancel").clicked() {
                        close = true;
                    }
                });
                ui.label(d.dir.display().to_string());
                egui::ScrollArea::vertical()
                    .max_height(300.0)
                    .show(ui, |ui| {
                        if ui.button("..").clicked() {
                            if let Some(up) = d.dir.parent() {
                                d.dir = up.to_path_buf();
                            }
                        }
                        let mut entries: Vec<_> = std::fs::read_dir(&d.dir)
                            .map(|r| r.filter_map(|e| e.ok()).map(|e| e.path()).collect())
                            .unwrap_or_default();
                        entries.sort();
                        for e in entries {
                            let name = e
                                .file_name()
                                .map_or(String::new(), |n| n.to_string_lossy().into());
                            if e.is_dir() {
                                if ui.button(format!("📁 {name}")).clicked() {
                                    d.dir = e.clone();
                                }
                            } else if ui.selectable_label(false, name).clicked() {
                                d.path = e.display().to_string();
                            }
                        }
                    });
            });
        if let Some(p) = chosen {
            let (for_area, for_zones) = (d.for_area, d.for_zones);
            self.dialog = None;
            if for_zones {
                self.open_zones(&p);
            } else {
                self.open(&p, for_area);
            }
        } else if !open || close {
            self.dialog = None;
        }
    }

    fn view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.panels.rects.insert("view", rect);
        // A fixed id: the profile panel comes and goes with each re-plan,
        // which would renumber an automatic one and drop a drag in progress
        // (a zone vertex dragged re-plans on every move).
        ui.allocate_rect(rect, Sense::hover());
        let resp = ui.interact(
            rect,
            egui::Id::unique("terracover-3d-view"),
            Sense::click_and_drag(),
        );
        let Some(scene) = self.state.scene.clone() else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no plan",
                Default::default(),
                Color32::WHITE,
            );
            return;
        };
        let ppp = ui.ctx().pixels_per_point();
        let (w, h) = (
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        );
        let aspect = w as f32 / h as f32;
        // A click on the view gives it the keys (a focused slider or field keeps them).
        if std::mem::take(&mut self.focus_view) || resp.clicked() || resp.drag_started() {
            ui.memory_mut(|m| m.stop_text_input());
        }
        // The photo view's keys.
        if self.cam.photo().is_some() && !ui.ctx().egui_wants_keyboard_input() {
            let keys: Vec<PhotoKey> = ui.input(|i| {
                i.events
                    .iter()
                    .filter_map(|e| match e {
                        egui::Event::Key {
                            key, pressed: true, ..
                        } => PhotoKey::from_egui(*key),
                        _ => None,
                    })
                    .collect()
            });
            for k in keys {
                self.photo_key(k);
            }
        }
        if self.cam.photo().is_none() {
            if self.photo_uploaded {
                self.upload();
            }
            self.orbit_input(ui, &resp, rect, &scene, aspect);
        } else {
            self.hover_zone = None;
        }
        let camera = self.cam.camera(self.panels.view, &scene, aspect);
        self.paint(ui, rect, [w, h], &camera);
        self.picking(ui, &resp, rect, &scene, &camera, [w, h]);
    }

    /// Mouse and keys on the orbit camera, and the clicks that draw the area.
    fn orbit_input(
        &mut self,
        ui: &mut egui::Ui,
        resp: &egui::Response,
        rect: Rect,
        scene: &Scene,
        aspect: f32,
    ) {
        let orbit = self
            .cam
            .orbit
            .get_or_insert_with(|| Orbit::preset(self.panels.view, scene, aspect));
        let before = *orbit;
        // Mouse: orbit (left), pan (right/middle), zoom to the cursor (wheel).
        let drawing = self.state.draft.is_some();
        let local = |p: Pos2| p - rect.min;
        let terrain = self.state.terrain.clone();
        let hit = |o: &Orbit, p: Pos2| -> Option<[f32; 3]> {
            let (eye, dir) = o.ray(local(p), rect.width(), rect.height());
            let ow = scene.to_world(eye);
            let dw = dir.map(f64::from);
            crate::scene::pick_ground(&terrain.surface, ow, dw).map(|q| scene.to_local(q))
        };
        // A drag that starts on a vertex of the selected zone moves it, from
        // its first frame (decided before the orbit turns, at the press).
        if self.zone_edit && !drawing && resp.drag_started_by(egui::PointerButton::Primary) {
            let tol = orbit.distance as f64 * 0.02;
            let origin = ui.input(|i| i.pointer.press_origin());
            self.drag_zone_vertex = self.state.selected_zone.and_then(|z| {
                let q = origin.and_then(|p| hit(orbit, p))?;
                self.state.nearest_zone_vertex(z, xy(scene, q), tol)
            });
        }
        let editing_vertex = (drawing && self.drag_vertex.is_some())
            || (self.zone_edit && self.drag_zone_vertex.is_some())
            || self.drag_hole.is_some();
        if resp.dragged_by(egui::PointerButton::Primary) && !editing_vertex {
            let d = resp.drag_delta();
            orbit.rotate(d.x * 0.4, d.y * 0.3);
        }
        if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            orbit.pan(resp.drag_delta(), rect.height());
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                let at = ui
                    .input(|i| i.pointer.hover_pos())
                    .and_then(|p| hit(orbit, p));
                orbit.zoom((-scroll * 0.002).exp(), at);
            }
        }
        ui.input(|i| {
            use egui::Key;
            let step = if i.modifiers.shift { 0.0 } else { 3.0 };
            if i.key_down(Key::ArrowLeft) {
                if step > 0.0 {
                    orbit.rotate(-step, 0.0)
                } else {
                    orbit.pan(Vec2::new(8.0, 0.0), rect.height())
                }
            }
            if i.key_down(Key::ArrowRight) {
                if step > 0.0 {
                    orbit.rotate(step, 0.0)
                } else {
                    orbit.pan(Vec2::new(-8.0, 0.0), rect.height())
                }
            }
            if i.key_down(Key::ArrowUp) {
                if step > 0.0 {
                    orbit.rotate(0.0, step)
                } else {
                    orbit.pan(Vec2::new(0.0, 8.0), rect.height())
                }
            }
            if i.key_down(Key::ArrowDown) {
                if step > 0.0 {
                    orbit.rotate(0.0, -step)
                } else {
                    orbit.pan(Vec2::new(0.0, -8.0), rect.height())
                }
            }
            if i.key_down(Key::PageUp) || i.key_down(Key::Plus) {
                orbit.zoom(0.97, None);
            }
            if i.key_down(Key::PageDown) || i.key_down(Key::Minus) {
                orbit.zoom(1.03, None);
            }
        });
        let orbit = *orbit;
        // Drawing the area: click adds, drag moves, right-click deletes.
        if drawing {
            let tol = orbit.distance as f64 * 0.02;
            if resp.drag_started_by(egui::PointerButton::Primary) {
                self.drag_vertex = resp
                    .interact_pointer_pos()
                    .and_then(|p| hit(&orbit, p))
                    .and_then(|q| self.state.nearest_vertex(xy(scene, q), tol));
            }
            if let (Some(i), Some(p)) = (self.drag_vertex, resp.interact_pointer_pos()) {
                if resp.dragged() {
                    if let Some(q) = hit(&orbit, p) {
                        self.state.move_vertex(i, xy(scene, q));
                    }
                }
            }
            if resp.drag_stopped() {
                self.drag_vertex = None;
            }
            if resp.clicked() {
                if let Some(q) = resp.interact_pointer_pos().and_then(|p| hit(&orbit, p)) {
                    self.state.add_vertex(xy(scene, q), None);
                }
            }
            if resp.secondary_clicked() {
                if let Some(i) = resp
                    .interact_pointer_pos()
                    .and_then(|p| hit(&orbit, p))
                    .and_then(|q| self.state.nearest_vertex(xy(scene, q), tol))
                {
                    self.state.delete_vertex(i);
                }
            }
        }
        // Holes are edited unless zones are (the two share the gestures).
        if !drawing && !self.zone_edit {
            let at = resp
                .interact_pointer_pos()
                .and_then(|p| hit(&orbit, p))
                .map(|q| xy(scene, q));
            let ctrl = ui.input(|i| i.modifiers.command);
            self.hole_input(resp, at, orbit.distance as f64 * 0.02, ctrl);
        }
        if !drawing && self.zone_edit {
            self.zone_input(resp, &orbit, &hit, scene);
        }
        self.hover_zone = resp
            .hover_pos()
            .and_then(|p| hit(&orbit, p))
            .and_then(|q| self.state.zone_at(xy(scene, q)));
        if orbit != before {
            self.dirty = true;
        }
    }

    /// The holes' vertices as handles to drag (the scene draws the rings).
    fn paint_hole_handles(
        &self,
        ui: &egui::Ui,
        scene: &Scene,
        to_screen: impl Fn([f32; 3]) -> Option<Pos2>,
    ) {
        let colour = Color32::from_rgb(250, 250, 250);
        for hole in self.state.region.parts.iter().flat_map(|p| &p.holes) {
            for q in self.ring_on_screen(scene, &hole.pts, &to_screen) {
                ui.painter()
                    .circle_stroke(q, 4.0, egui::Stroke::new(1.5, colour));
            }
        }
    }

    /// A ring's vertices on the terrain surface (the scene's base height
    /// where the surface has none), on screen; those off screen left out.
    fn ring_on_screen(
        &self,
        scene: &Scene,
        ring: &[[f64; 2]],
        to_screen: &impl Fn([f32; 3]) -> Option<Pos2>,
    ) -> Vec<Pos2> {
        let surface = &self.state.terrain.surface;
        ring.iter()
            .filter_map(|p| {
                let z = surface.height_at(p[0], p[1]).unwrap_or(scene.origin[2]);
                to_screen(scene.to_local([p[0], p[1], z]))
            })
            .collect()
    }

    /// Editing zones on the orbit view: a click selects the zone under the
    /// pointer (or, near the selected zone's edge, inserts a vertex there),
    /// a drag moves a vertex of the selected zone, right-click deletes one.
    /// Each edit re-plans (in the background).
    fn zone_input(
        &mut self,
        resp: &egui::Response,
        orbit: &Orbit,
        hit: &dyn Fn(&Orbit, Pos2) -> Option<[f32; 3]>,
        scene: &Scene,
    ) {
        let tol = orbit.distance as f64 * 0.02;
        let at = |p: Option<Pos2>| p.and_then(|p| hit(orbit, p)).map(|q| xy(scene, q));
        let sel = self.state.selected_zone;
        if let (Some(z), Some(i)) = (sel, self.drag_zone_vertex) {
            if resp.dragged() {
                if let Some(q) = at(resp.interact_pointer_pos()) {
                    self.state.move_zone_vertex(z, i, q);
                }
            }
        }
        if resp.drag_stopped() {
            self.drag_zone_vertex = None;
        }
        if resp.clicked() {
            if let Some(q) = at(resp.interact_pointer_pos()) {
                let near_edge = sel.and_then(|z| {
                    let e = self.state.nearest_zone_edge(z, q)?;
                    let ring = &self.state.zones[z].ring;
                    let (a, b) = (ring[e], ring[(e + 1) % ring.len()]);
                    let d = crate::geo::zone_geom::seg_ring_dist(&[a, b], q, q);
                    (d <= tol).then_some((z, e))
                });
                match near_edge {
                    Some((z, e)) => {
                        self.state.insert_zone_vertex(z, e, q);
                    }
                    None => {
                        let z = self.state.zone_at(q);
                        self.state.select_zone(z);
                    }
                }
            }
        }
        if resp.secondary_clicked() {
            if let Some(z) = sel {
                if let Some(i) = at(resp.interact_pointer_pos())
                    .and_then(|q| self.state.nearest_zone_vertex(z, q, tol))
                {
                    self.state.delete_zone_vertex(z, i);
                }
            }
        }
    }

    /// Editing the holes when not drawing: drag a hole vertex (re-planned as
    /// it moves), right-click deletes the vertex (or, inside a hole, the
    /// hole), ctrl-click on a hole edge adds a vertex. A refused edit keeps
    /// the region and plan, and its reason shows under the Area panel.
    fn hole_input(&mut self, resp: &egui::Response, at: Option<[f64; 2]>, tol: f64, ctrl: bool) {
        let s = &mut self.state;
        if resp.drag_started_by(egui::PointerButton::Primary) {
            self.drag_hole = at.and_then(|p| s.nearest_hole_vertex(p, tol));
        }
        if let (Some(v), Some(p), true) = (self.drag_hole, at, resp.dragged()) {
            s.move_hole_vertex(v, p);
            self.dirty = true;
        }
        if resp.drag_stopped() {
            self.drag_hole = None;
        }
        let Some(p) = at else { return };
        if resp.clicked() && ctrl {
            if let Some(v) = s.nearest_hole_edge(p, tol) {
                s.insert_hole_vertex(v, p);
                self.dirty = true;
            }
        }
        if resp.secondary_clicked() {
            if let Some(v) = s.nearest_hole_vertex(p, tol) {
                s.delete_hole_vertex(v);
            } else if let Some((part, hole)) = s.hole_at(p) {
                s.delete_hole(part, hole);
            }
            self.dirty = true;
        }
    }

    /// The draft polygon, and the air point under the pointer: hovering
    /// tells its facts, a click looks through it.
    fn picking(
        &mut self,
        ui: &mut egui::Ui,
        resp: &egui::Response,
        rect: Rect,
        scene: &Scene,
        camera: &crate::render::ViewCamera,
        [w, h]: [u32; 2],
    ) {
        let ppp = ui.ctx().pixels_per_point();
        let m = self.renderer.matrices(camera, w, h);
        let to_screen = |p: [f32; 3]| {
            m.project(p, w, h)
                .map(|q| rect.min + Vec2::new(q[0], q[1]) / ppp)
        };
        if let Some(p) = self.state.profile_marker() {
            profile_ui::paint_marker(ui.painter(), scene, p, to_screen);
        }
        if let Some(d) = &self.state.draft {
            let colour = if d.problem().is_none() {
                Color32::from_rgb(120, 230, 120)
            } else {
                Color32::from_rgb(255, 110, 90)
            };
            let pts = self.ring_on_screen(scene, &d.pts, &to_screen);
            paint_outline(ui, pts, colour, 4.0);
            return;
        }
        self.paint_hole_handles(ui, scene, to_screen);
        // A point inside the first zone near its first edge (off the photos
        // when that edge lies outside the area).
        self.zone_px = self.state.zones.first().and_then(|z| {
            let n = z.ring.len() as f64;
            let g = z
                .ring
                .iter()
                .fold([0.0, 0.0], |m, q| [m[0] + q[0] / n, m[1] + q[1] / n]);
            let (a, b) = (z.ring[0], z.ring[1 % z.ring.len()]);
            let c = [0, 1].map(|k| 0.9 * 0.5 * (a[k] + b[k]) + 0.1 * g[k]);
            let h = self.state.terrain.surface.height_at(c[0], c[1])?;
            to_screen(scene.to_local([c[0], c[1], h]))
        });
        // The selected zone's outline and vertices, as the state has them
        // (an edit the planner refused is shown here, beside the last good plan).
        if let Some(zone) = self
            .state
            .selected_zone
            .and_then(|z| self.state.zones.get(z))
        {
            let pts = self.ring_on_screen(scene, &zone.ring, &to_screen);
            paint_outline(ui, pts, Color32::from_rgb(255, 80, 60), 5.0);
        }
        let mut pick = None;
        if let (Some(pos), Some(plan)) = (resp.hover_pos(), &self.state.plan) {
            let best = plan
                .waypoints
                .iter()
                .filter_map(|wp| to_screen(scene.to_local(wp.air)).map(|s| (wp, s.distance(pos))))
                .filter(|(_, d)| *d <= 8.0)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((wp, _)) = best {
                let text = format!(
                    "waypoint {}\nE {:.1}  N {:.1}\nAMSL {:.1} m, AGL {:.1} m\ngimbal pitch {:.1}°, roll {:.1}°\nclick: look through this photo",
                    wp.index, wp.air[0], wp.air[1], wp.alt_amsl_m, wp.agl_m, wp.gimbal_pitch_deg, wp.gimbal_roll_deg
                );
                pick = Some(wp.index);
                resp.clone().on_hover_text_at_pointer(text);
            }
        }
        // No photo under the pointer: the zone under it names itself and its band.
        if pick.is_none() {
            if let Some(text) = self.hover_zone.and_then(|z| self.state.zone_label(z)) {
                resp.clone().on_hover_text_at_pointer(text);
            }
        }
        // The profile marks the photo hovered, else the one looked through.
        self.state
            .set_profile_photo(pick.or(self.cam.photo().map(|p| p.k)));
        if let (Some(k), true) = (pick, resp.clicked()) {
            self.look_through(k);
        }
    }

    /// Renders the scene into the offscreen target when needed and draws it.
    fn paint(
        &mut self,
        ui: &mut egui::Ui,
        rect: Rect,
        size: [u32; 2],
        cam: &crate::render::ViewCamera,
    ) {
        let rs = &self.render_state;
        let resized = self
            .target
            .as_ref()
            .is_none_or(|t| t.width != size[0] || t.height != size[1]);
        if resized {
            match RenderTarget::new(&rs.device, size[0], size[1]) {
                Ok(t) => {
                    let mut r = rs.renderer.write();
                    match self.texture {
                        Some(id) => r.update_egui_texture_from_wgpu_texture(
                            &rs.device,
                            &t.color_view,
                            wgpu::FilterMode::Linear,
                            id,
                        ),
                        None => {
                            self.texture = Some(r.register_native_texture(
                                &rs.device,
                                &t.color_view,
                                wgpu::FilterMode::Linear,
                            ))
                        }
                    }
                    self.target = Some(t);
                    self.dirty = true;
                }
                Err(e) => {
                    self.message = Some(e.to_string());
                    return;
                }
            }
        }
        if let (Some(t), Some(id)) = (&self.target, self.texture) {
            if self.dirty {
                self.renderer.options.deterministic = false;
                // The photo picked in the tools panel keeps its frustum when the rest thin out.
                self.renderer.frustum_keep = vec![self.photo_pick];
                self.renderer.render(t, cam);
                self.dirty = false;
            }
            ui.painter().image(
                id,
                rect,
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
            let ppp = ui.ctx().pixels_per_point();
            if let Some(p) = self.cam.photo() {
                // The photo's frame as `render --photo` paints it (the facts are in the tools panel).
                photo_view::paint(ui.painter(), rect, ppp, p, false);
            } else if let Some(scene) = &self.state.scene {
                // North arrow, scale bar and legend, as in headless mode.
                let m = self.renderer.matrices(cam, size[0], size[1]);
                crate::render::overlay::paint(ui.painter(), rect, ppp, scene, cam, &m, "");
            }
        }
    }
}

impl ViewerApp {
    /// The profile panel below the 3D view, once the plan is analysed: its
    /// cursor sets the 3D marker, the photo the view points at is marked on it.
    fn profile_panel(&mut self, ui: &mut egui::Ui) {
        let Some(prof) = self.state.profile().cloned() else {
            self.state.hover_profile(None);
            self.panels.rects.remove("profile plot");
            return;
        };
        let fresh = self
            .profile_series
            .as_ref()
            .is_none_or(|(p, _)| !Arc::ptr_eq(p, &prof));
        if fresh {
            self.profile_series = Some((prof.clone(), prof.series()));
        }
        let Some((_, ser)) = &self.profile_series else {
            return;
        };
        let datum = self
            .state
            .plan
            .as_ref()
            .map_or(String::new(), |p| p.altitude.vertical_datum.clone());
        let linked = profile_ui::Linked {
            cursor: self.state.profile_marker(),
            photo: self.state.profile_photo(),
        };
        let mut hover = None;
        egui::Panel::bottom("terracover-profile")
            .exact_size(profile_ui::PROFILE_HEIGHT)
            .resizable(false)
            .show(ui, |ui| {
                let (h, rect) = profile_ui::show(ui, &prof, ser, &datum, linked);
                hover = h;
                self.panels.rects.insert("profile plot", rect);
            });
        self.state.hover_profile(hover);
    }
}

fn xy(scene: &Scene, local: [f32; 3]) -> [f64; 2] {
    let w = scene.to_world(local);
    [w[0], w[1]]
}

impl FileDialog {
    fn new(for_area: bool) -> FileDialog {
        let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"));
        FileDialog {
            path: dir.display().to_string(),
            dir,
            for_area,
            for_zones: false,
        }
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let was_loading = self.state.loading().map(Path::to_path_buf);
        self.state.poll();
        if let Some(p) = was_loading.filter(|_| self.state.loading().is_none()) {
            if self.state.error.is_none() {
                self.message = Some(format!("opened {}", p.display()));
            }
        }
        self.sync_scene();
        // Files dropped onto the window.
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        // Shift held: a zone file (its formats are the area's, so the
        // content cannot tell them apart); the panel says so.
        let zones = ctx.input(|i| i.modifiers.shift);
        for p in dropped {
            if zones {
                self.open_zones(&p);
            } else {
                self.open(&p, false);
            }
        }
        let ch = self.panels.show(ui);
        if ch.plan {
            self.state.set_params(self.panels.params.clone());
            self.state.request_replan();
        }
        if ch.scene {
            // Display only: the scene is rebuilt around the same plan.
            let opts = self.panels.scene_options(&self.state.scene_options);
            self.state.set_scene_options(opts);
            self.renderer.options.contours = self.panels.display.contours;
            self.dirty = true;
        }
        if ch.overlay {
            self.state.set_overlay(self.panels.display.overlay);
        }
        self.sync_scene();
        if ch.view || self.panels.view != self.last_view {
            self.last_view = self.panels.view;
            self.cam.reset();
        }
        egui::Panel::right("terracover-tools")
            .exact_size(260.0)
            .resizable(false)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.tools(ui));
            });
        self.profile_panel(ui);
        egui::CentralPanel::default().show(ui, |ui| self.view(ui));
        self.dialog(&ctx);
        self.write_stats(ctx.pixels_per_point());
        if self.state.busy() || self.state.loading().is_some() {
            ctx.request_repaint();
        } else if self.state.analysis_pending() {
            // Wake up to start the analysis once the plan settled, and to show it.
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
    }
}

/// A closed outline through `pts`, with a dot of `radius` at each vertex.
fn paint_outline(ui: &egui::Ui, pts: Vec<Pos2>, colour: Color32, radius: f32) {
    let mut line = pts.clone();
    if let Some(first) = pts.first() {
        line.push(*first);
    }
    ui.painter()
        .add(egui::Shape::line(line, egui::Stroke::new(2.0, colour)));
    for p in pts {
        ui.painter().circle_filled(p, radius, colour);
    }
}
