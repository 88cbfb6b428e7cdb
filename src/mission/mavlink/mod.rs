//! Just enough MAVLink for the mission protocol: a codec, links, and the
//! ground-station upload with read-back.

pub mod exchange;
pub mod frame;
pub mod geofence;
pub mod normalise;
pub mod read_back;
pub mod transport;
pub mod upload;
