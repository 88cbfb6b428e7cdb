//! The egui panels as the viewer shows them: on the left terrain info,
//! area, camera, photogrammetry sliders, flight, display toggles and
//! statistics ([`Panels`]); on the right the viewer's tools ([`tools`]).
//! Headless `--ui` draws both over the scene; the viewer reuses
//! [`Panels::show`] and acts on the [`Changed`] it returns.

pub mod profile;
pub mod tools;

use egui::RichText;

use crate::analysis::raster::OverlayKind;
use crate::analysis::CoverageReport;
use crate::plan::{Plan, PlanParams, Stats};
use crate::render::camera::ViewPreset;
use crate::scene::{LayerId, SceneOptions, Visibility};

/// Width of the side panel, in points.
pub const PANEL_WIDTH: f32 = 290.0;

/// What the user changed this frame, so the caller redoes only what depends on it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Changed {
    /// Planning parameters: re-run `plan::run` (the terrain stays).
    pub plan: bool,
    /// Display toggles: rebuild the scene's draw lists (no re-plan).
    pub scene: bool,
    /// The heat map choice.
    pub overlay: bool,
    /// The view preset.
    pub view: bool,
}

impl Changed {
    pub fn any(self) -> bool {
        self.plan || self.scene || self.overlay || self.view
    }
}

/// Display toggles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Display {
    /// The scene's layers, one toggle each (labels from `scene::LAYERS`).
    pub layers: Visibility,
    /// Terrain styles, not layers.
    pub wireframe: bool,
    pub contours: bool,
    /// The map draped on the terrain (None: height colours).
    pub overlay: Option<OverlayKind>,
}

/// Read-only facts about the plan shown in the panels.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanInfo {
    pub dem: String,
    pub crs: String,
    pub dem_size: [usize; 2],
    pub cell_m: [f64; 2],
    pub surface: String,
    pub area_vertices: usize,
    /// The region's parts and holes (issue 17), [parts, holes].
    pub area_rings: [usize; 2],
    pub cells: usize,
    pub line_bearings: Vec<f64>,
    pub footprint_m: [f64; 2],
    pub gsd_cm: f64,
    pub stats: Stats,
    pub warnings: Vec<String>,
    /// The coverage analysis, once it has run for this plan.
    pub coverage: Option<CoverageReport>,
}

/// The panels' state.
#[derive(Debug, Clone, PartialEq)]
pub struct Panels {
    pub params: PlanParams,
    pub display: Display,
    pub view: ViewPreset,
    pub info: PlanInfo,
}

impl Panels {
    pub fn new(plan: &Plan, opts: &SceneOptions, contours: bool, view: ViewPreset) -> Panels {
        Panels {
            params: plan.params(),
            display: Display {
                layers: opts.visible,
                wireframe: opts.wireframe,
                contours,
                overlay: None,
            },
            view,
            info: PlanInfo {
                dem: plan.dem.path.clone(),
                crs: plan.crs.to_string(),
                dem_size: plan.dem.size,
                cell_m: plan.dem.cell_m,
                surface: format!(
                    "B-spline {}×{}, {}",
                    plan.surface.degree[0],
                    plan.surface.degree[1],
                    plan.surface.mode.label()
                ),
                area_vertices: plan.area.len()
                    + plan.area_holes.iter().map(Vec::len).sum::<usize>()
                    + plan
                        .area_parts
                        .iter()
                        .map(|p| p.area.len() + p.holes.iter().map(Vec::len).sum::<usize>())
                        .sum::<usize>(),
                area_rings: [
                    1 + plan.area_parts.len(),
                    plan.area_holes.len()
                        + plan.area_parts.iter().map(|p| p.holes.len()).sum::<usize>(),
                ],
                cells: plan.cells.len(),
                line_bearings: plan.cells.iter().map(|c| c.line_bearing_deg).collect(),
                footprint_m: [
                    plan.params.footprint_width_m,
                    plan.params.footprint_length_m,
                ],
                gsd_cm: plan.params.gsd_cm,
                stats: plan.stats.clone(),
                warnings: plan.warnings.clone(),
                coverage: None,
            },
        }
    }

    /// The scene options these toggles ask for, on top of `base`.
    pub fn scene_options(&self, base: &SceneOptions) -> SceneOptions {
        SceneOptions {
            visible: self.display.layers,
            wireframe: self.display.wireframe,
            ..base.clone()
        }
    }

    /// Shows the side panel in `ui` (the root Ui of an egui pass; egui 0.37
    /// places panels in a Ui rather than a Context).
    pub fn show(&mut self, ui: &mut egui::Ui) -> Changed {
        let mut ch = Changed::default();
        egui::Panel::left("terracover-panels")
            .exact_size(PANEL_WIDTH)
            .resizable(false)
            .show(ui, |ui| {
                ui.add_space(6.0);
                ui.heading("terracover");
                ui.add_space(4.0);
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.sections(ui, &mut ch);
                });
            });
        ch
    }

    /// The sections top to bottom; each adds what it changed to `ch`.
    fn sections(&mut self, ui: &mut egui::Ui, ch: &mut Changed) {
        let i = &self.info;
        section(ui, "Terrain", |ui| terrain_rows(ui, i));
        section(ui, "Area", |ui| area_rows(ui, i));
        section(ui, "Camera", |ui| {
            camera_rows(ui, &self.params.camera);
            ch.view |= view_choice(ui, &mut self.view);
        });
        section(ui, "Photogrammetry", |ui| {
            ch.plan |= photogrammetry(ui, &mut self.params, i);
        });
        section(ui, "Flight", |ui| {
            ch.plan |= flight(ui, &mut self.params.flight);
        });
        section(ui, "Display", |ui| {
            ch.scene |= display_toggles(ui, &mut self.display);
            ch.overlay |= heat_map_choice(ui, &mut self.display);
        });
        section(ui, "Statistics", |ui| {
            stats_rows(ui, &i.stats);
            match &i.coverage {
                Some(c) => coverage_rows(ui, c),
                None => {
                    ui.label(
                        RichText::new("coverage: not analysed yet (runs once the plan settles)")
                            .weak(),
                    );
                }
            }
            for w in &i.warnings {
                ui.label(RichText::new(format!("⚠ {w}")).color(WARN));
            }
        });
    }
}

/// The colour of a warning line.
const WARN: egui::Color32 = egui::Color32::from_rgb(240, 190, 80);

fn terrain_rows(ui: &mut egui::Ui, i: &PlanInfo) {
    grid(
        ui,
        "terrain",
        &[
            ("DEM", i.dem.clone()),
            ("CRS", i.crs.clone()),
            (
                "size",
                format!(
                    "{}×{} cells, {:.1}×{:.1} m",
                    i.dem_size[0], i.dem_size[1], i.cell_m[0], i.cell_m[1]
                ),
            ),
            ("surface", i.surface.clone()),
        ],
    );
}

fn area_rows(ui: &mut egui::Ui, i: &PlanInfo) {
    let bearings: Vec<String> = i.line_bearings.iter().map(|b| format!("{b:.1}°")).collect();
    let mut rows = vec![
        ("area", format!("{:.2} ha", i.stats.area_m2 / 1e4)),
        ("vertices", i.area_vertices.to_string()),
    ];
    // Only for a region: a simple area shows as before.
    if i.area_rings != [1, 0] {
        let [p, h] = i.area_rings;
        let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
        rows.push((
            "rings",
            format!("{}, {}", plural(p, "part"), plural(h, "hole")),
        ));
    }
    rows.push(("cells", i.cells.to_string()));
    rows.push(("line bearing", bearings.join(", ")));
    grid(ui, "area", &rows);
}

fn camera_rows(ui: &mut egui::Ui, c: &crate::plan::Camera) {
    grid(
        ui,
        "camera",
        &[
            ("model", c.name.clone()),
            (
                "sensor",
                format!(
                    "{}×{} mm, f {} mm",
                    c.sensor_width_mm, c.sensor_height_mm, c.focal_length_mm
                ),
            ),
            (
                "image",
                format!("{}×{} px", c.image_width_px, c.image_height_px),
            ),
        ],
    );
}

/// The view presets; true when another was chosen.
fn view_choice(ui: &mut egui::Ui, view: &mut ViewPreset) -> bool {
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        ui.label("view");
        for p in ViewPreset::ALL {
            changed |= ui.selectable_value(view, p, p.name()).changed();
        }
    });
    changed
}

/// The overlap and distance sliders; true when one moved.
fn photogrammetry(ui: &mut egui::Ui, p: &mut PlanParams, i: &PlanInfo) -> bool {
    let mut changed = ui
        .add(egui::Slider::new(&mut p.overlap.front, 0.0..=0.95).text("front overlap"))
        .changed();
    changed |= ui
        .add(egui::Slider::new(&mut p.overlap.side, 0.0..=0.95).text("side overlap"))
        .changed();
    changed |= ui
        .add(
            egui::Slider::new(&mut p.distance_m, 2.0..=200.0)
                .logarithmic(true)
                .suffix(" m")
                .text("distance d"),
        )
        .changed();
    ui.label(format!(
        "footprint {:.1} × {:.1} m, GSD {:.2} cm/px",
        i.footprint_m[0], i.footprint_m[1], i.gsd_cm
    ));
    changed
}

/// The speed and hover sliders; true when one moved.
fn flight(ui: &mut egui::Ui, f: &mut crate::plan::Flight) -> bool {
    let speed = ui.add(
        egui::Slider::new(&mut f.speed_m_s, 1.0..=20.0)
            .suffix(" m/s")
            .text("speed"),
    );
    let hover = ui.add(
        egui::Slider::new(&mut f.hover_s, 0.0..=10.0)
            .suffix(" s")
            .text("hover"),
    );
    speed.changed() || hover.changed()
}

/// The layer checkboxes; true when one was toggled (the scene is rebuilt).
pub fn display_toggles(ui: &mut egui::Ui, d: &mut Display) -> bool {
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        // One checkbox per layer, labelled from the layer table (scene::LAYERS).
        for id in LayerId::toggles() {
            changed |= ui.checkbox(&mut d.layers[id], id.label()).changed();
        }
        for (v, name) in [
            (&mut d.contours, "contours"),
            (&mut d.wireframe, "wireframe"),
        ] {
            changed |= ui.checkbox(v, name).changed();
        }
    });
    changed
}

/// The heat map draped on the terrain; true when another was chosen.
fn heat_map_choice(ui: &mut egui::Ui, d: &mut Display) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label("heat map");
        for (v, name) in [
            (None, "none"),
            (Some(OverlayKind::Overlap), "overlap"),
            (Some(OverlayKind::Gsd), "GSD"),
        ] {
            changed |= ui.selectable_value(&mut d.overlay, v, name).changed();
        }
    });
    changed
}

fn stats_rows(ui: &mut egui::Ui, s: &Stats) {
    grid(
        ui,
        "stats",
        &[
            ("lines", s.lines.to_string()),
            ("waypoints", s.waypoints.to_string()),
            ("turns", s.turns.to_string()),
            ("path", format!("{:.0} m", s.path_length_m)),
            ("flight time", format!("{:.1} min", s.flight_time_s / 60.0)),
            ("AGL", format!("{:.1}–{:.1} m", s.min_agl_m, s.max_agl_m)),
        ],
    );
}

/// The coverage analysis, its no-fly check and its warnings.
fn coverage_rows(ui: &mut egui::Ui, c: &CoverageReport) {
    let seen = |k: &str| c.seen_by_at_least.get(k).copied().unwrap_or(0.0) * 100.0;
    grid(
        ui,
        "coverage",
        &[
            (
                "seen by ≥1/2/3/4",
                format!(
                    "{:.1} / {:.1} / {:.1} / {:.1} %",
                    seen("1"),
                    seen("2"),
                    seen("3"),
                    seen("4")
                ),
            ),
            (
                "front overlap",
                format!(
                    "min {:.2} / median {:.2} (planned {:.2})",
                    c.front_overlap.min, c.front_overlap.median, c.planned_front_overlap
                ),
            ),
            (
                "side overlap",
                format!(
                    "min {:.2} / median {:.2} (planned {:.2})",
                    c.side_overlap.min, c.side_overlap.median, c.planned_side_overlap
                ),
            ),
            (
                "views per point",
                format!(
                    "min {} / median {:.1} / mean {:.1}",
                    c.views_per_point.min, c.views_per_point.median, c.views_per_point.mean
                ),
            ),
            (
                "reconstruction est.",
                format!("{:.1} % (seen by ≥ 3)", c.reconstruction_estimate * 100.0),
            ),
            (
                "photos added",
                if c.added_photos.is_empty() {
                    "— (not reported)".to_string()
                } else {
                    c.added_photos
                        .iter()
                        .map(|(k, n)| format!("{k} {n}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            ),
            (
                "d to the DEM",
                format!(
                    "{:.1}–{:.1} m (planned {:.1})",
                    c.distance_to_dem_m.min, c.distance_to_dem_m.max, c.distance_to_dem_m.planned
                ),
            ),
            (
                "GSD",
                format!("{:.2}–{:.2} cm/px", c.gsd_cm.min, c.gsd_cm.max),
            ),
            ("clearance", format!("≥ {:.1} m", c.min_clearance_m)),
        ],
    );
    if let Some(n) = &c.no_fly {
        no_fly_rows(ui, n);
    }
    for w in &c.warnings {
        ui.label(RichText::new(format!("⚠ {w}")).color(WARN));
    }
}

/// The analysis' no-fly check and the area it leaves not coverable.
fn no_fly_rows(ui: &mut egui::Ui, n: &crate::analysis::no_fly::NoFlyReport) {
    let check = if n.ok {
        format!("ok: {} segments, none enters a zone", n.segments_checked)
    } else {
        format!("FAILS: {} segment(s) enter a zone", n.violations.len())
    };
    let near = n
        .min_distance_m
        .map_or("—".to_string(), |d| format!("{d:.1} m"));
    grid(
        ui,
        "no-fly",
        &[
            (
                "no-fly zones",
                format!(
                    "{} ({} at the flown altitudes)",
                    n.zones, n.reaching_flown_altitudes
                ),
            ),
            ("no-fly check", check),
            ("nearest a zone", near),
            (
                "not coverable",
                format!(
                    "{:.0} m² ({:.2} ha) under zones",
                    n.not_coverable_m2,
                    n.not_coverable_m2 / 1e4
                ),
            ),
        ],
    );
    if !n.ok {
        ui.label(
            RichText::new(format!("⚠ {}", n.failures().join("; ")))
                .color(egui::Color32::from_rgb(255, 110, 90)),
        );
    }
}

fn section(ui: &mut egui::Ui, title: &str, body: impl FnOnce(&mut egui::Ui)) {
    egui::CollapsingHeader::new(RichText::new(title).strong())
        .default_open(true)
        .show(ui, body);
}

fn grid(ui: &mut egui::Ui, id: &str, rows: &[(&str, String)]) {
    egui::Grid::new(id)
        .num_columns(2)
        .spacing([10.0, 3.0])
        .show(ui, |ui| {
            for (k, v) in rows {
                ui.label(RichText::new(*k).weak());
                ui.add(egui::Label::new(v.as_str()).wrap());
                ui.end_row();
            }
        });
}
