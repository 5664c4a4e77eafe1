//! The render pass: camera paths to visible points, the radiance columns effects fill,
//! direct light, final gathering, the ray march through media, subsurface irradiance
//! samples, the film and its AOV layers and files, the previews' view transforms, and the
//! path-tracing oracle.

pub mod agx;
pub mod aov;
pub mod camera_path;
pub mod columns;
pub mod direct;
pub mod exr;
pub mod film;
pub mod final_gather;
pub mod march;
pub mod path;
pub mod roulette;
pub mod subsurface;
pub mod view;
pub mod visible;
pub mod window;
