//! The render as a schedule: its sets and run conditions, the stages added by plugins (one
//! file an effect), each timed by a wrapper, the settings split into per-stage
//! parameters, and the one render driver (load, prepare, passes, sums, write).

pub mod driver;
pub mod effects;
pub mod plugin;
pub mod schedule;
pub mod sets;
pub mod settings;
pub mod stage;
