//! Static pictures drawn with plotters on its bitmap backend: the elevation
//! and clearance profile ([`profile`]) and the 2D coverage maps ([`map`]).
//!
//! Text is set in a TrueType font compiled into the binary (DejaVu Sans,
//! assets/fonts, under its Bitstream Vera licence), registered with plotters'
//! ab_glyph backend, so no system font or fontconfig is needed on the user's
//! machine.

pub mod map;
pub mod profile;

use std::path::Path;
use std::sync::Once;

use crate::analysis::AnalysisError;

/// The font family every picture asks for.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37 (Debian's fonts-dejavu-core), 740 KiB.
const FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers [`FONT`] once per process.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid font compiled in: failure is a build defect,
        // caught by every plot test.
        let _ = plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, FONT_TTF);
    });
}

/// The font at `px` pixels, rounded up to an even size. plotters' ab_glyph
/// backend sets each glyph at `(size / 2 + glyph top) as i32`: with an odd size
/// the half pixel truncates towards zero, down for tall glyphs and up for a
/// short one, so a full stop sat a pixel above the baseline ("5·0" for "5.0").
/// With an even size every term is whole and all glyphs share the baseline.
pub fn font(px: u32) -> plotters::style::FontDesc<'static> {
    use plotters::style::IntoFont;
    (FONT, f64::from(px + px % 2)).into_font()
}

/// A plotters drawing call that failed. Its message only: plotters' error
/// types differ per backend and drawing call.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(String);

/// Any plotters error as a [`DrawError`].
pub(crate) fn err<E: std::fmt::Display>(e: E) -> DrawError {
    DrawError(e.to_string())
}

/// Encodes an RGB8 buffer as PNG; `what` names the picture in errors.
pub(crate) fn encode_rgb_png(
    what: &str,
    w: u32,
    h: u32,
    rgb: &[u8],
) -> Result<Vec<u8>, AnalysisError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ExtendedColorType, ImageEncoder};
    // image's encoder asserts the buffer's size; a wrong one is an error here.
    if rgb.len() as u64 != u64::from(w) * u64::from(h) * 3 {
        return Err(AnalysisError::Encode {
            what: format!("PNG {what}"),
            msg: format!("{} bytes for a {w}×{h} RGB image", rgb.len()),
        });
    }
    let mut bytes = Vec::new();
    // Flat colours and lines: the best compression halves the files.
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Paeth)
        .write_image(rgb, w, h, ExtendedColorType::Rgb8)
        .map_err(|e| AnalysisError::Encode {
            what: format!("PNG {what}"),
            msg: e.to_string(),
        })?;
    Ok(bytes)
}

/// Writes PNG bytes to `path`, atomically.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), AnalysisError> {
    crate::atomic::write(path, bytes).map_err(|source| AnalysisError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// A legend of swatches and labels across `area` from pixel row `y`, wrapped
/// onto a new row (22 px lower) where the next entry would not fit
/// (plotters' own legend sits inside the plot, over the data). Returns the
/// row of the last line.
pub(crate) fn legend_row<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    y: i32,
    items: &[(LegendMark, plotters::prelude::RGBAColor, String)],
) -> Result<i32, DrawError> {
    use plotters::prelude::*;
    let font: TextStyle = font(16).color(&BLACK);
    let width = area.dim_in_pixel().0 as i32;
    let (x0, mut x, mut y) = (14, 14, y);
    for (mark, c, text) in items {
        let w = area.estimate_text_size(text, &font).map_err(err)?.0 as i32 + 26 + 22;
        if x > x0 && x + w > width - 8 {
            x = x0;
            y += 22;
        }
        let c = *c;
        match mark {
            LegendMark::Box => {
                area.draw(&Rectangle::new([(x, y - 6), (x + 20, y + 6)], c.filled()))
            }
            LegendMark::Line => {
                area.draw(&PathElement::new([(x, y), (x + 20, y)], c.stroke_width(3)))
            }
            LegendMark::Dot => area.draw(&Circle::new((x + 10, y), 4, c.filled())),
            LegendMark::Triangle => area.draw(&TriangleMarker::new((x + 10, y), 7, c.filled())),
        }
        .map_err(err)?;
        area.draw(&Text::new(text.clone(), (x + 26, y - 8), font.clone()))
            .map_err(err)?;
        x += w;
    }
    Ok(y)
}

/// The symbol of a legend entry.
#[derive(Debug, Clone, Copy)]
pub(crate) enum LegendMark {
    Box,
    Line,
    Dot,
    Triangle,
}

/// A drawing failure of the picture `what`.
pub(crate) fn draw_error(what: &str, msg: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Encode {
        what: format!("drawing {what}"),
        msg: msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use plotters::prelude::*;

    /// The lowest dark row of each run of dark columns (one per glyph) of
    /// `text` drawn in `font`.
    fn glyph_bottoms(text: &str, font: FontDesc<'static>) -> Vec<u32> {
        let (w, h) = (160u32, 60u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.draw(&Text::new(text.to_string(), (4, 8), font))
                .unwrap();
            root.present().unwrap();
        }
        let dark = |x: u32, y: u32| buf[((y * w + x) * 3) as usize] < 110;
        let mut out = Vec::new();
        let mut run: Option<u32> = None;
        for x in 0..w {
            let low = (0..h).rev().find(|&y| dark(x, y));
            match (low, run) {
                (Some(y), Some(r)) => run = Some(r.max(y)),
                (Some(y), None) => run = Some(y),
                (None, Some(r)) => {
                    out.push(r);
                    run = None;
                }
                (None, None) => {}
            }
        }
        out
    }

    #[test]
    fn a_full_stop_sits_on_the_baseline_at_every_size() {
        // Before any FontDesc: it looks the font up when made.
        super::register_font();
        for px in 11..=24 {
            let b = glyph_bottoms("0 . 0", super::font(px));
            assert_eq!(b.len(), 3, "size {px}: glyphs {b:?}");
            assert_eq!(
                b[1], b[0],
                "size {px}: the full stop is off the baseline: {b:?}"
            );
            assert_eq!(b[2], b[0], "size {px}: {b:?}");
        }
    }
}
