//! The elevation and clearance profile as a viewer panel (egui_plot): the
//! same series and y range as `analyze --profile-png`
//! ([`crate::analysis::profile::Profile::series`]). The cursor is linked both
//! ways: the distance under the pointer goes back to the caller (which marks
//! that path point in the 3D view), and the photo the 3D view points at is
//! marked here.

use egui::{Align2, Color32, RichText};
use egui_plot::{
    FilledArea, Line, LineStyle, MarkerShape, Plot, PlotBounds, PlotImage, PlotPoint, Points, Text,
    VLine,
};

use crate::analysis::profile::{PathPoint, Profile, ProfileMark, ProfileSeries};

/// The panel's height, in points.
pub const PROFILE_HEIGHT: f32 = 240.0;

// The PNG's colours (src/plot/profile.rs).
const GROUND: Color32 = Color32::from_rgb(196, 170, 130);
const DEM_LINE: Color32 = Color32::from_rgb(150, 100, 50);
const SURFACE_LINE: Color32 = Color32::from_rgb(60, 160, 80);
const FLIGHT: Color32 = Color32::from_rgb(60, 120, 230);
const BAND: Color32 = Color32::from_rgb(220, 40, 40);
const AGL: Color32 = Color32::from_rgb(230, 120, 0);
const VIA: Color32 = Color32::from_rgb(200, 40, 200);
// The cursor and the photo in 3D: cyan, which neither the scene's path
// (yellow to orange) nor its terrain uses.
const PICK: Color32 = Color32::from_rgb(0, 230, 255);

/// The profile's data: the ground's fill, the band below the minimum
/// clearance, the lines, the photo marks and the vias, in plot `pu`.
fn data_items(pu: &mut egui_plot::PlotUi<'_>, ser: &ProfileSeries) {
    let y0 = ser.y_range[0];
    let xs: Vec<f64> = ser.ground.iter().map(|q| q[0]).collect();
    let g: Vec<f64> = ser.ground.iter().map(|q| q[1]).collect();
    let floor = vec![y0; xs.len()];
    pu.add(FilledArea::new("ground", &xs, &floor, &g).fill_color(GROUND.gamma_multiply(0.5)));
    let top: Vec<f64> = ser.band_top.iter().map(|q| q[1]).collect();
    if top.len() == g.len() {
        pu.add(
            FilledArea::new("below the min clearance", &xs, &g, &top)
                .fill_color(BAND.gamma_multiply(0.45)),
        );
    }
    pu.line(Line::new("DEM", ser.dem.clone()).color(DEM_LINE).width(1.5));
    pu.line(
        Line::new("B-spline surface", ser.surface.clone())
            .color(SURFACE_LINE)
            .style(LineStyle::dashed_dense())
            .width(1.5),
    );
    // Clipped by the plot where it runs above the range.
    pu.line(
        Line::new("AGL limit", ser.agl_limit.clone())
            .color(AGL)
            .style(LineStyle::dashed_loose())
            .width(1.5),
    );
    pu.line(
        Line::new("flight", ser.flight.clone())
            .color(FLIGHT)
            .width(2.0),
    );
    pu.points(
        Points::new("photos", ser.photos.clone())
            .color(FLIGHT)
            .radius(2.0)
            .filled(true),
    );
    if !ser.vias.is_empty() {
        pu.points(
            Points::new("clearance vias", ser.vias.clone())
                .color(VIA)
                .shape(MarkerShape::Up)
                .radius(5.0)
                .filled(true),
        );
    }
}

/// The profile's data ([`show_data`]) drawn once into a texture: the window
/// redraws the panel every frame while the 3D view moves, and on a CPU
/// rasteriser the data's 10⁴ triangles, stroked and filled over each other,
/// took some 20 ms a frame on a long survey where one image takes about one
/// (docs/benchmarks.md, *Issue 14, session 9*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataImage {
    pub texture: egui::TextureId,
    /// The plot frame it was drawn for, pixels.
    pub size_px: [u32; 2],
}

impl DataImage {
    /// Whether it shows the data of a plot frame `frame` at `ppp`.
    pub fn fits(&self, frame: egui::Rect, ppp: f32) -> bool {
        self.size_px == frame_px(frame, ppp)
    }
}

/// A plot frame's size in pixels.
pub fn frame_px(frame: egui::Rect, ppp: f32) -> [u32; 2] {
    [
        (frame.width() * ppp).round().max(1.0) as u32,
        (frame.height() * ppp).round().max(1.0) as u32,
    ]
}

/// What [`show`] drew: the plan-view distance under the pointer (None when
/// the pointer is elsewhere), the panel's plot (axes included) and the
/// plot's data frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown {
    pub hover: Option<f64>,
    pub rect: egui::Rect,
    pub frame: egui::Rect,
}

/// A plot the pointer cannot zoom, drag, scroll or reset: the panel shows
/// the whole path, always. No crosshair of egui_plot's own either: it snaps
/// to the nearest data point, away from the distance the 3D marker shows.
fn still_plot(id: &str) -> Plot<'_> {
    Plot::new(id)
        .allow_zoom(false)
        .allow_drag(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .show_x(false)
        .show_y(false)
}

/// The profile's data alone as [`show`] draws it within its frame: a plot
/// of `size` points with no axes, grid, background or margin, over the
/// same bounds. The picture a [`DataImage`] holds.
pub fn show_data(ui: &mut egui::Ui, p: &Profile, ser: &ProfileSeries, size: egui::Vec2) {
    let [y0, y1] = ser.y_range;
    let x1 = p.length_m.max(1.0);
    still_plot("terracover-profile-data")
        .width(size.x)
        .height(size.y)
        .show_axes(false)
        .show_grid(false)
        .show_background(false)
        .set_margin_fraction(egui::Vec2::ZERO)
        .show(ui, |pu| {
            pu.set_plot_bounds(PlotBounds::from_min_max([0.0, y0], [x1, y1]));
            data_items(pu, ser);
        });
}

/// What the 3D view links to the panel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Linked {
    /// The path point marked in 3D (the panel's own cursor, last frame).
    pub cursor: Option<PathPoint>,
    /// The photo the 3D view points at (hovered or looked through).
    pub photo: Option<ProfileMark>,
}

/// Shows the profile in `ui` (its whole available rect), its data from
/// `data` where that fits the plot's frame (else drawn here).
pub fn show(
    ui: &mut egui::Ui,
    p: &Profile,
    ser: &ProfileSeries,
    datum: &str,
    linked: Linked,
    data: Option<&DataImage>,
) -> Shown {
    let ppp = ui.ctx().pixels_per_point();
    // Wrapped: a row wider than the panel widened the plot past its edge.
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("Profile").strong());
        ui.label(format!(
            "{:.0} m flown · min clearance {:.1} m (limit {:.1}) · max AGL {:.1} m (limit {:.0}) · {} parts",
            p.length_m,
            p.min_clearance_m,
            p.min_clearance_limit_m,
            p.max_agl_m,
            p.max_agl_limit_m,
            ser.part_starts.len() + 1
        ));
        if let Some(c) = linked.cursor {
            ui.label(
                RichText::new(format!(
                    "at {:.0} m: {:.1} m AMSL, {:.1} m above the ground",
                    c.distance_m,
                    c.air[2],
                    c.air[2] - c.ground[2]
                ))
                .color(PICK),
            );
        }
    });
    // The key, in one row (a plot legend covered a fifth of the plot).
    ui.horizontal_wrapped(|ui| {
        for (c, t) in [
            (GROUND, "ground"),
            (BAND, "below the min clearance"),
            (DEM_LINE, "DEM"),
            (SURFACE_LINE, "surface (dashed)"),
            (AGL, "AGL limit (dashed)"),
            (FLIGHT, "flight, photos"),
            (VIA, "vias"),
            (Color32::from_gray(230), "part boundaries"),
            (PICK, "cursor / photo in 3D"),
        ] {
            let (r, _) = ui.allocate_exact_size(egui::vec2(14.0, 9.0), egui::Sense::hover());
            ui.painter().rect_filled(r, 1.0, c);
            ui.label(RichText::new(t).small());
        }
        ui.label(
            RichText::new(format!("heights m AMSL, {datum}"))
                .small()
                .weak(),
        );
    });
    let [y0, y1] = ser.y_range;
    let x1 = p.length_m.max(1.0);
    let r = still_plot("terracover-profile")
        .default_x_bounds(0.0, x1)
        .default_y_bounds(y0, y1)
        .x_axis_label("distance flown in plan view (m)")
        .y_axis_label("m AMSL")
        .show(ui, |pu| {
            // The whole path every frame: the plot's memory would keep the
            // bounds of an earlier, shorter or longer, plan.
            pu.set_plot_bounds(PlotBounds::from_min_max([0.0, y0], [x1, y1]));
            let frame = *pu.transform().frame();
            match data.filter(|d| d.fits(frame, ppp)) {
                Some(d) => pu.image(PlotImage::new(
                    "profile data",
                    d.texture,
                    PlotPoint::new(0.5 * x1, 0.5 * (y0 + y1)),
                    egui::vec2(x1 as f32, (y1 - y0) as f32),
                )),
                None => data_items(pu, ser),
            }
            for (i, &d) in ser.part_starts.iter().enumerate() {
                pu.vline(
                    VLine::new("mission parts", d)
                        .color(Color32::from_gray(230))
                        .style(LineStyle::dashed_loose())
                        .width(1.5),
                );
                pu.text(
                    // A row below the AGL limit's label.
                    Text::new(
                        "part",
                        PlotPoint::new(d, y1 - 0.09 * (y1 - y0)),
                        format!(" part {}", i + 2),
                    )
                    .anchor(Align2::LEFT_TOP)
                    .color(Color32::from_gray(230)),
                );
            }
            if !ser.agl_in_range {
                pu.text(
                    Text::new(
                        "AGL limit",
                        PlotPoint::new(0.0, y1),
                        format!(
                            "  AGL limit ({:.0} m) runs above: at least {:.1} m over the flight",
                            p.max_agl_limit_m,
                            p.max_agl_limit_m - p.max_agl_m
                        ),
                    )
                    .anchor(Align2::LEFT_TOP)
                    .color(AGL),
                );
            }
            if let Some(m) = linked.photo {
                pu.vline(
                    VLine::new("photo in 3D", m.distance_m)
                        .color(PICK)
                        .width(1.5),
                );
                pu.points(
                    Points::new("photo in 3D", vec![[m.distance_m, m.altitude_m]])
                        .color(PICK)
                        .radius(5.0)
                        .filled(true),
                );
            }
            if let Some(c) = linked.cursor {
                pu.vline(
                    VLine::new("cursor", c.distance_m)
                        .color(PICK.gamma_multiply(0.5))
                        .width(1.0),
                );
                pu.line(
                    Line::new(
                        "cursor",
                        vec![[c.distance_m, c.ground[2]], [c.distance_m, c.air[2]]],
                    )
                    .color(PICK)
                    .width(2.5),
                );
            }
        });
    // The distance under the pointer, by this frame's own transform.
    let hover = r.response.hover_pos().map(|pos| {
        r.transform
            .value_from_position(pos)
            .x
            .clamp(0.0, p.length_m)
    });
    Shown {
        hover,
        rect: r.response.rect,
        frame: *r.transform.frame(),
    }
}

/// The profile cursor's path point in the 3D view: the ground point, the
/// aircraft point and a vertical tick between them, projected by `to_screen`
/// (drawn over the image, so a hill in front does not hide it).
pub fn paint_marker(
    painter: &egui::Painter,
    scene: &crate::scene::Scene,
    p: PathPoint,
    to_screen: impl Fn([f32; 3]) -> Option<egui::Pos2>,
) {
    let (Some(g), Some(a)) = (
        to_screen(scene.to_local(p.ground)),
        to_screen(scene.to_local(p.air)),
    ) else {
        return;
    };
    let dark = egui::Stroke::new(4.0, Color32::from_black_alpha(160));
    painter.line_segment([g, a], dark);
    painter.line_segment([g, a], egui::Stroke::new(2.0, PICK));
    painter.circle(
        g,
        4.0,
        Color32::from_rgb(120, 80, 40),
        egui::Stroke::new(1.5, PICK),
    );
    painter.circle(a, 5.0, PICK, egui::Stroke::new(1.5, Color32::BLACK));
}

/// The profile panel as headless `render --ui` draws it: the profile, the
/// vertical datum's name and the cursor's distance, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadlessProfile {
    pub profile: std::sync::Arc<Profile>,
    pub datum: String,
    pub cursor_m: Option<f64>,
}
