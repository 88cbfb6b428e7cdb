//! The interactive viewer: a window-free [`state::ViewerState`] with a
//! background [`planner`], and (with the `gpu` feature) the eframe window.

#[cfg(feature = "gpu")]
pub mod orbit;
#[cfg(feature = "gpu")]
pub mod photo_view;
pub mod planner;
pub mod state;
#[cfg(feature = "gpu")]
pub mod window;
pub mod worker;

pub use state::{Draft, HoleVertex, ViewerState};
