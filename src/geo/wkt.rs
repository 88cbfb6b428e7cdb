//! WKT coordinate reference systems (OGC WKT1, ESRI WKT or WKT2), as `.prj`
//! sidecars, shapefiles and LAS 1.4 headers carry them. We need only the EPSG
//! code of the outer CRS.
//!
//! We parse the bracket tree instead of grepping for the last `AUTHORITY`, so a
//! compound CRS or a trailing `ID` of a sub-node cannot be mistaken for the CRS.

use super::crs::Crs;

/// Why a WKT names no CRS we can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WktError {
    #[error("the file is empty")]
    Empty,
    #[error("WKT ends early")]
    EndsEarly,
    #[error("unterminated quoted string in WKT")]
    Unterminated,
    #[error("WKT nested too deeply")]
    TooDeep,
    #[error("expected ',' or '{close}' at byte {at} of the WKT")]
    Expected { close: char, at: usize },
    #[error("unexpected character at byte {at} of the WKT")]
    UnexpectedChar { at: usize },
    #[error("unexpected text after the WKT at byte {at}")]
    TrailingText { at: usize },
    #[error("no WKT keyword found")]
    NoKeyword,
    #[error("a compound CRS without a horizontal CRS")]
    NoHorizontal,
    #[error("the WKT is a {keyword}, not a projected or geographic CRS")]
    NotACrs { keyword: String },
    #[error(
        "{keyword}[\"{name}\"] has no EPSG authority and is not a recognised UTM or WGS 84 name"
    )]
    Unrecognised { keyword: String, name: String },
}

/// A WKT node: `KEYWORD[arg, arg, ...]`.
#[derive(Debug, Clone, PartialEq)]
enum Wkt {
    Node(String, Vec<Wkt>),
    Text(String),
    Number(String),
}

impl Wkt {
    fn keyword(&self) -> Option<&str> {
        match self {
            Wkt::Node(k, _) => Some(k),
            _ => None,
        }
    }
    fn args(&self) -> &[Wkt] {
        match self {
            Wkt::Node(_, a) => a,
            _ => &[],
        }
    }
    /// The first quoted argument: the name of a CRS node.
    fn name(&self) -> Option<&str> {
        self.args().iter().find_map(|a| match a {
            Wkt::Text(s) => Some(s.as_str()),
            _ => None,
        })
    }
    fn text(&self) -> Option<&str> {
        match self {
            Wkt::Text(s) | Wkt::Number(s) => Some(s),
            Wkt::Node(..) => None,
        }
    }
}

/// Parses WKT text into its tree.
fn parse_wkt(s: &str) -> Result<Wkt, WktError> {
    let mut p = Parser {
        s: s.as_bytes(),
        i: 0,
        depth: 0,
    };
    p.skip_ws();
    let node = p.value()?;
    p.skip_ws();
    if p.i < p.s.len() {
        return Err(WktError::TrailingText { at: p.i });
    }
    match node {
        Wkt::Node(..) => Ok(node),
        _ => Err(WktError::NoKeyword),
    }
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    depth: usize,
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn value(&mut self) -> Result<Wkt, WktError> {
        self.skip_ws();
        match self.s.get(self.i) {
            None => Err(WktError::EndsEarly),
            Some(b'"') => {
                self.i += 1;
                let mut out = Vec::new();
                loop {
                    match self.s.get(self.i) {
                        None => return Err(WktError::Unterminated),
                        // WKT escapes a quote by doubling it.
                        Some(b'"') if self.s.get(self.i + 1) == Some(&b'"') => {
                            out.push(b'"');
                            self.i += 2;
                        }
                        Some(b'"') => {
                            self.i += 1;
                            break;
                        }
                        Some(&c) => {
                            out.push(c);
                            self.i += 1;
                        }
                    }
                }
                Ok(Wkt::Text(String::from_utf8_lossy(&out).into_owned()))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.i;
                while self.i < self.s.len()
                    && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
                {
                    self.i += 1;
                }
                let word = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                self.skip_ws();
                match self.s.get(self.i) {
                    Some(b'[') | Some(b'(') => {
                        self.depth += 1;
                        if self.depth > 64 {
                            return Err(WktError::TooDeep);
                        }
                        let close = if self.s[self.i] == b'[' { b']' } else { b')' };
                        self.i += 1;
                        let mut args = Vec::new();
                        self.skip_ws();
                        if self.s.get(self.i) == Some(&close) {
                            self.i += 1;
                        } else {
                            loop {
                                args.push(self.value()?);
                                self.skip_ws();
                                match self.s.get(self.i) {
                                    Some(b',') => self.i += 1,
                                    Some(&c) if c == close => {
                                        self.i += 1;
                                        break;
                                    }
                                    _ => {
                                        return Err(WktError::Expected {
                                            close: close as char,
                                            at: self.i,
                                        })
                                    }
                                }
                            }
                        }
                        self.depth -= 1;
                        Ok(Wkt::Node(word.to_ascii_uppercase(), args))
                    }
                    // A bare enumeration value such as `EAST` or `NORTH`.
                    _ => Ok(Wkt::Text(word)),
                }
            }
            Some(_) => {
                let start = self.i;
                while self.i < self.s.len()
                    && !matches!(self.s[self.i], b',' | b']' | b')')
                    && !self.s[self.i].is_ascii_whitespace()
                {
                    self.i += 1;
                }
                if self.i == start {
                    return Err(WktError::UnexpectedChar { at: self.i });
                }
                Ok(Wkt::Number(
                    String::from_utf8_lossy(&self.s[start..self.i]).into_owned(),
                ))
            }
        }
    }
}

const PROJECTED: &[&str] = &["PROJCS", "PROJCRS", "PROJECTEDCRS"];
const GEOGRAPHIC: &[&str] = &[
    "GEOGCS",
    "GEOGCRS",
    "GEOGRAPHICCRS",
    "GEODCRS",
    "GEODETICCRS",
];
const COMPOUND: &[&str] = &["COMPD_CS", "COMPOUNDCRS"];
const LOCAL: &[&str] = &["LOCAL_CS", "ENGCRS", "ENGINEERINGCRS"];

/// The CRS of a WKT string: the outer (horizontal) CRS node's EPSG authority,
/// else an ESRI-style UTM name, else a plain WGS 84 geographic CRS.
pub fn parse_wkt_crs(text: &str) -> Result<Crs, WktError> {
    let text = text.trim_start_matches('\u{feff}').trim();
    if text.is_empty() {
        return Err(WktError::Empty);
    }
    let mut root = parse_wkt(text)?;
    // The horizontal part of a compound CRS is its first CRS child.
    if root.keyword().is_some_and(|k| COMPOUND.contains(&k)) {
        root = root
            .args()
            .iter()
            .find(|a| {
                a.keyword()
                    .is_some_and(|k| PROJECTED.contains(&k) || GEOGRAPHIC.contains(&k))
            })
            .cloned()
            .ok_or(WktError::NoHorizontal)?;
    }
    let kw = root.keyword().unwrap_or_default().to_string();
    if LOCAL.contains(&kw.as_str()) {
        return Ok(Crs::Local);
    }
    let projected = PROJECTED.contains(&kw.as_str());
    if !projected && !GEOGRAPHIC.contains(&kw.as_str()) {
        return Err(WktError::NotACrs { keyword: kw });
    }
    if let Some(code) = epsg_authority(&root) {
        return Ok(Crs::Epsg(code));
    }
    let name = root.name().unwrap_or_default();
    if projected {
        if let Some(code) = utm_code_from_name(name) {
            return Ok(Crs::Epsg(code));
        }
    } else if is_wgs84_name(name) || root.args().iter().any(is_wgs84_datum) {
        return Ok(Crs::Epsg(4326));
    }
    Err(WktError::Unrecognised {
        keyword: kw,
        name: name.to_string(),
    })
}

const VERTICAL: &[&str] = &["VERT_CS", "VERTCRS", "VERTICALCRS"];

/// A length unit a WKT names (`UNIT` of a projected or vertical CRS, or
/// `LENGTHUNIT`), as written.
#[derive(Debug, Clone, PartialEq)]
pub struct LengthUnit {
    pub name: String,
    /// Its conversion factor to metres, when the node gives a number.
    pub to_metres: Option<f64>,
    /// Whether it lies in a vertical CRS (a compound CRS's heights).
    pub vertical: bool,
}

/// The length units of a WKT, in the order written: every `LENGTHUNIT`,
/// and every `UNIT` but those of a geographic CRS (angles). Angle and scale
/// units are left out.
pub fn length_units(text: &str) -> Result<Vec<LengthUnit>, WktError> {
    let text = text.trim_start_matches('\u{feff}').trim();
    if text.is_empty() {
        return Err(WktError::Empty);
    }
    let mut out = Vec::new();
    walk_units(&parse_wkt(text)?, false, false, &mut out);
    Ok(out)
}

/// [`length_units`] below `node`: `vertical` and `geographic` say what its
/// nearest CRS ancestor is.
fn walk_units(node: &Wkt, vertical: bool, geographic: bool, out: &mut Vec<LengthUnit>) {
    let Wkt::Node(k, args) = node else { return };
    let k = k.as_str();
    if k == "LENGTHUNIT" || (k == "UNIT" && !geographic) {
        out.push(LengthUnit {
            name: node.name().unwrap_or_default().to_string(),
            to_metres: args.iter().find_map(|a| match a {
                Wkt::Number(n) => n.parse().ok(),
                _ => None,
            }),
            vertical,
        });
        return;
    }
    let crs = |set: &[&str]| set.contains(&k);
    // WKT2's derived and projected CRSs name their base CRS with these.
    let base_geographic = k == "BASEGEOGCRS" || k == "BASEGEODCRS";
    let (vertical, geographic) = if crs(VERTICAL) || k == "BASEVERTCRS" {
        (true, false)
    } else if crs(GEOGRAPHIC) || base_geographic {
        (false, true)
    } else if crs(PROJECTED) || crs(COMPOUND) || crs(LOCAL) {
        (false, false)
    } else {
        (vertical, geographic)
    };
    for a in args {
        walk_units(a, vertical, geographic, out);
    }
}

/// `AUTHORITY["EPSG","32611"]` or `ID["EPSG",32611]` directly under `node`.
fn epsg_authority(node: &Wkt) -> Option<u32> {
    node.args().iter().rev().find_map(|a| match a {
        Wkt::Node(k, args) if k == "AUTHORITY" || k == "ID" => {
            let auth = args.first()?.text()?;
            if !auth.eq_ignore_ascii_case("EPSG") {
                return None;
            }
            args.get(1)?.text()?.trim().parse::<u32>().ok()
        }
        _ => None,
    })
}

fn normalise(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect::<String>()
        .split('_')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

fn is_wgs84_name(name: &str) -> bool {
    matches!(
        normalise(name).as_str(),
        "wgs_84" | "wgs84" | "wgs_1984" | "gcs_wgs_1984" | "world_geodetic_system_1984"
    )
}

fn is_wgs84_datum(node: &Wkt) -> bool {
    matches!(node.keyword(), Some("DATUM") | Some("GEODETICDATUM"))
        && node.name().is_some_and(|n| {
            matches!(
                normalise(n).as_str(),
                "wgs_1984" | "d_wgs_1984" | "wgs84" | "world_geodetic_system_1984"
            )
        })
}

/// "WGS_1984_UTM_Zone_11N" / "WGS 84 / UTM zone 11N" → 32611 (S → 327xx);
/// NAD83 and ETRS89 northern zones → 269xx and 258xx.
fn utm_code_from_name(name: &str) -> Option<u32> {
    let n = normalise(name);
    let (datum, rest) = n.split_once("_utm_zone_")?;
    let (digits, hemi) = rest.split_at(rest.find(|c: char| !c.is_ascii_digit())?);
    let zone: u32 = digits.parse().ok()?;
    if !(1..=60).contains(&zone) {
        return None;
    }
    let south = match hemi {
        "n" | "_n" | "_north" | "north" => false,
        "s" | "_s" | "_south" | "south" => true,
        _ => return None,
    };
    match (datum, south) {
        ("wgs_1984" | "wgs_84" | "wgs84", false) => Some(32600 + zone),
        ("wgs_1984" | "wgs_84" | "wgs84", true) => Some(32700 + zone),
        ("nad_1983" | "nad83" | "nad_83", false) if (1..=23).contains(&zone) => Some(26900 + zone),
        ("etrs_1989" | "etrs89", false) if (28..=38).contains(&zone) => Some(25800 + zone),
        _ => None,
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn length_units_are_those_of_the_projected_and_vertical_crs() {
        let compound = r#"COMPD_CS["x",PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84",UNIT["degree",0.0174532925199433]],UNIT["metre",1],AUTHORITY["EPSG","32611"]],VERT_CS["NAVD88 height (ftUS)",VERT_DATUM["North American Vertical Datum 1988",2005],UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]]]]"#;
        let u = length_units(compound).unwrap();
        assert_eq!(u.len(), 2, "{u:?}");
        assert_eq!(
            (u[0].name.as_str(), u[0].to_metres, u[0].vertical),
            ("metre", Some(1.0), false)
        );
        assert_eq!(u[1].name, "US survey foot");
        assert_eq!(u[1].to_metres, Some(0.304800609601219));
        assert!(u[1].vertical);
        // WKT2: the axis' LENGTHUNIT, the geographic CRS's ANGLEUNIT left out;
        // a foot in a name is not a unit.
        let wkt2 = r#"COMPOUNDCRS["feet in a name",PROJCRS["x (ftUS)",BASEGEOGCRS["NAD83",UNIT["degree",0.0174532925199433]],CS[Cartesian,2],AXIS["easting",east,LENGTHUNIT["metre",1]]],VERTCRS["NAVD88",CS[vertical,1],AXIS["up",up,LENGTHUNIT["foot",0.3048]]]]"#;
        let u = length_units(wkt2).unwrap();
        let names: Vec<(&str, bool)> = u.iter().map(|u| (u.name.as_str(), u.vertical)).collect();
        assert_eq!(names, vec![("metre", false), ("foot", true)]);
        assert!(length_units("").is_err());
    }

    use super::*;

    #[test]
    fn ogc_wkt1_takes_outer_authority() {
        let wkt = r#"PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433],AUTHORITY["EPSG","4326"]],PROJECTION["Transverse_Mercator"],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","32611"]]"#;
        assert_eq!(parse_wkt_crs(wkt), Ok(Crs::Epsg(32611)));
    }

    #[test]
    fn wkt2_id() {
        let wkt = r#"PROJCRS["WGS 84 / UTM zone 33N",BASEGEOGCRS["WGS 84",DATUM["World Geodetic System 1984",ELLIPSOID["WGS 84",6378137,298.257223563]],ID["EPSG",4326]],CONVERSION["UTM zone 33N",METHOD["Transverse Mercator",ID["EPSG",9807]]],CS[Cartesian,2],ID["EPSG",32633]]"#;
        assert_eq!(parse_wkt_crs(wkt), Ok(Crs::Epsg(32633)));
    }

    #[test]
    fn esri_names() {
        let esri = r#"PROJCS["WGS_1984_UTM_Zone_11N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],UNIT["Meter",1.0]]"#;
        assert_eq!(parse_wkt_crs(esri), Ok(Crs::Epsg(32611)));
        assert_eq!(
            parse_wkt_crs(r#"PROJCS["WGS_1984_UTM_Zone_19S",GEOGCS["x"]]"#),
            Ok(Crs::Epsg(32719))
        );
        assert_eq!(
            parse_wkt_crs(r#"PROJCS["NAD_1983_UTM_Zone_11N",GEOGCS["x"]]"#),
            Ok(Crs::Epsg(26911))
        );
        let geo = r#"GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]]"#;
        assert_eq!(parse_wkt_crs(geo), Ok(Crs::Epsg(4326)));
    }

    #[test]
    fn compound_takes_horizontal() {
        let wkt = r#"COMPD_CS["x",PROJCS["WGS 84 / UTM zone 11N",GEOGCS["WGS 84"],AUTHORITY["EPSG","32611"]],VERT_CS["EGM96",AUTHORITY["EPSG","5773"]],AUTHORITY["EPSG","9999"]]"#;
        assert_eq!(parse_wkt_crs(wkt), Ok(Crs::Epsg(32611)));
    }

    #[test]
    fn local_and_unknown() {
        assert_eq!(
            parse_wkt_crs(r#"LOCAL_CS["site",UNIT["m",1]]"#),
            Ok(Crs::Local)
        );
        let e = parse_wkt_crs(r#"PROJCS["My_Custom_Lambert",GEOGCS["GCS_Foo"]]"#).unwrap_err();
        assert!(e.to_string().contains("My_Custom_Lambert"), "{e}");
        assert!(parse_wkt_crs("").is_err());
        assert!(parse_wkt_crs("PROJCS[\"x\"").is_err());
        assert!(parse_wkt_crs("hello world").is_err());
        assert!(parse_wkt_crs(&"A[".repeat(1000)).is_err());
    }
}
