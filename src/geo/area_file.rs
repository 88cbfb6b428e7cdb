//! Reading survey areas: GeoJSON, KML, CSV, ESRI shapefiles.
//!
//! GeoJSON (RFC 7946) and KML are WGS 84 lon/lat by definition and are
//! transformed into the DEM's CRS; a legacy GeoJSON `crs` member overrides
//! that. A shapefile is in the CRS its `.prj` names ([`super::area_shp`]).
//! CSV holds x, y already in the DEM's CRS, which is also the only way
//! to give an area for a DEM without a CRS. Every error names the file.

use std::path::Path;

use serde_json::Value;

use super::area_shp;
use super::crs::Transformer;
use super::{Crs, GeoError, Part, Polygon, Region};

/// Survey-area files are small; anything bigger is almost surely the wrong file.
pub const MAX_BYTES: u64 = 64 << 20;
/// The most vertices a survey area may have. Counted while parsing, so a file
/// of 10⁸ vertices is refused before they are stored. The bound is set by the
/// planner, not the reader: the convex decomposition (geo::decompose) took
/// 8 s on a 1000-vertex circle and over 100 s on 3000 vertices (debug build,
/// docs/reliability.md), and a survey boundary needs far fewer.
pub const MAX_VERTICES: usize = 1_000;
/// XML nodes a KML may hold (roxmltree's own limit): bounds the parse's memory
/// (~100 bytes a node) whatever the file's shape.
pub const MAX_KML_NODES: u32 = 1_000_000;

const WGS84: Crs = Crs::Epsg(4326);

/// The area formats by extension, for messages.
const EXTENSIONS: &str =
    "use .geojson/.json, .kml, .shp (with its .prj), or .csv/.txt (x,y in the DEM's CRS)";

/// What is wrong inside a survey-area file; the reader names the file
/// ([`GeoError::BadArea`]). The CSV and legacy-`crs` cases are also the
/// no-fly reader's.
#[derive(Debug, thiserror::Error)]
pub(crate) enum AreaFileError {
    #[error("unknown extension {0:?}; {EXTENSIONS}")]
    Extension(String),
    #[error(
        "more than {MAX_VERTICES} vertices; a survey boundary needs far fewer: simplify it \
         (e.g. ogr2ogr -simplify, or QGIS Simplify) and try again"
    )]
    TooManyVertices,
    #[error(
        "the coordinates are in {0} but the DEM has no CRS, so they cannot be placed on it; \
         give the area as a CSV of x,y in the DEM's own frame (or a DEM with a CRS)"
    )]
    NoTargetCrs(Crs),
    #[error("cannot go from {src} to {target}: {reason}")]
    Transformer {
        src: Crs,
        target: Crs,
        reason: Box<GeoError>,
    },
    #[error("vertex {i}: {reason}")]
    Vertex { i: usize, reason: Box<GeoError> },
    // GeoJSON
    #[error("not valid JSON: {0}")]
    Json(serde_json::Error),
    #[error("the Polygon{of}'s \"coordinates\" is not an array of rings")]
    RingsNotArray { of: String },
    #[error("the Polygon{of} has no rings")]
    NoRings { of: String },
    #[error("{what} is not an array of positions")]
    RingNotArray { what: String },
    #[error("position {i} of {what} is not [x, y] numbers: {value}")]
    Position {
        i: usize,
        what: String,
        value: Value,
    },
    #[error("unsupported \"crs\" member {0}; only {{\"type\": \"name\", \"properties\": {{\"name\": \"EPSG:…\"}}}} is understood")]
    CrsMember(Value),
    #[error("cannot read an EPSG code from crs name {0:?}")]
    CrsName(String),
    #[error("the {0} has no \"coordinates\"")]
    NoCoordinates(String),
    #[error("the MultiPolygon's \"coordinates\" is not an array of polygons")]
    MultiNotArray,
    #[error("{0} holds a MultiPolygon of no parts")]
    EmptyMulti(String),
    #[error("the Feature has no geometry")]
    NoGeometry,
    #[error("the FeatureCollection has no \"features\" array")]
    NoFeatures,
    #[error("no Polygon feature in the FeatureCollection (geometries: {0})")]
    NoPolygonFeature(String),
    #[error("no Polygon in the GeometryCollection")]
    NoPolygonGeometry,
    #[error("{0} is not a GeoJSON object (no \"type\")")]
    NoType(String),
    #[error("{what} is a {ty}, not a Polygon")]
    NotPolygon { what: String, ty: String },
    // KML
    #[error(
        "more than {MAX_KML_NODES} XML nodes; a survey area's KML is far smaller: export \
         only the area's polygon"
    )]
    TooManyNodes,
    #[error("not valid XML: {0}")]
    Xml(roxmltree::Error),
    #[error("no <Polygon> in the KML (a path or points cannot be surveyed as an area)")]
    NoKmlPolygon,
    #[error("the <Polygon>{of} has no outerBoundaryIs/LinearRing/coordinates")]
    NoOuterBoundary { of: String },
    #[error("innerBoundaryIs {h}{of} has no LinearRing/coordinates")]
    NoInnerRing { h: usize, of: String },
    #[error("<coordinates> at line {line}, tuple {i}: {tuple:?} is not lon,lat[,alt]")]
    Tuple { line: u32, i: usize, tuple: String },
    // CSV
    #[error("no vertices (expected lines of x, y in the DEM's CRS)")]
    NoVertices,
    #[error("line {line}: cannot read two numbers x, y from {text:?}")]
    CsvLine { line: usize, text: String },
}

/// Reads a survey polygon from `path` and returns it in `target` (the DEM's
/// planning CRS). The format is chosen by extension: `.geojson`/`.json`,
/// `.kml`, `.shp`, `.csv`/`.txt`. An area with holes or several parts is
/// refused here; [`read_region`] takes them.
pub fn read_area(path: &Path, target: &Crs) -> Result<Polygon, GeoError> {
    simple(read_region(path, target)?, &path.display().to_string())
}

/// Reads a survey region (parts with holes) from `path`, in `target`.
pub fn read_region(path: &Path, target: &Crs) -> Result<Region, GeoError> {
    read_region_noted(path, target).map(|(r, _)| r)
}

/// [`read_region`], with notes on how the file was read that the user should
/// see (a shapefile without a `.prj` taken in the DEM's CRS, a missing
/// `.shx`/`.dbf`, a ring wound the wrong way): warnings, not errors.
pub fn read_region_noted(path: &Path, target: &Crs) -> Result<(Region, Vec<String>), GeoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let bad = |msg: String| GeoError::BadArea {
        path: Some(path.display().to_string()),
        msg,
    };
    let name = path.display().to_string();
    match ext.as_str() {
        "shp" => {
            let (raw, notes) = area_shp::read_shapefile(path, target)?;
            Ok((region_of(raw, &name, target)?, notes))
        }
        "geojson" | "json" | "kml" | "csv" | "txt" => {
            let text = read_text(path)?;
            Ok((parse_region(&text, &ext, &name, target)?, Vec::new()))
        }
        // A shapefile's sidecars: the .shp is what holds the shapes.
        "shx" | "dbf" | "prj" | "cpg" | "sbn" | "sbx" => Err(bad(format!(
            "a .{ext} is one of a shapefile's sidecar files; give its .shp ({}) instead",
            path.with_extension("shp").display()
        ))),
        _ => Err(bad(AreaFileError::Extension(ext).to_string())),
    }
}

/// The region of a shapefile given as the bytes of its `.shp` and the text
/// of its `.prj` (None: in `target`, as a CSV); `name` names the `.shp` in
/// messages. What [`read_region`] does for a `.shp` path, less the sidecar
/// files' checks.
pub fn parse_shp_region(
    shp: &[u8],
    prj: Option<&str>,
    name: &str,
    target: &Crs,
) -> Result<Region, GeoError> {
    let prj_path = Path::new(name).with_extension("prj");
    let (raw, _) = area_shp::shp_raw(shp, prj.map(|t| (prj_path.as_path(), t)), name, target)?;
    region_of(raw.raw, name, target)
}

/// Parses survey-area text in the format of extension `ext` (`geojson`/`json`,
/// `kml`, `csv`/`txt`) and returns it in `target`; `name` names it in messages.
/// Refuses holes and several parts (see [`parse_region`]).
pub fn parse_area(text: &str, ext: &str, name: &str, target: &Crs) -> Result<Polygon, GeoError> {
    simple(parse_region(text, ext, name, target)?, name)
}

fn simple(r: Region, name: &str) -> Result<Polygon, GeoError> {
    if r.is_simple() {
        return r
            .parts
            .into_iter()
            .next()
            .map(|p| p.outer)
            .ok_or_else(|| GeoError::BadArea {
                path: Some(name.to_string()),
                msg: "no polygon".into(),
            });
    }
    Err(GeoError::BadArea {
        path: Some(name.to_string()),
        msg: format!(
            "{} parts and {} holes, where one polygon without holes is needed here",
            r.parts.len(),
            r.parts.iter().map(|p| p.holes.len()).sum::<usize>()
        ),
    })
}

/// [`parse_area`] for regions: GeoJSON Polygon holes, MultiPolygon and
/// collections of polygons; KML innerBoundaryIs and every <Polygon> (e.g.
/// in a MultiGeometry); CSV blocks separated by blank lines (the first an
/// outer ring, each later one a hole of the part it starts in, else a new
/// part). Validated by [`Region::new`]; every error names the file.
pub fn parse_region(text: &str, ext: &str, name: &str, target: &Crs) -> Result<Region, GeoError> {
    let bad = |msg: String| GeoError::BadArea {
        path: Some(name.to_string()),
        msg,
    };
    let raw = match ext {
        "geojson" | "json" => parse_geojson(text),
        "kml" => parse_kml(text),
        "csv" | "txt" => parse_csv(text).map(|blocks| Raw {
            crs: None,
            parts: Vec::new(),
            blocks,
            names: Vec::new(),
        }),
        _ => Err(AreaFileError::Extension(ext.to_string())),
    }
    .map_err(|e| bad(e.to_string()))?;
    region_of(raw, name, target)
}

/// Rings as read into a validated region in `target`; messages name `name`.
fn region_of(raw: Raw, name: &str, target: &Crs) -> Result<Region, GeoError> {
    let bad = |msg: String| GeoError::BadArea {
        path: Some(name.to_string()),
        msg,
    };
    let with = |e: GeoError| e.with_path(Path::new(name));
    // CSV is in the target CRS; GeoJSON/KML in lon/lat unless a crs member says otherwise.
    let ring = |pts: Vec<[f64; 2]>, what: &str| -> Result<Polygon, GeoError> {
        let pts = match &raw.crs {
            None => pts,
            Some(src) => reproject(&pts, src, target).map_err(|m| bad(format!("{what}: {m}")))?,
        };
        Polygon::new(pts).map_err(|e| match e {
            GeoError::BadArea { msg, .. } if what != "the area" => bad(format!("{what}: {msg}")),
            e => with(e),
        })
    };
    let several = raw.parts.len() + raw.blocks.len() > 1;
    if !raw.blocks.is_empty() {
        let rings = raw
            .blocks
            .into_iter()
            .enumerate()
            .map(|(i, b)| {
                let what = if several {
                    format!("block {i} (rings counted from 0, separated by blank lines)")
                } else {
                    "the area".to_string()
                };
                ring(b, &what)
            })
            .collect::<Result<Vec<_>, _>>()?;
        return Region::from_rings(rings).map_err(with);
    }
    let np = raw.parts.len();
    let names = raw.names;
    let mut parts = Vec::with_capacity(np);
    for (p, (outer, holes)) in raw.parts.into_iter().enumerate() {
        let of = if np > 1 {
            format!(" of part {p}")
        } else {
            String::new()
        };
        let named = names.get(p);
        let what = match named {
            Some((n, _)) => n.clone(),
            None if np > 1 || !holes.is_empty() => format!("the outer ring{of}"),
            None => "the area".to_string(),
        };
        let outer = ring(outer, &what)?;
        let holes = holes
            .into_iter()
            .enumerate()
            .map(|(h, pts)| {
                let what = named
                    .and_then(|(_, hs)| hs.get(h).cloned())
                    .unwrap_or_else(|| format!("hole {h}{of}"));
                ring(pts, &what)
            })
            .collect::<Result<Vec<_>, _>>()?;
        parts.push(Part { outer, holes });
    }
    Region::new(parts).map_err(|e| match e {
        // The region names parts and holes by position; say where they are.
        GeoError::BadArea { msg, .. } if !names.is_empty() => {
            bad(format!("{msg} ({})", legend(&names)))
        }
        e => with(e),
    })
}

/// Where the parts and holes of a region are in the file: "part 0 is record
/// 0, ring 0; its hole 0 is record 0, ring 1; …" (the first 12).
fn legend(names: &[(String, Vec<String>)]) -> String {
    let mut out = Vec::new();
    for (p, (outer, holes)) in names.iter().enumerate() {
        out.push(format!("part {p} is {outer}"));
        for (h, n) in holes.iter().enumerate() {
            out.push(format!(
                "its hole {h} is {}",
                n.trim_end_matches(" (a hole)")
            ));
        }
    }
    let more = out.len().saturating_sub(12);
    out.truncate(12);
    if more > 0 {
        out.push(format!("{more} more"));
    }
    out.join("; ")
}

/// Rings as read from a file, and the CRS their coordinates are in (None:
/// the target CRS): parts as (outer, holes), or a CSV's blocks, to be sorted
/// into parts once they are polygons. `names` names each part's outer ring
/// and holes in messages where the file has its own numbering (a
/// shapefile's records); empty: by position.
pub(crate) struct Raw {
    pub crs: Option<Crs>,
    pub parts: Vec<RawPart>,
    pub blocks: Vec<Vec<[f64; 2]>>,
    pub names: Vec<(String, Vec<String>)>,
}

pub(crate) type RawPart = (Vec<[f64; 2]>, Vec<Vec<[f64; 2]>>);

fn read_text(path: &Path) -> Result<String, GeoError> {
    let io = |source| GeoError::Io {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > MAX_BYTES {
        return Err(GeoError::BadArea {
            path: Some(path.display().to_string()),
            msg: format!(
                "file is {} MiB; a survey area should be far smaller (limit {} MiB)",
                meta.len() >> 20,
                MAX_BYTES >> 20
            ),
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    String::from_utf8(bytes).map_err(|e| GeoError::BadArea {
        path: Some(path.display().to_string()),
        msg: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

fn reproject(pts: &[[f64; 2]], src: &Crs, target: &Crs) -> Result<Vec<[f64; 2]>, AreaFileError> {
    if src == target {
        return Ok(pts.to_vec());
    }
    if *target == Crs::Local {
        return Err(AreaFileError::NoTargetCrs(src.clone()));
    }
    let t = Transformer::new(src, target).map_err(|e| AreaFileError::Transformer {
        src: src.clone(),
        target: target.clone(),
        reason: Box::new(e),
    })?;
    pts.iter()
        .enumerate()
        .map(|(i, p)| {
            t.convert(p[0], p[1]).map_err(|e| AreaFileError::Vertex {
                i,
                reason: Box::new(e),
            })
        })
        .collect()
}

// ---------------------------------------------------------------- GeoJSON

fn parse_geojson(text: &str) -> Result<Raw, AreaFileError> {
    let v: Value = serde_json::from_str(text).map_err(AreaFileError::Json)?;
    let crs = match v.get("crs") {
        None | Some(Value::Null) => WGS84,
        Some(c) => legacy_crs(c)?,
    };
    let mut polys = Vec::new();
    find_polygons(&v, "the file", &mut polys)?;
    let np = polys.len();
    let mut count = 0usize;
    let mut parts = Vec::with_capacity(np);
    for (p, coords) in polys.into_iter().enumerate() {
        let of = if np > 1 {
            format!(" of polygon {p}")
        } else {
            String::new()
        };
        let rings = coords
            .as_array()
            .ok_or_else(|| AreaFileError::RingsNotArray { of: of.clone() })?;
        if rings.is_empty() {
            return Err(AreaFileError::NoRings { of });
        }
        let mut read = Vec::with_capacity(rings.len());
        for (k, r) in rings.iter().enumerate() {
            let what = if k == 0 {
                format!("the outer ring{of}")
            } else {
                format!("hole {}{of}", k - 1)
            };
            let ring = r
                .as_array()
                .ok_or_else(|| AreaFileError::RingNotArray { what: what.clone() })?;
            count += ring.len();
            if count > MAX_VERTICES {
                return Err(AreaFileError::TooManyVertices);
            }
            let pts = ring
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let a = p.as_array().filter(|a| a.len() >= 2);
                    match a.map(|a| (a[0].as_f64(), a[1].as_f64())) {
                        Some((Some(x), Some(y))) => Ok([x, y]),
                        _ => Err(AreaFileError::Position {
                            i,
                            what: what.clone(),
                            value: p.clone(),
                        }),
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            read.push(pts);
        }
        let outer = read.remove(0);
        parts.push((outer, read));
    }
    Ok(Raw {
        crs: Some(crs),
        parts,
        blocks: Vec::new(),
        names: Vec::new(),
    })
}

/// The legacy (GeoJSON 2008) named `crs` member: "EPSG:32611",
/// "urn:ogc:def:crs:EPSG::32611" or OGC CRS84.
pub(crate) fn legacy_crs(c: &Value) -> Result<Crs, AreaFileError> {
    let name = c
        .get("properties")
        .and_then(|p| p.get("name"))
        .and_then(Value::as_str)
        .filter(|_| c.get("type").and_then(Value::as_str) == Some("name"))
        .ok_or_else(|| AreaFileError::CrsMember(c.clone()))?;
    let n = name.trim();
    let upper = n.to_ascii_uppercase();
    if upper.ends_with("CRS84") {
        return Ok(WGS84);
    }
    let code = upper
        .rsplit(':')
        .next()
        .filter(|_| upper.contains("EPSG"))
        .and_then(|c| c.parse::<u32>().ok())
        .ok_or_else(|| AreaFileError::CrsName(n.to_string()))?;
    Ok(Crs::Epsg(code))
}

/// The `coordinates` (rings) of every Polygon in `v`: the geometry itself,
/// a Feature's, every part of a MultiPolygon, every polygon feature of a
/// collection (features of other geometries, e.g. points, are passed over).
fn find_polygons<'a>(
    v: &'a Value,
    what: &str,
    out: &mut Vec<&'a Value>,
) -> Result<(), AreaFileError> {
    let ty = v.get("type").and_then(Value::as_str).unwrap_or("");
    let coords = || {
        v.get("coordinates")
            .ok_or_else(|| AreaFileError::NoCoordinates(ty.to_string()))
    };
    let is_poly = |g: &Value| {
        matches!(
            g.get("type").and_then(Value::as_str),
            Some("Polygon" | "MultiPolygon")
        )
    };
    match ty {
        "Polygon" => out.push(coords()?),
        "MultiPolygon" => {
            let parts = coords()?.as_array().ok_or(AreaFileError::MultiNotArray)?;
            if parts.is_empty() {
                return Err(AreaFileError::EmptyMulti(what.to_string()));
            }
            out.extend(parts);
        }
        "Feature" => match v.get("geometry") {
            Some(g) if !g.is_null() => find_polygons(g, "the Feature", out)?,
            _ => return Err(AreaFileError::NoGeometry),
        },
        "FeatureCollection" => {
            let feats = v
                .get("features")
                .and_then(Value::as_array)
                .ok_or(AreaFileError::NoFeatures)?;
            let mut seen = Vec::new();
            for (i, f) in feats.iter().enumerate() {
                match f.get("geometry").filter(|g| !g.is_null()) {
                    Some(g) if is_poly(g) => find_polygons(g, &format!("feature {i}"), out)?,
                    g => seen.push(
                        g.and_then(|g| g.get("type"))
                            .and_then(Value::as_str)
                            .unwrap_or("none")
                            .to_string(),
                    ),
                }
            }
            if out.is_empty() {
                return Err(AreaFileError::NoPolygonFeature(if seen.is_empty() {
                    "none".to_string()
                } else {
                    seen.join(", ")
                }));
            }
        }
        "GeometryCollection" => {
            let gs = v
                .get("geometries")
                .and_then(Value::as_array)
                .map_or(&[][..], Vec::as_slice);
            for g in gs.iter().filter(|g| is_poly(g)) {
                find_polygons(g, "the GeometryCollection", out)?;
            }
            if out.is_empty() {
                return Err(AreaFileError::NoPolygonGeometry);
            }
        }
        "" => return Err(AreaFileError::NoType(what.to_string())),
        other => {
            return Err(AreaFileError::NotPolygon {
                what: what.to_string(),
                ty: other.to_string(),
            })
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- KML

fn parse_kml(text: &str) -> Result<Raw, AreaFileError> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_KML_NODES,
    };
    let doc = roxmltree::Document::parse_with_options(text, opt).map_err(|e| match e {
        roxmltree::Error::NodesLimitReached => AreaFileError::TooManyNodes,
        e => AreaFileError::Xml(e),
    })?;
    // Match local names only: KML 2.2, 2.1 and un-namespaced files all occur.
    let named = |n: &roxmltree::Node, name: &str| n.is_element() && n.tag_name().name() == name;
    // Every <Polygon>: a MultiGeometry's, or several Placemarks'.
    let polys: Vec<_> = doc.descendants().filter(|n| named(n, "Polygon")).collect();
    if polys.is_empty() {
        return Err(AreaFileError::NoKmlPolygon);
    }
    let np = polys.len();
    let mut count = 0usize;
    let mut parts = Vec::with_capacity(np);
    for (p, poly) in polys.iter().enumerate() {
        let of = if np > 1 {
            format!(" of <Polygon> {p}")
        } else {
            String::new()
        };
        let outer = poly
            .children()
            .find(|n| named(n, "outerBoundaryIs"))
            .and_then(ring_of)
            .ok_or_else(|| AreaFileError::NoOuterBoundary { of: of.clone() })?;
        let outer = kml_coords(&doc, outer, &mut count)?;
        let holes = poly
            .children()
            .filter(|n| named(n, "innerBoundaryIs"))
            .enumerate()
            .map(|(h, b)| {
                let c =
                    ring_of(b).ok_or_else(|| AreaFileError::NoInnerRing { h, of: of.clone() })?;
                kml_coords(&doc, c, &mut count)
            })
            .collect::<Result<Vec<_>, _>>()?;
        parts.push((outer, holes));
    }
    Ok(Raw {
        crs: Some(WGS84),
        parts,
        blocks: Vec::new(),
        names: Vec::new(),
    })
}

/// The <coordinates> of a boundary's LinearRing.
fn ring_of<'a, 'i>(b: roxmltree::Node<'a, 'i>) -> Option<roxmltree::Node<'a, 'i>> {
    let named = |n: &roxmltree::Node, name: &str| n.is_element() && n.tag_name().name() == name;
    b.descendants()
        .find(|n| named(n, "LinearRing"))
        .and_then(|r| r.children().find(|n| named(n, "coordinates")))
}

/// The lon, lat tuples of a <coordinates> element; `count` adds up the
/// vertices of the whole file against [`MAX_VERTICES`].
fn kml_coords(
    doc: &roxmltree::Document,
    coords: roxmltree::Node,
    count: &mut usize,
) -> Result<Vec<[f64; 2]>, AreaFileError> {
    let line = doc.text_pos_at(coords.range().start).row;
    let text: String = coords
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect();
    text.split_whitespace()
        .enumerate()
        .map(|(i, tuple)| {
            *count += 1;
            if *count > MAX_VERTICES {
                return Err(AreaFileError::TooManyVertices);
            }
            let mut it = tuple.split(',').map(|f| f.trim().parse::<f64>());
            match (it.next(), it.next()) {
                (Some(Ok(lon)), Some(Ok(lat))) => Ok([lon, lat]),
                _ => Err(AreaFileError::Tuple {
                    line,
                    i,
                    tuple: tuple.to_string(),
                }),
            }
        })
        .collect()
}

// ---------------------------------------------------------------- CSV

/// x, y per line, separated by `;`, `,` or whitespace (`;` wins, so a line
/// can never be split ambiguously); `#` starts a comment; one header line is
/// allowed before the first vertex. Further columns (e.g. z) are ignored.
/// A blank line (empty or only spaces, not a comment) ends a ring: the
/// blocks are the rings, sorted into parts and holes by the caller.
fn parse_csv(text: &str) -> Result<Vec<Vec<[f64; 2]>>, AreaFileError> {
    let blocks = csv_rings(text, Some(MAX_VERTICES))?;
    if blocks.is_empty() {
        return Err(AreaFileError::NoVertices);
    }
    Ok(blocks)
}

/// The rings of a CSV file as [`parse_csv`] reads them (also the `--no-fly`
/// CSV reader's), none for a file without vertices; more than `max`
/// vertices in all is the survey area's error.
pub(crate) fn csv_rings(
    text: &str,
    max: Option<usize>,
) -> Result<Vec<Vec<[f64; 2]>>, AreaFileError> {
    let max = max.unwrap_or(usize::MAX);
    let mut blocks: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut pts = Vec::new();
    let mut count = 0usize;
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
        if raw.trim().is_empty() {
            if !pts.is_empty() {
                blocks.push(std::mem::take(&mut pts));
            }
            continue;
        }
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = if line.contains(';') {
            line.split(';').map(str::trim).collect()
        } else if line.contains(',') {
            line.split(',').map(str::trim).collect()
        } else {
            line.split_whitespace().collect()
        };
        let xy = match fields.as_slice() {
            [x, y, ..] => x.parse::<f64>().ok().zip(y.parse::<f64>().ok()),
            _ => None,
        };
        match xy {
            Some(_) if count >= max => return Err(AreaFileError::TooManyVertices),
            Some((x, y)) => {
                count += 1;
                pts.push([x, y])
            }
            // A header has no numbers at all; "1,x" is a broken vertex.
            None if count == 0
                && !header_seen
                && fields.iter().all(|f| f.parse::<f64>().is_err()) =>
            {
                header_seen = true
            }
            None => {
                return Err(AreaFileError::CsvLine {
                    line: i + 1,
                    text: raw.trim().to_string(),
                })
            }
        }
    }
    if !pts.is_empty() {
        blocks.push(pts);
    }
    Ok(blocks)
}
