//! LiDAR point clouds (`.las`, `.laz`, read with the `las` crate and its
//! pure-Rust LAZ decoder) made into a [`Dem`] from their ground points.
//!
//! - **Which points:** ground (class 2), and for the legacy point formats 0–5
//!   also class 8 ("model key-point", a thinned ground set in LAS 1.1–1.3).
//!   Withheld points are dropped. A cloud with no such point is refused, with
//!   how to classify it (PDAL `filters.smrf`, LAStools `lasground`).
//! - **Gridding:** up to [`FIT_MAX_POINTS`] ground points go through the
//!   least-squares B-spline fit of the XYZ reader ([`super::fit`]), which
//!   interpolates sparse points smoothly. Beyond that the fit's control net is
//!   capped ([`super::fit::MAX_UNKNOWNS`]) and would smooth away what a dense
//!   cloud resolves, and its cost grows with every point, so the points are
//!   **binned** instead, streamed into a grid whose memory follows the window:
//!   each cell keeps the count, the sum of heights and the sum of the points'
//!   offsets from its centre. The cell starts at the file's mean point
//!   spacing (at least [`MIN_BIN_CELL`]) and doubles until the occupied cells
//!   hold two ground points on average. A node's height is the mean of its
//!   points, moved to the cell centre along the slope seen from the
//!   neighbouring cells (so a tilted plane is not biased by where in the cell
//!   its points fell). Cells without a ground point (a roof, a pond) are
//!   filled from the coarser levels (push-pull); those farther than
//!   [`MAX_FILL_M`] from any ground point stay nodata, so the planner refuses
//!   an area over a large void instead of flying over invented ground.
//! - **Window:** given an area's box, only points within
//!   [`super::xyz::WINDOW_MARGIN_M`] of it are kept, as for XYZ files.
//! - **CRS:** the header's WKT VLR (LAS 1.4), else its GeoTIFF GeoKeys VLR,
//!   else a `.prj` beside the file, else local. Heights are taken as metres;
//!   a vertical unit in feet (WKT `VERT_CS` unit, VerticalUnitsGeoKey) is
//!   converted, horizontal feet are refused.
//! - **Malformed files:** the header's counts and offsets, the LAZ chunk
//!   table's entry count and every layered LAZ chunk's layer sizes are checked
//!   against the file's size before the `las`/`laz` crates read them, since
//!   they allocate what the file claims before reading it (the `dem_las` fuzz
//!   target found 1.6 KB files costing 2–4 GB). The LAZ decoder's panics on
//!   damaged data are caught (`guarded`) and become errors naming the file.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use super::{check_size, fit, prj, xyz, Dem, DemError};
use crate::geo::crs::Crs;
use crate::progress::Stage;

/// The most ground points gridded by the least-squares fit: four per
/// coefficient of the largest control net it solves (its own aim).
pub const FIT_MAX_POINTS: usize = 4 * fit::MAX_UNKNOWNS;
/// The finest bin (metres, or 1e-5 degrees in a geographic CRS): what a
/// LiDAR DEM is delivered at; the planner needs no finer (docs/method.md).
pub const MIN_BIN_CELL: f64 = 1.0;
/// Cells farther than this (metres) from a ground point stay nodata.
pub const MAX_FILL_M: f64 = 30.0;
/// The most bins held at once (20 bytes each): the cell is doubled until the
/// grid fits.
const BIN_MAX_CELLS: usize = 8_000_000;
/// Passes of the slope correction of the bins' means.
const SLOPE_PASSES: usize = 6;
/// Bytes of point records decoded per read (the record length can reach
/// 64 KB with extra bytes, so a count of points alone could ask for gigabytes).
const CHUNK_BYTES: u64 = 4 << 20;
/// Coordinates beyond this are not a survey's (and would break cell indexing).
const MAX_COORD: f64 = 1e9;

/// How the ground points became a grid.
#[derive(Debug, Clone, PartialEq)]
pub enum Gridding {
    /// Least-squares fit of at most [`FIT_MAX_POINTS`] points.
    Fit(fit::FitStats),
    /// Binned at `cell`; `filled` nodes had no ground point and were
    /// interpolated, `nodata` were too far from one.
    Bin {
        cell: f64,
        filled: usize,
        nodata: usize,
    },
}

/// What a read kept and dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct LasStats {
    /// Points in the file.
    pub points: u64,
    /// Ground points in the file.
    pub ground: u64,
    /// Ground points gridded (those within the window, if any).
    pub kept: u64,
    /// Points of other classes, and withheld points, dropped.
    pub dropped: u64,
    pub gridding: Gridding,
}

/// Reads the whole cloud and grids its ground points.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    read_with_stats(path).map(|(d, _)| d)
}

/// As [`read`], also telling what was kept and how it was gridded.
pub fn read_with_stats(path: &Path) -> Result<(Dem, LasStats), DemError> {
    read_file(path, None)
}

/// Reads only the ground points within [`xyz::WINDOW_MARGIN_M`] of the box
/// `b` (`[xmin, ymin, xmax, ymax]`, in the cloud's CRS, which must not be
/// geographic) and grids them: memory follows the window, not the file. A box
/// that does not meet the cloud is an error naming both extents.
pub fn read_window(path: &Path, b: [f64; 4]) -> Result<Dem, DemError> {
    read_window_with_stats(path, b).map(|(d, _)| d)
}

/// As [`read_window`], also telling what was kept.
pub fn read_window_with_stats(path: &Path, b: [f64; 4]) -> Result<(Dem, LasStats), DemError> {
    read_file(path, Some(b))
}

/// The cloud's CRS from its header (or `.prj`) alone, to bring an area into
/// it before a windowed read.
pub fn read_crs(path: &Path) -> Result<Crs, DemError> {
    let name = path.display().to_string();
    let (file, len) = open_file(path, &name)?;
    let reader = open(BufReader::new(file), len, &name)?;
    Ok(file_crs(path, reader.header(), &name)?.0)
}

/// Parses a LAS/LAZ file held in memory (the fuzz target); the CRS comes from
/// the header alone.
pub fn parse(bytes: &[u8], name: &str) -> Result<Dem, DemError> {
    let reader = open(
        std::io::Cursor::new(bytes.to_vec()),
        bytes.len() as u64,
        name,
    )?;
    let (crs, zf) = header_crs(reader.header(), name)?.unwrap_or((Crs::Local, 1.0));
    grid_cloud(reader, name, crs, zf, None).map(|(d, _)| d)
}

fn open_file(path: &Path, name: &str) -> Result<(File, u64), DemError> {
    let io = |source| DemError::Io {
        path: name.to_string(),
        source,
    };
    let file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    Ok((file, len))
}

fn read_file(path: &Path, b: Option<[f64; 4]>) -> Result<(Dem, LasStats), DemError> {
    let name = path.display().to_string();
    let (file, len) = open_file(path, &name)?;
    let reader = open(BufReader::with_capacity(1 << 20, file), len, &name)?;
    let (crs, zf) = file_crs(path, reader.header(), &name)?;
    if b.is_some() && crs.is_geographic() {
        return Err(DemError::malformed(
            &name,
            "a window is given in metres but the cloud is in longitude/latitude; read it whole",
        ));
    }
    grid_cloud(reader, &name, crs, zf, b)
}

fn bad(name: &str, msg: impl Into<String>) -> DemError {
    DemError::malformed(name, msg)
}

/// What to do about a file that is cut short or damaged.
const REPAIR: &str = "copy the file again, or check it with `lasinfo` or `pdal info`";

/// Checks the header's counts and offsets against the file's length, then
/// opens the `las` reader (which would otherwise allocate what a corrupt
/// header claims, or overflow computing the end of the points).
fn open<R: Read + Seek + Send + Sync + 'static>(
    mut r: R,
    len: u64,
    name: &str,
) -> Result<::las::Reader, DemError> {
    let raw = ::las::raw::Header::read_from(&mut r).map_err(|e| {
        bad(
            name,
            format!("is not a readable LAS/LAZ file ({e}); the header is {}", {
                if len < 227 {
                    format!("cut short ({len} bytes, a LAS header has at least 227)")
                } else {
                    "damaged".to_string()
                }
            }),
        )
    })?;
    // Where the `las` crate reads the VLRs from: right after the header it
    // read (whatever header_size says).
    let vlr_start = r.stream_position().map_err(|e| io_bad(name, e))?;
    let n = match (raw.number_of_point_records, &raw.large_file) {
        (0, Some(l)) => l.number_of_point_records,
        (n, _) => u64::from(n),
    };
    let rl = u64::from(raw.point_data_record_length);
    let off = u64::from(raw.offset_to_point_data);
    let compressed = raw.point_data_record_format & 0x80 != 0;
    for (axis, s, o) in [
        ("x", raw.x_scale_factor, raw.x_offset),
        ("y", raw.y_scale_factor, raw.y_offset),
        ("z", raw.z_scale_factor, raw.z_offset),
    ] {
        if !(s.is_finite() && s != 0.0 && o.is_finite()) {
            return Err(bad(
                name,
                format!(
                    "the header's {axis} scale {s} / offset {o} are not finite non-zero numbers; {REPAIR}"
                ),
            ));
        }
    }
    let b = [raw.min_x, raw.min_y, raw.max_x, raw.max_y];
    let valid =
        b.iter().all(|v| v.is_finite() && v.abs() < MAX_COORD) && b[0] <= b[2] && b[1] <= b[3];
    if n > 0 && !valid {
        return Err(bad(
            name,
            format!(
                "the header's bounds x {}…{}, y {}…{} are not a valid extent; {REPAIR} \
                 (`lasinfo -repair_bb` rewrites them)",
                b[0], b[2], b[1], b[3]
            ),
        ));
    }
    if off > len {
        return Err(bad(
            name,
            format!(
                "is truncated: its points start at byte {off} but it has {len} bytes; {REPAIR}"
            ),
        ));
    }
    if rl < 20 {
        return Err(bad(
            name,
            format!("point records of {rl} bytes are shorter than any LAS point format; {REPAIR}"),
        ));
    }
    let end = n.checked_mul(rl).and_then(|p| p.checked_add(off));
    match end {
        None => {
            return Err(bad(
                name,
                format!("the header claims {n} points, more than any file holds; {REPAIR}"),
            ))
        }
        Some(end) if !compressed && end > len => {
            return Err(bad(
                name,
                format!(
                    "is truncated: the header announces {n} points ({} bytes from byte {off}) but \
                     the file ends at byte {len}; {REPAIR}",
                    n * rl
                ),
            ))
        }
        _ => {}
    }
    if let Some(e) = &raw.evlr {
        if e.number_of_evlrs > 0 {
            let s = e.start_of_first_evlr;
            let ok = s.checked_add(60).is_some_and(|h| h <= len) && {
                r.seek(SeekFrom::Start(s + 20))
                    .map_err(|e| io_bad(name, e))?;
                let size = read_u64(&mut r).map_err(|e| io_bad(name, e))?;
                size <= len - s - 60
            };
            if !ok {
                return Err(bad(
                    name,
                    format!("its extended VLR at byte {s} runs past the end of the file ({len} bytes); {REPAIR}"),
                ));
            }
        }
    }
    if compressed {
        check_chunk_table(&mut r, off, len, name)?;
        let vlr = laszip_vlr(&mut r, &raw, vlr_start, len, name)?;
        check_layers(&mut r, &vlr, off, len, n, name)?;
    }
    r.seek(SeekFrom::Start(0)).map_err(|e| io_bad(name, e))?;
    guarded(|| ::las::Reader::new(r))
        .ok_or_else(|| corrupt(name, 0))?
        .map_err(|e| bad(name, format!("cannot be read as LAS/LAZ: {e}; {REPAIR}")))
}

thread_local! {
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, which decodes untrusted bytes, turning a panic into None. The
/// LAZ decoder asserts on symbols a damaged file can hold (laz 0.13,
/// `decoders.rs`); a user must get an error naming the file, not a panic. The
/// process's panic hook is wrapped once so that such a caught panic prints
/// nothing; any other panic is reported as before.
fn guarded<T>(f: impl FnOnce() -> T) -> Option<T> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                prev(info)
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was));
    r.ok()
}

fn corrupt(name: &str, read: u64) -> DemError {
    bad(
        name,
        format!(
            "is damaged: its compressed points cannot be decoded (after {read} points); {REPAIR}"
        ),
    )
}

fn io_bad(name: &str, e: std::io::Error) -> DemError {
    bad(name, format!("is damaged or cut short ({e}); {REPAIR}"))
}

fn read_u64<R: Read>(r: &mut R) -> std::io::Result<u64> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    Ok(u64::from_le_bytes(b))
}

/// The LAZ chunk table, as the `laz` crate finds it: its entry count must not
/// exceed the file's size (each chunk takes at least a byte), since the crate
/// reserves memory for that many entries up front.
fn check_chunk_table<R: Read + Seek>(
    r: &mut R,
    off: u64,
    len: u64,
    name: &str,
) -> Result<(), DemError> {
    let ioe = |e| io_bad(name, e);
    if off + 8 > len {
        return Err(bad(
            name,
            format!("is truncated: no LAZ data after byte {off}; {REPAIR}"),
        ));
    }
    r.seek(SeekFrom::Start(off)).map_err(ioe)?;
    let mut table = read_u64(r).map_err(ioe)? as i64;
    if table <= off as i64 {
        r.seek(SeekFrom::Start(len - 8)).map_err(ioe)?;
        table = read_u64(r).map_err(ioe)? as i64;
        if table <= off as i64 {
            return Ok(()); // no table: the crate reads the chunks in order or says so
        }
    }
    let t = table as u64;
    if t.checked_add(8).is_none_or(|e| e > len) {
        return Err(bad(
            name,
            format!("is truncated: its LAZ chunk table should be at byte {t} but the file has {len} bytes; {REPAIR}"),
        ));
    }
    r.seek(SeekFrom::Start(t + 4)).map_err(ioe)?;
    let mut c = [0u8; 4];
    r.read_exact(&mut c).map_err(ioe)?;
    let chunks = u64::from(u32::from_le_bytes(c));
    if chunks > len {
        return Err(bad(
            name,
            format!("its LAZ chunk table claims {chunks} chunks in {len} bytes; {REPAIR}"),
        ));
    }
    Ok(())
}

/// The LASzip VLR ("laszip encoded", 22204) among the header's VLRs, read
/// the way the `las` crate reads them; None if absent (the crate says so).
fn laszip_vlr<R: Read + Seek>(
    r: &mut R,
    raw: &::las::raw::Header,
    start: u64,
    len: u64,
    name: &str,
) -> Result<Option<Vec<u8>>, DemError> {
    let ioe = |e| io_bad(name, e);
    let mut pos = start;
    for _ in 0..raw.number_of_variable_length_records {
        if pos + 54 > len {
            break;
        }
        r.seek(SeekFrom::Start(pos)).map_err(ioe)?;
        let mut h = [0u8; 54];
        r.read_exact(&mut h).map_err(ioe)?;
        let user = &h[2..18];
        let id = u16::from_le_bytes([h[18], h[19]]);
        let size = u64::from(u16::from_le_bytes([h[20], h[21]]));
        if user.starts_with(b"laszip encoded") && id == 22204 {
            let mut d = vec![0u8; size as usize];
            r.read_exact(&mut d).map_err(ioe)?;
            return Ok(Some(d));
        }
        pos += 54 + size;
    }
    Ok(None)
}

/// Walks the chunks of a layered LAZ (point formats 6–10): each starts with
/// its first point raw, a count and the byte size of every layer, which the
/// `laz` crate allocates (zeroed) before reading. A size beyond the file's end
/// is a damaged file, refused here before it costs gigabytes.
fn check_layers<R: Read + Seek>(
    r: &mut R,
    vlr: &Option<Vec<u8>>,
    off: u64,
    len: u64,
    n: u64,
    name: &str,
) -> Result<(), DemError> {
    let Some(v) = vlr else { return Ok(()) };
    let u16_at = |o: usize| v.get(o..o + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
    let (Some(compressor), Some(items)) = (u16_at(0), u16_at(32)) else {
        return Ok(()); // too short: the crate refuses it
    };
    // The crate decodes layers when the first item's version is 3 or 4,
    // whatever the compressor field says.
    if !matches!(u16_at(38), Some(3 | 4)) {
        return Ok(()); // point-wise: no layers
    }
    let chunk = v
        .get(12..16)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .unwrap_or(0);
    let (mut raw_size, mut layers) = (0u64, 0u64);
    for k in 0..usize::from(items) {
        let (Some(t), Some(size)) = (u16_at(34 + 6 * k), u16_at(36 + 6 * k)) else {
            return Ok(());
        };
        raw_size += u64::from(size);
        layers += match t {
            10 => 9,      // Point14: xy/returns, z, class, flags, intensity, angle, user, source, time
            11 | 13 => 1, // RGB14, WavePacket14
            12 => 2,      // RGBNIR14: RGB and NIR
            14 => u64::from(size), // Byte14: one layer per extra byte
            _ => return Ok(()), // not a layered item: the crate refuses it
        };
    }
    // Point-wise (compressor 0 or 1): one chunk, no chunk-table offset first.
    let one_chunk = compressor <= 1;
    let ioe = |e| io_bad(name, e);
    let (mut pos, mut points) = (if one_chunk { off } else { off + 8 }, 0u64);
    while points < n {
        let head = pos + raw_size + 4 + 4 * layers;
        if head > len {
            return Err(bad(
                name,
                format!("is truncated: LAZ chunk at byte {pos} runs past the end ({len} bytes); {REPAIR}"),
            ));
        }
        r.seek(SeekFrom::Start(pos + raw_size)).map_err(ioe)?;
        let count = u64::from(u32::from_le_bytes({
            let mut b = [0u8; 4];
            r.read_exact(&mut b).map_err(ioe)?;
            b
        }));
        let mut sum = 0u64;
        for _ in 0..layers {
            let mut b = [0u8; 4];
            r.read_exact(&mut b).map_err(ioe)?;
            sum += u64::from(u32::from_le_bytes(b));
        }
        if head + sum > len {
            return Err(bad(
                name,
                format!(
                    "is damaged or cut short: the LAZ chunk at byte {pos} claims {sum} bytes of \
                     layers, past the end of the file ({len} bytes); {REPAIR}"
                ),
            ));
        }
        pos = head + sum;
        // Fixed-size chunks hold `chunk` points (the crate's count); variable
        // ones say how many.
        let step = if one_chunk {
            n
        } else if chunk == u32::MAX {
            count
        } else {
            u64::from(chunk)
        };
        if step == 0 {
            break;
        }
        points += step;
    }
    Ok(())
}

/// The CRS and vertical factor (to metres) of the cloud: its header's, else
/// the `.prj` beside it, else local.
fn file_crs(path: &Path, h: &::las::Header, name: &str) -> Result<(Crs, f64), DemError> {
    if let Some(c) = header_crs(h, name)? {
        return Ok(c);
    }
    let Some(p) = prj::prj_path(path) else {
        return Ok((Crs::Local, 1.0));
    };
    let crs = prj::read_prj(&p)?;
    let text = String::from_utf8_lossy(&super::read_bytes(&p)?).into_owned();
    let zf = wkt_units(&text, &p.display().to_string())?;
    Ok((crs, zf))
}

const PROJECTION: &str = "LASF_Projection";
const WKT_RECORD: u16 = 2112;
const GEOKEYS_RECORD: u16 = 34735;
const PROJ_LINEAR_UNITS: u16 = 3076;
const VERTICAL_UNITS: u16 = 4099;

/// The CRS the header's VLRs name, with the factor that brings its heights
/// to metres; None when it has neither a WKT nor a GeoKeys record.
fn header_crs(h: &::las::Header, name: &str) -> Result<Option<(Crs, f64)>, DemError> {
    let vlr = |id: u16| {
        h.all_vlrs()
            .find(|v| v.user_id == PROJECTION && v.record_id == id)
    };
    if let Some(v) = vlr(WKT_RECORD) {
        let text = String::from_utf8_lossy(&v.data);
        let text = text.trim_end_matches('\0');
        let crs = crate::geo::wkt::parse_wkt_crs(text).map_err(|e| {
            bad(
                name,
                format!(
                    "cannot tell the CRS from the WKT in its header: {e}; reproject the cloud to an \
                     EPSG CRS (e.g. `pdal translate in.laz out.laz reprojection \
                     --filters.reprojection.out_srs=EPSG:32611`)"
                ),
            )
        })?;
        return Ok(Some((crs, wkt_units(text, name)?)));
    }
    let Some(v) = vlr(GEOKEYS_RECORD) else {
        return Ok(None);
    };
    let keys: Vec<u16> = v
        .data
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect();
    let gk = super::geotiff::parse_geokeys(&keys).map_err(|e| {
        bad(
            name,
            format!("its GeoKeys VLR (LASF_Projection 34735): {e}"),
        )
    })?;
    let key = |k: u16| {
        keys.get(4..)
            .unwrap_or(&[])
            .chunks_exact(4)
            .take(usize::from(keys[3]))
            .find(|e| e[0] == k && e[1] == 0)
            .map(|e| e[3])
    };
    if let Some(u @ (9002 | 9003)) = key(PROJ_LINEAR_UNITS) {
        return Err(feet_refused(name, &format!("ProjLinearUnitsGeoKey {u}")));
    }
    let zf = match key(VERTICAL_UNITS) {
        None | Some(9001) => 1.0,
        Some(9002) => FOOT,
        Some(9003) => US_SURVEY_FOOT,
        Some(u) => {
            return Err(bad(
                name,
                format!(
                    "VerticalUnitsGeoKey is {u}, not metre (9001) or foot (9002, 9003); convert \
                     the heights to metres"
                ),
            ))
        }
    };
    Ok(Some((gk.crs, zf)))
}

const FOOT: f64 = 0.3048;
const US_SURVEY_FOOT: f64 = 1200.0 / 3937.0;

fn feet_refused(name: &str, what: &str) -> DemError {
    bad(
        name,
        format!(
            "its horizontal coordinates are in feet ({what}); terracover plans in metres: \
             reproject the cloud to a metric CRS such as UTM (e.g. `pdal translate in.laz out.laz \
             reprojection --filters.reprojection.out_srs=EPSG:32611`)"
        ),
    )
}

/// The factor that brings heights to metres from a WKT's units: the unit of
/// its vertical CRS (`VERT_CS`/`VERTCRS`, after the horizontal one in a
/// compound CRS), where one is in feet; a horizontal unit in feet is refused.
fn wkt_units(text: &str, name: &str) -> Result<f64, DemError> {
    let units = crate::geo::wkt::length_units(text)
        .map_err(|e| bad(name, format!("cannot read the units of its WKT: {e}")))?;
    let mut zf = 1.0;
    for u in units {
        let unit = u.name.to_ascii_lowercase();
        if !(unit.contains("foot") || unit.contains("feet") || unit.starts_with("ft")) {
            continue;
        }
        if !u.vertical {
            return Err(feet_refused(name, &format!("WKT unit \"{}\"", u.name)));
        }
        zf = u
            .to_metres
            .filter(|f| f.is_finite() && (0.29..0.32).contains(f))
            .ok_or_else(|| {
                bad(
                    name,
                    format!(
                        "its vertical unit \"{}\" has no conversion factor to metres near 0.3048; \
                         convert the heights to metres",
                        u.name
                    ),
                )
            })?;
    }
    Ok(zf)
}

/// The ground classes kept: 2, and for the legacy formats 8 (model key-point).
fn is_ground(class: u8, extended: bool) -> bool {
    class == 2 || (!extended && class == 8)
}

fn class_name(c: u8) -> &'static str {
    match c {
        0 => "never classified",
        1 => "unclassified",
        2 => "ground",
        3 => "low vegetation",
        4 => "medium vegetation",
        5 => "high vegetation",
        6 => "building",
        7 => "low noise",
        8 => "model key-point",
        9 => "water",
        17 => "bridge deck",
        18 => "high noise",
        _ => "other",
    }
}

/// Streams the points in chunks, keeping the ground points within the
/// window's margin, and grids them.
fn grid_cloud(
    mut reader: ::las::Reader,
    name: &str,
    crs: Crs,
    zf: f64,
    b: Option<[f64; 4]>,
) -> Result<(Dem, LasStats), DemError> {
    let h = reader.header().clone();
    let n = h.number_of_points();
    if n == 0 {
        return Err(bad(
            name,
            "holds no points; give a LAS/LAZ file with ground points",
        ));
    }
    let hb = h.bounds();
    let file_ext = [hb.min.x, hb.min.y, hb.max.x, hb.max.y];
    let keep = b.map(|b| {
        let m = xyz::WINDOW_MARGIN_M;
        [b[0] - m, b[1] - m, b[2] + m, b[3] + m]
    });
    let ext = match keep {
        None => file_ext,
        Some(k) => {
            let e = [
                k[0].max(file_ext[0]),
                k[1].max(file_ext[1]),
                k[2].min(file_ext[2]),
                k[3].min(file_ext[3]),
            ];
            if e[0] > e[2] || e[1] > e[3] {
                let b = b.unwrap_or(k);
                return Err(bad(
                    name,
                    format!(
                        "the area's box [{:.1}, {:.1}]–[{:.1}, {:.1}] lies outside the point \
                         cloud's extent [{:.1}, {:.1}]–[{:.1}, {:.1}] ({crs}); is this the cloud \
                         of that place, and the area in its CRS?",
                        b[0], b[1], b[2], b[3], file_ext[0], file_ext[1], file_ext[2], file_ext[3]
                    ),
                ));
            }
            e
        }
    };
    let geographic = crs.is_geographic();
    let min_cell = if geographic { 1e-5 } else { MIN_BIN_CELL };
    let spacing = ((file_ext[2] - file_ext[0]) * (file_ext[3] - file_ext[1]) / n as f64).sqrt();
    let mut cell = fit::nice_floor(spacing).max(min_cell);
    while Bins::count(ext, cell) > BIN_MAX_CELLS as f64 {
        cell *= 2.0;
    }
    let mut bins = Bins::new(ext, cell);
    let tol = [h.transforms().x.scale.abs(), h.transforms().y.scale.abs()];

    let extended = h.point_format().is_extended;
    let t = *h.transforms();
    let stage = Stage::new("read LAS points", n);
    let mut pd = ::las::PointDataBuilder::new().for_header(&h).build();
    let chunk = (CHUNK_BYTES / pd.record_len().max(1) as u64).max(1);
    let mut pts: Option<Vec<[f64; 3]>> = Some(Vec::new());
    let (mut ground, mut kept) = (0u64, 0u64);
    let mut classes = [0u64; 256];
    let mut read = 0u64;
    while read < n {
        let got = guarded(|| reader.fill_points(chunk.min(n - read), &mut pd))
            .ok_or_else(|| corrupt(name, read))?
            .map_err(|e| {
                bad(
                    name,
                    format!(
                        "is damaged or cut short after {read} of the {n} points its header \
                         announces ({e}); {REPAIR}"
                    ),
                )
            })?;
        if got == 0 {
            return Err(bad(
                name,
                format!("ends after {read} of the {n} points its header announces; {REPAIR}"),
            ));
        }
        let rl = pd.record_len();
        for rec in pd.raw_bytes().chunks_exact(rl) {
            let i32_at =
                |o: usize| i32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
            let (class, held) = if extended {
                (rec[16], rec[15] & 0x04 != 0)
            } else {
                (rec[15] & 0x1f, rec[15] & 0x80 != 0)
            };
            classes[usize::from(class)] += 1;
            if held || !is_ground(class, extended) {
                continue;
            }
            ground += 1;
            let (x, y) = (t.x.direct(i32_at(0)), t.y.direct(i32_at(4)));
            let z = t.z.direct(i32_at(8)) * zf;
            if !(x >= file_ext[0] - tol[0]
                && x <= file_ext[2] + tol[0]
                && y >= file_ext[1] - tol[1]
                && y <= file_ext[3] + tol[1])
            {
                return Err(bad(
                    name,
                    format!(
                        "point {} at ({x}, {y}) lies outside the header's bounds \
                         [{}, {}]–[{}, {}]: the header is wrong; rewrite it (`lasinfo -repair_bb`, \
                         or `pdal translate`)",
                        read + 1,
                        file_ext[0],
                        file_ext[1],
                        file_ext[2],
                        file_ext[3]
                    ),
                ));
            }
            if !z.is_finite() {
                return Err(bad(
                    name,
                    format!("point {} has no finite height", read + 1),
                ));
            }
            if !(x >= ext[0] && x <= ext[2] && y >= ext[1] && y <= ext[3]) {
                continue;
            }
            kept += 1;
            bins.add(x, y, z);
            if let Some(p) = &mut pts {
                if p.len() < FIT_MAX_POINTS {
                    p.push([x, y, z]);
                } else {
                    pts = None; // binned: the points are not needed
                }
            }
        }
        read += got;
        stage.set(read);
    }
    drop(stage);
    let dropped = n - ground;
    if kept == 0 {
        return Err(no_ground(name, n, ground, &classes, extended, b.is_some()));
    }
    let (dem, gridding) = match pts {
        Some(p) => {
            let (d, s) = fit::fit_points(name, &p, None, crs)?;
            (d, Gridding::Fit(s))
        }
        None => {
            while bins.mean_per_occupied() < 2.0 && bins.cols >= 4 && bins.rows >= 4 {
                bins = bins.coarsen();
            }
            let cell = bins.cell;
            let max_fill = if geographic {
                MAX_FILL_M * 1e-5
            } else {
                MAX_FILL_M
            };
            let (d, filled, nodata) = bins.into_dem(name, crs, max_fill)?;
            (
                d,
                Gridding::Bin {
                    cell,
                    filled,
                    nodata,
                },
            )
        }
    };
    Ok((
        dem,
        LasStats {
            points: n,
            ground,
            kept,
            dropped,
            gridding,
        },
    ))
}

/// No ground point (in the window): what the cloud holds and how to fix it.
fn no_ground(
    name: &str,
    n: u64,
    ground: u64,
    classes: &[u64; 256],
    extended: bool,
    windowed: bool,
) -> DemError {
    if windowed && ground > 0 {
        return bad(
            name,
            format!(
                "none of its {ground} ground points lies within {:.0} m of the area; is this the \
                 cloud of that place, and the area in its CRS?",
                xyz::WINDOW_MARGIN_M
            ),
        );
    }
    let mut held: Vec<(usize, u64)> = classes
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, k)| k > 0)
        .collect();
    held.sort_by_key(|&(_, k)| std::cmp::Reverse(k));
    let list = held
        .iter()
        .take(5)
        .map(|&(c, k)| format!("class {c} ({}) × {k}", class_name(c as u8)))
        .collect::<Vec<_>>()
        .join(", ");
    let which = if extended {
        "ground (class 2)"
    } else {
        "ground (class 2, or 8 model key-point)"
    };
    bad(
        name,
        format!(
            "none of its {n} points is classified {which} (it holds {list}); classify the \
             ground first (PDAL: `pdal translate in.laz ground.laz smrf`, LAStools: `lasground`), \
             or, if every point is bare ground, set class 2 (`pdal translate in.laz ground.laz \
             assign --filters.assign.value=\"Classification = 2\"`)"
        ),
    )
}

/// Ground points binned on a grid aligned to multiples of `cell`; column 0
/// is the west, row 0 the south. Per cell: the count, the sum of heights and
/// the sum of the points' offsets from the cell's centre.
struct Bins {
    /// South-west corner of cell (0, 0), a multiple of `cell`.
    x0: f64,
    y0: f64,
    cell: f64,
    cols: usize,
    rows: usize,
    n: Vec<u32>,
    sz: Vec<f64>,
    sx: Vec<f32>,
    sy: Vec<f32>,
}

impl Bins {
    /// Cells of a grid of `cell` over `ext` (as f64, so a huge count does not overflow).
    fn count(ext: [f64; 4], cell: f64) -> f64 {
        (((ext[2] - ext[0]) / cell).floor() + 2.0) * (((ext[3] - ext[1]) / cell).floor() + 2.0)
    }

    fn new(ext: [f64; 4], cell: f64) -> Bins {
        let x0 = (ext[0] / cell).floor() * cell;
        let y0 = (ext[1] / cell).floor() * cell;
        // A point on the east or north edge goes into the last cell, not a new one.
        let cols = (((ext[2] - x0) / cell).ceil() as usize).max(1);
        let rows = (((ext[3] - y0) / cell).ceil() as usize).max(1);
        let k = cols * rows;
        Bins {
            x0,
            y0,
            cell,
            cols,
            rows,
            n: vec![0; k],
            sz: vec![0.0; k],
            sx: vec![0.0; k],
            sy: vec![0.0; k],
        }
    }

    fn add(&mut self, x: f64, y: f64, z: f64) {
        let fx = (x - self.x0) / self.cell;
        let fy = (y - self.y0) / self.cell;
        let c = (fx.floor().max(0.0) as usize).min(self.cols - 1);
        let r = (fy.floor().max(0.0) as usize).min(self.rows - 1);
        let i = r * self.cols + c;
        self.n[i] += 1;
        self.sz[i] += z;
        self.sx[i] += ((fx - c as f64 - 0.5) * self.cell) as f32;
        self.sy[i] += ((fy - r as f64 - 0.5) * self.cell) as f32;
    }

    fn mean_per_occupied(&self) -> f64 {
        let occ = self.n.iter().filter(|&&k| k > 0).count();
        let tot: u64 = self.n.iter().map(|&k| u64::from(k)).sum();
        tot as f64 / occ.max(1) as f64
    }

    /// The same points on cells twice as large (still aligned to their multiples).
    fn coarsen(&self) -> Bins {
        let cell = 2.0 * self.cell;
        let kx = ((self.x0 / self.cell).round() as i64).rem_euclid(2) as usize;
        let ky = ((self.y0 / self.cell).round() as i64).rem_euclid(2) as usize;
        let cols = (self.cols - 1 + kx) / 2 + 1;
        let rows = (self.rows - 1 + ky) / 2 + 1;
        let x0 = self.x0 - kx as f64 * self.cell;
        let y0 = self.y0 - ky as f64 * self.cell;
        let mut out = Bins {
            x0,
            y0,
            cell,
            cols,
            rows,
            n: vec![0; cols * rows],
            sz: vec![0.0; cols * rows],
            sx: vec![0.0; cols * rows],
            sy: vec![0.0; cols * rows],
        };
        for r in 0..self.rows {
            for c in 0..self.cols {
                let i = r * self.cols + c;
                let k = self.n[i];
                if k == 0 {
                    continue;
                }
                let (pc, pr) = ((c + kx) / 2, (r + ky) / 2);
                let j = pr * cols + pc;
                // Child centre minus parent centre: ±cell/4 of the new cell.
                let dx = (((c + kx) % 2) as f64 - 0.5) * self.cell;
                let dy = (((r + ky) % 2) as f64 - 0.5) * self.cell;
                out.n[j] += k;
                out.sz[j] += self.sz[i];
                out.sx[j] += self.sx[i] + (f64::from(k) * dx) as f32;
                out.sy[j] += self.sy[i] + (f64::from(k) * dy) as f32;
            }
        }
        out
    }

    /// The DEM over the occupied cells' extent: nodes at the cell centres,
    /// each the mean of its points moved to the centre along the local
    /// slope; empty cells filled, or nodata beyond `max_fill`. Also the
    /// counts of filled and nodata nodes.
    fn into_dem(
        self,
        name: &str,
        crs: Crs,
        max_fill: f64,
    ) -> Result<(Dem, usize, usize), DemError> {
        let (mut c0, mut c1, mut r0, mut r1) = (usize::MAX, 0, usize::MAX, 0);
        for r in 0..self.rows {
            for c in 0..self.cols {
                if self.n[r * self.cols + c] > 0 {
                    (c0, c1, r0, r1) = (c0.min(c), c1.max(c), r0.min(r), r1.max(r));
                }
            }
        }
        let (cols, rows) = (c1 + 1 - c0, r1 + 1 - r0);
        check_size(name, cols, rows)?;
        let src = |c: usize, r: usize| (r + r0) * self.cols + c + c0;
        let h = self.cell;
        // Per node (south row first): the mean height and the mean offset of
        // the points from the centre; NaN where empty.
        let mut mean = vec![f64::NAN; cols * rows];
        let mut off = vec![[0.0; 2]; cols * rows];
        for r in 0..rows {
            for c in 0..cols {
                let i = src(c, r);
                if self.n[i] > 0 {
                    let k = f64::from(self.n[i]);
                    mean[r * cols + c] = self.sz[i] / k;
                    off[r * cols + c] = [f64::from(self.sx[i]) / k, f64::from(self.sy[i]) / k];
                }
            }
        }
        // Slope along one axis from the neighbours (central where both exist).
        let slope = |a: f64, m: f64, b: f64| match (a.is_nan(), b.is_nan()) {
            (false, false) => (b - a) / (2.0 * h),
            (false, true) => (m - a) / h,
            (true, false) => (b - m) / h,
            (true, true) => 0.0,
        };
        // Each mean moved to its centre along the slope of the neighbours;
        // again with the slope of the moved neighbours, whose own offsets
        // then no longer tilt it (each pass about halves the error).
        let mut est = mean.clone();
        for _ in 0..SLOPE_PASSES {
            let prev = est.clone();
            let at = |c: usize, r: usize, dc: isize, dr: isize| {
                let (cc, rr) = (c as isize + dc, r as isize + dr);
                if cc < 0 || rr < 0 || cc as usize >= cols || rr as usize >= rows {
                    f64::NAN
                } else {
                    prev[rr as usize * cols + cc as usize]
                }
            };
            for r in 0..rows {
                for c in 0..cols {
                    let k = r * cols + c;
                    if mean[k].is_nan() {
                        continue;
                    }
                    let gx = slope(at(c, r, -1, 0), prev[k], at(c, r, 1, 0));
                    let gy = slope(at(c, r, 0, -1), prev[k], at(c, r, 0, 1));
                    est[k] = mean[k] - gx * off[k][0] - gy * off[k][1];
                }
            }
        }
        // Row 0 of the DEM is the north.
        let mut z = vec![f64::NAN; cols * rows];
        for r in 0..rows {
            z[(rows - 1 - r) * cols..(rows - r) * cols]
                .copy_from_slice(&est[r * cols..(r + 1) * cols]);
        }
        let empty: Vec<bool> = z.iter().map(|v| v.is_nan()).collect();
        fill_voids(&mut z, cols, rows);
        let dist = distance_to_data(&empty, cols, rows);
        let holes: Vec<usize> = (0..z.len())
            .filter(|&k| empty[k] && f64::from(dist[k]) * h <= max_fill)
            .collect();
        relax(&mut z, cols, rows, &holes);
        let (filled, mut nodata) = (holes.len(), 0);
        for (k, v) in z.iter_mut().enumerate() {
            if empty[k] && f64::from(dist[k]) * h > max_fill {
                *v = f64::NAN;
                nodata += 1;
            }
        }
        let x0 = self.x0 + (c0 as f64 + 0.5) * h;
        let y0 = self.y0 + (r1 as f64 + 0.5) * h;
        let dem = Dem::new(name, crs, cols, rows, x0, y0, h, h, z)?;
        Ok((dem, filled, nodata))
    }
}

/// Fills NaN cells by push-pull: each is the bilinear blend of the grid at
/// half the resolution (averaged from the valid cells, and filled the same
/// way), so a void takes a smooth surface from its rim at any size.
fn fill_voids(z: &mut [f64], cols: usize, rows: usize) {
    if !z.iter().any(|v| v.is_nan()) || z.iter().all(|v| v.is_nan()) {
        return;
    }
    let (cc, cr) = (cols.div_ceil(2), rows.div_ceil(2));
    let mut coarse = vec![f64::NAN; cc * cr];
    for r in 0..cr {
        for c in 0..cc {
            let (mut s, mut k) = (0.0, 0);
            for (dc, dr) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (fc, fr) = (2 * c + dc, 2 * r + dr);
                if fc < cols && fr < rows {
                    let v = z[fr * cols + fc];
                    if !v.is_nan() {
                        s += v;
                        k += 1;
                    }
                }
            }
            if k > 0 {
                coarse[r * cc + c] = s / f64::from(k);
            }
        }
    }
    fill_voids(&mut coarse, cc, cr);
    let at = |c: usize, r: usize| coarse[r.min(cr - 1) * cc + c.min(cc - 1)];
    for r in 0..rows {
        for c in 0..cols {
            if !z[r * cols + c].is_nan() {
                continue;
            }
            // This cell's centre in the coarse grid's index space.
            let u = ((c as f64 + 0.5) / 2.0 - 0.5).max(0.0);
            let v = ((r as f64 + 0.5) / 2.0 - 0.5).max(0.0);
            let (i, j) = (u.floor() as usize, v.floor() as usize);
            let (fu, fv) = (u - i as f64, v - j as f64);
            z[r * cols + c] = (1.0 - fv) * ((1.0 - fu) * at(i, j) + fu * at(i + 1, j))
                + fv * ((1.0 - fu) * at(i, j + 1) + fu * at(i + 1, j + 1));
        }
    }
}

/// Gauss-Seidel sweeps of the discrete Laplace equation over the filled
/// cells `holes` (the others stay): push-pull's blocky blend becomes the
/// smooth membrane over the void, which reproduces a plane exactly. The
/// sweeps stop when the largest change is below 0.1 mm, or after 200.
fn relax(z: &mut [f64], cols: usize, rows: usize, holes: &[usize]) {
    for _ in 0..200 {
        let mut change = 0.0f64;
        for &k in holes {
            let (c, r) = (k % cols, k / cols);
            let (mut s, mut n) = (0.0, 0.0);
            for (ok, j) in [
                (c > 0, k.wrapping_sub(1)),
                (c + 1 < cols, k + 1),
                (r > 0, k.wrapping_sub(cols)),
                (r + 1 < rows, k + cols),
            ] {
                if ok && !z[j].is_nan() {
                    s += z[j];
                    n += 1.0;
                }
            }
            if n > 0.0 {
                let v = s / n;
                change = change.max((v - z[k]).abs());
                z[k] = v;
            }
        }
        if change < 1e-4 {
            break;
        }
    }
}

/// Distance in cells from each cell to the nearest non-empty one (a two-pass
/// chamfer with steps 1 and √2, within 8 % of Euclidean).
fn distance_to_data(empty: &[bool], cols: usize, rows: usize) -> Vec<f32> {
    let mut d: Vec<f32> = empty
        .iter()
        .map(|&e| if e { f32::INFINITY } else { 0.0 })
        .collect();
    let s2 = std::f32::consts::SQRT_2;
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            let mut v = d[i];
            if c > 0 {
                v = v.min(d[i - 1] + 1.0);
            }
            if r > 0 {
                v = v.min(d[i - cols] + 1.0);
                if c > 0 {
                    v = v.min(d[i - cols - 1] + s2);
                }
                if c + 1 < cols {
                    v = v.min(d[i - cols + 1] + s2);
                }
            }
            d[i] = v;
        }
    }
    for r in (0..rows).rev() {
        for c in (0..cols).rev() {
            let i = r * cols + c;
            let mut v = d[i];
            if c + 1 < cols {
                v = v.min(d[i + 1] + 1.0);
            }
            if r + 1 < rows {
                v = v.min(d[i + cols] + 1.0);
                if c + 1 < cols {
                    v = v.min(d[i + cols + 1] + s2);
                }
                if c > 0 {
                    v = v.min(d[i + cols - 1] + s2);
                }
            }
            d[i] = v;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wkt_vertical_feet_are_converted_and_horizontal_feet_refused() {
        let compound = r#"COMPD_CS["x",PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84",UNIT["degree",0.0174532925199433]],UNIT["metre",1],AUTHORITY["EPSG","32611"]],VERT_CS["NAVD88 height (ftUS)",VERT_DATUM["North American Vertical Datum 1988",2005],UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]]]]"#;
        let f = wkt_units(compound, "t").unwrap();
        assert!((f - US_SURVEY_FOOT).abs() < 1e-12, "{f}");
        let metric = r#"PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84",UNIT["degree",0.0174532925199433]],UNIT["metre",1]]"#;
        assert_eq!(wkt_units(metric, "t").unwrap(), 1.0);
        let feet = r#"PROJCS["NAD83 / California zone 5 (ftUS)",GEOGCS["NAD83",UNIT["degree",0.0174532925199433]],UNIT["US survey foot",0.304800609601219]]"#;
        let e = wkt_units(feet, "t").unwrap_err().to_string();
        assert!(e.contains("feet") && e.contains("reproject"), "{e}");
    }

    #[test]
    fn binning_a_plane_is_exact_at_the_centres() {
        // Points at uneven places in their cells: the slope correction puts
        // the mean back at the centre.
        let mut b = Bins::new([0.0, 0.0, 40.0, 40.0], 4.0);
        let f = |x: f64, y: f64| 100.0 + 0.3 * x - 0.2 * y;
        for i in 0..200 {
            for j in 0..200 {
                let (x, y) = (
                    i as f64 * 0.2 + 0.03,
                    j as f64 * 0.2 + 0.17 * ((i % 3) as f64),
                );
                if x <= 40.0 && y <= 40.0 {
                    b.add(x, y, f(x, y));
                }
            }
        }
        let (d, filled, nodata) = b.into_dem("t", Crs::Local, 30.0).unwrap();
        assert_eq!((filled, nodata), (0, 0));
        for r in 0..d.rows {
            for c in 0..d.cols {
                let [x, y] = d.node_xy(c, r);
                assert!(
                    (d.at(c, r) - f(x, y)).abs() < 1e-3,
                    "({c},{r}) {} vs {}",
                    d.at(c, r),
                    f(x, y)
                );
            }
        }
    }

    #[test]
    fn coarsening_keeps_the_sums_and_the_centres() {
        let mut b = Bins::new([3.0, 5.0, 20.0, 17.0], 1.0);
        for i in 0..170 {
            for j in 0..120 {
                let (x, y) = (3.0 + i as f64 * 0.1, 5.0 + j as f64 * 0.1);
                b.add(x, y, x + 2.0 * y);
            }
        }
        let c = b.coarsen();
        assert_eq!(c.cell, 2.0);
        assert_eq!(c.x0 % 2.0, 0.0);
        assert_eq!(c.n.iter().map(|&k| u64::from(k)).sum::<u64>(), 170 * 120);
        let (d, _, _) = c.into_dem("t", Crs::Local, 30.0).unwrap();
        for r in 0..d.rows {
            for c in 0..d.cols {
                let [x, y] = d.node_xy(c, r);
                assert!(
                    (d.at(c, r) - (x + 2.0 * y)).abs() < 1e-3,
                    "({c},{r}) of {}x{} at ({x},{y}): {} vs {}",
                    d.cols,
                    d.rows,
                    d.at(c, r),
                    x + 2.0 * y
                );
            }
        }
    }

    #[test]
    fn voids_are_filled_near_data_and_left_far_from_it() {
        let mut b = Bins::new([0.0, 0.0, 100.0, 10.0], 1.0);
        for i in 0..100 {
            for j in 0..10 {
                // A 6 m gap at x 20–26 and a 60 m one at x 30–90.
                let x = i as f64 + 0.5;
                if (20.0..26.0).contains(&x) || (30.0..90.0).contains(&x) {
                    continue;
                }
                b.add(x, j as f64 + 0.5, 50.0);
            }
        }
        let (d, filled, nodata) = b.into_dem("t", Crs::Local, 10.0).unwrap();
        assert!(d.z.iter().all(|v| v.is_nan() || (v - 50.0).abs() < 1e-9));
        assert!((d.at(22, 5) - 50.0).abs() < 1e-9);
        assert!(d.at(60, 5).is_nan());
        assert_eq!(filled + nodata, 66 * 10);
        assert!(nodata > 30 * 10, "{nodata}");
    }
}
