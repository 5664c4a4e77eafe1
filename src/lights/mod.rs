//! Lights: the punctual light component, emissive meshes, glowing volumes and the
//! environment as emitters
//! (sampling for shadow rays and for photons), and projection maps that aim photons at
//! their targets.

pub mod area;
pub mod emitter;
pub mod environment;
pub mod light;
pub mod projection;
pub mod projection_map;
pub mod volume;
