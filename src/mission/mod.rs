//! From a plan to an autopilot mission: the item sequence ([`items`]), the
//! file formats, and the MAVLink upload ([`mavlink`]). See docs/mission.md.

pub mod csv;
pub mod export;
pub mod fence;
pub mod geojson;
pub mod items;
pub mod kml;
pub mod mavlink;
pub mod no_fly;
pub mod parts;
pub mod qgc;
pub mod wpl;

pub use items::{build, AltFrame, End, Home, Mission, MissionItem, MissionOptions, Part, Trigger};

/// Errors of export and upload. `is_input` tells bad input (exit 2) from a
/// failed link or vehicle (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{what}: the plan has no latitude/longitude (its DEM has no CRS, {crs}); georeference the DEM to export {what}")]
    NoLatLon { what: String, crs: String },
    #[error("the mission has {count} items, more than the limit of {limit} (max_items); split it, or raise the limit if the autopilot has room")]
    TooManyItems { count: usize, limit: usize },
    /// A mission option or input out of range, named by its parameter
    /// (the CLI names the flag that sets it).
    #[error("{param}: {msg}")]
    BadOption { param: MissionParam, msg: String },
    #[error("--connect {spec}: {why}")]
    BadConnect { spec: String, why: String },
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("no vehicle heartbeat on {link} within {secs} s — is the vehicle connected and sending on that port? (udpout: the vehicle must listen there; udpin: the vehicle or router must send to this address)")]
    NoVehicle { link: String, secs: u64 },
    #[error("{phase}: no answer from the vehicle (system {sysid}) after {tries} tries of {timeout_ms} ms — the link was lost or the vehicle stopped responding")]
    Timeout {
        phase: String,
        sysid: u8,
        tries: u32,
        timeout_ms: u64,
    },
    #[error("{phase}: the vehicle refused the mission: MISSION_ACK {name} ({code}){hint}")]
    Nack {
        phase: String,
        code: u8,
        name: &'static str,
        hint: String,
    },
    #[error("{phase}: the vehicle's side of the transfer kept giving up, {attempts} attempts ({why}) — the link loses too much; try a longer --item-timeout-ms, more --retries, or a better link")]
    GaveUp {
        phase: &'static str,
        attempts: u32,
        why: String,
    },
    #[error("the mission is not safe to fly: {0}")]
    Unsafe(String),
    #[error("read-back differs from what was sent: {0}")]
    Mismatch(String),
    #[error("{0}")]
    Protocol(String),
    /// A failure of the fence (the no-fly zones), uploaded after the mission.
    #[error("the no-fly fence (MAV_MISSION_TYPE_FENCE, sent after the mission, which is on the vehicle and verified): {0}; the vehicle keeps the fence it had before, if any: do not fly this mission until its fence is right")]
    Fence(Box<MissionError>),
}

/// A mission parameter, as [`MissionOptions`] and the plan name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionParam {
    /// The plan's waypoints.
    Waypoints,
    /// [`MissionOptions::home`].
    Home,
    /// [`MissionOptions::clearance_m`].
    Clearance,
    /// [`MissionOptions::climb_m_s`].
    ClimbRate,
    /// [`MissionOptions::descent_m_s`].
    DescentRate,
    /// [`MissionOptions::max_flight_s`].
    MaxFlight,
    /// [`MissionOptions::max_items`].
    MaxItems,
    /// The plan's no-fly zones (`no_fly`).
    NoFly,
}

impl MissionParam {
    /// The parameter's name: the field that holds it.
    pub fn name(self) -> &'static str {
        match self {
            MissionParam::Waypoints => "waypoints",
            MissionParam::Home => "home",
            MissionParam::Clearance => "clearance_m",
            MissionParam::ClimbRate => "climb_m_s",
            MissionParam::DescentRate => "descent_m_s",
            MissionParam::MaxFlight => "max_flight_s",
            MissionParam::MaxItems => "max_items",
            MissionParam::NoFly => "no_fly",
        }
    }
}

impl std::fmt::Display for MissionParam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl MissionError {
    /// Bad input or usage (exit 2), as opposed to a link or vehicle failure.
    pub fn is_input(&self) -> bool {
        if let MissionError::Fence(e) = self {
            return e.is_input();
        }
        matches!(
            self,
            MissionError::NoLatLon { .. }
                | MissionError::TooManyItems { .. }
                | MissionError::BadOption { .. }
                | MissionError::BadConnect { .. }
        )
    }
}
