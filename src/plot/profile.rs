//! The elevation and clearance profile as a PNG (`analyze --profile-png`):
//! distance flown on x, metres AMSL on y; the ground (DEM and B-spline
//! surface), the flight altitude, the band below the minimum clearance, the
//! AGL limit line, photos, via points and mission-part boundaries.

use std::path::Path;

use plotters::prelude::*;

use super::{
    draw_error, encode_rgb_png, err, legend_row, register_font, write_file, LegendMark, FONT,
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
        return Err(draw_error(what, "the path has no samples".into()));
    }
    register_font();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(&mut buf, w, h, p, datum).map_err(|m| draw_error(what, m))?;
    encode_rgb_png(what, w, h, &buf)
}

fn draw(buf: &mut [u8], w: u32, h: u32, p: &Profile, datum: &str) -> Result<(), String> {
    let s = &p.samples;
    let pts = |f: &dyn Fn(&crate::analysis::profile::ProfileSample) -> Option<f64>| {
        s.iter()
            .filter_map(|q| f(q).map(|v| (q.distance_m, v)))
            .collect::<Vec<_>>()
    };
    let alt = pts(&|q| Some(q.altitude_m));
    let dem = pts(&|q| q.dem_m);
    let surf = pts(&|q| q.surface_m);
    let high = pts(&|q| q.ground_high_m());
    let band_top = pts(&|q| q.ground_high_m().map(|g| g + p.min_clearance_limit_m));
    let agl = pts(&|q| q.ground_low_m().map(|g| g + p.max_agl_limit_m));
    let lo = high
        .iter()
        .chain(&alt)
        .map(|q| q.1)
        .fold(f64::INFINITY, f64::min);
    let hi = agl
        .iter()
        .chain(&alt)
        .map(|q| q.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.05 * (hi - lo).max(10.0);
    let (y0, y1) = (lo - pad, hi + pad);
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
    top.draw(&Text::new(
        title,
        (14, 8),
        (FONT, 19).into_font().color(&BLACK),
    ))
    .map_err(err)?;
    let mut legend = vec![
        (
            LegendMark::Box,
            GROUND.mix(0.55),
            if s.iter().any(|q| q.obstacle_m.is_some()) {
                "ground (higher of DEM, surface and obstacles)".to_string()
            } else {
                "ground (higher of DEM and surface)".to_string()
            },
        ),
        (
            LegendMark::Box,
            BAND.mix(0.28),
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
            format!("battery parts ({})", p.part_starts_m.len() + 1),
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
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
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
        .draw_series(std::iter::once(Polygon::new(band, BAND.mix(0.28).filled())))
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
    chart
        .draw_series(DashedLineSeries::new(agl, 10, 6, AGL.stroke_width(2)))
        .map_err(err)?;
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
                    + Text::new(
                        format!("part {}", i + 2),
                        (5, 4),
                        (FONT, 15).into_font().color(&BLACK),
                    ),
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
        chart
            .draw_series([EmptyElement::at(at)
                + Cross::new((0, 0), 7, BLACK.stroke_width(2))
                + Text::new(label, (dx, -24), (FONT, 15).into_font())])
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}
