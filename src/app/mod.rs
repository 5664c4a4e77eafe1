//! TODO

pub mod budget;
#[cfg(feature = "cli")]
pub mod cli;
pub mod farm;
#[cfg(feature = "cli")]
pub mod sweep;
