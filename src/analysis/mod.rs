//! Checking a plan against the photogrammetric constraints on the terrain.

pub mod projection;
