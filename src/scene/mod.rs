//! TODO

pub mod components;
pub mod effects;
pub mod export;
pub mod loader;
pub mod translucency;
pub mod validate;
