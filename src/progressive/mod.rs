//! TODO

pub mod part;
pub mod schedule;
pub mod sums;
