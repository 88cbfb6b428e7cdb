//! No-fly zones: polygons the flown path must not enter (issue 17).
//!
//! This is the shared shape of a zone once read; the reader, the path check,
//! the routing around zones and the fence export all work on it.

use serde::{Deserialize, Serialize};

/// One no-fly zone, in the plan CRS (metres, the same frame as the plan's
/// `area` and waypoints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoFlyZone {
    /// A name for messages and for the fence (the file's name or the
    /// feature's `name` property).
    pub name: String,
    /// The outline, open (the first vertex is not repeated), counter-clockwise,
    /// in plan-CRS easting/northing.
    pub ring: Vec<[f64; 2]>,
    /// The altitudes the zone spans; `None` means all altitudes (the whole
    /// column above the outline is closed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<AltitudeBand>,
}

/// A closed altitude band, in metres above mean sea level in the plan's
/// vertical datum (the `altitude` section of the plan says which).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AltitudeBand {
    pub floor_amsl_m: f64,
    pub ceiling_amsl_m: f64,
}
