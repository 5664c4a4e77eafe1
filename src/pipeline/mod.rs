//! TODO

pub mod driver;
pub mod schedule;
pub mod settings;
