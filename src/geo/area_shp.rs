//! Survey areas from ESRI shapefiles: the Polygon, PolygonZ and PolygonM
//! records of a `.shp` (z and m are dropped), in the CRS its `.prj` names.
//!
//! Each record (a feature) holds one or more rings. Per the shapefile spec
//! an outer ring winds clockwise and a hole counter-clockwise; a hole belongs
//! to the smallest outer ring of its record that holds it. Every outer ring is
//! a part of the region, so several records are several areas in one plan.
//! As GDAL and pyshp do, a record of counter-clockwise rings only is taken
//! as outer rings wound the wrong way, and a hole in no outer ring of its
//! record as an area of its own.
//!
//! The records are walked here, one after another from the `.shp` alone, so
//! the `.shx` index is not needed; the shapefile crate decodes each record.
//! The `.dbf`'s attributes are not used; its record count is checked against
//! the `.shp`'s. Records are numbered from 0, as QGIS and ogrinfo number
//! features.

use std::io::Cursor;
use std::path::Path;

use shapefile::{ReadableShape, Shape};

use super::area_file::{Raw, RawPart, MAX_BYTES, MAX_VERTICES};
use super::polygon::shoelace2;
use super::wkt::parse_wkt_crs;
use super::{sidecar, Crs, GeoError};

/// The file header's size, and where the records start.
const HEADER: usize = 100;
/// The longest `.prj` read: a WKT CRS is a few KB.
const MAX_PRJ_BYTES: u64 = 1 << 20;

/// Why a `.shp`'s bytes hold no usable survey area; the reader names the file.
#[derive(Debug, thiserror::Error)]
pub(crate) enum ShpError {
    #[error("{0} bytes: too short for a shapefile, whose header alone is 100 bytes (the file is truncated or not a .shp)")]
    Short(usize),
    #[error("not an ESRI shapefile (file code {0}, where a .shp has 9994)")]
    FileCode(i32),
    #[error("the header declares {declared} bytes but the file holds {actual}: it is truncated; copy it again")]
    Truncated { declared: u64, actual: usize },
    #[error("record {i} is cut off at byte {at} (it needs {need} bytes, {left} are left): the file is truncated or corrupt; copy it again")]
    RecordCut {
        i: usize,
        at: usize,
        need: u64,
        left: usize,
    },
    #[error("{what}; a survey area needs a shapefile of polygons (Polygon, PolygonZ or PolygonM): e.g. in QGIS, Vector › Geometry Tools › Lines to Polygons for a closed boundary line, or draw the area as a polygon layer")]
    NotPolygons { what: String },
    #[error("record {i} is a {ty} in a {header} shapefile: the file is corrupt")]
    MixedTypes {
        i: usize,
        ty: String,
        header: String,
    },
    #[error("record {i}: {msg}: the record is corrupt")]
    Corrupt { i: usize, msg: String },
    #[error("record {i}, ring {k}, vertex {v} is ({x}, {y}): not a finite coordinate")]
    NonFinite {
        i: usize,
        k: usize,
        v: usize,
        x: f64,
        y: f64,
    },
    #[error(
        "more than {MAX_VERTICES} vertices; a survey boundary needs far fewer: simplify it \
         (e.g. ogr2ogr -simplify, or QGIS Simplify) and try again"
    )]
    TooManyVertices,
    #[error("it holds no polygon ({records} records{nulls}): an empty shapefile; draw the area in it or export the layer again")]
    Empty { records: usize, nulls: String },
}

/// The rings of a `.shp` sorted into parts, each ring named by its record
/// and its place in it.
pub(crate) struct ShpRings {
    pub parts: Vec<RawPart>,
    pub names: Vec<(String, Vec<String>)>,
    pub records: usize,
    pub notes: Vec<String>,
}

fn type_name(code: i32) -> String {
    match code {
        0 => "Null".into(),
        1 => "Point".into(),
        3 => "PolyLine".into(),
        5 => "Polygon".into(),
        8 => "MultiPoint".into(),
        11 => "PointZ".into(),
        13 => "PolyLineZ".into(),
        15 => "PolygonZ".into(),
        18 => "MultiPointZ".into(),
        21 => "PointM".into(),
        23 => "PolyLineM".into(),
        25 => "PolygonM".into(),
        31 => "MultiPatch".into(),
        c => format!("shape type {c}"),
    }
}

fn is_polygon(code: i32) -> bool {
    matches!(code, 5 | 15 | 25)
}

fn be_i32(b: &[u8], at: usize) -> i32 {
    i32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn le_i32(b: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Parses the bytes of a `.shp` into parts and holes (coordinates as in the
/// file). Never panics: every length is checked before it is used.
pub(crate) fn parse_shp(b: &[u8]) -> Result<ShpRings, ShpError> {
    if b.len() < HEADER {
        return Err(ShpError::Short(b.len()));
    }
    let code = be_i32(b, 0);
    if code != 9994 {
        return Err(ShpError::FileCode(code));
    }
    // The file length is in 16-bit words; bytes past it are ignored.
    let declared = u64::from(be_i32(b, 24).max(0) as u32) * 2;
    if declared > b.len() as u64 {
        return Err(ShpError::Truncated {
            declared,
            actual: b.len(),
        });
    }
    let end = (declared as usize).max(HEADER);
    let header_type = le_i32(b, 32);
    if header_type != 0 && !is_polygon(header_type) {
        return Err(ShpError::NotPolygons {
            what: format!("it holds {} shapes", type_name(header_type)),
        });
    }
    let mut pos = HEADER;
    let mut i = 0usize;
    let mut count = 0usize;
    let mut nulls = 0usize;
    let mut out = ShpRings {
        parts: Vec::new(),
        names: Vec::new(),
        records: 0,
        notes: Vec::new(),
    };
    while pos < end {
        if end - pos < 8 {
            return Err(ShpError::RecordCut {
                i,
                at: pos,
                need: 8,
                left: end - pos,
            });
        }
        let words = be_i32(b, pos + 4);
        if words < 2 {
            return Err(ShpError::Corrupt {
                i,
                msg: format!("its content length is {words} words, too short for a shape type"),
            });
        }
        let len = words as u64 * 2;
        let start = pos + 8;
        if len > (end - start) as u64 {
            return Err(ShpError::RecordCut {
                i,
                at: pos,
                need: len + 8,
                left: end - pos,
            });
        }
        let content = &b[start..start + len as usize];
        pos = start + len as usize;
        let ty = le_i32(content, 0);
        if ty == 0 {
            // A null shape: a feature without geometry (e.g. deleted).
            nulls += 1;
            i += 1;
            continue;
        }
        if !is_polygon(ty) {
            if header_type == 0 {
                return Err(ShpError::NotPolygons {
                    what: format!("record {i} is a {}", type_name(ty)),
                });
            }
            return Err(ShpError::MixedTypes {
                i,
                ty: type_name(ty),
                header: type_name(header_type),
            });
        }
        // Check the counts against the record's length before the decoder
        // reserves memory for them (a crafted count would ask for gigabytes).
        if content.len() < 44 {
            return Err(ShpError::Corrupt {
                i,
                msg: format!(
                    "{} bytes, shorter than a polygon's 44-byte head",
                    content.len()
                ),
            });
        }
        let (np, nv) = (le_i32(content, 36), le_i32(content, 40));
        let need = 44 + 4 * i64::from(np) + 16 * i64::from(nv);
        if np < 1 || nv < 0 || need > content.len() as i64 {
            return Err(ShpError::Corrupt {
                i,
                msg: format!(
                    "it declares {np} rings and {nv} vertices, which do not fit its {} bytes",
                    content.len()
                ),
            });
        }
        let first = le_i32(content, 44);
        if first != 0 {
            return Err(ShpError::Corrupt {
                i,
                msg: format!("its first ring starts at vertex {first}, not 0"),
            });
        }
        count += nv as usize;
        if count > MAX_VERTICES {
            return Err(ShpError::TooManyVertices);
        }
        let shape =
            Shape::read_from(&mut Cursor::new(content), content.len() as i32).map_err(|e| {
                ShpError::Corrupt {
                    i,
                    msg: format!("{e:?}"),
                }
            })?;
        let rings: Vec<Vec<[f64; 2]>> = match shape {
            Shape::Polygon(p) => p
                .into_inner()
                .into_iter()
                .map(|r| r.into_inner().iter().map(|q| [q.x, q.y]).collect())
                .collect(),
            Shape::PolygonZ(p) => p
                .into_inner()
                .into_iter()
                .map(|r| r.into_inner().iter().map(|q| [q.x, q.y]).collect())
                .collect(),
            Shape::PolygonM(p) => p
                .into_inner()
                .into_iter()
                .map(|r| r.into_inner().iter().map(|q| [q.x, q.y]).collect())
                .collect(),
            other => {
                return Err(ShpError::Corrupt {
                    i,
                    msg: format!("decoded as {}", other.shapetype()),
                })
            }
        };
        add_record(i, rings, &mut out)?;
        i += 1;
    }
    out.records = i;
    if out.parts.is_empty() {
        return Err(ShpError::Empty {
            records: i,
            nulls: if nulls > 0 {
                format!(", {nulls} of them null shapes")
            } else {
                String::new()
            },
        });
    }
    Ok(out)
}

/// Sorts record `i`'s rings into outer rings and holes by their winding.
fn add_record(i: usize, rings: Vec<Vec<[f64; 2]>>, out: &mut ShpRings) -> Result<(), ShpError> {
    for (k, r) in rings.iter().enumerate() {
        if let Some((v, q)) = r
            .iter()
            .enumerate()
            .find(|(_, q)| !(q[0].is_finite() && q[1].is_finite()))
        {
            return Err(ShpError::NonFinite {
                i,
                k,
                v,
                x: q[0],
                y: q[1],
            });
        }
    }
    let area2: Vec<f64> = rings.iter().map(|r| shoelace2(r)).collect();
    // Clockwise is outer; a zero-area ring is kept as outer, and refused
    // with its name when it is made a polygon.
    let all_ccw = area2.iter().all(|&a| a > 0.0);
    let is_outer = |k: usize| all_ccw || area2[k] <= 0.0;
    let outers: Vec<usize> = (0..rings.len()).filter(|&k| is_outer(k)).collect();
    let first_part = out.parts.len();
    for &k in &outers {
        out.parts.push((rings[k].clone(), Vec::new()));
        out.names
            .push((format!("record {i}, ring {k}"), Vec::new()));
    }
    for k in (0..rings.len()).filter(|&k| !is_outer(k)) {
        let q = rings[k][0];
        let home = outers
            .iter()
            .enumerate()
            .filter(|(_, &o)| super::zone_geom::contains(&rings[o], q))
            .min_by(|a, b| area2[*a.1].abs().total_cmp(&area2[*b.1].abs()))
            .map(|(n, _)| first_part + n);
        match home {
            Some(p) => {
                out.parts[p].1.push(rings[k].clone());
                out.names[p]
                    .1
                    .push(format!("record {i}, ring {k} (a hole)"));
            }
            None => {
                out.notes.push(format!(
                    "record {i}, ring {k} winds counter-clockwise (a hole) but lies in no outer ring of its record: it is taken as an area of its own, as GDAL and pyshp take it"
                ));
                out.parts.push((rings[k].clone(), Vec::new()));
                out.names
                    .push((format!("record {i}, ring {k}"), Vec::new()));
            }
        }
    }
    Ok(())
}

fn read_bounded(path: &Path, max: u64, what: &str) -> Result<Vec<u8>, GeoError> {
    let io = |source| GeoError::Io {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > max {
        return Err(GeoError::BadArea {
            path: Some(path.display().to_string()),
            msg: format!(
                "{what} is {} KiB; a survey area's is far smaller (limit {} KiB)",
                meta.len() >> 10,
                max >> 10
            ),
        });
    }
    std::fs::read(path).map_err(io)
}

/// Reads the shapefile at `path` (the `.shp`; `.prj` and `.dbf` beside it)
/// into [`Raw`] rings in the CRS of its `.prj`, or in `target` without one
/// (then a note says so, as it does for a missing `.shx` or `.dbf`).
pub(crate) fn read_shapefile(path: &Path, target: &Crs) -> Result<(Raw, Vec<String>), GeoError> {
    let name = path.display().to_string();
    let bytes = read_bounded(path, MAX_BYTES, "the .shp")?;
    let prj = match sidecar(path, "prj") {
        Some(p) => {
            let raw = read_bounded(&p, MAX_PRJ_BYTES, "the .prj")?;
            Some((p, String::from_utf8_lossy(&raw).into_owned()))
        }
        None => None,
    };
    let (raw, mut notes) = shp_raw(
        &bytes,
        prj.as_ref().map(|(p, t)| (p.as_path(), t.as_str())),
        &name,
        target,
    )?;
    let mut missing: Vec<String> = Vec::new();
    for ext in ["shx", "dbf"] {
        if sidecar(path, ext).is_none() {
            missing.push(path.with_extension(ext).display().to_string());
        }
    }
    if let Some(dbf) = sidecar(path, "dbf") {
        // The record count is at byte 4 of the .dbf header.
        let head = std::fs::File::open(&dbf).and_then(|f| {
            use std::io::Read;
            let mut h = [0u8; 8];
            f.take(8).read_exact(&mut h).map(|_| h)
        });
        match head {
            Ok(h) => {
                let n = u32::from_le_bytes([h[4], h[5], h[6], h[7]]) as usize;
                if n != raw.records {
                    notes.push(format!(
                        "{} has {n} record(s) but {name} has {}: the two are not from the same export; the shapes are read from the .shp",
                        dbf.display(),
                        raw.records
                    ));
                }
            }
            Err(e) => notes.push(format!(
                "cannot read {} ({e}); its attributes are not needed, the shapes are read from the .shp",
                dbf.display()
            )),
        }
    }
    if !missing.is_empty() {
        notes.push(format!(
            "no {} beside {name}: not needed to read the shapes, which come from the .shp alone (other GIS tools need them)",
            missing.join(" or ")
        ));
    }
    Ok((raw.raw, notes))
}

/// What [`shp_raw`] gives: the rings and the record count.
pub(crate) struct ShpRaw {
    pub raw: Raw,
    pub records: usize,
}

/// The rings of `.shp` bytes and the CRS of its `.prj` text (`prj`: its path,
/// for messages, and text); `name` names the `.shp` in messages.
pub(crate) fn shp_raw(
    bytes: &[u8],
    prj: Option<(&Path, &str)>,
    name: &str,
    target: &Crs,
) -> Result<(ShpRaw, Vec<String>), GeoError> {
    let bad = |msg: String| GeoError::BadArea {
        path: Some(name.to_string()),
        msg,
    };
    let rings = parse_shp(bytes).map_err(|e| bad(e.to_string()))?;
    let mut notes = rings.notes;
    let crs = match prj {
        Some((p, text)) => {
            let crs = parse_wkt_crs(text).map_err(|e| {
                bad(format!(
                    "its {} names no CRS terracover can read ({e}); reproject the shapefile to WGS 84 or the DEM's UTM zone (e.g. ogr2ogr -t_srs EPSG:4326 out.shp in.shp)",
                    p.display()
                ))
            })?;
            match crs {
                // A local frame: the coordinates are the DEM's own, as a CSV's.
                Crs::Local => {
                    notes.push(format!(
                        "{} names a local frame: the coordinates of {name} are taken to be in the DEM's CRS ({target})",
                        p.display()
                    ));
                    None
                }
                c => {
                    if let Err(e) = c.proj_string() {
                        return Err(bad(format!(
                            "its {} names {c}, which terracover cannot transform ({e}); reproject the shapefile to WGS 84 or the DEM's UTM zone (e.g. ogr2ogr -t_srs EPSG:4326 out.shp in.shp)",
                            p.display()
                        )));
                    }
                    Some(c)
                }
            }
        }
        None => {
            notes.push(format!(
                "{name} has no .prj beside it: its coordinates are taken to be in the DEM's CRS ({target}), as a CSV's are"
            ));
            None
        }
    };
    if crs.is_none() && target.utm_zone().is_some() {
        // UTM eastings are 100–900 km; a boundary within ±180, ±90 is lon/lat.
        let mut outer = rings.parts.iter().flat_map(|(o, _)| o);
        let first = outer.clone().next().copied();
        let lonlat = outer.all(|q| q[0].abs() <= 180.0 && q[1].abs() <= 90.0);
        if let Some(q) = first.filter(|_| lonlat) {
            return Err(bad(format!(
                "its coordinates look like longitude/latitude (vertex 0 is ({}, {})), but it has no .prj to say so, and the DEM's CRS is {target}: put the shapefile's .prj beside it (WGS 84: GEOGCS[\"WGS 84\", …])",
                q[0], q[1]
            )));
        }
    }
    Ok((
        ShpRaw {
            raw: Raw {
                crs,
                parts: rings.parts,
                blocks: Vec::new(),
                names: rings.names,
            },
            records: rings.records,
        },
        notes,
    ))
}
