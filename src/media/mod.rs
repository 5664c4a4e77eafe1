//! TODO

pub mod dipole;
pub mod medium;
pub mod nested;
