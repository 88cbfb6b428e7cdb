//! Reading survey areas: GeoJSON, KML, CSV.
//!
//! GeoJSON (RFC 7946) and KML are WGS 84 lon/lat by definition and are
//! transformed into the DEM's CRS; a legacy GeoJSON `crs` member overrides
//! that. CSV holds x, y already in the DEM's CRS, which is also the only way
//! to give an area for a DEM without a CRS. Every error names the file.

use std::path::Path;

use serde_json::Value;

use super::crs::Transformer;
use super::{Crs, GeoError, Polygon};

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

/// Reads a survey polygon from `path` and returns it in `target` (the DEM's
/// planning CRS). The format is chosen by extension: `.geojson`/`.json`,
/// `.kml`, `.csv`/`.txt`.
pub fn read_area(path: &Path, target: &Crs) -> Result<Polygon, GeoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let bad = |msg: String| GeoError::BadArea {
        path: Some(path.display().to_string()),
        msg,
    };
    if !matches!(ext.as_str(), "geojson" | "json" | "kml" | "csv" | "txt") {
        return Err(bad(format!(
            "unknown extension {ext:?}; use .geojson/.json, .kml, or .csv/.txt (x,y in the DEM's CRS)"
        )));
    }
    let text = read_text(path)?;
    parse_area(&text, &ext, &path.display().to_string(), target)
}

/// Parses survey-area text in the format of extension `ext` (`geojson`/`json`,
/// `kml`, `csv`/`txt`) and returns it in `target`; `name` names it in messages.
pub fn parse_area(text: &str, ext: &str, name: &str, target: &Crs) -> Result<Polygon, GeoError> {
    let bad = |msg: String| GeoError::BadArea {
        path: Some(name.to_string()),
        msg,
    };
    let ring = match ext {
        "geojson" | "json" => parse_geojson(text),
        "kml" => parse_kml(text),
        "csv" | "txt" => parse_csv(text).map(|pts| Ring { crs: None, pts }),
        _ => Err(format!(
            "unknown extension {ext:?}; use .geojson/.json, .kml, or .csv/.txt (x,y in the DEM's CRS)"
        )),
    }
    .map_err(bad)?;
    // CSV is in the target CRS; GeoJSON/KML in lon/lat unless a crs member says otherwise.
    let pts = match ring.crs {
        None => ring.pts,
        Some(src) => reproject(&ring.pts, &src, target).map_err(bad)?,
    };
    Polygon::new(pts).map_err(|e| e.with_path(Path::new(name)))
}

fn too_many_vertices() -> String {
    format!(
        "more than {MAX_VERTICES} vertices; a survey boundary needs far fewer: simplify it \
         (e.g. ogr2ogr -simplify, or QGIS Simplify) and try again"
    )
}

/// A ring as read from a file, and the CRS its coordinates are in (None: the
/// target CRS).
struct Ring {
    crs: Option<Crs>,
    pts: Vec<[f64; 2]>,
}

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

fn reproject(pts: &[[f64; 2]], src: &Crs, target: &Crs) -> Result<Vec<[f64; 2]>, String> {
    if src == target {
        return Ok(pts.to_vec());
    }
    if *target == Crs::Local {
        return Err(format!(
            "the coordinates are in {src} but the DEM has no CRS, so they cannot be placed on it; \
             give the area as a CSV of x,y in the DEM's own frame (or a DEM with a CRS)"
        ));
    }
    let t = Transformer::new(src, target)
        .map_err(|e| format!("cannot go from {src} to {target}: {e}"))?;
    pts.iter()
        .enumerate()
        .map(|(i, p)| {
            t.convert(p[0], p[1])
                .map_err(|e| format!("vertex {i}: {e}"))
        })
        .collect()
}

// ---------------------------------------------------------------- GeoJSON

fn parse_geojson(text: &str) -> Result<Ring, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    let crs = match v.get("crs") {
        None | Some(Value::Null) => WGS84,
        Some(c) => legacy_crs(c)?,
    };
    let coords = find_polygon(&v, "the file")?
        .as_array()
        .ok_or("the Polygon's \"coordinates\" is not an array of rings")?;
    let outer = match coords.len() {
        0 => return Err("the Polygon has no rings".into()),
        1 => &coords[0],
        n => {
            return Err(format!(
                "the Polygon has {} hole(s); terracover plans over areas without holes: \
                 remove the inner rings, or split the area into several files",
                n - 1
            ))
        }
    };
    let ring = outer
        .as_array()
        .ok_or("the Polygon's outer ring is not an array of positions")?;
    if ring.len() > MAX_VERTICES {
        return Err(too_many_vertices());
    }
    let pts = ring
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let a = p.as_array().filter(|a| a.len() >= 2);
            match a.map(|a| (a[0].as_f64(), a[1].as_f64())) {
                Some((Some(x), Some(y))) => Ok([x, y]),
                _ => Err(format!(
                    "position {i} of the outer ring is not [x, y] numbers: {p}"
                )),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Ring {
        crs: Some(crs),
        pts,
    })
}

/// The legacy (GeoJSON 2008) named `crs` member: "EPSG:32611",
/// "urn:ogc:def:crs:EPSG::32611" or OGC CRS84.
fn legacy_crs(c: &Value) -> Result<Crs, String> {
    let name = c
        .get("properties")
        .and_then(|p| p.get("name"))
        .and_then(Value::as_str)
        .filter(|_| c.get("type").and_then(Value::as_str) == Some("name"))
        .ok_or_else(|| {
            format!("unsupported \"crs\" member {c}; only {{\"type\": \"name\", \"properties\": {{\"name\": \"EPSG:…\"}}}} is understood")
        })?;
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
        .ok_or_else(|| format!("cannot read an EPSG code from crs name {n:?}"))?;
    Ok(Crs::Epsg(code))
}

/// The rings (`coordinates`) of the first Polygon: the geometry itself, a
/// Feature's, or the first polygon feature of a collection. A MultiPolygon of
/// one part counts.
fn find_polygon<'a>(v: &'a Value, what: &str) -> Result<&'a Value, String> {
    let ty = v.get("type").and_then(Value::as_str).unwrap_or("");
    let coords = || {
        v.get("coordinates")
            .ok_or_else(|| format!("the {ty} has no \"coordinates\""))
    };
    match ty {
        "Polygon" => coords(),
        "MultiPolygon" => {
            let parts = coords()?.as_array().map_or(&[][..], Vec::as_slice);
            if let [one] = parts {
                Ok(one)
            } else {
                Err(format!(
                    "{what} holds a MultiPolygon of {} parts; give one polygon per file",
                    parts.len()
                ))
            }
        }
        "Feature" => match v.get("geometry") {
            Some(g) if !g.is_null() => find_polygon(g, "the Feature"),
            _ => Err("the Feature has no geometry".into()),
        },
        "FeatureCollection" => {
            let feats = v
                .get("features")
                .and_then(Value::as_array)
                .ok_or("the FeatureCollection has no \"features\" array")?;
            let mut seen = Vec::new();
            for f in feats {
                let g = f.get("geometry").filter(|g| !g.is_null());
                let gt = g
                    .and_then(|g| g.get("type"))
                    .and_then(Value::as_str)
                    .unwrap_or("none");
                if matches!(gt, "Polygon" | "MultiPolygon") {
                    if let Some(g) = g {
                        return find_polygon(g, "the first polygon feature");
                    }
                }
                seen.push(gt.to_string());
            }
            Err(format!(
                "no Polygon feature in the FeatureCollection (geometries: {})",
                if seen.is_empty() {
                    "none".to_string()
                } else {
                    seen.join(", ")
                }
            ))
        }
        "GeometryCollection" => v
            .get("geometries")
            .and_then(Value::as_array)
            .and_then(|gs| {
                gs.iter().find(|g| {
                    matches!(
                        g.get("type").and_then(Value::as_str),
                        Some("Polygon" | "MultiPolygon")
                    )
                })
            })
            .ok_or_else(|| "no Polygon in the GeometryCollection".to_string())
            .and_then(|g| find_polygon(g, "the GeometryCollection")),
        "" => Err(format!("{what} is not a GeoJSON object (no \"type\")")),
        other => Err(format!("{what} is a {other}, not a Polygon")),
    }
}

// ---------------------------------------------------------------- KML

fn parse_kml(text: &str) -> Result<Ring, String> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_KML_NODES,
    };
    let doc = roxmltree::Document::parse_with_options(text, opt).map_err(|e| match e {
        roxmltree::Error::NodesLimitReached => format!(
            "more than {MAX_KML_NODES} XML nodes; a survey area's KML is far smaller: export \
             only the area's polygon"
        ),
        e => format!("not valid XML: {e}"),
    })?;
    // Match local names only: KML 2.2, 2.1 and un-namespaced files all occur.
    let named = |n: &roxmltree::Node, name: &str| n.is_element() && n.tag_name().name() == name;
    let poly = doc
        .descendants()
        .find(|n| named(n, "Polygon"))
        .ok_or("no <Polygon> in the KML (a path or points cannot be surveyed as an area)")?;
    let holes = poly
        .children()
        .filter(|n| named(n, "innerBoundaryIs"))
        .count();
    if holes > 0 {
        return Err(format!(
            "the first <Polygon> has {holes} <innerBoundaryIs> hole(s); terracover plans over \
             areas without holes: remove them, or split the area"
        ));
    }
    let coords = poly
        .children()
        .find(|n| named(n, "outerBoundaryIs"))
        .and_then(|o| o.descendants().find(|n| named(n, "LinearRing")))
        .and_then(|r| r.children().find(|n| named(n, "coordinates")))
        .ok_or("the first <Polygon> has no outerBoundaryIs/LinearRing/coordinates")?;
    let line = doc.text_pos_at(coords.range().start).row;
    let text: String = coords
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect();
    let pts = text
        .split_whitespace()
        .enumerate()
        .map(|(i, tuple)| {
            if i >= MAX_VERTICES {
                return Err(too_many_vertices());
            }
            let mut it = tuple.split(',').map(|f| f.trim().parse::<f64>());
            match (it.next(), it.next()) {
                (Some(Ok(lon)), Some(Ok(lat))) => Ok([lon, lat]),
                _ => Err(format!(
                    "<coordinates> at line {line}, tuple {i}: {tuple:?} is not lon,lat[,alt]"
                )),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Ring {
        crs: Some(WGS84),
        pts,
    })
}

// ---------------------------------------------------------------- CSV

/// x, y per line, separated by `;`, `,` or whitespace (`;` wins, so a line
/// can never be split ambiguously); `#` starts a comment; one header line is
/// allowed before the first vertex. Further columns (e.g. z) are ignored.
fn parse_csv(text: &str) -> Result<Vec<[f64; 2]>, String> {
    let mut pts = Vec::new();
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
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
            Some(_) if pts.len() >= MAX_VERTICES => return Err(too_many_vertices()),
            Some((x, y)) => pts.push([x, y]),
            // A header has no numbers at all; "1,x" is a broken vertex.
            None if pts.is_empty()
                && !header_seen
                && fields.iter().all(|f| f.parse::<f64>().is_err()) =>
            {
                header_seen = true
            }
            None => {
                return Err(format!(
                    "line {}: cannot read two numbers x, y from {:?}",
                    i + 1,
                    raw.trim()
                ))
            }
        }
    }
    if pts.is_empty() {
        return Err("no vertices (expected lines of x, y in the DEM's CRS)".into());
    }
    Ok(pts)
}
