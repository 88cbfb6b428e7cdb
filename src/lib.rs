//! terracover: 3D coverage path planning for a quadrotor with a gimbal camera
//! over natural terrain, under photogrammetric constraints (front and side
//! overlap, constant camera-to-ground distance, camera along the terrain normal).
//!
//! ```text
//!  DEM file ──dem::load──▶ Dem ──plan::Terrain::build──▶ Surface (B-spline, eq. 1–2)
//!                                      │                + convex cells of the area
//!                                      ▼
//!  plan::run: direction (Alg. 1) → lines (eq. 3–4) → footprints (eq. 5–6)
//!             → air points (eq. 7) → gimbal (eq. 8–9) → path → stats ──▶ Plan
//!                                      │
//!            ┌─────────────────────────┼──────────────────────┐
//!            ▼                         ▼                      ▼
//!       mission (export,          scene + render          analysis
//!       MAVLink upload)           (GPU, headless)        (coverage)
//! ```

pub mod analysis;
pub mod app;
pub mod assets;
pub mod atomic;
pub mod brief;
pub mod colmap;
pub mod dem;
pub mod flightlog;
pub mod geo;
#[cfg(feature = "gpu")]
pub mod headless;
pub mod mission;
#[cfg(feature = "gpu")]
pub mod photos;
pub mod plan;
pub mod plot;
pub mod progress;
#[cfg(feature = "gpu")]
pub mod render;
pub mod scene;
pub mod surface;
#[cfg(feature = "gpu")]
pub mod ui;
