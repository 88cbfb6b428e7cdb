//! What makes a still image readable: a north arrow, a scale bar and the
//! height legend, painted with egui over the 3D view (so the viewer can paint
//! the same over its image), plus a one-line caption. The legend follows
//! [`Scene::legend`]: heights, or the values of a draped map.

use egui::{Align2, Color32, FontId, Pos2, Rect, Stroke, Vec2};

use super::camera::{Matrices, ViewCamera};
use super::nice_step;
use crate::scene::{height_colour, Legend, Scene};

fn c32(c: [f32; 4]) -> Color32 {
    Color32::from_rgb(
        (c[0] * 255.0).round() as u8,
        (c[1] * 255.0).round() as u8,
        (c[2] * 255.0).round() as u8,
    )
}

/// Screen point (points, in `rect`) of local point `p`, from matrices made for `rect`'s pixel size.
fn to_screen(m: &Matrices, rect: Rect, ppp: f32, p: [f32; 3]) -> Option<Pos2> {
    let w = (rect.width() * ppp).round() as u32;
    let h = (rect.height() * ppp).round() as u32;
    let q = m.project(p, w.max(1), h.max(1))?;
    Some(rect.min + Vec2::new(q[0], q[1]) / ppp)
}

/// Paints the overlay for a view rendered with `m` (from `camera`) into `rect`.
pub fn paint(
    painter: &egui::Painter,
    rect: Rect,
    ppp: f32,
    scene: &Scene,
    camera: &ViewCamera,
    m: &Matrices,
    caption: &str,
) {
    let ink = Color32::from_rgb(235, 235, 235);
    let shadow = Color32::from_black_alpha(170);
    // Sized for a 640×400-point view and shrunk below it, so small snapshots stay readable.
    let k = (rect.width() / 640.0)
        .min(rect.height() / 400.0)
        .clamp(0.7, 1.0);
    let small = FontId::proportional(11.0 * k);
    let t = camera.target;

    // North arrow, top right: grid north as it runs through the view centre.
    let centre = rect.right_top() + Vec2::new(-30.0, 32.0) * k;
    painter.circle_filled(centre, 20.0 * k, shadow);
    let len = scene_extent(scene) * 0.05;
    if let (Some(a), Some(b)) = (
        to_screen(m, rect, ppp, t),
        to_screen(m, rect, ppp, [t[0], t[1] + len, t[2]]),
    ) {
        let d = b - a;
        let dir = if d.length() > 1e-3 {
            d.normalized()
        } else {
            Vec2::new(0.0, -1.0)
        };
        let nrm = Vec2::new(-dir.y, dir.x);
        let tip = centre + dir * 14.0 * k;
        let tail = centre - dir * 10.0 * k;
        painter.add(egui::Shape::convex_polygon(
            vec![
                tip,
                tail + nrm * 7.0 * k,
                centre - dir * 4.0 * k,
                tail - nrm * 7.0 * k,
            ],
            Color32::from_rgb(230, 60, 50),
            Stroke::new(1.0, ink),
        ));
        painter.text(
            centre + dir * 26.0 * k,
            Align2::CENTER_CENTER,
            "N",
            FontId::proportional(13.0 * k),
            ink,
        );
    }

    // Scale bar, bottom left: metres along the screen's horizontal at the view centre.
    let right = {
        let f = [
            t[0] - camera.eye[0],
            t[1] - camera.eye[1],
            t[2] - camera.eye[2],
        ];
        let r = [
            f[1] * camera.up[2] - f[2] * camera.up[1],
            f[2] * camera.up[0] - f[0] * camera.up[2],
            f[0] * camera.up[1] - f[1] * camera.up[0],
        ];
        let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt().max(1e-9);
        [r[0] / n, r[1] / n, r[2] / n]
    };
    let probe = scene_extent(scene) * 0.1;
    if let (Some(a), Some(b)) = (
        to_screen(m, rect, ppp, t),
        to_screen(
            m,
            rect,
            ppp,
            [
                t[0] + right[0] * probe,
                t[1] + right[1] * probe,
                t[2] + right[2] * probe,
            ],
        ),
    ) {
        let pts_per_m = (b - a).length() / probe;
        if pts_per_m.is_finite() && pts_per_m > 0.0 {
            let metres = nice_step_below(100.0 * k / pts_per_m);
            let w = metres * pts_per_m;
            let o = rect.left_bottom() + Vec2::new(16.0, -20.0) * k;
            painter.rect_filled(
                Rect::from_min_max(
                    o + Vec2::new(-8.0, -18.0) * k,
                    o + Vec2::new(w + 8.0 * k, 12.0 * k),
                ),
                3.0,
                shadow,
            );
            for q in 0..4 {
                let x0 = o.x + w * q as f32 / 4.0;
                let x1 = o.x + w * (q + 1) as f32 / 4.0;
                let fill = if q % 2 == 0 {
                    ink
                } else {
                    Color32::from_rgb(40, 40, 40)
                };
                painter.rect_filled(
                    Rect::from_min_max(Pos2::new(x0, o.y), Pos2::new(x1, o.y + 6.0 * k)),
                    0.0,
                    fill,
                );
            }
            painter.rect_stroke(
                Rect::from_min_max(o, o + Vec2::new(w, 6.0 * k)),
                0.0,
                Stroke::new(1.0, ink),
                egui::StrokeKind::Outside,
            );
            painter.text(
                o + Vec2::new(0.0, -3.0),
                Align2::LEFT_BOTTOM,
                "0",
                small.clone(),
                ink,
            );
            painter.text(
                o + Vec2::new(w, -3.0),
                Align2::RIGHT_BOTTOM,
                format_m(metres),
                small.clone(),
                ink,
            );
        }
    }

    legend(painter, rect, scene, k, &small, ink, shadow);

    if !caption.is_empty() {
        let g = painter.layout_no_wrap(caption.to_string(), small, ink);
        let p = rect.left_top() + Vec2::new(10.0, 10.0);
        painter.rect_filled(
            Rect::from_min_size(p - Vec2::splat(5.0), g.size() + Vec2::splat(10.0)),
            3.0,
            shadow,
        );
        painter.galley(p, g, ink);
    }
}

/// The colour key, bottom right: heights, or the draped map's values.
fn legend(
    painter: &egui::Painter,
    rect: Rect,
    scene: &Scene,
    k: f32,
    small: &FontId,
    ink: Color32,
    shadow: Color32,
) {
    let (colours, top, bottom, title, below): (Vec<Color32>, String, String, &str, _) =
        match &scene.legend {
            Legend::Height => {
                let (lo, hi) = (scene.height_range[0], scene.height_range[1]);
                let steps = 22;
                (
                    (0..steps)
                        .map(|i| c32(height_colour((i as f64 + 0.5) / steps as f64)))
                        .collect(),
                    format!("{hi:.0} m"),
                    format!("{lo:.0} m"),
                    "",
                    None,
                )
            }
            Legend::Map {
                title,
                range,
                ramp,
                below,
            } => (
                ramp.iter()
                    .map(|c| Color32::from_rgb(c[0], c[1], c[2]))
                    .collect(),
                format_value(range[1]),
                format_value(range[0]),
                title.as_str(),
                below.as_ref(),
            ),
        };
    let bar = Rect::from_min_size(
        rect.right_bottom() + Vec2::new(-22.0, -112.0) * k,
        Vec2::new(10.0, 90.0) * k,
    );
    let extra = if below.is_some() { 16.0 } else { 0.0 };
    let head = if title.is_empty() { 0.0 } else { 14.0 };
    // Wide enough for the longer end label (the height legend's 50 points fit "1234 m").
    let label_w = [&top, &bottom]
        .iter()
        .map(|t| {
            painter
                .layout_no_wrap(t.to_string(), small.clone(), ink)
                .size()
                .x
        })
        .fold(0.0f32, f32::max);
    let left = ((label_w + 8.0) / k).max(50.0);
    painter.rect_filled(
        Rect::from_min_max(
            bar.min - Vec2::new(left, 10.0 + head) * k,
            bar.max + Vec2::new(8.0, 10.0 + extra) * k,
        ),
        3.0,
        shadow,
    );
    let n = colours.len().max(1) as f32;
    for (i, c) in colours.iter().enumerate() {
        let (t0, t1) = (i as f32 / n, (i + 1) as f32 / n);
        let r = Rect::from_min_max(
            Pos2::new(bar.min.x, bar.max.y - bar.height() * t1),
            Pos2::new(bar.max.x, bar.max.y - bar.height() * t0),
        );
        painter.rect_filled(r, 0.0, *c);
    }
    painter.rect_stroke(bar, 0.0, Stroke::new(1.0, ink), egui::StrokeKind::Outside);
    if !title.is_empty() {
        painter.text(
            bar.right_top() + Vec2::new(0.0, -6.0 * k),
            Align2::RIGHT_BOTTOM,
            title,
            small.clone(),
            ink,
        );
    }
    painter.text(
        bar.left_top() + Vec2::new(-4.0, 0.0),
        Align2::RIGHT_CENTER,
        top,
        small.clone(),
        ink,
    );
    painter.text(
        bar.left_bottom() + Vec2::new(-4.0, 0.0),
        Align2::RIGHT_CENTER,
        bottom,
        small.clone(),
        ink,
    );
    if let Some((c, label)) = below {
        let sw = Rect::from_min_size(
            bar.left_bottom() + Vec2::new(0.0, 5.0 * k),
            Vec2::new(10.0, 8.0) * k,
        );
        painter.rect_filled(sw, 0.0, Color32::from_rgb(c[0], c[1], c[2]));
        painter.text(
            sw.left_center() + Vec2::new(-4.0, 0.0),
            Align2::RIGHT_CENTER,
            label,
            small.clone(),
            ink,
        );
    }
}

/// A legend value: whole numbers as such, others to two decimals.
fn format_value(v: f32) -> String {
    if (v - v.round()).abs() < 1e-4 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

fn scene_extent(scene: &Scene) -> f32 {
    let b = if scene.area_bounds.is_empty() {
        scene.bounds
    } else {
        scene.area_bounds
    };
    let s = [0, 1].map(|k| b.max[k] - b.min[k]);
    s[0].max(s[1]).max(1.0)
}

/// 1, 2 or 5 times a power of ten, at most `x`.
fn nice_step_below(x: f32) -> f32 {
    let s = nice_step(x);
    if s > x * 1.0001 {
        // nice_step rounds up; step down one notch (5→2, 2→1, 1→0.5).
        let p = 10f32.powf(s.log10().floor());
        let m = (s / p).round();
        return if m >= 5.0 {
            2.0 * p
        } else if m >= 2.0 {
            p
        } else {
            0.5 * p
        };
    }
    s
}

fn format_m(m: f32) -> String {
    if m >= 1000.0 {
        format!("{} km", m / 1000.0)
    } else if m >= 1.0 {
        format!("{m:.0} m")
    } else {
        format!("{m} m")
    }
}
