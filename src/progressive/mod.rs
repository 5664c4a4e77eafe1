//! TODO

pub mod passes;
