//! TODO

pub mod bsdf;
pub mod glossy;
pub mod microfacet;
pub mod optics;
pub mod texture;
