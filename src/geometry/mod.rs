//! TODO

pub mod bvh;
pub mod transmittance;
pub mod triangle;
