//! The viewer window: eframe on wgpu. The 3D view is the renderer's offscreen
//! target (the same draw path as headless mode), rendered at half resolution
//! while the view moves ([`motion`]) and copied into the window by a paint
//! callback ([`blit`]); the
//! panels are [`Panes`]: [`crate::ui::Panels`] on the left and
//! [`crate::ui::tools`] on the right, over the state. Planning runs on the
//! background planner; this file keeps the loop, the camera, the picking and
//! what the panels leave to a window (camera, file dialog, screenshot).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui::{Color32, Rect, Sense};

use crate::analysis::profile::{Profile, ProfileSeries};
use crate::render::camera::ViewPreset;
use crate::render::target::COLOR_FORMAT;
use crate::render::Renderer;
use crate::ui::profile as profile_ui;
use crate::ui::tools::{Action, OpenWhat, PhotoFacts, PhotoStep};

mod blit;
mod editing;
mod motion;
mod profile_data;

use super::file_dialog::{FileDialog, Outcome};
pub use super::orbit::Orbit;
use super::panes::Panes;
use super::photo_view::{self, PhotoKey, ViewerCamera};
use super::{ViewerError, ViewerState};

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
        // The panels are flat colours, with no gradient to band; dithering
        // would cost every pixel of the window on a CPU rasteriser.
        dithering: false,
        ..Default::default()
    };
    let mut state = Some(state);
    eframe::run_native(
        TITLE,
        options,
        Box::new(move |cc| {
            let st = state.take().ok_or(ViewerError::StartedTwice)?;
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

struct ViewerApp {
    /// The state with its two panels.
    panes: Panes,
    render_state: egui_wgpu::RenderState,
    renderer: Renderer,
    /// The 3D view's targets: full resolution, and reduced while the view moves.
    views: motion::ViewTargets,
    uploaded: u64,
    /// The orbit camera, or the view through a photo.
    cam: ViewerCamera,
    /// Whether the renderer holds the photo view's scene (not the plan's own).
    photo_uploaded: bool,
    /// Take the keyboard focus off the panels on the next frame.
    focus_view: bool,
    dirty: bool,
    dialog: Option<FileDialog>,
    drag_vertex: Option<usize>,
    /// The hole vertex being dragged (not drawing): re-planned as it moves.
    drag_hole: Option<super::HoleVertex>,
    /// The vertex of the selected zone being dragged.
    drag_zone_vertex: Option<usize>,
    /// The zone under the pointer (its footprint on the ground), for the label.
    hover_zone: Option<usize>,
    last_view: ViewPreset,
    /// The local origin of the scene shown: it moves with the terrain and area.
    origin: Option<[f64; 3]>,
    /// The profile panel's series, of the profile they were made from.
    profile_series: Option<(Arc<Profile>, ProfileSeries)>,
    /// The profile's data as one image.
    profile_data: profile_data::ProfileData,
}

impl ViewerApp {
    fn new(
        cc: &eframe::CreationContext<'_>,
        mut state: ViewerState,
    ) -> Result<ViewerApp, ViewerError> {
        let rs = cc.wgpu_render_state.clone().ok_or(ViewerError::NoWgpu)?;
        blit::install(&rs);
        // The panels' fill is the window's clear colour instead (`clear_color`):
        // the same pixels, without a blended layer over a million of them a
        // frame on a CPU rasteriser (docs/benchmarks.md, *Issue 14, session 9*).
        cc.egui_ctx
            .all_styles_mut(|s| s.visuals.panel_fill = Color32::TRANSPARENT);
        let surface = rs.target_format;
        let mut renderer = Renderer::new(&rs.device, &rs.queue, COLOR_FORMAT);
        // The window redraws while the view moves: the terrain's level of
        // detail and the photos' points thinned to what the screen can show
        // keep a large survey's frame cheap (the PNG paths draw them whole).
        renderer.terrain_lod_px = crate::render::VIEWER_LOD_PX;
        renderer.point_gap_px = crate::render::VIEWER_POINT_GAP_PX;
        state.start_background();
        Ok(ViewerApp {
            panes: Panes::new(state)?,
            render_state: rs,
            renderer,
            views: motion::ViewTargets::new(surface),
            uploaded: 0,
            cam: ViewerCamera::default(),
            photo_uploaded: false,
            focus_view: false,
            dirty: true,
            dialog: None,
            drag_vertex: None,
            drag_hole: None,
            drag_zone_vertex: None,
            hover_zone: None,
            last_view: ViewPreset::Iso,
            origin: None,
            profile_series: None,
            profile_data: Default::default(),
        })
    }

    /// Uploads a new scene and refreshes the panels' read-only facts.
    fn sync_scene(&mut self) {
        if self.uploaded == self.panes.state.scene_version {
            return;
        }
        self.uploaded = self.panes.state.scene_version;
        if let (Some(scene), Some(plan)) = (&self.panes.state.scene, &self.panes.state.plan) {
            // Another terrain or area: frame it afresh.
            if self.origin != Some(scene.origin) {
                self.origin = Some(scene.origin);
                self.cam.reset();
            }
            // A re-plan keeps the photo number looked through.
            self.cam
                .refresh(plan, self.panes.state.plan_terrain(), scene);
            self.panes.refresh();
            self.upload();
        }
    }

    /// Uploads what the view shows: the plan's scene, or the photo view's.
    fn upload(&mut self) {
        let Some(scene) = &self.panes.state.scene else {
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
        let (Some(plan), Some(scene)) = (&self.panes.state.plan, &self.panes.state.scene) else {
            return;
        };
        match self
            .cam
            .look_through(plan, self.panes.state.plan_terrain(), scene, k)
        {
            Ok(()) => {
                // The keys step photos now, whichever widget was focused.
                self.focus_view = true;
                self.upload();
            }
            Err(e) => self.panes.tools.message = Some(e.to_string()),
        }
    }

    /// A key of the photo view; re-uploads when the view changed.
    fn photo_key(&mut self, key: PhotoKey) {
        let (Some(plan), Some(scene)) = (&self.panes.state.plan, &self.panes.state.scene) else {
            return;
        };
        if self
            .cam
            .key(key, plan, self.panes.state.plan_terrain(), scene)
        {
            self.upload();
        }
    }

    fn open(&mut self, path: &Path, for_area: bool) {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let area = for_area || matches!(ext.as_str(), "geojson" | "json" | "kml" | "shp");
        self.cam.reset();
        // A CSV is an area (x,y) or a DEM of points: try the area first.
        if area || (ext == "csv" && self.panes.state.load_area(path)) {
            let ok = ext == "csv" || self.panes.state.load_area(path);
            let warned: String = self
                .panes
                .state
                .area_warnings
                .iter()
                .map(|w| format!("\nwarning: {w}"))
                .collect();
            self.panes.tools.message = ok.then(|| format!("opened {}{warned}", path.display()));
            return;
        }
        // DEMs open in the background: a large one takes seconds.
        self.panes.state.error = None;
        self.panes.state.load_dem_in_background(path);
        self.panes.tools.message = None;
    }

    /// Opens a zone file; the error (naming the file) stays in the panel.
    fn open_zones(&mut self, path: &Path) {
        self.panes.tools.message = self
            .panes
            .state
            .load_zones(path)
            .then(|| format!("opened no-fly zones {}", path.display()));
    }

    /// Does what the tools panel left to the window.
    fn act(&mut self, a: Action, ctx: &egui::Context) {
        if a.leaves_photo() {
            // Drawing and zone editing pick on the orbit view.
            self.cam.leave();
        }
        match a {
            Action::View(_) | Action::FrameArea => self.cam.reset(),
            Action::LookThrough(k) => self.look_through(k),
            Action::Photo(step) => self.photo_key(match step {
                PhotoStep::Previous => PhotoKey::Previous,
                PhotoStep::Next => PhotoKey::Next,
                PhotoStep::Leave => PhotoKey::Leave,
            }),
            Action::Open(what) => self.dialog = Some(FileDialog::new(what)),
            Action::Screenshot => self.screenshot(ctx),
            _ => {}
        }
    }

    /// Writes the window's next frame to `terracover-<time>.png`.
    fn screenshot(&mut self, ctx: &egui::Context) {
        let path = PathBuf::from(format!(
            "terracover-{}.png",
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs())
        ));
        let out = path.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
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
        self.panes.tools.message = Some(format!("screenshot → {}", path.display()));
    }

    /// The file dialog, while open; opens what it chose.
    fn dialog(&mut self, ctx: &egui::Context) {
        let Some(d) = &mut self.dialog else {
            return;
        };
        let what = d.what;
        match d.show(ctx) {
            Outcome::Open => {}
            Outcome::Closed => self.dialog = None,
            Outcome::Chosen(p) => {
                self.dialog = None;
                match what {
                    OpenWhat::Zones => self.open_zones(&p),
                    OpenWhat::Area => self.open(&p, true),
                    OpenWhat::Dem => self.open(&p, false),
                }
            }
        }
    }

    fn view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        // A fixed id: the profile panel comes and goes with each re-plan,
        // which would renumber an automatic one and drop a drag in progress
        // (a zone vertex dragged re-plans on every move).
        ui.allocate_rect(rect, Sense::hover());
        let resp = ui.interact(
            rect,
            egui::Id::unique("terracover-3d-view"),
            Sense::click_and_drag(),
        );
        let Some(scene) = self.panes.state.scene.clone() else {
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
        let camera = self.cam.camera(self.panes.panels.view, &scene, aspect);
        self.paint(ui, rect, [w, h], &camera);
        self.picking(ui, &resp, rect, &scene, &camera, [w, h]);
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
        let frame = match self.views.frame(rs, size, self.dirty) {
            Ok(Some(f)) => f,
            Ok(None) => return,
            Err(e) => {
                self.panes.tools.message = Some(e.to_string());
                return;
            }
        };
        let mut rendered = None;
        if frame.render {
            self.renderer.options.deterministic = false;
            // The photo picked in the tools panel keeps its frustum when the rest thin out.
            self.renderer.frustum_keep = vec![self.panes.tools.photo_pick];
            self.renderer.pixel_scale = frame.scale;
            // A motion frame is shown for a moment, enlarged: coarser terrain.
            self.renderer.terrain_lod_px = if frame.scale < 1.0 {
                crate::render::VIEWER_MOTION_LOD_PX
            } else {
                crate::render::VIEWER_LOD_PX
            };
            let t0 = std::time::Instant::now();
            self.renderer.render(frame.target, cam);
            rendered = Some(([frame.target.width, frame.target.height], t0.elapsed()));
            self.dirty = false;
        }
        // Decided with the frame, not asked again: the view may settle in between.
        let motion_frame = frame.scale < 1.0;
        let copy = frame.blit;
        self.views.log(size, rendered);
        if motion_frame {
            // Wake once the view is still, for the full-resolution frame.
            ui.ctx().request_repaint_after(motion::SETTLE);
        }
        ui.painter()
            .add(egui_wgpu::Callback::new_paint_callback(rect, copy));
        let ppp = ui.ctx().pixels_per_point();
        if let Some(p) = self.cam.photo() {
            // The photo's frame as `render --photo` paints it (the facts are in the tools panel).
            photo_view::paint(ui.painter(), rect, ppp, p, false);
        } else if let Some(scene) = &self.panes.state.scene {
            // North arrow, scale bar and legend, as in headless mode.
            let m = self.renderer.matrices(cam, size[0], size[1]);
            crate::render::overlay::paint(ui.painter(), rect, ppp, scene, cam, &m, "");
        }
    }
}

impl ViewerApp {
    /// The profile panel below the 3D view, once the plan is analysed: its
    /// cursor sets the 3D marker, the photo the view points at is marked on it.
    fn profile_panel(&mut self, ui: &mut egui::Ui) {
        let Some(prof) = self.panes.state.profile().cloned() else {
            self.panes.state.hover_profile(None);
            return;
        };
        let fresh = self
            .profile_series
            .as_ref()
            .is_none_or(|(p, _)| !Arc::ptr_eq(p, &prof));
        if fresh {
            let ser = prof
                .series()
                .thinned(crate::analysis::profile::PROFILE_DRAW_POINTS);
            self.profile_series = Some((prof.clone(), ser));
        }
        let Some((_, ser)) = &self.profile_series else {
            return;
        };
        let datum = self
            .panes
            .state
            .plan
            .as_ref()
            .map_or(String::new(), |p| p.altitude.vertical_datum.clone());
        let linked = profile_ui::Linked {
            cursor: self.panes.state.profile_marker(),
            photo: self.panes.state.profile_photo(),
        };
        let data = self.profile_data.image(&prof);
        let shown = egui::Panel::bottom("terracover-profile")
            .exact_size(profile_ui::PROFILE_HEIGHT)
            .resizable(false)
            .show(ui, |ui| {
                profile_ui::show(ui, &prof, ser, &datum, linked, data)
            })
            .inner;
        self.panes.state.hover_profile(shown.hover);
        // Drawn for the next frame on (this one drew the data itself).
        let ppp = ui.ctx().pixels_per_point();
        if let Err(e) = self
            .profile_data
            .update(&self.render_state, &prof, ser, &shown, ppp)
        {
            self.panes.tools.message = Some(format!("profile panel: {e}"));
        }
    }
}

impl eframe::App for ViewerApp {
    /// The panels' fill of the theme shown: the panels leave theirs out.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        panel_clear_colour(visuals, self.render_state.target_format)
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let was_loading = self.panes.state.loading().map(Path::to_path_buf);
        self.panes.state.poll();
        if let Some(p) = was_loading.filter(|_| self.panes.state.loading().is_none()) {
            if self.panes.state.error.is_none() {
                self.panes.tools.message = Some(format!("opened {}", p.display()));
            }
        }
        self.sync_scene();
        self.dropped_files(&ctx);
        let photo = self.cam.photo().map(|p| PhotoFacts {
            rows: p.rows(),
            neighbours: p.neighbours.len(),
        });
        let shown = self.panes.show(ui, photo);
        if shown.changed.scene {
            self.renderer.options.contours = self.panes.panels.display.contours;
            self.dirty = true;
        }
        for a in shown.actions {
            self.act(a, &ctx);
        }
        self.sync_scene();
        if shown.changed.view || self.panes.panels.view != self.last_view {
            self.last_view = self.panes.panels.view;
            self.cam.reset();
        }
        self.profile_panel(ui);
        // No fill under the 3D view: the copy covers it, and on a CPU
        // rasteriser each egui pixel costs (see blit.rs).
        let frame = egui::Frame::central_panel(ui.style()).fill(Color32::TRANSPARENT);
        egui::CentralPanel::default()
            .frame(frame)
            .show(ui, |ui| self.view(ui));
        self.dialog(&ctx);
        let s = &self.panes.state;
        if s.busy() || s.loading().is_some() || s.fitting().is_some() {
            ctx.request_repaint();
        } else if s.analysis_pending() {
            // Wake up to start the analysis once the plan settled, and to show it.
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
    }
}

/// The clear value that shows as the theme's panel fill: sRGB surfaces take
/// linear values (the store encodes them), others the display value itself.
fn panel_clear_colour(visuals: &egui::Visuals, surface: wgpu::TextureFormat) -> [f32; 4] {
    let theme = if visuals.dark_mode {
        egui::Visuals::dark()
    } else {
        egui::Visuals::light()
    };
    let fill = theme.panel_fill;
    if surface.is_srgb() {
        egui::Rgba::from(fill).to_array()
    } else {
        fill.to_normalized_gamma_f32()
    }
}

impl ViewerApp {
    /// Files dropped onto the window; with Shift held, zone files (their
    /// formats are the area's, so the content cannot tell them apart; the
    /// panel says so).
    fn dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        let zones = ctx.input(|i| i.modifiers.shift);
        for p in dropped {
            if zones {
                self.open_zones(&p);
            } else {
                self.open(&p, false);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clear_colour_is_the_themes_panel_fill_in_the_surfaces_encoding() {
        let dark = egui::Visuals::dark();
        let fill = dark.panel_fill;
        // The window's panels have no fill of their own.
        let mut shown = dark.clone();
        shown.panel_fill = Color32::TRANSPARENT;
        let c = panel_clear_colour(&shown, wgpu::TextureFormat::Rgba8Unorm);
        assert_eq!(c, fill.to_normalized_gamma_f32());
        let to_u8 = |v: f32| (v * 255.0).round() as u8;
        assert_eq!(
            [to_u8(c[0]), to_u8(c[1]), to_u8(c[2])],
            [fill.r(), fill.g(), fill.b()]
        );
        assert_eq!(c[3], 1.0, "opaque");
        // An sRGB surface encodes on store: it takes the linear value.
        let l = panel_clear_colour(&shown, wgpu::TextureFormat::Bgra8UnormSrgb);
        assert_eq!(l, egui::Rgba::from(fill).to_array());
        assert!(l[0] < c[0], "linear is darker than its encoding");
        // The light theme's fill in the light theme.
        let light = panel_clear_colour(&egui::Visuals::light(), wgpu::TextureFormat::Rgba8Unorm);
        assert_eq!(
            light,
            egui::Visuals::light().panel_fill.to_normalized_gamma_f32()
        );
    }
}
