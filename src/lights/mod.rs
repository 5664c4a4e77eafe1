//! TODO

pub mod emitter;
pub mod projection;
