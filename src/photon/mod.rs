//! The photon pass and its maps: structure-of-arrays photon storage and its compact
//! encodings, emission as a function of the photon's index, Russian-roulette rules, the
//! tracer, the balanced kd-tree, the searches and the radiance estimates read from it.

pub mod coverage;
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
