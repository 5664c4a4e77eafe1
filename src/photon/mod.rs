//! TODO

pub mod deposits;
pub mod emission;
pub mod encoding;
pub mod estimate;
pub mod kdtree;
pub mod roulette;
pub mod search;
pub mod store;
pub mod tracing;
pub mod volume_estimate;
