//! The interactive viewer: a window-free [`state::ViewerState`] with a
//! background [`planner`], and (with the `gpu` feature) both panels over it
//! ([`panes`]) and the eframe window.

pub mod error;
#[cfg(feature = "gpu")]
pub mod file_dialog;
#[cfg(feature = "gpu")]
pub mod orbit;
#[cfg(feature = "gpu")]
pub mod panes;
#[cfg(feature = "gpu")]
pub mod photo_view;
pub mod planner;
pub mod state;
#[cfg(feature = "gpu")]
pub mod window;
pub mod worker;

pub use error::ViewerError;
pub use state::{Draft, HoleVertex, ViewerState};
