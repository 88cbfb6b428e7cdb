//! The 2D coverage maps as PNGs (`analyze --overlap-png`, `--gsd-png`,
//! `--view-angle-png`): a map in the planning CRS at one scale on both axes,
//! with a title, a colour bar with labelled ticks and an "unseen" swatch, a
//! north arrow, a scale bar, projected-coordinate ticks, the area outline and
//! the seams between its convex cells.
//!
//! The map is coloured per output pixel, not per grid cell: a pixel is
//! painted only when its centre lies inside the survey polygon, so the edge
//! follows the polygon at pixel resolution instead of the cells' staircase.
//! The value is the cell's under the pixel (overlap: counts are discrete) or
//! bilinear between cell centres (GSD, view angle: continuous); a pixel inside
//! the polygon over a cell whose centre lies outside takes its nearest inside
//! neighbour's value.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{draw_error, encode_rgb_png, err, font, register_font, write_file, DrawError};
use crate::analysis::coverage::CoverageGrid;
use crate::analysis::raster::{ramp, value_range, OverlayKind};
use crate::analysis::AnalysisError;
use crate::geo::{Crs, Polygon};

/// Colour of area no photo sees.
pub const UNSEEN: RGBColor = RGBColor(220, 30, 30);

/// Which per-cell value a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    /// Number of photos that see the point.
    Overlap,
    /// GSD of the best photo, cm/px.
    Gsd,
    /// Smallest angle between a view ray and the surface normal, degrees.
    ViewAngle,
}

impl MapKind {
    fn title(self) -> &'static str {
        match self {
            MapKind::Overlap => "Overlap: photos that see each point",
            MapKind::Gsd => "Ground sampling distance of the best photo",
            MapKind::ViewAngle => "View angle to the terrain normal (most frontal photo)",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            MapKind::Overlap => "photos",
            MapKind::Gsd => "GSD (cm/px)",
            MapKind::ViewAngle => "angle (°)",
        }
    }

    /// The cell's value: None where no photo sees it.
    fn value(self, g: &CoverageGrid, k: usize) -> Option<f32> {
        let v = match self {
            MapKind::Overlap => g.count[k] as f32,
            MapKind::Gsd => g.gsd_cm[k],
            MapKind::ViewAngle => g.view_angle_deg[k],
        };
        let seen = g.count[k] > 0 && v.is_finite();
        seen.then_some(v)
    }
}

/// What a map is drawn from.
pub struct MapInput<'a> {
    pub grid: &'a CoverageGrid,
    pub area: &'a Polygon,
    /// The convex cells the area was planned in (their shared edges are the seams).
    pub cells: &'a [Polygon],
    pub crs: &'a Crs,
    /// The second title line (plan, photos, cell size…).
    pub subtitle: String,
}

/// The value range of the colour bar: overlap 1..max (at least 4, the ramp
/// starts at one photo), GSD and view angle min..max of the seen cells.
fn colour_range(kind: MapKind, inp: &MapInput) -> [f32; 2] {
    colour_range_of(kind, inp.grid)
}

fn colour_range_of(kind: MapKind, grid: &CoverageGrid) -> [f32; 2] {
    let vals: Vec<f32> = (0..grid.geom.len())
        .filter(|&k| grid.inside[k])
        .filter_map(|k| kind.value(grid, k))
        .collect();
    match kind {
        MapKind::Overlap => [1.0, value_range(OverlayKind::Overlap, &vals)[1]],
        MapKind::Gsd => value_range(OverlayKind::Gsd, &vals),
        MapKind::ViewAngle => {
            let hi = vals.iter().copied().fold(0.0f32, f32::max);
            [0.0, (hi.ceil()).max(1.0)]
        }
    }
}

fn colour_of(kind: MapKind, v: f32, range: [f32; 2]) -> RGBColor {
    let t = match kind {
        MapKind::Overlap => (v.round() - range[0]) / (range[1] - range[0]).max(1.0),
        _ => (v - range[0]) / (range[1] - range[0]),
    };
    let c = ramp(t);
    RGBColor(c[0], c[1], c[2])
}

/// The value at planar (x, y) for a point inside the polygon: None where no
/// photo sees it.
fn value_at(kind: MapKind, g: &CoverageGrid, x: f64, y: f64) -> Option<f32> {
    let geom = &g.geom;
    let idx = |c: usize, r: usize| r * geom.cols + c;
    // The cell under the point, or its nearest inside neighbour at the edge.
    let (c, r) = geom.cell_at(x, y)?;
    let (c, r) = if g.inside[idx(c, r)] {
        (c, r)
    } else {
        let mut best = None;
        let mut best_d = f64::INFINITY;
        for dr in -1i64..=1 {
            for dc in -1i64..=1 {
                let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                if cc < 0 || rr < 0 || cc as usize >= geom.cols || rr as usize >= geom.rows {
                    continue;
                }
                let (cc, rr) = (cc as usize, rr as usize);
                if g.inside[idx(cc, rr)] {
                    let p = geom.centre(cc, rr);
                    let d = (p[0] - x).hypot(p[1] - y);
                    if d < best_d {
                        best_d = d;
                        best = Some((cc, rr));
                    }
                }
            }
        }
        best?
    };
    let v0 = kind.value(g, idx(c, r));
    if kind == MapKind::Overlap || v0.is_none() {
        return v0;
    }
    // Bilinear between the four nearest cell centres that are inside and seen.
    let fc = (x - geom.x_min) / geom.cell_m - 0.5;
    let fr = (geom.y_max - y) / geom.cell_m - 0.5;
    let (c0, r0) = (fc.floor(), fr.floor());
    let (tx, ty) = ((fc - c0) as f32, (fr - r0) as f32);
    let (mut sum, mut wsum) = (0.0f32, 0.0f32);
    for (dc, dr, w) in [
        (0, 0, (1.0 - tx) * (1.0 - ty)),
        (1, 0, tx * (1.0 - ty)),
        (0, 1, (1.0 - tx) * ty),
        (1, 1, tx * ty),
    ] {
        let (cc, rr) = (c0 as i64 + dc, r0 as i64 + dr);
        if cc < 0 || rr < 0 || cc as usize >= geom.cols || rr as usize >= geom.rows {
            continue;
        }
        let k = idx(cc as usize, rr as usize);
        if let (true, Some(v)) = (g.inside[k], kind.value(g, k)) {
            sum += w * v;
            wsum += w;
        }
    }
    Some(if wsum > 1e-6 { sum / wsum } else { v0? })
}

/// The map's colours on a `pw`×`ph` pixel raster over the planar extent
/// `[x0, y0, x1, y1]`, row-major from the north-west pixel: None where the
/// pixel's centre lies outside `area`, [`UNSEEN`] where no photo sees it.
pub fn raster_pixels(
    kind: MapKind,
    grid: &CoverageGrid,
    area: &Polygon,
    extent: [f64; 4],
    pw: u32,
    ph: u32,
) -> Vec<Option<[u8; 3]>> {
    let [x0, y0, x1, y1] = extent;
    let inp_range = colour_range_of(kind, grid);
    let mut out = Vec::with_capacity((pw * ph) as usize);
    for py in 0..ph {
        let y = y1 - (py as f64 + 0.5) * (y1 - y0) / ph as f64;
        for px in 0..pw {
            let x = x0 + (px as f64 + 0.5) * (x1 - x0) / pw as f64;
            if !area.contains([x, y]) {
                out.push(None);
                continue;
            }
            let c = match value_at(kind, grid, x, y) {
                Some(v) => colour_of(kind, v, inp_range),
                None => UNSEEN,
            };
            out.push(Some([c.0, c.1, c.2]));
        }
    }
    out
}

/// A round length at most `target` metres: 1, 2, 3, 4 or 5 × 10^k.
fn nice(target: f64) -> f64 {
    let e = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 3.0, 4.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * e)
        .rfind(|&v| v <= target)
        .unwrap_or(e)
}

/// Writes `kind`'s map of `inp` at `path` (atomic), about `width` pixels wide.
pub fn write_png(
    path: &Path,
    kind: MapKind,
    inp: &MapInput,
    width: u32,
) -> Result<(), AnalysisError> {
    let bytes = png_bytes(&path.display().to_string(), kind, inp, width)?;
    write_file(path, &bytes)
}

/// The map as PNG bytes; `what` names it in errors.
pub fn png_bytes(
    what: &str,
    kind: MapKind,
    inp: &MapInput,
    width: u32,
) -> Result<Vec<u8>, AnalysisError> {
    if inp.grid.geom.is_empty() {
        return Err(draw_error(what, "the coverage grid is empty"));
    }
    register_font();
    // The map's extent: the area's box plus 6 %, at one scale on both axes.
    let b = inp.area.bbox();
    let pad = 0.06 * (b[2] - b[0]).max(b[3] - b[1]);
    let (ex, ey) = (b[2] - b[0] + 2.0 * pad, b[3] - b[1] + 2.0 * pad);
    let (left, right_panel, top, bottom) = (122u32, 190u32, 74u32, 62u32);
    let plot_w = width.saturating_sub(left + right_panel + 20).max(200);
    let plot_h = ((plot_w as f64 * ey / ex).round() as u32).clamp(200, 1400);
    let (w, h) = (left + plot_w + 20 + right_panel, top + plot_h + bottom);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(
        &mut buf,
        (w, h),
        (left, top, plot_w, plot_h, bottom),
        kind,
        inp,
        b,
        pad,
    )
    .map_err(|m| draw_error(what, m))?;
    encode_rgb_png(what, w, h, &buf)
}

#[allow(clippy::too_many_arguments)]
fn draw(
    buf: &mut [u8],
    (w, h): (u32, u32),
    (left, top, plot_w, plot_h, bottom): (u32, u32, u32, u32, u32),
    kind: MapKind,
    inp: &MapInput,
    b: [f64; 4],
    pad: f64,
) -> Result<(), DrawError> {
    let range = colour_range(kind, inp);
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    root.draw(&Text::new(kind.title(), (16, 10), font(22).color(&BLACK)))
        .map_err(err)?;
    root.draw(&Text::new(
        inp.subtitle.clone(),
        (16, 40),
        font(15).color(&RGBColor(70, 70, 70)),
    ))
    .map_err(err)?;
    // World extent fitted to the plot's pixel aspect (one metre = one scale).
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let m_per_px =
        ((b[2] - b[0] + 2.0 * pad) / plot_w as f64).max((b[3] - b[1] + 2.0 * pad) / plot_h as f64);
    let (hx, hy) = (
        0.5 * plot_w as f64 * m_per_px,
        0.5 * plot_h as f64 * m_per_px,
    );
    let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
    let map_area = root.clone().shrink((left, top), (plot_w, plot_h));
    let mut chart = ChartBuilder::on(&map_area)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    // The raster, pixel by pixel, masked at the polygon.
    {
        let pa = chart.plotting_area().strip_coord_spec();
        let (pw, ph) = pa.dim_in_pixel();
        let px = raster_pixels(kind, inp.grid, inp.area, [x0, y0, x1, y1], pw, ph);
        for (i, c) in px.iter().enumerate() {
            if let Some(c) = c {
                let (x, y) = ((i % pw as usize) as i32, (i / pw as usize) as i32);
                pa.draw_pixel((x, y), &RGBColor(c[0], c[1], c[2]))
                    .map_err(err)?;
            }
        }
    }
    // Seams (the cells' outlines, dashed), then the area's outline.
    let ring = |p: &Polygon| -> Vec<(f64, f64)> {
        p.pts
            .iter()
            .chain(p.pts.first())
            .map(|q| (q[0], q[1]))
            .collect()
    };
    // Only the cells' inner edges: those on the area's outline are drawn by it.
    for c in inp.cells.iter().filter(|_| inp.cells.len() > 1) {
        for (a, b) in c.edges() {
            let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            if inp.area.distance_to_boundary(mid) < 1e-6 {
                continue;
            }
            chart
                .draw_series(DashedLineSeries::new(
                    [(a[0], a[1]), (b[0], b[1])],
                    7,
                    5,
                    WHITE.stroke_width(2),
                ))
                .map_err(err)?;
        }
    }
    chart
        .draw_series(LineSeries::new(ring(inp.area), BLACK.stroke_width(2)))
        .map_err(err)?;
    // Projected-coordinate ticks on a frame around the map.
    // The same rect as the map once the label areas are taken off.
    // (24 px in from the left: plotters centres the rotated y title on the
    // label area's edge, which would cut it in half at x = 0.)
    let frame = root
        .clone()
        .shrink((24, top), (left - 24 + plot_w, plot_h + bottom));
    let mut axes = ChartBuilder::on(&frame)
        .x_label_area_size(bottom)
        .y_label_area_size(left - 24)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    axes.configure_mesh()
        .disable_mesh()
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc(format!("easting (m, {})", inp.crs))
        .y_desc(format!("northing (m, {})", inp.crs))
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(err)?;
    axes.plotting_area()
        .draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
        .map_err(err)?;
    drop(axes);
    drop(chart);
    let panel = root
        .clone()
        .shrink((left + plot_w + 20, top), (w - left - plot_w - 20, plot_h));
    colour_bar(&panel, kind, range)?;
    scale_bar(&panel, m_per_px, plot_h)?;
    north_arrow(&map_area, inp, [x0, y0, x1, y1], m_per_px)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The colour bar with its ticks, and the "unseen" swatch below it.
fn colour_bar<DB: DrawingBackend>(
    p: &DrawingArea<DB, Shift>,
    kind: MapKind,
    range: [f32; 2],
) -> Result<(), DrawError> {
    let (_, ph) = p.dim_in_pixel();
    let small = font(14).color(&BLACK);
    p.draw(&Text::new(kind.unit(), (0, 0), font(16).color(&BLACK)))
        .map_err(err)?;
    let (bx, by0) = (4, 26);
    let by1 = (ph as i32 / 2).max(by0 + 80);
    let span = (by1 - by0) as f32;
    // Counts are bins: value v fills [v − ½, v + ½] of the bar, its tick in the middle.
    let bar = match kind {
        MapKind::Overlap => [range[0] - 0.5, range[1] + 0.5],
        _ => range,
    };
    for y in by0..=by1 {
        let t = 1.0 - (y - by0) as f32 / span;
        let v = bar[0] + t * (bar[1] - bar[0]);
        let c = colour_of(kind, v, range);
        p.draw(&PathElement::new([(bx, y), (bx + 22, y)], c))
            .map_err(err)?;
    }
    p.draw(&Rectangle::new(
        [(bx, by0), (bx + 22, by1)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    let ticks: Vec<f32> = match kind {
        MapKind::Overlap => {
            let n = range[1] as u32;
            let step = ((n as f32 / 8.0).ceil() as u32).max(1);
            (1..=n)
                .filter(|v| (v - 1) % step == 0 || *v == n)
                .map(|v| v as f32)
                .collect()
        }
        _ => (0..5)
            .map(|i| range[0] + i as f32 / 4.0 * (range[1] - range[0]))
            .collect(),
    };
    for v in ticks {
        let t = (v - bar[0]) / (bar[1] - bar[0]);
        let y = by1 - (t * span).round() as i32;
        p.draw(&PathElement::new([(bx + 22, y), (bx + 28, y)], BLACK))
            .map_err(err)?;
        let label = match kind {
            MapKind::Overlap => format!("{}", v as u32),
            MapKind::Gsd => format!("{v:.3}"),
            MapKind::ViewAngle => format!("{v:.0}°"),
        };
        p.draw(&Text::new(label, (bx + 32, y - 8), small.clone()))
            .map_err(err)?;
    }
    let sy = by1 + 16;
    p.draw(&Rectangle::new(
        [(bx, sy), (bx + 22, sy + 14)],
        UNSEEN.filled(),
    ))
    .map_err(err)?;
    p.draw(&Rectangle::new(
        [(bx, sy), (bx + 22, sy + 14)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    p.draw(&Text::new(
        "unseen (0 photos)",
        (bx + 32, sy - 1),
        small.clone(),
    ))
    .map_err(err)?;
    Ok(())
}

/// The north arrow (grid north is up; the true north's offset from it said
/// beside) inside the map frame, in the corner whose box covers the
/// least of the area, on a white box that lets the data show through faintly
/// (beside the colour bar it read as part of the legend, not of the map).
/// `world`: the map's extent `[x0, y0, x1, y1]`, `m_per_px` its scale.
fn north_arrow<DB: DrawingBackend>(
    p: &DrawingArea<DB, Shift>,
    inp: &MapInput,
    world: [f64; 4],
    m_per_px: f64,
) -> Result<(), DrawError> {
    let small = font(14).color(&BLACK);
    let conv = convergence_deg(inp);
    let (bw, bh) = (if conv.is_some() { 142 } else { 104 }, 78);
    let (pw, ph) = p.dim_in_pixel();
    let (bx, by) = arrow_corner(inp.area, world, m_per_px, (pw as i32, ph as i32), (bw, bh));
    p.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        WHITE.mix(0.82).filled(),
    ))
    .map_err(err)?;
    p.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        RGBColor(150, 150, 150).stroke_width(1),
    ))
    .map_err(err)?;
    let (ax, ay) = (bx + 22, by + 32);
    p.draw(&plotters::element::Polygon::new(
        vec![
            (ax, ay),
            (ax - 11, ay + 34),
            (ax, ay + 26),
            (ax + 11, ay + 34),
        ],
        BLACK.filled(),
    ))
    .map_err(err)?;
    p.draw(&Text::new("N", (ax - 7, ay - 26), font(20).color(&BLACK)))
        .map_err(err)?;
    p.draw(&Text::new("grid north", (ax + 18, ay + 4), small.clone()))
        .map_err(err)?;
    if let Some(c) = conv {
        let side = if c >= 0.0 { "W" } else { "E" };
        p.draw(&Text::new(
            format!("true N {:.2}° {side}", c.abs()),
            (ax + 18, ay + 22),
            small.clone(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The top-left pixel of a `(bw, bh)` box 6 px in from one of the corners of
/// a `(pw, ph)` map: the corner where the fewest of a 12 × 8 grid of points
/// in the box fall inside `area` (top-left first on a tie).
pub(crate) fn arrow_corner(
    area: &Polygon,
    world: [f64; 4],
    m_per_px: f64,
    (pw, ph): (i32, i32),
    (bw, bh): (i32, i32),
) -> (i32, i32) {
    let corners = [
        (6, 6),
        (pw - bw - 6, 6),
        (6, ph - bh - 6),
        (pw - bw - 6, ph - bh - 6),
    ];
    let covered = |&(cx, cy): &(i32, i32)| {
        let mut n = 0;
        for i in 0..12 {
            for j in 0..8 {
                let px = f64::from(cx) + f64::from(bw) * (i as f64 + 0.5) / 12.0;
                let py = f64::from(cy) + f64::from(bh) * (j as f64 + 0.5) / 8.0;
                let q = [world[0] + px * m_per_px, world[3] - py * m_per_px];
                n += usize::from(area.contains(q));
            }
        }
        n
    };
    let mut best = corners[0];
    let mut best_n = covered(&best);
    for c in &corners[1..] {
        let n = covered(c);
        if n < best_n {
            (best, best_n) = (*c, n);
        }
    }
    best
}

/// The scale bar in the side panel, below the colour bar.
fn scale_bar<DB: DrawingBackend>(
    p: &DrawingArea<DB, Shift>,
    m_per_px: f64,
    plot_h: u32,
) -> Result<(), DrawError> {
    let small = font(14).color(&BLACK);
    let base = plot_h as i32 - 150;
    // Scale bar: a round length near 150 px, in four black/white parts.
    let len_m = nice(150.0 * m_per_px);
    let len_px = (len_m / m_per_px).round() as i32;
    let (sx, sy) = (6, base + 78);
    for i in 0..4 {
        let x0 = sx + i * len_px / 4;
        let x1 = sx + (i + 1) * len_px / 4;
        let fill = if i % 2 == 0 { BLACK } else { WHITE };
        p.draw(&Rectangle::new([(x0, sy), (x1, sy + 8)], fill.filled()))
            .map_err(err)?;
    }
    p.draw(&Rectangle::new(
        [(sx, sy), (sx + len_px, sy + 8)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    p.draw(&Text::new("0", (sx - 3, sy + 12), small.clone()))
        .map_err(err)?;
    p.draw(&Text::new(
        format!("{len_m:.0} m"),
        (sx + len_px - 10, sy + 12),
        small.clone(),
    ))
    .map_err(err)?;
    Ok(())
}

/// Degrees by which true north lies west (+) or east (−) of grid north at
/// the area's centre; None in a local frame.
fn convergence_deg(inp: &MapInput) -> Option<f64> {
    let c = inp.area.centroid();
    let a = crate::geo::crs::to_lonlat(inp.crs, c[0], c[1]).ok()?;
    let n = crate::geo::crs::to_lonlat(inp.crs, c[0], c[1] + 100.0).ok()?;
    // The true bearing of grid north: east of true north when positive, so
    // true north is that many degrees west of grid north.
    let bearing = ((n[0] - a[0]) * a[1].to_radians().cos())
        .atan2(n[1] - a[1])
        .to_degrees();
    Some(bearing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_north_arrow_goes_to_the_corner_the_area_leaves_free() {
        // A 100 m map at 1 m/px; the area fills all but its top-right corner.
        let area = Polygon::new(vec![
            [0.0, 0.0],
            [100.0, 0.0],
            [100.0, 40.0],
            [40.0, 100.0],
            [0.0, 100.0],
        ])
        .unwrap();
        let world = [0.0, 0.0, 100.0, 100.0];
        let c = arrow_corner(&area, world, 1.0, (100, 100), (30, 20));
        assert_eq!(c, (100 - 30 - 6, 6));
        // Free everywhere: the top-left.
        let small = Polygon::new(vec![[45.0, 45.0], [55.0, 45.0], [55.0, 55.0]]).unwrap();
        assert_eq!(
            arrow_corner(&small, world, 1.0, (100, 100), (30, 20)),
            (6, 6)
        );
    }
}
