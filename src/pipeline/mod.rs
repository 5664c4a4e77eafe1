//! TODO

pub mod driver;
pub mod effects;
pub mod plugin;
pub mod schedule;
pub mod sets;
pub mod settings;
pub mod stage;
