//! The scene as entities: components (meshes, materials, cameras), their validation, the
//! effects analysis (what the scene calls for, and why), the translucency plan, and the
//! glTF loader and exporter.

pub mod components;
pub mod effects;
pub mod export;
pub mod loader;
pub mod translucency;
pub mod validate;
