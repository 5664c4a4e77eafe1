//! The stages of a render, one file each, in schedule order (see
//! [`crate::pipeline::schedule::render_schedule`]):
//!
//! | set | system | reads | writes |
//! |---|---|---|---|
//! | `BuildScene` | [`validate_scene::validate_scene`] | every scene entity, `Medium` | `InvalidScene` (on a violation) |
//! | `BuildScene` | [`build_bvh::build_scene_bvh`] | mesh entities, lights | `SceneGeometry`, `LightSet` |
//! | `BuildScene` | [`build_projection_maps::build_projection_maps`] | `SceneGeometry`, `LightSet`, `Medium` | `ProjectionMaps` |
//! | `BuildScene` | [`analyze_effects::analyze_scene_effects`] | `SceneGeometry`, `LightSet`, `ProjectionMaps`, `Medium` | `Effects` |
//! | `BuildScene` | [`plan_searches::plan_searches`] | `SceneGeometry`, `RenderSettings` | `Searches` |
//! | `Emit` | [`emit::emit_photons`] | `SceneGeometry`, `LightSet`, `ProjectionMaps` | `PhotonRays<M>` (each photon's accepted attempt) |
//! | `Bounce` | [`bounce::trace_photon_bounces`] | `PhotonRays<M>` (each ray regenerated where it is traced), `LightSet`, `ProjectionMaps` | `StoredPhotons<M>`, `SubsurfaceDeposits` (global) |
//! | `BuildMaps` | [`build_maps::build_photon_map`] | `StoredPhotons<M>` (consumed under `ConsumeStoredPhotons`) | `PhotonMap<M>` |
//! | `BuildMaps` | [`precompute_irradiance::precompute_irradiance`] | `PhotonMap<Global>` | `PhotonMap<Irradiance>` |
//! | `BuildMaps` | [`sample_subsurface::sample_subsurface_irradiance`] | `SceneGeometry`, `LightSet`, `SubsurfaceDeposits`, `Medium` | `Subsurface` |
//! | `Render` | [`render_tiles::render_tiles`] | camera, settings | `Film`, by running per `CameraTile`: |
//! | ↳ `TraceCameraPaths` | [`trace_camera_paths::trace_camera_paths`] | `CameraTile`, camera, geometry, `Medium` | `VisiblePoints` |
//! | ↳ `Shade` | [`direct_light::direct_light`] | `VisiblePoints`, geometry, lights, `Medium` | `Radiance<Direct>` |
//! | ↳ `Shade` | [`caustic_radiance::caustic_radiance`] | `VisiblePoints`, `PhotonMap<Caustic>`, `CausticFilter<F>` | `Radiance<Caustics>` |
//! | ↳ `Shade` | [`final_gather::final_gather`] | `VisiblePoints`, `PhotonMap<Global>`, `PhotonMap<Irradiance>`, geometry | `Radiance<Indirect>` |
//! | ↳ `Shade` | [`march_media::march_media`] | `VisiblePoints`, `Medium`, `PhotonMap<Volume>`, `PhotonMap<Global>`, geometry, lights | `InScattered`, `Radiance<Media>` |
//! | ↳ `Composite` | [`composite::composite`] | `VisiblePoints`, the columns | the tile's `Film` and `Aovs` pixels, `RenderStats` |
//! | `Render` (`--method path`) | [`path_trace::render_path_traced`] | geometry, lights, medium, camera | `Film`, `Aovs` |
//! | `Write` | [`write_film::write_film`] | `Film`, `OutputPaths` | files |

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
