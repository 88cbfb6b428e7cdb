//! ESRI ASCII grids (`.asc`): a `key value` header, then `nrows × ncols`
//! numbers from the north row down, free-form whitespace. The CRS comes from an
//! optional `.prj` beside the file.
//!
//! The claimed size is checked against [`super::MAX_CELLS`] and against the file
//! length before anything is allocated, so a corrupt header cannot ask for
//! gigabytes.

use std::io::Read;
use std::path::Path;

use super::{check_size, prj, Dem, DemError, NodeRange};

/// Reads an ESRI ASCII grid. Nodes are cell centres for `xllcorner`/`yllcorner`
/// (as GDAL reads them) and the given points for `xllcenter`/`yllcenter`.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let (file, len, name) = open(path)?;
    let crs = prj::crs_beside(path)?;
    parse_from(&name, file, len, crs, None)
}

/// The node geometry of an ESRI ASCII grid, from its header alone.
pub fn read_grid(path: &Path) -> Result<super::Grid, DemError> {
    let (file, _, name) = open(path)?;
    let crs = prj::crs_beside(path)?;
    let mut t = Tokens::new(file, &name);
    let g = geometry(&name, &parse_header(&name, &mut t)?, crs)?;
    Ok(g.grid)
}

/// The nodes `range` of an ESRI ASCII grid, streamed: only the window's rows
/// and columns are kept, and reading stops after its last row (what follows is
/// not checked, as a whole read would).
pub fn read_window(path: &Path, range: NodeRange) -> Result<Dem, DemError> {
    let (file, len, name) = open(path)?;
    let crs = prj::crs_beside(path)?;
    parse_from(&name, file, len, crs, Some(range))
}

fn open(path: &Path) -> Result<(std::fs::File, u64, String), DemError> {
    let name = path.display().to_string();
    let io = |source| DemError::Io {
        path: name.clone(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    Ok((file, len, name))
}

/// Whitespace-separated tokens with their line numbers (1-based), read from a
/// stream in blocks so a large grid is never held whole.
struct Tokens<'p, R: Read> {
    r: R,
    path: &'p str,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    /// Bytes taken from the stream so far.
    taken: u64,
    line: usize,
    tok: Vec<u8>,
    /// Where the last read token ends in the stream.
    tok_end: u64,
    /// Where the last taken (not peeked) token ends.
    taken_end: u64,
    peeked: Option<(usize, u64)>,
    eof: bool,
}

impl<'p, R: Read> Tokens<'p, R> {
    fn new(r: R, path: &'p str) -> Self {
        Tokens {
            r,
            path,
            buf: vec![0; 1 << 16],
            pos: 0,
            end: 0,
            taken: 0,
            line: 1,
            tok: Vec::new(),
            tok_end: 0,
            taken_end: 0,
            peeked: None,
            eof: false,
        }
    }

    /// The next byte, None at the end.
    fn byte(&mut self) -> Result<Option<u8>, DemError> {
        if self.pos == self.end {
            if self.eof {
                return Ok(None);
            }
            let n = loop {
                match self.r.read(&mut self.buf) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(source) => {
                        return Err(DemError::Io {
                            path: self.path.to_string(),
                            source,
                        })
                    }
                }
            };
            if n == 0 {
                self.eof = true;
                return Ok(None);
            }
            (self.pos, self.end) = (0, n);
        }
        let b = self.buf[self.pos];
        self.pos += 1;
        self.taken += 1;
        Ok(Some(b))
    }

    /// Reads the next token into `self.tok`; its line, or None at the end.
    fn advance(&mut self) -> Result<Option<usize>, DemError> {
        self.tok.clear();
        let first = loop {
            match self.byte()? {
                None => return Ok(None),
                Some(b'\n') => self.line += 1,
                Some(b) if b.is_ascii_whitespace() => {}
                Some(b) => break b,
            }
        };
        let line = self.line;
        self.tok.push(first);
        loop {
            match self.byte()? {
                None => {
                    self.tok_end = self.taken;
                    break;
                }
                Some(b) if b.is_ascii_whitespace() => {
                    self.tok_end = self.taken - 1;
                    if b == b'\n' {
                        self.line += 1;
                    }
                    break;
                }
                Some(b) => self.tok.push(b),
            }
        }
        Ok(Some(line))
    }

    /// The next token (in `self.tok`) and its line.
    fn next_token(&mut self) -> Result<Option<usize>, DemError> {
        let line = match self.peeked.take() {
            Some((line, end)) => {
                self.taken_end = end;
                Some(line)
            }
            None => {
                let line = self.advance()?;
                self.taken_end = self.tok_end;
                line
            }
        };
        Ok(line)
    }

    /// Looks at the next token (left in `self.tok`) without taking it.
    fn peek(&mut self) -> Result<Option<usize>, DemError> {
        if self.peeked.is_none() {
            self.peeked = self.advance()?.map(|line| (line, self.tok_end));
        }
        Ok(self.peeked.map(|(line, _)| line))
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

fn parse_header<R: Read>(path: &str, t: &mut Tokens<R>) -> Result<Header, DemError> {
    let mut h = Header::default();
    // The header ends at the first token that is a number.
    while let Some(line) = t.peek()? {
        if number(&t.tok).is_some() {
            break;
        }
        t.next_token()?;
        let key_tok = std::mem::take(&mut t.tok);
        let key = String::from_utf8_lossy(&key_tok).to_ascii_lowercase();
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
                    show(&key_tok)
                ),
            ));
        }
        let value = match t.next_token()? {
            Some(_) => number(&t.tok).ok_or_else(|| {
                DemError::malformed(
                    path,
                    format!(
                        "header line {line}: value {:?} of {key} is not a number",
                        show(&t.tok)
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

/// The header checked: the node geometry and the nodata value.
struct Geometry {
    grid: super::Grid,
    nodata: Option<f64>,
}

fn geometry(path: &str, h: &Header, crs: crate::geo::crs::Crs) -> Result<Geometry, DemError> {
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
    let x0 = if x_centre { x } else { x + dx / 2.0 };
    let y_south = if y_centre { y } else { y + dy / 2.0 };
    let y0 = y_south + (nrows - 1) as f64 * dy;
    Ok(Geometry {
        grid: super::Grid {
            crs,
            cols: ncols,
            rows: nrows,
            x0,
            y0,
            dx,
            dy,
        },
        nodata: h.nodata,
    })
}

/// Parses the grid text; `path` is only used in messages.
pub fn parse(path: &str, bytes: &[u8], crs: crate::geo::crs::Crs) -> Result<Dem, DemError> {
    parse_from(path, bytes, bytes.len() as u64, crs, None)
}

/// Parses a grid of `len` bytes from `r`, keeping only the nodes `window` if
/// given (then reading stops after the window's last row).
fn parse_from<R: Read>(
    path: &str,
    r: R,
    len: u64,
    crs: crate::geo::crs::Crs,
    window: Option<NodeRange>,
) -> Result<Dem, DemError> {
    let mut t = Tokens::new(r, path);
    let h = parse_header(path, &mut t)?;
    let Geometry { grid, nodata } = geometry(path, &h, crs)?;
    let (ncols, nrows) = (grid.cols, grid.rows);
    let n = ncols * nrows;
    // Each value takes at least one character and one separator: a header that
    // claims more values than the file could hold is truncated, say so now.
    let rest = len.saturating_sub(t.taken_end);
    if rest < (2 * n as u64).saturating_sub(1) {
        return Err(DemError::malformed(
            path,
            format!(
                "header claims {ncols}×{nrows} = {n} values but only {rest} bytes of data follow; \
                 the file is truncated or ncols/nrows are wrong"
            ),
        ));
    }
    let w = match window {
        Some(w) => NodeRange {
            c0: w.c0,
            r0: w.r0,
            c1: w.c1.min(ncols),
            r1: w.r1.min(nrows),
        },
        None => NodeRange {
            c0: 0,
            r0: 0,
            c1: ncols,
            r1: nrows,
        },
    };
    if w.c1 <= w.c0 + 1 || w.r1 <= w.r0 + 1 {
        return Err(DemError::malformed(
            path,
            format!(
                "window [{},{})×[{},{}) leaves fewer than 2×2 nodes",
                w.c0, w.c1, w.r0, w.r1
            ),
        ));
    }
    let last = w.r1 * ncols;
    let mut z = Vec::with_capacity((w.c1 - w.c0) * (w.r1 - w.r0));
    for k in 0..last {
        let (row, col) = (k / ncols, k % ncols);
        let Some(line) = t.next_token()? else {
            return Err(DemError::malformed(
                path,
                format!(
                    "truncated: {k} of {n} values ({ncols}×{nrows}), data ends at row {row}, column {col}; \
                     check ncols/nrows or re-export the grid"
                ),
            ));
        };
        let v = number(&t.tok).ok_or_else(|| {
            DemError::malformed(
                path,
                format!(
                    "line {line}: value {:?} (row {row}, column {col}) is not a number; fix the cell \
                     or check that ncols/nrows match the data",
                    show(&t.tok)
                ),
            )
        })?;
        let is_nodata = match nodata {
            Some(nd) if nd.is_nan() => v.is_nan(),
            Some(nd) => v == nd,
            None => false,
        };
        if !is_nodata && !v.is_finite() {
            return Err(DemError::malformed(
                path,
                format!(
                    "line {line}: value {:?} at row {row}, column {col} is not finite and not the declared \
                     NODATA_value; declare it as NODATA_value or fix the cell",
                    show(&t.tok)
                ),
            ));
        }
        if row >= w.r0 && col >= w.c0 && col < w.c1 {
            z.push(if is_nodata { f64::NAN } else { v });
        }
    }
    if window.is_none() {
        if let Some(line) = t.next_token()? {
            return Err(DemError::malformed(
                path,
                format!(
                    "line {line}: extra data {:?} after the {ncols}×{nrows} values the header announces; \
                     check ncols/nrows",
                    show(&t.tok)
                ),
            ));
        }
    }
    let (cols, rows) = (w.c1 - w.c0, w.r1 - w.r0);
    let mut dem = Dem::new(
        path,
        grid.crs,
        cols,
        rows,
        grid.x0 + w.c0 as f64 * grid.dx,
        grid.y0 - w.r0 as f64 * grid.dy,
        grid.dx,
        grid.dy,
        z,
    )?;
    if window.is_some() {
        dem.window = Some(super::Window {
            file_size: [ncols, nrows],
            offset: [w.c0, w.r0],
        });
    }
    Ok(dem)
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
    fn window_is_the_crop_and_stops_after_its_last_row() {
        // 5×4 grid; the last row is garbage, which a window above it never reads.
        let text =
            "ncols 5\nnrows 4\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n\
                    1 2 3 4 5\n6 -9999 8 9 10\n11 12 13 14 15\nx x x x x\n";
        let w = NodeRange {
            c0: 1,
            r0: 1,
            c1: 4,
            r1: 3,
        };
        let d = parse_from(
            "t.asc",
            text.as_bytes(),
            text.len() as u64,
            Crs::Local,
            Some(w),
        )
        .unwrap();
        assert_eq!((d.cols, d.rows, d.x0, d.y0), (3, 2, 115.0, 225.0));
        assert!(d.z[0].is_nan());
        assert_eq!(d.z[1..], [8.0, 9.0, 12.0, 13.0, 14.0]);
        assert_eq!(
            d.window,
            Some(crate::dem::Window {
                file_size: [5, 4],
                offset: [1, 1]
            })
        );
        // The whole read does meet the garbage, and the same window of a clean
        // grid equals the whole read cropped.
        assert!(p(text).unwrap_err().to_string().contains("not a number"));
        let clean = text.replace("x x x x x", "16 17 18 19 20");
        let full = p(&clean).unwrap().crop(1, 1, 4, 3).unwrap();
        let win = parse_from(
            "t.asc",
            clean.as_bytes(),
            clean.len() as u64,
            Crs::Local,
            Some(w),
        )
        .unwrap();
        assert_eq!(
            (win.x0, win.y0, win.cols, win.rows),
            (full.x0, full.y0, full.cols, full.rows)
        );
        assert_eq!(format!("{:?}", win.z), format!("{:?}", full.z));
        // A token across the 64 KiB read blocks (bytes 65534..65538) is joined.
        let big = format!(
            "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n{}1.25 2 3 4",
            " ".repeat(65_483)
        );
        assert_eq!(p(&big).unwrap().z, [1.25, 2.0, 3.0, 4.0]);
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
