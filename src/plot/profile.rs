//! The elevation and clearance profile as a PNG (`analyze --profile-png`):
//! distance flown on x, metres AMSL on y; the ground (DEM and B-spline
//! surface), the flight altitude, the band below the minimum clearance, the
//! AGL limit line, photos, via points and mission-part boundaries.

use std::path::Path;

use plotters::prelude::*;

use super::{
    draw_error, encode_rgb_png, err, font, legend_row, register_font, write_file, DrawError,
    LegendMark,
};
use crate::analysis::profile::Profile;
use crate::analysis::AnalysisError;

const GROUND: RGBColor = RGBColor(196, 170, 130);
const DEM_LINE: RGBColor = RGBColor(120, 80, 40);
const SURFACE_LINE: RGBColor = RGBColor(40, 130, 60);
const FLIGHT: RGBColor = RGBColor(20, 80, 200);
const BAND: RGBColor = RGBColor(220, 40, 40);
const AGL: RGBColor = RGBColor(230, 120, 0);
const VIA: RGBColor = RGBColor(180, 0, 180);

/// Writes `p` as a `w`×`h` PNG at `path` (atomic). `datum` names the
/// vertical datum of the heights, for the y axis.
pub fn write_png(
    path: &Path,
    p: &Profile,
    datum: &str,
    w: u32,
    h: u32,
) -> Result<(), AnalysisError> {
    let bytes = png_bytes(&path.display().to_string(), p, datum, w, h)?;
    write_file(path, &bytes)
}

/// The profile as PNG bytes; `what` names it in errors.
pub fn png_bytes(
    what: &str,
    p: &Profile,
    datum: &str,
    w: u32,
    h: u32,
) -> Result<Vec<u8>, AnalysisError> {
    if p.samples.is_empty() {
        return Err(draw_error(what, "the path has no samples"));
    }
    register_font();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(&mut buf, w, h, p, datum).map_err(|m| draw_error(what, m))?;
    encode_rgb_png(what, w, h, &buf)
}

fn draw(buf: &mut [u8], w: u32, h: u32, p: &Profile, datum: &str) -> Result<(), DrawError> {
    // The series and y range the viewer's panel draws too. The AGL limit
    // far above the flight is drawn where it enters the range and named at
    // the top edge: scaling to it flattened the ground and flight lines.
    let ser = p.series();
    let tup = |v: &[[f64; 2]]| v.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>();
    let (alt, dem, surf, high, band_top, agl) = (
        tup(&ser.flight),
        tup(&ser.dem),
        tup(&ser.surface),
        tup(&ser.ground),
        tup(&ser.band_top),
        tup(&ser.agl_limit),
    );
    let [y0, y1] = ser.y_range;
    let x1 = p.length_m.max(1.0);

    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = format!(
        "Elevation and clearance along the flown path: {} photos, {:.0} m flown; min clearance {:.1} m (limit {:.1} m), max AGL {:.1} m (limit {:.0} m)",
        p.photos.len(),
        p.length_m,
        p.min_clearance_m,
        p.min_clearance_limit_m,
        p.max_agl_m,
        p.max_agl_limit_m
    );
    let (top, body) = root.split_vertically(88);
    top.draw(&Text::new(title, (14, 8), font(19).color(&BLACK)))
        .map_err(err)?;
    let mut legend = vec![
        (
            LegendMark::Box,
            GROUND.mix(0.55),
            if p.samples.iter().any(|q| q.obstacle_m.is_some()) {
                "ground (higher of DEM, surface and obstacles)".to_string()
            } else {
                "ground (higher of DEM and surface)".to_string()
            },
        ),
        (
            LegendMark::Box,
            BAND.mix(0.45),
            format!("below the min clearance ({:.1} m)", p.min_clearance_limit_m),
        ),
        (LegendMark::Line, DEM_LINE.to_rgba(), "DEM".into()),
        (
            LegendMark::Line,
            SURFACE_LINE.to_rgba(),
            "B-spline surface (dashed)".into(),
        ),
        (
            LegendMark::Line,
            AGL.to_rgba(),
            format!(
                "AGL limit ({:.0} m above the lower ground)",
                p.max_agl_limit_m
            ),
        ),
        (LegendMark::Line, FLIGHT.to_rgba(), "flight altitude".into()),
        (
            LegendMark::Dot,
            FLIGHT.to_rgba(),
            format!("photos ({})", p.photos.len()),
        ),
        (
            LegendMark::Triangle,
            VIA.to_rgba(),
            format!("clearance vias ({})", p.vias.len()),
        ),
    ];
    if !p.part_starts_m.is_empty() {
        legend.push((
            LegendMark::Line,
            BLACK.to_rgba(),
            format!("mission parts ({})", p.part_starts_m.len() + 1),
        ));
    }
    legend_row(&top, 44, &legend)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(0.0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("distance flown in plan view (m), from above home")
        .y_desc(format!("altitude (m AMSL, {datum})"))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(font(15))
        .axis_desc_style(font(16))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;

    chart
        .draw_series(AreaSeries::new(high.clone(), y0, GROUND.mix(0.55)))
        .map_err(err)?;
    // The band the path must stay above: ground to ground + min clearance.
    let mut band: Vec<(f64, f64)> = band_top.clone();
    band.extend(high.iter().rev());
    chart
        .draw_series(std::iter::once(Polygon::new(band, BAND.mix(0.45).filled())))
        .map_err(err)?;
    // Its top edge as a line, so a thin band still reads.
    chart
        .draw_series(LineSeries::new(band_top.clone(), BAND.stroke_width(1)))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(dem, DEM_LINE.stroke_width(2)))
        .map_err(err)?;
    chart
        .draw_series(DashedLineSeries::new(
            surf,
            6,
            4,
            SURFACE_LINE.stroke_width(2),
        ))
        .map_err(err)?;
    // The AGL limit where it lies in the range (runs of samples below the top).
    for run in agl.split(|q| q.1 > y1).filter(|r| r.len() > 1) {
        chart
            .draw_series(DashedLineSeries::new(
                run.to_vec(),
                10,
                6,
                AGL.stroke_width(2),
            ))
            .map_err(err)?;
    }
    chart
        .draw_series(LineSeries::new(alt, FLIGHT.stroke_width(2)))
        .map_err(err)?;
    chart
        .draw_series(
            p.photos
                .iter()
                .map(|m| Circle::new((m.distance_m, m.altitude_m), 3, FLIGHT.filled())),
        )
        .map_err(err)?;
    chart
        .draw_series(
            p.vias
                .iter()
                .map(|m| TriangleMarker::new((m.distance_m, m.altitude_m), 7, VIA.filled())),
        )
        .map_err(err)?;
    for (i, &d) in p.part_starts_m.iter().enumerate() {
        chart
            .draw_series(DashedLineSeries::new(
                [(d, y0), (d, y1)],
                8,
                5,
                BLACK.stroke_width(2),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((d, y1))
                    + Text::new(format!("part {}", i + 2), (5, 28), font(15).color(&BLACK)),
            ))
            .map_err(err)?;
    }
    // Where the smallest clearance is; its label kept inside the plot.
    if let Some(q) = p.samples.iter().find(|q| {
        (q.distance_m - p.min_clearance_at_m).abs() < 1e-9
            && q.clearance_m()
                .is_some_and(|c| (c - p.min_clearance_m).abs() < 1e-9)
    }) {
        let at = (q.distance_m, q.altitude_m);
        let label = format!("min clearance {:.1} m", p.min_clearance_m);
        let dx = if q.distance_m > 0.75 * x1 { -190 } else { 10 };
        boxed(
            &mut chart,
            at,
            (dx, -24),
            label,
            font(15).color(&BLACK),
            true,
        )?;
    }
    if !ser.agl_in_range || agl.iter().any(|q| q.1 > y1) {
        let headroom = p.max_agl_limit_m - p.max_agl_m;
        let text = format!(
            "▲ AGL limit ({:.0} m above the lower ground) runs above the chart: at least {:.1} m over the flight",
            p.max_agl_limit_m, headroom
        );
        boxed(
            &mut chart,
            (0.0, y1),
            (8, 6),
            text,
            font(16).color(&AGL),
            false,
        )?;
    }
    root.present().map_err(err)?;
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A label at `at` + `off` pixels on a white box, so the lines it crosses
/// (part boundaries, the grid) do not run through its letters; with `cross`,
/// a cross drawn at `at` itself.
fn boxed(
    chart: &mut Chart,
    at: (f64, f64),
    off: (i32, i32),
    text: String,
    style: TextStyle,
    cross: bool,
) -> Result<(), DrawError> {
    let (tw, th) = chart
        .plotting_area()
        .estimate_text_size(&text, &style)
        .map_err(err)?;
    let (tw, th) = (tw as i32, th as i32);
    let bg = Rectangle::new(
        [(off.0 - 3, off.1 - 2), (off.0 + tw + 3, off.1 + th + 3)],
        WHITE.mix(0.88).filled(),
    );
    let el = EmptyElement::at(at) + bg + Text::new(text, off, style);
    if cross {
        chart
            .draw_series([el + Cross::new((0, 0), 7, BLACK.stroke_width(2))])
            .map_err(err)?;
    } else {
        chart.draw_series([el]).map_err(err)?;
    }
    Ok(())
}
