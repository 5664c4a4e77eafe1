//! TODO

pub mod area;
pub mod emitter;
pub mod light;
pub mod projection;
pub mod projection_map;
pub mod volume;
