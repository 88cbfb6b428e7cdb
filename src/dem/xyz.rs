//! Scattered points (`x y z` per line: XYZ, CSV or survey exports) made into a
//! regular grid by a least-squares B-spline fit (see [`super::fit`]).
//!
//! Separators: comma, semicolon (then a decimal comma is accepted), tab or
//! spaces. `#` starts a comment; a first line that holds no number is a header.

use std::path::Path;

use super::{fit, prj, Dem, DemError};

pub use super::fit::FitStats;

/// Options of the least-squares fit of scattered points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitOptions {
    /// Output node spacing in metres; None chooses one from the point density.
    pub cell: Option<f64>,
}

/// Reads a point file and fits a grid to it. The CRS is that of a `.prj`
/// beside the file, else local.
pub fn read(path: &Path, opts: &FitOptions) -> Result<Dem, DemError> {
    read_with_stats(path, opts).map(|(d, _)| d)
}

/// As [`read`], also returning how well the fit matches the points.
pub fn read_with_stats(path: &Path, opts: &FitOptions) -> Result<(Dem, FitStats), DemError> {
    let name = path.display().to_string();
    let (pts, _) = stream_points(path, &name, None)?;
    let crs = prj::crs_beside(path)?;
    fit::fit_points(&name, &pts, opts.cell, crs)
}

/// Metres of points kept around an area's box by [`read_window`]: twice the
/// terrain's margin, so the fit is settled well outside what the planner keeps.
pub const WINDOW_MARGIN_M: f64 = 2.0 * super::MARGIN_M;

/// Streams the points, keeping only those within [`WINDOW_MARGIN_M`] of the
/// box `b` (`[xmin, ymin, xmax, ymax]`, in the points' CRS), and fits them.
/// None where `b` is not inside the extent of all the points: the caller then
/// reads the file whole, so an area leaving the DEM is reported as before.
pub fn read_window(path: &Path, opts: &FitOptions, b: [f64; 4]) -> Result<Option<Dem>, DemError> {
    let name = path.display().to_string();
    let m = WINDOW_MARGIN_M;
    let keep = [b[0] - m, b[1] - m, b[2] + m, b[3] + m];
    let (pts, all) = stream_points(path, &name, Some(keep))?;
    if !(b[0] >= all[0] && b[1] >= all[1] && b[2] <= all[2] && b[3] <= all[3]) {
        return Ok(None);
    }
    let crs = prj::crs_beside(path)?;
    fit::fit_points(&name, &pts, opts.cell, crs).map(|(d, _)| Some(d))
}

/// Reads the points line by line (never the whole text), keeping those in
/// `keep` (all when None); also the extent of all of them.
fn stream_points(
    path: &Path,
    name: &str,
    keep: Option<[f64; 4]>,
) -> Result<(Vec<[f64; 3]>, [f64; 4]), DemError> {
    use std::io::BufRead;
    let io = |source| DemError::Io {
        path: name.to_string(),
        source,
    };
    let mut r = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
    let mut pts = Vec::new();
    let mut all = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let (mut buf, mut offset, mut line_no, mut first) = (Vec::new(), 0usize, 0usize, true);
    loop {
        buf.clear();
        if r.read_until(b'\n', &mut buf).map_err(io)? == 0 {
            break;
        }
        line_no += 1;
        let text = std::str::from_utf8(&buf).map_err(|e| {
            DemError::malformed(
                name,
                format!(
                    "is not a text file of x y z points (invalid UTF-8 at byte {})",
                    offset + e.valid_up_to()
                ),
            )
        })?;
        offset += buf.len();
        let raw = text.strip_suffix('\n').unwrap_or(text);
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        if let Some(p) = parse_line(name, line_no, raw, &mut first)? {
            all = [
                all[0].min(p[0]),
                all[1].min(p[1]),
                all[2].max(p[0]),
                all[3].max(p[1]),
            ];
            if keep.is_none_or(|k| p[0] >= k[0] && p[1] >= k[1] && p[0] <= k[2] && p[1] <= k[3]) {
                pts.push(p);
            }
        }
    }
    Ok((pts, all))
}

/// Parses `x y z` lines; `path` is only used in messages.
pub fn parse_points(path: &str, text: &str) -> Result<Vec<[f64; 3]>, DemError> {
    let mut pts = Vec::new();
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        if let Some(p) = parse_line(path, i + 1, raw, &mut first)? {
            pts.push(p);
        }
    }
    Ok(pts)
}

/// One line of an XYZ file: its point, or None for a blank, comment or header
/// line (only the first non-blank line may be a header).
fn parse_line(
    path: &str,
    line_no: usize,
    raw: &str,
    first: &mut bool,
) -> Result<Option<[f64; 3]>, DemError> {
    let line = raw.split('#').next().unwrap_or("").trim();
    let line = line.trim_start_matches('\u{feff}');
    if line.is_empty() {
        return Ok(None);
    }
    let fields: Vec<String> = if line.contains(';') {
        line.split(';')
            .map(|f| f.trim().replace(',', "."))
            .collect()
    } else if line.contains(',') {
        line.split(',').map(|f| f.trim().to_string()).collect()
    } else {
        line.split_whitespace().map(str::to_string).collect()
    };
    let nums: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
    let was_first = std::mem::replace(first, false);
    if was_first && nums.iter().all(Option::is_none) {
        return Ok(None); // header, e.g. "x,y,z" or "Easting Northing Height"
    }
    if fields.len() != 3 {
        return Err(DemError::malformed(
            path,
            format!(
                "line {line_no}: expected 3 values (x y z), found {}: {:?}; {}",
                fields.len(),
                short(line),
                if fields.len() > 3 {
                    "keep only the x, y and z columns (drop point ids or codes)"
                } else {
                    "complete or remove the line"
                }
            ),
        ));
    }
    let mut p = [0.0; 3];
    for (k, (f, v)) in fields.iter().zip(&nums).enumerate() {
        match v {
            Some(v) if v.is_finite() => p[k] = *v,
            Some(_) => {
                return Err(DemError::malformed(
                    path,
                    format!(
                        "line {line_no}: {} = {f:?} is not finite; remove or fix the point",
                        ["x", "y", "z"][k]
                    ),
                ))
            }
            None => {
                return Err(DemError::malformed(
                    path,
                    format!(
                        "line {line_no}: {} = {f:?} is not a number",
                        ["x", "y", "z"][k]
                    ),
                ))
            }
        }
    }
    Ok(Some(p))
}

fn short(s: &str) -> String {
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        let p = parse_points("t", "x,y,z\n1,2,3\n# c\n4, 5, 6 # tail\n").unwrap();
        assert_eq!(p, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let p = parse_points("t", "1;2,5;3\n1\t2\t3\n 7  8   9\n").unwrap();
        assert_eq!(p, vec![[1.0, 2.5, 3.0], [1.0, 2.0, 3.0], [7.0, 8.0, 9.0]]);
    }

    #[test]
    fn errors() {
        let e = parse_points("t", "1 2 3\n1 2 x\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("not a number"), "{e}");
        let e = parse_points("t", "1 2 3 4\n").unwrap_err().to_string();
        assert!(e.contains("expected 3 values"), "{e}");
        let e = parse_points("t", "1 2 nan\n").unwrap_err().to_string();
        assert!(e.contains("not finite"), "{e}");
        // A header is only allowed first.
        assert!(parse_points("t", "1 2 3\nx y z\n").is_err());
    }
}
