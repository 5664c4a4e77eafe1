//! The scene's geometry: triangles with watertight intersection, the CWBVH (obvhs) with
//! its per-triangle records, and transmittance along shadow rays through the volumes.

pub mod bvh;
pub mod transmittance;
pub mod triangle;
