//! The bottom layer: what every other layer uses and that names no renderer concept above
//! it. Vector math and frames, the seeded random numbers and low-discrepancy points,
//! sampling distributions, the spectral tables (wavelengths, CIE matching, upsampling),
//! errors (`thiserror`, with the file and the reason) and the render's statistics and
//! progress.

pub mod error;
pub mod math;
pub mod report;
pub mod rng;
pub mod sampler;
pub mod sampling;
pub mod spectral;
