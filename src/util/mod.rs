//! TODO

pub mod error;
pub mod math;
pub mod report;
pub mod rng;
pub mod sampler;
pub mod sampling;
pub mod spectral;
