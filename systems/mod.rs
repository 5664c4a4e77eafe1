//! The stages of a render, one thin system a file: each reads its resources, calls the
//! physics in `src/`, and writes its outputs. The one table of them (set, system, plugin,
//! reads, writes) is in the crate docs, [`crate`]'s "Stages".

pub mod analyze_effects;
pub mod bounce;
pub mod build_bvh;
pub mod build_maps;
pub mod build_projection_maps;
pub mod caustic_radiance;
pub mod composite;
pub mod direct_light;
pub mod emit;
pub mod final_gather;
pub mod march_media;
pub mod path_trace;
pub mod plan_searches;
pub mod plan_translucency;
pub mod precompute_irradiance;
pub mod render_tiles;
pub mod sample_subsurface;
pub mod trace_camera_paths;
pub mod validate_scene;
pub mod write_film;
