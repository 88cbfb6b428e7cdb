//! Writing a plan's mission to a file in one of the export formats: the one
//! path `terracover export` and the viewer's export button share.

use std::path::{Path, PathBuf};

use super::{csv, geojson, kml, qgc, wpl, Mission, MissionError, MissionOptions};
use crate::plan::Plan;

/// The export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// QGC WPL 110 `.waypoints` (Mission Planner, ArduPilot).
    Waypoints,
    /// QGroundControl `.plan`.
    QgcPlan,
    Kml,
    GeoJson,
    Csv,
}

impl Format {
    pub const ALL: [Format; 5] = [
        Format::Waypoints,
        Format::QgcPlan,
        Format::Kml,
        Format::GeoJson,
        Format::Csv,
    ];

    /// The CLI's name (`--format`).
    pub fn name(self) -> &'static str {
        match self {
            Format::Waypoints => "waypoints",
            Format::QgcPlan => "plan",
            Format::Kml => "kml",
            Format::GeoJson => "geojson",
            Format::Csv => "csv",
        }
    }

    /// The usual file extension: the same word as the format's name.
    pub fn extension(self) -> &'static str {
        self.name()
    }

    /// Viewing formats hold the photo waypoints, not autopilot items, so no
    /// item or battery limit applies to them.
    pub fn is_viewing(self) -> bool {
        matches!(self, Format::Kml | Format::GeoJson | Format::Csv)
    }
}

/// What an export wrote.
#[derive(Debug)]
pub struct Written {
    /// Each file with its count (items for autopilot formats, waypoints otherwise).
    pub files: Vec<(PathBuf, usize)>,
    /// The mission (None for a CSV of a plan without lat/lon).
    pub mission: Option<Mission>,
}

/// `name.ext` → `name-partN.ext`.
pub fn part_path(p: &Path, n: usize) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}-part{n}.{}", e.to_string_lossy()),
        None => format!("{stem}-part{n}"),
    };
    p.with_file_name(name)
}

fn write(path: &Path, text: &str) -> Result<(), MissionError> {
    crate::atomic::write(path, text.as_bytes()).map_err(|source| MissionError::Io {
        what: format!("writing {}", path.display()),
        source,
    })
}

/// Whether every waypoint has a latitude and longitude (the DEM has a CRS).
pub fn has_latlon(plan: &Plan) -> bool {
    plan.waypoints
        .iter()
        .all(|w| w.lat.is_some() && w.lon.is_some())
}

/// The one export a plan without lat/lon allows: CSV with x, y in its own
/// frame and no mission items.
pub fn xy_csv(plan: &Plan, out: &Path) -> Result<Written, MissionError> {
    write(out, &csv::write(plan, None))?;
    Ok(Written {
        files: vec![(out.to_path_buf(), plan.waypoints.len())],
        mission: None,
    })
}

/// Builds `plan`'s mission with `opt` and writes it to `out` as `format`
/// (split missions to `-partN` files), each file atomically.
///
/// The viewing formats (KML, GeoJSON, CSV) hold the photo waypoints and take
/// no item or flight-time limit; the autopilot formats (`.waypoints`,
/// `.plan`) hold the mission items, split over `opt.max_items` when
/// `opt.split` is set.
///
/// # Examples
///
/// The bundled survey, planned with the default parameters and written as
/// QGC WPL files, home below the first photo. Its mission is over the default
/// limit of 700 items, so it is split into parts, each taking off and
/// returning:
///
/// ```
/// use terracover::mission::export::{export, part_path, Format};
/// use terracover::mission::{items::home_below_first, MissionOptions};
/// use terracover::plan::{self, PlanParams, Terrain};
///
/// let dem = terracover::assets::dem()?;
/// let area = terracover::assets::area(&dem.crs)?;
/// let terrain = Terrain::build(&dem, area, Default::default())?;
/// let plan = plan::run(&terrain, &PlanParams::default())?;
///
/// let dir = tempfile::tempdir()?;
/// let out = dir.path().join("survey.waypoints");
/// let mut opt = MissionOptions::new(home_below_first(&plan)?);
/// opt.split = true;
/// let written = export(&plan, Format::Waypoints, &out, opt)?;
/// assert!(written.files.len() > 1);
/// assert_eq!(written.files[0].0, part_path(&out, 1));
/// for (path, items) in &written.files {
///     let text = std::fs::read_to_string(path)?;
///     assert!(text.starts_with("QGC WPL 110\n"));
///     // One line per item after the header, none over the limit.
///     assert_eq!(text.lines().count(), items + 1);
///     assert!(*items <= 700);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
///
/// - [`MissionError::NoLatLon`] when the plan has no latitude/longitude (its
///   DEM has no CRS); [`xy_csv`] writes such a plan.
/// - [`MissionError::BadOption`] for an option out of range (named by its
///   [`MissionParam`](super::MissionParam)), a home inside a no-fly zone, or
///   a single waypoint that no part can hold.
/// - [`MissionError::TooManyItems`] over `opt.max_items` without `opt.split`.
/// - [`MissionError::Unsafe`] when the takeoff or return leg cannot keep its
///   clearance or enters a no-fly zone.
/// - [`MissionError::Io`] when a file cannot be written (the old file stays).
pub fn export(
    plan: &Plan,
    format: Format,
    out: &Path,
    mut opt: MissionOptions,
) -> Result<Written, MissionError> {
    if !has_latlon(plan) {
        return Err(MissionError::NoLatLon {
            what: format!("the {} file", format.name()),
            crs: plan.crs.label(),
        });
    }
    if format.is_viewing() {
        opt.max_items = super::items::NO_ITEM_LIMIT;
        opt.max_flight_s = None;
    }
    let mut m = super::build(plan, &opt)?;
    let (fence, notes) = super::no_fly::fence_polygons(plan, &m)?;
    if format == Format::QgcPlan {
        m.warnings.extend(notes);
    }
    let mut files = Vec::new();
    if format.is_viewing() {
        let text = match format {
            Format::Kml => kml::write(plan, &m)?,
            Format::GeoJson => geojson::write(plan, &m)?,
            _ => csv::write(plan, Some(&m)),
        };
        write(out, &text)?;
        files.push((out.to_path_buf(), plan.waypoints.len()));
    } else {
        let many = m.parts.len() > 1;
        for (i, part) in m.parts.iter().enumerate() {
            let path = if many {
                part_path(out, i + 1)
            } else {
                out.to_path_buf()
            };
            let text = match format {
                Format::Waypoints => wpl::write(&part.items),
                _ => {
                    let label = format!("{}/{}", i + 1, m.parts.len());
                    qgc::write_with_fence(&m, part, plan.params.speed_m_s, &label, &fence)
                }
            };
            write(&path, &text)?;
            files.push((path, part.items.len()));
        }
    }
    Ok(Written {
        files,
        mission: Some(m),
    })
}
