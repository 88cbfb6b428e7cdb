//! Input on the 3D view: the orbit camera's mouse and keys, drawing the
//! area, editing holes and zones, and picking an air point (hover tells its
//! facts, a click looks through it).

use egui::{Color32, Pos2, Rect, Vec2};

use super::ViewerApp;
use crate::app::orbit::Orbit;
use crate::scene::Scene;
use crate::ui::profile as profile_ui;

impl ViewerApp {
    /// Mouse and keys on the orbit camera, and the clicks that draw the area.
    pub(super) fn orbit_input(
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
            .get_or_insert_with(|| Orbit::preset(self.panes.panels.view, scene, aspect));
        let before = *orbit;
        // Mouse: orbit (left), pan (right/middle), zoom to the cursor (wheel).
        let drawing = self.panes.state.draft.is_some();
        let local = |p: Pos2| p - rect.min;
        let terrain = self.panes.state.terrain.clone();
        let heights = self.panes.state.ground_heights();
        let hit = |o: &Orbit, p: Pos2| -> Option<[f32; 3]> {
            let (eye, dir) = o.ray(local(p), rect.width(), rect.height());
            let ow = scene.to_world(eye);
            let dw = dir.map(f64::from);
            crate::scene::pick_ground(&terrain.surface, heights, ow, dw).map(|q| scene.to_local(q))
        };
        // A drag that starts on a vertex of the selected zone moves it, from
        // its first frame (decided before the orbit turns, at the press).
        if self.panes.tools.zone_edit
            && !drawing
            && resp.drag_started_by(egui::PointerButton::Primary)
        {
            let tol = orbit.distance as f64 * 0.02;
            let origin = ui.input(|i| i.pointer.press_origin());
            self.drag_zone_vertex = self.panes.state.selected_zone.and_then(|z| {
                let q = origin.and_then(|p| hit(orbit, p))?;
                self.panes.state.nearest_zone_vertex(z, xy(scene, q), tol)
            });
        }
        let editing_vertex = (drawing && self.drag_vertex.is_some())
            || (self.panes.tools.zone_edit && self.drag_zone_vertex.is_some())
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
                    .and_then(|q| self.panes.state.nearest_vertex(xy(scene, q), tol));
            }
            if let (Some(i), Some(p)) = (self.drag_vertex, resp.interact_pointer_pos()) {
                if resp.dragged() {
                    if let Some(q) = hit(&orbit, p) {
                        self.panes.state.move_vertex(i, xy(scene, q));
                    }
                }
            }
            if resp.drag_stopped() {
                self.drag_vertex = None;
            }
            if resp.clicked() {
                if let Some(q) = resp.interact_pointer_pos().and_then(|p| hit(&orbit, p)) {
                    self.panes.state.add_vertex(xy(scene, q), None);
                }
            }
            if resp.secondary_clicked() {
                if let Some(i) = resp
                    .interact_pointer_pos()
                    .and_then(|p| hit(&orbit, p))
                    .and_then(|q| self.panes.state.nearest_vertex(xy(scene, q), tol))
                {
                    self.panes.state.delete_vertex(i);
                }
            }
        }
        // Holes are edited unless zones are (the two share the gestures).
        if !drawing && !self.panes.tools.zone_edit {
            let at = || {
                resp.interact_pointer_pos()
                    .and_then(|p| hit(&orbit, p))
                    .map(|q| xy(scene, q))
            };
            let ctrl = ui.input(|i| i.modifiers.command);
            self.hole_input(resp, at, orbit.distance as f64 * 0.02, ctrl);
        }
        if !drawing && self.panes.tools.zone_edit {
            self.zone_input(resp, &orbit, &hit, scene);
        }
        // The ray is cast only when there is a zone to find: on a 10⁷-node
        // surface it took a tenth of each frame while the pointer hovered.
        self.hover_zone = resp
            .hover_pos()
            .filter(|_| !self.panes.state.zones.is_empty())
            .and_then(|p| hit(&orbit, p))
            .and_then(|q| self.panes.state.zone_at(xy(scene, q)));
        if orbit != before {
            self.dirty = true;
            // Drawn at the motion resolution until it is still again.
            self.views.moved();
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
        for hole in self.panes.state.region.parts.iter().flat_map(|p| &p.holes) {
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
        let surface = &self.panes.state.terrain.surface;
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
        let sel = self.panes.state.selected_zone;
        if let (Some(z), Some(i)) = (sel, self.drag_zone_vertex) {
            if resp.dragged() {
                if let Some(q) = at(resp.interact_pointer_pos()) {
                    self.panes.state.move_zone_vertex(z, i, q);
                }
            }
        }
        if resp.drag_stopped() {
            self.drag_zone_vertex = None;
        }
        if resp.clicked() {
            if let Some(q) = at(resp.interact_pointer_pos()) {
                let near_edge = sel.and_then(|z| {
                    let e = self.panes.state.nearest_zone_edge(z, q)?;
                    let ring = &self.panes.state.zones[z].ring;
                    let (a, b) = (ring[e], ring[(e + 1) % ring.len()]);
                    let d = crate::geo::zone_geom::seg_ring_dist(&[a, b], q, q);
                    (d <= tol).then_some((z, e))
                });
                match near_edge {
                    Some((z, e)) => {
                        self.panes.state.insert_zone_vertex(z, e, q);
                    }
                    None => {
                        let z = self.panes.state.zone_at(q);
                        self.panes.state.select_zone(z);
                    }
                }
            }
        }
        if resp.secondary_clicked() {
            if let Some(z) = sel {
                if let Some(i) = at(resp.interact_pointer_pos())
                    .and_then(|q| self.panes.state.nearest_zone_vertex(z, q, tol))
                {
                    self.panes.state.delete_zone_vertex(z, i);
                }
            }
        }
    }

    /// Editing the holes when not drawing: drag a hole vertex (re-planned as
    /// it moves), right-click deletes the vertex (or, inside a hole, the
    /// hole), ctrl-click on a hole edge adds a vertex. A refused edit keeps
    /// the region and plan, and its reason shows under the Area panel.
    /// `at` casts the pointer's ray, only for a gesture that needs the
    /// ground under it: not on every frame of an orbit drag.
    fn hole_input(
        &mut self,
        resp: &egui::Response,
        at: impl Fn() -> Option<[f64; 2]>,
        tol: f64,
        ctrl: bool,
    ) {
        let s = &mut self.panes.state;
        if resp.drag_started_by(egui::PointerButton::Primary) {
            self.drag_hole = at().and_then(|p| s.nearest_hole_vertex(p, tol));
        }
        if let (Some(v), true) = (self.drag_hole, resp.dragged()) {
            if let Some(p) = at() {
                s.move_hole_vertex(v, p);
                self.dirty = true;
            }
        }
        if resp.drag_stopped() {
            self.drag_hole = None;
        }
        if !((resp.clicked() && ctrl) || resp.secondary_clicked()) {
            return;
        }
        let Some(p) = at() else { return };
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
    pub(super) fn picking(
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
        if let Some(p) = self.panes.state.profile_marker() {
            profile_ui::paint_marker(ui.painter(), scene, p, to_screen);
        }
        if let Some(d) = &self.panes.state.draft {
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
        // The selected zone's outline and vertices, as the state has them
        // (an edit the planner refused is shown here, beside the last good plan).
        if let Some(zone) = self
            .panes
            .state
            .selected_zone
            .and_then(|z| self.panes.state.zones.get(z))
        {
            let pts = self.ring_on_screen(scene, &zone.ring, &to_screen);
            paint_outline(ui, pts, Color32::from_rgb(255, 80, 60), 5.0);
        }
        let mut pick = None;
        if let (Some(pos), Some(plan)) = (resp.hover_pos(), &self.panes.state.plan) {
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
            if let Some(text) = self.hover_zone.and_then(|z| self.panes.state.zone_label(z)) {
                resp.clone().on_hover_text_at_pointer(text);
            }
        }
        // The profile marks the photo hovered, else the one looked through.
        self.panes
            .state
            .set_profile_photo(pick.or(self.cam.photo().map(|p| p.k)));
        if let (Some(k), true) = (pick, resp.clicked()) {
            self.look_through(k);
        }
    }
}

fn xy(scene: &Scene, local: [f32; 3]) -> [f64; 2] {
    let w = scene.to_world(local);
    [w[0], w[1]]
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
