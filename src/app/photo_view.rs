//! Looking through one planned photo. The 3D view jumps to the waypoint's
//! camera (its exact pinhole, [`ViewCamera::through_photo`]); the window's
//! aspect is not the photo's, so the view is widened a little and the photo's
//! exact frame is outlined, the rest dimmed; the frustums of the neighbouring
//! photos are faded in (the previous and next on its line, and those on the
//! adjacent lines whose footprints overlap it).
//!
//! [`ViewerCamera`] switches between this and the orbit camera, which is left
//! untouched meanwhile, so leaving puts the orbit back where it was. The same
//! view renders headless ([`render_headless`], `terracover render --photo K`).

use egui::{Align2, Color32, FontId, Pos2, Rect, Stroke, Vec2};

use crate::headless::{Headless, Image};
use crate::plan::{Plan, Terrain, Waypoint};
use crate::render::camera::{ViewCamera, ViewPreset};
use crate::render::egui_layer::EguiLayer;
use crate::render::target::{RenderTarget, COLOR_FORMAT};
use crate::render::{FrameOptions, RenderError};
use crate::scene::{self, LayerData, LayerId, Scene, Segment};

use super::error::ViewerError;
use super::orbit::Orbit;

/// The neighbours' frustums: pale blue at 45 % opacity, context rather than subject.
pub const NEIGHBOUR_COLOUR: [f32; 4] = [0.55, 0.80, 1.0, 0.45];
const NEIGHBOUR_PX: f32 = 1.5;
/// The photo's frame fills this share of the view along its tighter side,
/// so its outline is never cut by the window's edge.
pub const FRAME_FILL: f32 = 0.92;

/// What the panel says about the photo looked through.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoInfo {
    /// The waypoint index (flight order, from 0), of `count`.
    pub index: usize,
    pub count: usize,
    pub line: usize,
    /// The camera (air point) in the planning CRS.
    pub position: [f64; 3],
    pub crs: String,
    /// WGS 84 latitude, longitude of the camera, when the CRS has a transform.
    pub latlon: Option<[f64; 2]>,
    pub alt_amsl_m: f64,
    pub agl_m: f64,
    /// Clockwise from grid north (the plan's), and from true north when the
    /// CRS has a transform (the mission's yaw, [`crate::mission::items::true_heading`]).
    pub heading_grid_deg: f64,
    pub heading_true_deg: Option<f64>,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// From the camera along the optical axis to the ground (the higher of
    /// surface and DEM), measured; None if the axis leaves the terrain.
    pub distance_m: Option<f64>,
    pub planned_distance_m: f64,
    /// The GSD at `distance_m`, cm/px.
    pub gsd_cm: Option<f64>,
}

/// The view through photo `k` of a plan.
#[derive(Debug, Clone)]
pub struct PhotoView {
    pub k: usize,
    /// The photo's exact pinhole.
    pub camera: ViewCamera,
    /// Tangents of the half angles of view across and along track (the image's width and height).
    pub half_fov_tan: [f32; 2],
    /// Waypoint indices whose frustums are faded in.
    pub neighbours: Vec<usize>,
    pub info: PhotoInfo,
    /// The neighbours' frustum edges and draped footprints, local metres.
    pub segments: Vec<Segment>,
}

impl PhotoView {
    /// The view through waypoint `k` of `plan` (on `terrain`, shown as `scene`).
    pub fn new(
        plan: &Plan,
        terrain: &Terrain,
        scene: &Scene,
        k: usize,
    ) -> Result<PhotoView, ViewerError> {
        let n = plan.waypoints.len();
        let w = plan.waypoints.get(k).ok_or(if n == 0 {
            ViewerError::NoPhotos
        } else {
            ViewerError::NoSuchPhoto { k, n }
        })?;
        let cam = &plan.params.camera;
        let [tx, ty] = cam.half_fov_tan();
        let d = plan.params.distance_m;
        let neighbours = neighbours(plan, terrain, k);
        let mut segments = Vec::new();
        for &i in &neighbours {
            frustum(
                scene,
                terrain,
                &plan.waypoints[i],
                [tx, ty],
                d,
                plan.params.footprint_width_m,
                &mut segments,
            );
        }
        let axis =
            crate::plan::gimbal::camera_frame(w.heading_deg, w.gimbal_pitch_deg, w.gimbal_roll_deg)
                .axis
                .to_array();
        let distance_m = axis_distance(terrain, w.air, axis, 20.0 * d);
        let latlon = w.lat.zip(w.lon).map(|(la, lo)| [la, lo]);
        let heading_true_deg = latlon
            .and_then(|[la, lo]| crate::mission::items::true_heading(&plan.crs, w, la, lo).ok());
        Ok(PhotoView {
            k,
            camera: ViewCamera::through_photo(scene, w, cam),
            half_fov_tan: [tx as f32, ty as f32],
            neighbours,
            info: PhotoInfo {
                index: k,
                count: n,
                line: w.line,
                position: w.air,
                crs: plan.crs.to_string(),
                latlon,
                alt_amsl_m: w.alt_amsl_m,
                agl_m: w.agl_m,
                heading_grid_deg: w.heading_deg,
                heading_true_deg,
                pitch_deg: w.gimbal_pitch_deg,
                roll_deg: w.gimbal_roll_deg,
                distance_m,
                planned_distance_m: d,
                gsd_cm: distance_m.map(|t| cam.gsd_cm(t)),
            },
            segments,
        })
    }

    /// Tangent of the view's vertical half angle at `aspect` (width / height):
    /// the photo's, widened so its whole frame fits with a margin.
    fn tan_v(&self, aspect: f32) -> f32 {
        let [tx, ty] = self.half_fov_tan;
        ty.max(tx / aspect.max(1e-3)) / FRAME_FILL
    }

    /// The camera the view renders with at `aspect`: the photo's eye and
    /// orientation, its angle of view widened to fit the frame (see [`PhotoView::frame_px`]).
    pub fn view_camera(&self, aspect: f32) -> ViewCamera {
        ViewCamera {
            fov_y_deg: (2.0 * self.tan_v(aspect).atan()).to_degrees(),
            ..self.camera
        }
    }

    /// The photo's frame in a `w × h` view, pixels: [left, top, right, bottom].
    pub fn frame_px(&self, w: u32, h: u32) -> [f32; 4] {
        let (w, h) = (w.max(1) as f32, h.max(1) as f32);
        let tan_v = self.tan_v(w / h);
        let [tx, ty] = self.half_fov_tan;
        let hx = tx / (tan_v * w / h) * 0.5 * w;
        let hy = ty / tan_v * 0.5 * h;
        [0.5 * w - hx, 0.5 * h - hy, 0.5 * w + hx, 0.5 * h + hy]
    }

    /// `base` as drawn in this view: the plan's own frustums and footprints
    /// give way to the neighbours'.
    pub fn scene(&self, base: &Scene) -> Scene {
        let mut s = base.clone();
        let f = s.layer_mut(LayerId::Frustums);
        f.data = LayerData::Segments(self.segments.clone());
        f.visible = true;
        s.layer_mut(LayerId::Footprints).data = LayerData::Segments(Vec::new());
        // Few and all wanted: nothing for the renderer to thin.
        s.frustum_groups.clear();
        s
    }

    /// The panel's rows: label and value.
    pub fn rows(&self) -> Vec<(&'static str, String)> {
        let i = &self.info;
        let mut rows = vec![
            (
                "photo",
                format!("{} of {} (from 0), line {}", i.index, i.count, i.line),
            ),
            (
                "position",
                format!(
                    "E {:.1}  N {:.1}  ({})",
                    i.position[0], i.position[1], i.crs
                ),
            ),
        ];
        if let Some([la, lo]) = i.latlon {
            rows.push(("lat, lon", format!("{la:.6}°, {lo:.6}°")));
        }
        rows.push((
            "altitude",
            format!("{:.1} m AMSL, {:.1} m AGL", i.alt_amsl_m, i.agl_m),
        ));
        rows.push((
            "heading",
            match i.heading_true_deg {
                Some(t) => format!("{:.1}° grid, {t:.1}° true", i.heading_grid_deg),
                None => format!(
                    "{:.1}° grid (no true north in this CRS)",
                    i.heading_grid_deg
                ),
            },
        ));
        rows.push((
            "gimbal",
            format!("pitch {:.1}°, roll {:.1}°", i.pitch_deg, i.roll_deg),
        ));
        rows.push((
            "to the terrain",
            match i.distance_m {
                Some(t) => format!("{t:.1} m (planned d {:.1} m)", i.planned_distance_m),
                None => format!(
                    "— (the axis leaves the terrain; planned d {:.1} m)",
                    i.planned_distance_m
                ),
            },
        ));
        rows.push((
            "GSD",
            i.gsd_cm
                .map_or("—".to_string(), |g| format!("{g:.2} cm/px there")),
        ));
        rows
    }
}

/// The photos whose frustums show with photo `k`: the previous and next on
/// its line, and those on the adjacent lines whose footprints overlap its own.
pub fn neighbours(plan: &Plan, terrain: &Terrain, k: usize) -> Vec<usize> {
    let wps = &plan.waypoints;
    let Some(w) = wps.get(k) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if k > 0 && wps[k - 1].line == w.line {
        out.push(k - 1);
    }
    if k + 1 < wps.len() && wps[k + 1].line == w.line {
        out.push(k + 1);
    }
    let p = &plan.params;
    let [tx, ty] = p.camera.half_fov_tan();
    let foot = |o: &Waypoint| {
        scene::ground_corners(&terrain.surface, o, tx, ty, p.distance_m).map(|c| [c[0], c[1]])
    };
    let mine = foot(w);
    // Footprints whose centres are further apart than this cannot overlap
    // (1.5 diagonals: slopes stretch them).
    let reach = 1.5 * p.footprint_width_m.hypot(p.footprint_length_m);
    for (i, o) in wps.iter().enumerate() {
        let near = (o.footprint[0] - w.footprint[0]).hypot(o.footprint[1] - w.footprint[1]) < reach;
        if o.line.abs_diff(w.line) == 1 && near && overlap(&mine, &foot(o)) {
            out.push(i);
        }
    }
    out
}

/// Whether two convex quadrilaterals share area (separating axes; touching is not overlap).
fn overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    for poly in [a, b] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let axis = [p[1] - q[1], q[0] - p[0]];
            let span = |s: &[[f64; 2]; 4]| {
                s.iter()
                    .map(|v| v[0] * axis[0] + v[1] * axis[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                        (lo.min(x), hi.max(x))
                    })
            };
            let ((a0, a1), (b0, b1)) = (span(a), span(b));
            let tol = 1e-9 * (a1 - a0).abs().max(1.0);
            if a1 <= b0 + tol || b1 <= a0 + tol {
                return false;
            }
        }
    }
    true
}

/// Photo `o`'s frustum: the edges from its air point to its footprint's
/// corners, and the footprint draped on the terrain.
fn frustum(
    scene: &Scene,
    terrain: &Terrain,
    o: &Waypoint,
    [tx, ty]: [f64; 2],
    d: f64,
    footprint_w: f64,
    out: &mut Vec<Segment>,
) {
    let corners = scene::ground_corners(&terrain.surface, o, tx, ty, d);
    let apex = scene.to_local(o.air);
    for c in &corners {
        out.push(Segment {
            a: apex,
            b: scene.to_local(*c),
            colour_a: NEIGHBOUR_COLOUR,
            colour_b: NEIGHBOUR_COLOUR,
            width_px: NEIGHBOUR_PX,
        });
    }
    let ring: Vec<[f64; 2]> = corners.iter().map(|c| [c[0], c[1]]).collect();
    out.extend(scene::draped_ring(
        scene,
        &terrain.surface,
        &ring,
        (footprint_w / 16.0).max(0.05),
        NEIGHBOUR_COLOUR,
        NEIGHBOUR_PX,
    ));
}

/// Distance from `o` along unit `d` to the ground (the higher of surface and
/// DEM), by marching then bisecting; None if the ray leaves the terrain first.
fn axis_distance(terrain: &Terrain, o: [f64; 3], d: [f64; 3], max_t: f64) -> Option<f64> {
    let above = |t: f64| {
        terrain
            .ground_at(o[0] + t * d[0], o[1] + t * d[1])
            .map(|g| o[2] + t * d[2] - g)
    };
    if above(0.0)? <= 0.0 {
        return Some(0.0);
    }
    let steps = 400;
    let dt = max_t / steps as f64;
    for k in 1..=steps {
        let t1 = k as f64 * dt;
        if above(t1)? <= 0.0 {
            let (mut a, mut b) = (t1 - dt, t1);
            for _ in 0..50 {
                let m = 0.5 * (a + b);
                if above(m)? > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
    }
    None
}

/// The keys of the photo view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhotoKey {
    Next,
    Previous,
    Leave,
}

impl PhotoKey {
    /// The keys held in the viewer: N or → next, P or ← previous, Esc leaves.
    pub fn from_egui(key: egui::Key) -> Option<PhotoKey> {
        use egui::Key;
        match key {
            Key::N | Key::ArrowRight => Some(PhotoKey::Next),
            Key::P | Key::ArrowLeft => Some(PhotoKey::Previous),
            Key::Escape => Some(PhotoKey::Leave),
            _ => None,
        }
    }
}

/// The viewer's camera: the orbit, or the view through a photo on top of it.
#[derive(Debug, Clone, Default)]
pub struct ViewerCamera {
    /// None until the view is framed (the first frame, or after a preset).
    pub orbit: Option<Orbit>,
    photo: Option<PhotoView>,
}

impl ViewerCamera {
    /// The photo looked through, if any.
    pub fn photo(&self) -> Option<&PhotoView> {
        self.photo.as_ref()
    }

    /// Looks through photo `k`; on an error (no such photo) the view stays.
    pub fn look_through(
        &mut self,
        plan: &Plan,
        terrain: &Terrain,
        scene: &Scene,
        k: usize,
    ) -> Result<(), ViewerError> {
        self.photo = Some(PhotoView::new(plan, terrain, scene, k)?);
        Ok(())
    }

    /// Acts on `key`; true when the view changed. Stepping stops at the
    /// first and the last photo.
    pub fn key(&mut self, key: PhotoKey, plan: &Plan, terrain: &Terrain, scene: &Scene) -> bool {
        let Some(k) = self.photo.as_ref().map(|p| p.k) else {
            return false;
        };
        let next = match key {
            PhotoKey::Leave => return self.leave(),
            PhotoKey::Next => k + 1,
            PhotoKey::Previous => match k.checked_sub(1) {
                Some(j) => j,
                None => return false,
            },
        };
        next < plan.waypoints.len() && self.look_through(plan, terrain, scene, next).is_ok()
    }

    /// Back to the orbit camera, where it was; true if a photo was shown.
    pub fn leave(&mut self) -> bool {
        self.photo.take().is_some()
    }

    /// Frames the area afresh (a preset, another terrain): leaves the photo too.
    pub fn reset(&mut self) {
        self.photo = None;
        self.orbit = None;
    }

    /// After a re-plan: the same photo number in the new plan (the last when
    /// it has fewer), or the orbit when it has none.
    pub fn refresh(&mut self, plan: &Plan, terrain: &Terrain, scene: &Scene) {
        if let Some(k) = self.photo.as_ref().map(|p| p.k) {
            let k = k.min(plan.waypoints.len().saturating_sub(1));
            if self.look_through(plan, terrain, scene, k).is_err() {
                self.photo = None;
            }
        }
    }

    /// The camera to render with at `aspect`: the photo's, or the orbit's
    /// (framing `preset` first if it has not been set).
    pub fn camera(&mut self, preset: ViewPreset, scene: &Scene, aspect: f32) -> ViewCamera {
        match &self.photo {
            Some(p) => p.view_camera(aspect),
            None => self
                .orbit
                .get_or_insert_with(|| Orbit::preset(preset, scene, aspect))
                .camera(),
        }
    }
}

/// Paints the photo view's frame and panel over a view rendered into `rect`
/// (points; `ppp` pixels per point): the area outside the photo dimmed, the
/// frame outlined with a tick at the image's top; with `facts` the facts in
/// a box at the top left (the window has them in its panel instead), and the
/// keys along the bottom.
pub fn paint(painter: &egui::Painter, rect: Rect, ppp: f32, view: &PhotoView, facts: bool) {
    let w = (rect.width() * ppp).round() as u32;
    let h = (rect.height() * ppp).round() as u32;
    let f = view.frame_px(w, h);
    let frame = Rect::from_min_max(
        rect.min + Vec2::new(f[0], f[1]) / ppp,
        rect.min + Vec2::new(f[2], f[3]) / ppp,
    );
    let dim = Color32::from_black_alpha(120);
    for r in [
        Rect::from_min_max(rect.min, Pos2::new(rect.max.x, frame.min.y)),
        Rect::from_min_max(Pos2::new(rect.min.x, frame.max.y), rect.max),
        Rect::from_min_max(
            Pos2::new(rect.min.x, frame.min.y),
            Pos2::new(frame.min.x, frame.max.y),
        ),
        Rect::from_min_max(
            Pos2::new(frame.max.x, frame.min.y),
            Pos2::new(rect.max.x, frame.max.y),
        ),
    ] {
        if r.width() > 0.0 && r.height() > 0.0 {
            painter.rect_filled(r, 0.0, dim);
        }
    }
    let amber = Color32::from_rgb(255, 200, 60);
    painter.rect_stroke(
        frame,
        0.0,
        Stroke::new(2.0, amber),
        egui::StrokeKind::Middle,
    );
    // The image's top edge (its first row) carries a tick.
    let top = Pos2::new(frame.center().x, frame.min.y);
    painter.add(egui::Shape::convex_polygon(
        vec![
            top + Vec2::new(-7.0, 0.0),
            top + Vec2::new(7.0, 0.0),
            top + Vec2::new(0.0, 9.0),
        ],
        amber,
        Stroke::NONE,
    ));

    let k = (rect.width() / 640.0)
        .min(rect.height() / 400.0)
        .clamp(0.7, 1.0);
    let font = FontId::proportional(11.5 * k);
    let ink = Color32::from_rgb(235, 235, 235);
    if facts {
        paint_facts(painter, rect, view, font.clone(), ink);
    }
    painter.text(
        Pos2::new(rect.center().x, rect.max.y - 6.0),
        Align2::CENTER_BOTTOM,
        "N or Right: next · P or Left: previous · Esc: back to the orbit view",
        font,
        ink,
    );
}

fn paint_facts(painter: &egui::Painter, rect: Rect, view: &PhotoView, font: FontId, ink: Color32) {
    let text: String = view
        .rows()
        .iter()
        .map(|(a, b)| format!("{a}  {b}"))
        .collect::<Vec<_>>()
        .join("\n");
    let galley = painter.layout(text, font, ink, rect.width() * 0.6);
    let at = rect.min + Vec2::new(8.0, 8.0);
    painter.rect_filled(
        Rect::from_min_size(at, galley.size()).expand(5.0),
        3.0,
        Color32::from_black_alpha(175),
    );
    painter.galley(at, galley, ink);
}

/// Renders the view through photo `view.k` of `base` at `width × height`, as
/// the viewer shows it (frame, dimmed margin, faded neighbours, the facts).
pub fn render_headless(
    hl: &mut Headless,
    base: &Scene,
    view: &PhotoView,
    width: u32,
    height: u32,
    frame: FrameOptions,
) -> Result<Image, RenderError> {
    let (dev, queue) = (&hl.gpu.device, &hl.gpu.queue);
    hl.renderer.options = frame;
    hl.renderer.prepare(&view.scene(base));
    let target = RenderTarget::new(dev, width, height)?;
    let cam = view.view_camera(width as f32 / height.max(1) as f32);
    hl.renderer.render(&target, &cam);
    // Points per pixel as headless mode sizes its overlay.
    let ppp = (height as f32 / 900.0).max(1.0);
    let mut layer = EguiLayer::new(dev, COLOR_FORMAT);
    layer.draw(dev, queue, &target, ppp, |ui| {
        let rect = ui.max_rect();
        paint(ui.painter(), rect, ppp, view, true);
    });
    Ok(Image {
        width,
        height,
        rgba: target.read_rgba(dev, queue)?,
    })
}
