//! TODO

pub mod aov;
pub mod camera_path;
pub mod columns;
pub mod direct;
pub mod exr;
pub mod film;
pub mod final_gather;
pub mod march;
pub mod path;
pub mod subsurface;
pub mod visible;
