//! The interactive viewer: a window-free [`state::ViewerState`] with a
//! background [`planner`], and (with the `gpu` feature) the eframe window.

pub mod planner;
pub mod state;
#[cfg(feature = "gpu")]
pub mod window;
pub mod worker;

pub use state::{Draft, ViewerState};
