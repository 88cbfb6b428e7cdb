//! Reading no-fly zones (`--no-fly FILE`): GeoJSON, KML or CSV, one or more
//! polygons, each optionally with an altitude band.
//!
//! - GeoJSON (RFC 7946, WGS 84 lon/lat unless a legacy `crs` member says
//!   otherwise): every Polygon and every part of a MultiPolygon of the file
//!   (a bare geometry, a Feature, a FeatureCollection, a GeometryCollection).
//!   Feature properties: `name`; `floor_m` and `ceiling_m`, metres above mean
//!   sea level in the plan's vertical datum (the DEM's), the same datum as
//!   every altitude of the plan. A zone with neither is closed at every
//!   altitude. Heights above ground (`floor_agl_m`, `ceiling_agl_m`) are
//!   refused: a fence is a fixed volume on the autopilot, and a band that
//!   follows the terrain is not one; convert it to AMSL over the zone.
//! - KML (lon/lat): every `<Polygon>`, named by its Placemark's `<name>`,
//!   with the band from `<ExtendedData>` `Data`/`SimpleData` named `floor_m`
//!   and `ceiling_m`.
//! - CSV: x, y in the DEM's CRS (as survey-area CSV), one ring per block of
//!   lines, blocks separated by blank lines; no bands.
//!
//! Zones with holes are refused (a fence polygon has none). Every error names
//! the file and the feature or line.

use std::path::Path;

use serde_json::Value;

use super::area_file::AreaFileError;
use super::crs::Transformer;
use super::zone::{AltitudeBand, NoFlyZone};
use super::{Crs, GeoError, Polygon};

/// The most zones a file may hold, and vertices in all. The router's
/// visibility graph costs (vertices)² × (vertices) segment tests to build:
/// 0.55 s for one 200-vertex zone in a debug build (2.9 ms at 50), so 300 in
/// all stays within seconds; a no-fly outline needs far fewer.
pub const MAX_ZONES: usize = 100;
pub const MAX_VERTICES: usize = 300;
/// Zone files are small; anything bigger is the wrong file.
pub const MAX_BYTES: u64 = 16 << 20;
/// The floor of a band given only a ceiling: below any land (the Dead Sea
/// shore is at −430 m).
pub const OPEN_FLOOR_M: f64 = -1_000.0;
/// The ceiling of a band given only a floor: above anything a drone reaches.
pub const OPEN_CEILING_M: f64 = 100_000.0;

/// A polygon as read, before reprojection.
struct Raw {
    name: String,
    ring: Vec<[f64; 2]>,
    band: Option<AltitudeBand>,
}

/// What is wrong inside a zone file; the reader names the file
/// ([`GeoError::BadZone`]). `what` names the feature or zone.
#[derive(Debug, thiserror::Error)]
enum ZoneFileError {
    /// The survey-area reader's parsers (CSV, legacy `crs` member).
    #[error(transparent)]
    Area(#[from] AreaFileError),
    #[error("{what}: floor_m {floor} must be below ceiling_m {ceiling} (metres AMSL)")]
    Band {
        what: String,
        floor: f64,
        ceiling: f64,
    },
    #[error("not valid JSON: {0}")]
    Json(serde_json::Error),
    #[error("{what}: property {key:?}: heights above ground are not taken (a fence is a fixed volume); give floor_m / ceiling_m in metres AMSL in the DEM's vertical datum")]
    AglProperty { what: String, key: &'static str },
    #[error("{what}: property {key:?} is {value}, not a number of metres AMSL")]
    NotMetres {
        what: String,
        key: String,
        value: Value,
    },
    #[error("a Polygon has no \"coordinates\"")]
    NoCoordinates,
    #[error("a MultiPolygon has no \"coordinates\" array")]
    NoMultiCoordinates,
    #[error("the FeatureCollection has no \"features\" array")]
    NoFeatures,
    #[error("not a GeoJSON object (no \"type\")")]
    NoType,
    #[error("unknown GeoJSON type {0:?}")]
    UnknownType(String),
    #[error("zone {name:?}: \"coordinates\" is not an array of rings")]
    RingsNotArray { name: String },
    #[error("zone {name:?}: the Polygon has no rings")]
    NoRings { name: String },
    #[error("zone {name:?}: the Polygon has {holes} hole(s); a fence polygon has none: give the zone as polygons without inner rings")]
    Holes { name: String, holes: usize },
    #[error("zone {name:?}: the ring is not an array of positions")]
    RingNotArray { name: String },
    #[error("zone {name:?}: more than {MAX_VERTICES} vertices")]
    TooManyVertices { name: String },
    #[error("zone {name:?}: position {i} is not [x, y] numbers: {value}")]
    Position {
        name: String,
        i: usize,
        value: Value,
    },
    #[error("not valid XML: {0}")]
    Xml(roxmltree::Error),
    #[error(
        "<Polygon> at line {line} ({name:?}) has <innerBoundaryIs> holes; a fence polygon has none"
    )]
    KmlHoles { line: u32, name: String },
    #[error("<Polygon> at line {line} has no outerBoundaryIs/LinearRing/coordinates")]
    NoOuterBoundary { line: u32 },
    #[error("<coordinates> at line {line}, tuple {i}: {tuple:?} is not lon,lat[,alt]")]
    Tuple { line: u32, i: usize, tuple: String },
    #[error("zone {name:?}: {key} {text:?} is not a number of metres AMSL")]
    KmlNotMetres {
        name: String,
        key: String,
        text: String,
    },
    #[error("zone {name:?}: {key}: heights above ground are not taken (a fence is a fixed volume); give floor_m / ceiling_m in metres AMSL")]
    KmlAgl { name: String, key: &'static str },
}

fn bad(path: &str, msg: impl Into<String>) -> GeoError {
    GeoError::BadZone {
        path: path.to_string(),
        msg: msg.into(),
    }
}

/// Reads the zones of `path` into `target` (the planning CRS); the format
/// by extension (`.geojson`/`.json`, `.kml`, `.csv`/`.txt`).
pub fn read_zones(path: &Path, target: &Crs) -> Result<Vec<NoFlyZone>, GeoError> {
    let name = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "geojson" | "json" | "kml" | "csv" | "txt") {
        return Err(bad(
            &name,
            format!("unknown extension {ext:?}; use .geojson/.json, .kml, or .csv/.txt (x,y in the DEM's CRS)"),
        ));
    }
    let io = |e: std::io::Error| bad(&name, format!("cannot read the file: {e}"));
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > MAX_BYTES {
        return Err(bad(
            &name,
            format!(
                "file is {} MiB, over the {} MiB limit for a zone file",
                meta.len() >> 20,
                MAX_BYTES >> 20
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        bad(
            &name,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })?;
    parse_zones(&text, &ext, &name, target)
}

/// Parses zone text in the format of extension `ext`; `name` names it in
/// messages (and is the stem of zones without a name).
pub fn parse_zones(
    text: &str,
    ext: &str,
    name: &str,
    target: &Crs,
) -> Result<Vec<NoFlyZone>, GeoError> {
    let stem = Path::new(name)
        .file_name()
        .map_or(name.to_string(), |s| s.to_string_lossy().into_owned());
    let (raws, src) = match ext {
        "geojson" | "json" => geojson(text, &stem).map_err(|e| bad(name, e.to_string()))?,
        "kml" => (
            kml(text, &stem).map_err(|e| bad(name, e.to_string()))?,
            None,
        ),
        "csv" | "txt" => (
            csv(text, &stem).map_err(|e| bad(name, e.to_string()))?,
            Some(target.clone()),
        ),
        _ => return Err(bad(name, format!("unknown extension {ext:?}"))),
    };
    let src = src.unwrap_or(Crs::Epsg(4326));
    if raws.is_empty() {
        return Err(bad(name, "no polygon in the file"));
    }
    if raws.len() > MAX_ZONES {
        return Err(bad(
            name,
            format!("{} zones, more than {MAX_ZONES}", raws.len()),
        ));
    }
    let total: usize = raws.iter().map(|r| r.ring.len()).sum();
    if total > MAX_VERTICES {
        return Err(bad(
            name,
            format!("{total} vertices in all, more than {MAX_VERTICES}: simplify the zones (e.g. ogr2ogr -simplify, or QGIS Simplify)"),
        ));
    }
    let t = if src == *target {
        None
    } else if *target == Crs::Local {
        return Err(bad(
            name,
            format!("the zones are in {src} but the DEM has no CRS; give them as CSV of x,y in the DEM's frame"),
        ));
    } else {
        Some(
            Transformer::new(&src, target)
                .map_err(|e| bad(name, format!("cannot go from {src} to {target}: {e}")))?,
        )
    };
    let mut out = Vec::with_capacity(raws.len());
    for r in raws {
        let pts = match &t {
            None => r.ring,
            Some(t) => r
                .ring
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    t.convert(p[0], p[1])
                        .map_err(|e| bad(name, format!("zone {:?}, vertex {i}: {e}", r.name)))
                })
                .collect::<Result<_, _>>()?,
        };
        let poly = Polygon::new(pts).map_err(|e| match e {
            GeoError::BadArea { msg, .. } => bad(name, format!("zone {:?}: {msg}", r.name)),
            other => other,
        })?;
        out.push(NoFlyZone {
            name: r.name,
            ring: poly.pts,
            band: r.band,
        });
    }
    Ok(out)
}

/// The band from optional floor and ceiling (AMSL), checked.
fn band(
    floor: Option<f64>,
    ceiling: Option<f64>,
    what: &str,
) -> Result<Option<AltitudeBand>, ZoneFileError> {
    let (f, c) = match (floor, ceiling) {
        (None, None) => return Ok(None),
        (f, c) => (f.unwrap_or(OPEN_FLOOR_M), c.unwrap_or(OPEN_CEILING_M)),
    };
    if !(f.is_finite() && c.is_finite() && f < c) {
        return Err(ZoneFileError::Band {
            what: what.to_string(),
            floor: f,
            ceiling: c,
        });
    }
    Ok(Some(AltitudeBand {
        floor_amsl_m: f,
        ceiling_amsl_m: c,
    }))
}

// ---------------------------------------------------------------- GeoJSON

fn geojson(text: &str, stem: &str) -> Result<(Vec<Raw>, Option<Crs>), ZoneFileError> {
    let v: Value = serde_json::from_str(text).map_err(ZoneFileError::Json)?;
    let crs = match v.get("crs") {
        None | Some(Value::Null) => None,
        Some(c) => Some(super::area_file::legacy_crs(c)?),
    };
    let mut out = Vec::new();
    collect(&v, None, stem, &mut out)?;
    Ok((out, crs))
}

/// A feature's properties: name and band.
struct Props {
    name: Option<String>,
    band: Option<AltitudeBand>,
}

fn props(f: &Value, what: &str) -> Result<Props, ZoneFileError> {
    let Some(p) = f.get("properties").filter(|p| p.is_object()) else {
        return Ok(Props {
            name: None,
            band: None,
        });
    };
    for agl in ["floor_agl_m", "ceiling_agl_m"] {
        if p.get(agl).is_some_and(|v| !v.is_null()) {
            return Err(ZoneFileError::AglProperty {
                what: what.to_string(),
                key: agl,
            });
        }
    }
    let num = |keys: &[&str]| -> Result<Option<f64>, ZoneFileError> {
        for k in keys {
            match p.get(*k) {
                None | Some(Value::Null) => continue,
                Some(v) => {
                    return v
                        .as_f64()
                        .map(Some)
                        .ok_or_else(|| ZoneFileError::NotMetres {
                            what: what.to_string(),
                            key: k.to_string(),
                            value: v.clone(),
                        })
                }
            }
        }
        Ok(None)
    };
    let floor = num(&["floor_m", "floor_amsl_m"])?;
    let ceiling = num(&["ceiling_m", "ceiling_amsl_m"])?;
    Ok(Props {
        name: p.get("name").and_then(Value::as_str).map(str::to_string),
        band: band(floor, ceiling, what)?,
    })
}

fn collect(
    v: &Value,
    feat: Option<&Props>,
    stem: &str,
    out: &mut Vec<Raw>,
) -> Result<(), ZoneFileError> {
    let ty = v.get("type").and_then(Value::as_str).unwrap_or("");
    let what = || format!("feature {}", out.len());
    let push = |coords: &Value, out: &mut Vec<Raw>| -> Result<(), ZoneFileError> {
        let k = out.len();
        let name = feat
            .and_then(|f| f.name.clone())
            .unwrap_or_else(|| format!("{stem} #{k}"));
        let ring = polygon_ring(coords, &name)?;
        out.push(Raw {
            name,
            ring,
            band: feat.and_then(|f| f.band),
        });
        Ok(())
    };
    match ty {
        "Polygon" => push(
            v.get("coordinates").ok_or(ZoneFileError::NoCoordinates)?,
            out,
        ),
        "MultiPolygon" => {
            let parts = v
                .get("coordinates")
                .and_then(Value::as_array)
                .ok_or(ZoneFileError::NoMultiCoordinates)?;
            for p in parts {
                push(p, out)?;
            }
            Ok(())
        }
        "Feature" => {
            let p = props(v, &what())?;
            match v.get("geometry") {
                Some(g) if !g.is_null() => collect(g, Some(&p), stem, out),
                _ => Ok(()),
            }
        }
        "FeatureCollection" => {
            let fs = v
                .get("features")
                .and_then(Value::as_array)
                .ok_or(ZoneFileError::NoFeatures)?;
            for f in fs {
                collect(f, None, stem, out)?;
            }
            Ok(())
        }
        "GeometryCollection" => {
            for g in v
                .get("geometries")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
            {
                collect(g, feat, stem, out)?;
            }
            Ok(())
        }
        // Points and lines are not zones; a collection may hold them beside the zones.
        "Point" | "MultiPoint" | "LineString" | "MultiLineString" => Ok(()),
        "" => Err(ZoneFileError::NoType),
        other => Err(ZoneFileError::UnknownType(other.to_string())),
    }
}

fn polygon_ring(coords: &Value, name: &str) -> Result<Vec<[f64; 2]>, ZoneFileError> {
    let name = || name.to_string();
    let rings = coords
        .as_array()
        .ok_or_else(|| ZoneFileError::RingsNotArray { name: name() })?;
    let outer = match rings.as_slice() {
        [] => return Err(ZoneFileError::NoRings { name: name() }),
        [one] => one,
        more => {
            return Err(ZoneFileError::Holes {
                name: name(),
                holes: more.len() - 1,
            })
        }
    };
    let pts = outer
        .as_array()
        .ok_or_else(|| ZoneFileError::RingNotArray { name: name() })?;
    if pts.len() > MAX_VERTICES {
        return Err(ZoneFileError::TooManyVertices { name: name() });
    }
    pts.iter()
        .enumerate()
        .map(|(i, p)| {
            let a = p.as_array().filter(|a| a.len() >= 2);
            match a.map(|a| (a[0].as_f64(), a[1].as_f64())) {
                Some((Some(x), Some(y))) => Ok([x, y]),
                _ => Err(ZoneFileError::Position {
                    name: name(),
                    i,
                    value: p.clone(),
                }),
            }
        })
        .collect()
}

// ---------------------------------------------------------------- KML

fn kml(text: &str, stem: &str) -> Result<Vec<Raw>, ZoneFileError> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: super::area_file::MAX_KML_NODES,
    };
    let doc = roxmltree::Document::parse_with_options(text, opt).map_err(ZoneFileError::Xml)?;
    let named = |n: &roxmltree::Node, name: &str| n.is_element() && n.tag_name().name() == name;
    let mut out = Vec::new();
    for poly in doc.descendants().filter(|n| named(n, "Polygon")) {
        let line = doc.text_pos_at(poly.range().start).row;
        let placemark = poly.ancestors().find(|n| named(n, "Placemark"));
        let name = placemark
            .and_then(|p| p.children().find(|n| named(n, "name")))
            .and_then(|n| n.text())
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| format!("{stem} #{}", out.len()));
        if poly.children().any(|n| named(&n, "innerBoundaryIs")) {
            return Err(ZoneFileError::KmlHoles { line, name });
        }
        let coords = poly
            .children()
            .find(|n| named(n, "outerBoundaryIs"))
            .and_then(|o| o.descendants().find(|n| named(n, "coordinates")))
            .ok_or(ZoneFileError::NoOuterBoundary { line })?;
        let text: String = coords
            .descendants()
            .filter(|n| n.is_text())
            .filter_map(|n| n.text())
            .collect();
        let ring = text
            .split_whitespace()
            .enumerate()
            .map(|(i, tuple)| {
                let mut it = tuple.split(',').map(|f| f.trim().parse::<f64>());
                match (it.next(), it.next()) {
                    (Some(Ok(lon)), Some(Ok(lat))) => Ok([lon, lat]),
                    _ => Err(ZoneFileError::Tuple {
                        line,
                        i,
                        tuple: tuple.to_string(),
                    }),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        // The band from the Placemark's ExtendedData.
        let data = |key: &str| -> Result<Option<f64>, ZoneFileError> {
            let Some(pm) = placemark else { return Ok(None) };
            let node = pm.descendants().find(|n| {
                (named(n, "Data") || named(n, "SimpleData")) && n.attribute("name") == Some(key)
            });
            let Some(node) = node else { return Ok(None) };
            let t: String = if named(&node, "Data") {
                node.children()
                    .find(|n| named(n, "value"))
                    .and_then(|v| v.text())
                    .unwrap_or("")
                    .to_string()
            } else {
                node.text().unwrap_or("").to_string()
            };
            t.trim()
                .parse::<f64>()
                .map(Some)
                .map_err(|_| ZoneFileError::KmlNotMetres {
                    name: name.clone(),
                    key: key.to_string(),
                    text: t.clone(),
                })
        };
        for agl in ["floor_agl_m", "ceiling_agl_m"] {
            if !matches!(data(agl), Ok(None)) {
                return Err(ZoneFileError::KmlAgl {
                    name: name.clone(),
                    key: agl,
                });
            }
        }
        let b = band(
            data("floor_m")?,
            data("ceiling_m")?,
            &format!("zone {name:?}"),
        )?;
        out.push(Raw {
            name,
            ring,
            band: b,
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------- CSV

/// x, y per line as the survey-area CSV reader takes them
/// ([`super::area_file::csv_rings`]); a blank line ends a zone.
fn csv(text: &str, stem: &str) -> Result<Vec<Raw>, ZoneFileError> {
    // The zones' own vertex limit is checked over all zones by the caller.
    let rings = super::area_file::csv_rings(text, None)?;
    Ok(rings
        .into_iter()
        .enumerate()
        .map(|(k, ring)| Raw {
            name: format!("{stem} #{k}"),
            ring,
            band: None,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geojson_features_with_bands() {
        let t = r#"{"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32611"}},
          "features":[
           {"type":"Feature","properties":{"name":"road"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[0,10],[10,10],[10,0],[0,0]]]}},
           {"type":"Feature","properties":{"ceiling_m":900.5},"geometry":{"type":"MultiPolygon","coordinates":[[[[20,0],[30,0],[30,10]]],[[[40,0],[50,0],[50,10]]]]}},
           {"type":"Feature","properties":{},"geometry":{"type":"Point","coordinates":[1,2]}}]}"#;
        let z = parse_zones(t, "geojson", "z.geojson", &Crs::Epsg(32611)).unwrap();
        assert_eq!(z.len(), 3);
        assert_eq!(z[0].name, "road");
        assert!(z[0].band.is_none());
        // Made CCW and open.
        assert_eq!(z[0].ring.len(), 4);
        let b = z[1].band.unwrap();
        assert_eq!((b.floor_amsl_m, b.ceiling_amsl_m), (OPEN_FLOOR_M, 900.5));
        assert_eq!(z[2].name, "z.geojson #2");
    }

    #[test]
    fn errors_name_the_field() {
        let agl = r#"{"type":"Feature","properties":{"floor_agl_m":10},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1]]]}}"#;
        let e = parse_zones(agl, "geojson", "a.geojson", &Crs::Epsg(4326))
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.geojson") && e.contains("floor_agl_m"), "{e}");
        let inv = r#"{"type":"Feature","properties":{"floor_m":100,"ceiling_m":50},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1]]]}}"#;
        let e = parse_zones(inv, "geojson", "b.geojson", &Crs::Epsg(4326))
            .unwrap_err()
            .to_string();
        assert!(e.contains("floor_m") && e.contains("ceiling_m"), "{e}");
        let txt = r#"{"type":"Feature","properties":{"ceiling_m":"high"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1]]]}}"#;
        let e = parse_zones(txt, "geojson", "c.geojson", &Crs::Epsg(4326))
            .unwrap_err()
            .to_string();
        assert!(e.contains("ceiling_m") && e.contains("not a number"), "{e}");
        let hole =
            r#"{"type":"Polygon","coordinates":[[[0,0],[9,0],[9,9],[0,9]],[[1,1],[2,1],[2,2]]]}"#;
        let e = parse_zones(hole, "geojson", "d.geojson", &Crs::Epsg(4326))
            .unwrap_err()
            .to_string();
        assert!(e.contains("hole"), "{e}");
        let bow = "0,0\n1,1\n1,0\n0,1\n";
        let e = parse_zones(bow, "csv", "e.csv", &Crs::Epsg(32611))
            .unwrap_err()
            .to_string();
        assert!(e.contains("e.csv") && e.contains("e.csv #0"), "{e}");
    }

    #[test]
    fn kml_and_csv() {
        let k = r#"<kml xmlns="http://www.opengis.net/kml/2.2"><Document>
          <Placemark><name>nest</name><ExtendedData><Data name="floor_m"><value>1000</value></Data><Data name="ceiling_m"><value>1200</value></Data></ExtendedData>
          <Polygon><outerBoundaryIs><LinearRing><coordinates>0,0 1,0 1,1 0,0</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
          <Placemark><Polygon><outerBoundaryIs><LinearRing><coordinates>2,0 3,0 3,1</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
          </Document></kml>"#;
        let z = parse_zones(k, "kml", "z.kml", &Crs::Epsg(4326)).unwrap();
        assert_eq!(z.len(), 2);
        assert_eq!(z[0].name, "nest");
        assert_eq!(z[0].band.unwrap().floor_amsl_m, 1000.0);
        assert!(z[1].band.is_none());
        let c = "x,y\n0,0\n10,0\n10,10\n\n# second\n20,0\n30,0\n30,10\n";
        let z = parse_zones(c, "csv", "z.csv", &Crs::Epsg(32611)).unwrap();
        assert_eq!(z.len(), 2);
        assert_eq!(z[1].ring[0], [20.0, 0.0]);
        let e = parse_zones("1,2\n3,x\n", "csv", "f.csv", &Crs::Epsg(32611))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        // Too many vertices in all: refused with the advice to simplify.
        let circle: String = (0..=MAX_VERTICES)
            .map(|i| {
                let a = i as f64 / (MAX_VERTICES + 1) as f64 * std::f64::consts::TAU;
                format!("{},{}\n", 100.0 * a.cos(), 100.0 * a.sin())
            })
            .collect();
        let e = parse_zones(&circle, "csv", "g.csv", &Crs::Epsg(32611))
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.csv") && e.contains("simplify"), "{e}");
    }
}
