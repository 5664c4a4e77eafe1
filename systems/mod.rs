//! The stages of a render, one file each, in schedule order (see
//! [`crate::pipeline::render_schedule`]):
//!
//! | set | system | reads | writes |
//! |---|---|---|---|
//! | `BuildScene` | [`validate_scene::validate_scene`] | every scene entity, `Medium` | `InvalidScene` (on a violation) |
//! | `BuildScene` | [`build_bvh::build_scene_bvh`] | mesh entities, lights | `SceneGeometry`, `LightSet` |
//! | `BuildScene` | [`build_projection_maps::build_projection_maps`] | `SceneGeometry`, `LightSet`, `Medium` | `ProjectionMaps` |
//! | `BuildScene` | [`analyze_effects::analyze_scene_effects`] | `SceneGeometry`, `LightSet`, `ProjectionMaps`, `Medium` | `Effects` |
//! | `Emit` | [`emit::emit_photons`] | `SceneGeometry`, `LightSet`, `ProjectionMaps` | `PhotonRays<M>` |
//! | `Bounce` | [`bounce::trace_photon_bounces`] | `PhotonRays<M>` | `StoredPhotons<M>` |
//! | `BuildMaps` | [`build_maps::build_photon_map`] | `StoredPhotons<M>` | `PhotonMap<M>` |
//! | `BuildMaps` | [`precompute_irradiance::precompute_irradiance`] | `PhotonMap<Global>` | `PhotonMap<Irradiance>` |
//! | `Gather` | [`gather::render_image`] | maps, geometry, camera | `Film` |
//! | `Gather` (`--method path`) | [`path_trace::render_path_traced`] | geometry, lights, medium, camera | `Film`, `FilmVariance` |
//! | `Write` | [`write_film::write_film`] | `Film`, `OutputPaths` | files |

pub mod analyze_effects;
pub mod bounce;
pub mod build_bvh;
pub mod build_maps;
pub mod build_projection_maps;
pub mod emit;
pub mod gather;
pub mod path_trace;
pub mod precompute_irradiance;
pub mod validate_scene;
pub mod write_film;
