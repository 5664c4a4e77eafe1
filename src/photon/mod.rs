//! TODO

pub mod emission;
pub mod estimate;
pub mod kdtree;
pub mod store;
pub mod tracing;
