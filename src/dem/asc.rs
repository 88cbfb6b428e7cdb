//! ESRI ASCII grids (`.asc`): a `key value` header, then `nrows × ncols`
//! numbers from the north row down, free-form whitespace. The CRS comes from an
//! optional `.prj` beside the file.
//!
//! The claimed size is checked against [`super::MAX_CELLS`] and against the file
//! length before anything is allocated, so a corrupt header cannot ask for
//! gigabytes.

use std::path::Path;

use super::{check_size, prj, Dem, DemError};

/// Reads an ESRI ASCII grid. Nodes are cell centres for `xllcorner`/`yllcorner`
/// (as GDAL reads them) and the given points for `xllcenter`/`yllcenter`.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let bytes = super::read_bytes(path)?;
    let crs = prj::crs_beside(path)?;
    parse(&path.display().to_string(), &bytes, crs)
}

/// Whitespace-separated tokens with their line numbers (1-based).
struct Tokens<'a> {
    s: &'a [u8],
    i: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next_token(&mut self) -> Option<(&'a [u8], usize)> {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            if self.s[self.i] == b'\n' {
                self.line += 1;
            }
            self.i += 1;
        }
        if self.i >= self.s.len() {
            return None;
        }
        let start = self.i;
        while self.i < self.s.len() && !self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
        Some((&self.s[start..self.i], self.line))
    }

    fn peek(&self) -> Option<&'a [u8]> {
        let mut t = Tokens {
            s: self.s,
            i: self.i,
            line: self.line,
        };
        t.next_token().map(|(tok, _)| tok)
    }
}

fn number(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

fn show(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(tok);
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.into_owned()
    }
}

#[derive(Default)]
struct Header {
    ncols: Option<usize>,
    nrows: Option<usize>,
    /// (value, is_centre)
    x: Option<(f64, bool)>,
    y: Option<(f64, bool)>,
    cellsize: Option<f64>,
    dx: Option<f64>,
    dy: Option<f64>,
    nodata: Option<f64>,
}

const KEYS: &str =
    "ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, cellsize (or dx and dy), NODATA_value";

fn count(path: &str, key: &str, v: f64, line: usize) -> Result<usize, DemError> {
    if !(v.is_finite() && v >= 1.0 && v.fract() == 0.0) {
        return Err(DemError::malformed(
            path,
            format!("header line {line}: {key} {v} must be a positive whole number"),
        ));
    }
    // Saturates for absurd values; check_size refuses them next.
    Ok(if v > usize::MAX as f64 {
        usize::MAX
    } else {
        v as usize
    })
}

fn parse_header(path: &str, t: &mut Tokens) -> Result<Header, DemError> {
    let mut h = Header::default();
    // The header ends at the first token that is a number.
    while let Some(tok) = t.peek() {
        if number(tok).is_some() {
            break;
        }
        let (key_tok, line) = t.next_token().unwrap_or((tok, t.line));
        let key = String::from_utf8_lossy(key_tok).to_ascii_lowercase();
        let known = matches!(
            key.as_str(),
            "ncols"
                | "nrows"
                | "xllcorner"
                | "xllcenter"
                | "yllcorner"
                | "yllcenter"
                | "cellsize"
                | "dx"
                | "dy"
                | "nodata_value"
                | "nodata"
        );
        if !known {
            return Err(DemError::malformed(
                path,
                format!(
                    "line {line}: unexpected {:?} where a header key or a number was expected; \
                     an ESRI ASCII grid header has {KEYS}",
                    show(key_tok)
                ),
            ));
        }
        let value = match t.next_token() {
            Some((v, _)) => number(v).ok_or_else(|| {
                DemError::malformed(
                    path,
                    format!(
                        "header line {line}: value {:?} of {key} is not a number",
                        show(v)
                    ),
                )
            })?,
            None => {
                return Err(DemError::malformed(
                    path,
                    format!("header line {line}: {key} has no value and no data follows"),
                ))
            }
        };
        let dup = match key.as_str() {
            "ncols" => h
                .ncols
                .replace(count(path, "ncols", value, line)?)
                .is_some(),
            "nrows" => h
                .nrows
                .replace(count(path, "nrows", value, line)?)
                .is_some(),
            "xllcorner" => h.x.replace((value, false)).is_some(),
            "xllcenter" => h.x.replace((value, true)).is_some(),
            "yllcorner" => h.y.replace((value, false)).is_some(),
            "yllcenter" => h.y.replace((value, true)).is_some(),
            "cellsize" => h.cellsize.replace(value).is_some(),
            "dx" => h.dx.replace(value).is_some(),
            "dy" => h.dy.replace(value).is_some(),
            _ => h.nodata.replace(value).is_some(),
        };
        if dup {
            return Err(DemError::malformed(
                path,
                format!("header line {line}: {key} (or its corner/center twin) is given twice"),
            ));
        }
    }
    Ok(h)
}

/// Parses the grid text; `path` is only used in messages.
pub fn parse(path: &str, bytes: &[u8], crs: crate::geo::crs::Crs) -> Result<Dem, DemError> {
    let mut t = Tokens {
        s: bytes,
        i: 0,
        line: 1,
    };
    let h = parse_header(path, &mut t)?;
    let missing = |k: &str| {
        DemError::malformed(
            path,
            format!("header has no {k}; an ESRI ASCII grid header needs {KEYS}"),
        )
    };
    let ncols = h.ncols.ok_or_else(|| missing("ncols"))?;
    let nrows = h.nrows.ok_or_else(|| missing("nrows"))?;
    let (x, x_centre) = h.x.ok_or_else(|| missing("xllcorner or xllcenter"))?;
    let (y, y_centre) = h.y.ok_or_else(|| missing("yllcorner or yllcenter"))?;
    let (dx, dy) = match (h.cellsize, h.dx, h.dy) {
        (Some(c), None, None) => (c, c),
        (None, Some(dx), Some(dy)) => (dx, dy),
        (None, None, None) => return Err(missing("cellsize")),
        _ => {
            return Err(DemError::malformed(
                path,
                "header must give either cellsize or both dx and dy",
            ))
        }
    };
    if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
        return Err(DemError::malformed(
            path,
            format!("cell size ({dx}, {dy}) must be positive; fix the cellsize line"),
        ));
    }
    if !(x.is_finite() && y.is_finite()) {
        return Err(DemError::malformed(path, "lower-left corner is not finite"));
    }
    check_size(path, ncols, nrows)?;
    let n = ncols * nrows;
    // Each value takes at least one character and one separator: a header that
    // claims more values than the file could hold is truncated, say so now.
    let rest = bytes.len() - t.i;
    if rest < (2 * n).saturating_sub(1) {
        return Err(DemError::malformed(
            path,
            format!(
                "header claims {ncols}×{nrows} = {n} values but only {rest} bytes of data follow; \
                 the file is truncated or ncols/nrows are wrong"
            ),
        ));
    }
    let nodata = h.nodata;
    let mut z = Vec::with_capacity(n);
    while z.len() < n {
        let k = z.len();
        let (row, col) = (k / ncols, k % ncols);
        let Some((tok, line)) = t.next_token() else {
            return Err(DemError::malformed(
                path,
                format!(
                    "truncated: {k} of {n} values ({ncols}×{nrows}), data ends at row {row}, column {col}; \
                     check ncols/nrows or re-export the grid"
                ),
            ));
        };
        let v = number(tok).ok_or_else(|| {
            DemError::malformed(
                path,
                format!(
                    "line {line}: value {:?} (row {row}, column {col}) is not a number; fix the cell \
                     or check that ncols/nrows match the data",
                    show(tok)
                ),
            )
        })?;
        let is_nodata = match nodata {
            Some(nd) if nd.is_nan() => v.is_nan(),
            Some(nd) => v == nd,
            None => false,
        };
        if is_nodata {
            z.push(f64::NAN);
        } else if !v.is_finite() {
            return Err(DemError::malformed(
                path,
                format!(
                    "line {line}: value {:?} at row {row}, column {col} is not finite and not the declared \
                     NODATA_value; declare it as NODATA_value or fix the cell",
                    show(tok)
                ),
            ));
        } else {
            z.push(v);
        }
    }
    if let Some((tok, line)) = t.next_token() {
        return Err(DemError::malformed(
            path,
            format!(
                "line {line}: extra data {:?} after the {ncols}×{nrows} values the header announces; \
                 check ncols/nrows",
                show(tok)
            ),
        ));
    }
    let x0 = if x_centre { x } else { x + dx / 2.0 };
    let y_south = if y_centre { y } else { y + dy / 2.0 };
    let y0 = y_south + (nrows - 1) as f64 * dy;
    Dem::new(path, crs, ncols, nrows, x0, y0, dx, dy, z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::crs::Crs;

    fn p(s: &str) -> Result<Dem, DemError> {
        parse("t.asc", s.as_bytes(), Crs::Local)
    }

    #[test]
    fn corner_and_centre() {
        let d = p("ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 -9999 6\n").unwrap();
        assert_eq!(
            (d.cols, d.rows, d.x0, d.y0, d.dx, d.dy),
            (3, 2, 105.0, 215.0, 10.0, 10.0)
        );
        assert_eq!(d.z[..3], [1.0, 2.0, 3.0]);
        assert!(d.z[4].is_nan());
        let d = p("NROWS 2 NCOLS 2 XLLCENTER 0 YLLCENTER 0 DX 1 DY 2 1 2 3 4").unwrap();
        assert_eq!((d.x0, d.y0, d.dx, d.dy), (0.0, 2.0, 1.0, 2.0));
    }

    #[test]
    fn huge_header_is_refused_before_allocating() {
        let e = p("ncols 1e9\nnrows 1e9\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2").unwrap_err();
        assert!(matches!(e, DemError::TooLarge { .. }), "{e}");
        let e =
            p("ncols 10000\nnrows 10000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2").unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
    }
}
