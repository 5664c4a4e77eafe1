//! # photonmap
//!
//! An offline global-illumination renderer built on Henrik Wann Jensen's two-pass photon
//! mapping, organised as a data-oriented ECS on `bevy_ecs`.
//!
//! * **Pass 1** (view independent): photons leave every light, are traced with Russian
//!   roulette and stored at diffuse hits, and each map is balanced into an implicit-heap
//!   kd-tree ([`photon`]).
//! * **Pass 2** (render), one camera tile at a time: camera rays follow mirrors and glass
//!   to visible points ([`render::visible`]); direct light, the caustic map, final
//!   gathering against the global map and the medium's glow each write their own radiance
//!   column ([`render::columns`]); the composite sums them into the film, and the files are
//!   written.
//! * **The oracle** (`--method path`): [`render::path`] is an unbiased path tracer over the
//!   same scene, emitters and materials and none of the photon maps; the test suite judges
//!   the photon mapper against it.
//!
//! Scenes, lights, materials and cameras are entities with components ([`scene`]); photons
//! live in structure-of-arrays resources ([`photon::store`]), never one entity each.
//!
//! ## Stages
//! The stages are systems in one [`bevy_ecs::schedule::Schedule`], ordered by the
//! [`pipeline::sets::RenderSet`] sets and added by plugins ([`pipeline::plugin`], one
//! file an effect in [`pipeline::effects`]); this is the one table of them. Every stage is
//! timed by a wrapper ([`pipeline::stage`]): the report lists each system's seconds, keyed
//! by the system and its set, a stage swapped in included.
//!
//! | set (postcondition) | system (plugin) | reads | writes |
//! |---|---|---|---|
//! | `BuildScene`: the scene obeys [`scene::validate`], or `InvalidScene` says why and nothing later runs | [`systems::validate_scene`] (Base) | every scene entity, `Medium` | `InvalidScene` |
//! | | [`systems::build_bvh`] (Base) | mesh entities, lights | `SceneGeometry`, `LightSet` |
//! | | [`systems::plan_translucency`] (Base) | `SceneGeometry`, `Light`s, `TranslucencyParams` | `TranslucencyPlan` |
//! | | [`systems::build_projection_maps`] (Base) | `SceneGeometry`, `LightSet`, `Medium`, `EmissionParams` | `ProjectionMaps` |
//! | | [`systems::analyze_effects`] (Base) | geometry, lights, projection maps, `Medium`, overrides, `TranslucencyPlan` | `Effects` |
//! | | [`systems::plan_searches`] (Base) | `SceneGeometry`, `EstimateParams` | `Searches` |
//! | `Emit`: each enabled map's photons leave the lights | [`systems::emit`] (GlobalIllumination, Caustics) | geometry, lights, projection maps, `EmissionParams`, `Seed` | `PhotonRays<M>` |
//! | `Bounce`: every photon stored or absorbed, with rule `R` | [`systems::bounce`] (GlobalIllumination, Caustics) | `PhotonRays<M>`, lights, `TracingParams`, `SpectralParams`, `TranslucencyPlan` | `StoredPhotons<M>`, `SubsurfaceDeposits` |
//! | `BuildMaps`: balanced kd-trees | [`systems::build_maps`] (GlobalIllumination, Caustics, Media) | `StoredPhotons<M>` | `PhotonMap<M>` |
//! | | [`systems::precompute_irradiance`] (GlobalIllumination) | `PhotonMap<Global>`, `EstimateParams`, `GatherParams` | `PhotonMap<Irradiance>` |
//! | | [`systems::sample_subsurface`] (Translucency) | geometry, lights, `SubsurfaceDeposits`, `TranslucencyPlan` | `Subsurface` |
//! | `Render`: the film holds the radiance | [`systems::render_tiles`] runs the tile schedule per camera tile ([`systems::path_trace`] instead for the oracle, plugin Oracle) | `Camera`, `CameraParams`, `OutputParams` | `Film`, `Aovs` |
//! | ↳ `TraceCameraPaths`: the tile's visible points and medium segments | [`systems::trace_camera_paths`] (Base) | `CameraTile`, camera, geometry, `CameraParams`, `SpectralParams` | `VisiblePoints` |
//! | ↳ `Shade`: one radiance column per effect | [`systems::direct_light`] (Base) | visible points, lights, `CameraParams` | `Radiance<Direct>` |
//! | | [`systems::caustic_radiance`] (Caustics, filter `F`) | visible points, `PhotonMap<Caustic>`, `CausticFilter<F>` | `Radiance<Caustics>` |
//! | | [`systems::final_gather`] (GlobalIllumination) | visible points, `PhotonMap<Global>`, `PhotonMap<Irradiance>`, `GatherParams` | `Radiance<Indirect>` |
//! | | [`systems::march_media`] (Media) | visible points, `Medium`, `PhotonMap<Volume>`, `MediaParams` | `Radiance<Media>`, `InScattered` |
//! | ↳ `Composite`: the tile's pixels | [`systems::composite`] (Base) | visible points, every registered column | the tile's `Film` and `Aovs` pixels, `RenderStats` |
//! | `Write`: the files are on disk | [`systems::write_film`] (Base, Oracle) | `Film`, `Aovs`, `OutputPaths`, `CameraParams` (the crop) | files |
//!
//! Each stage reads its own parameters (`…Params`, [`Seed`](util::rng::Seed)), which
//! [`pipeline::settings::RenderSettings::insert_stage_params`] splits the settings into.
//!
//! ## Layers
//! Each folder is a layer that imports only from the layers below it (the crate root's
//! [`Spectrum`] is everyone's); no file imports one that imports it back. `tests/layers.rs`
//! reads this list and fails on any import against it, naming the file, the line and both
//! layers. Highest first:
//! ```text
//! app          the command line, sweeps, the budget planner, the farm (feature `cli`)
//! pipeline     render sets and schedules, the render driver, settings and per-stage parameters
//! systems      the stages, one thin system a file (top-level systems/)
//! scenes       the project's own scenes as bundle builders (top-level scenes/)
//! progressive  radius schedule, fixed-point pass sums, part files, merging
//! render       visible points, camera paths, direct light, gathering, the march, subsurface, film, the oracle
//! photon       photon storage, emission, tracing rules, kd-tree, estimates
//! scene        components, validation, effects analysis, translucency plan, glTF loader and exporter
//! lights       emitters, light components, projection maps
//! geometry     triangles, the BVH, transmittance along rays
//! media        homogeneous media, nested dielectric volumes, the dipole
//! materials    BSDFs, microfacets, textures, the optics all of them share
//! util         math, random numbers, sampling, spectra, errors, statistics
//! ```
//!
//! ## Every light path counted once
//! Camera paths follow mirrors and glass (S*) to their first diffuse point x; what reaches
//! the camera is split by the last events before x (Heckbert's notation, L light, D diffuse,
//! S mirror or glass, M a scattering in the medium), each class by exactly one term. A
//! glossy-specular lobe G (rough metal without a diffuse part, rough glass, below
//! `--glossy-specular-roughness`: [`materials::bsdf::Material::glossy_specular`]) counts as
//! S in every row: camera paths, caustic photons and gather rays go on through it by
//! sampling it. Rough glass above the threshold is G for camera paths only; other glossy
//! surfaces are D, with f_r-weighted estimates.
//!
//! | path class (ending at x) | counted by |
//! |---|---|
//! | L_e seen directly (through S*) | the camera path |
//! | L_e seen through (S\|G)* with a G | shadow rays at the camera path's last glossy vertex, weighted against its BSDF-sampled continuation's meeting the emitter (power heuristic; past an S after that G, the continuation alone), both on the emission layer |
//! | L D | shadow rays (through the medium's transmittance) |
//! | L (S\|G)+ D | the caustic map (caustic pass: no medium events): L S+ D, the glossy caustics L G+ D, and chains such as L G S+ D |
//! | L … M S* D | global photons flagged `MEDIUM_LAST`, read directly at x |
//! | L … D (S\|G)* D | final gathering: gather rays through S and G (D G+ D) to a diffuse x₂ and the global map's estimate there (gather rays that reach an emitter, directly or through S and G, add nothing: the rows above hold those paths) |
//! | L M (along a camera segment) | ray-marched shadow rays |
//! | L (D, S or M)+ M (along a camera segment) | the volume map: global photons after their first flight, L S+ M from the caustic pass |
//!
//! The environment (the sky) is a light like the others, L above: a camera path that
//! leaves the scene (through S*) sees it, shadow rays hold its L D, its photons (aimed at
//! the targets' footprints) its L S+ D and the global map's rows, and a gather ray that
//! escapes adds nothing, as one that reaches a lamp.
//!
//! The oracle ([`render::path`]) counts all of them with one estimator, and `tests/transport.rs`
//! compares the two class by class.
//!
//! ## Conventions (stated once, used everywhere)
//! * Lengths in metres; glTF's right-handed frame with +Y up; a camera looks down its local -Z.
//! * Colours are linear Rec.709 RGB, each channel transported independently ([`Spectrum`]);
//!   past a dispersive glass a path carries one wavelength in nm instead ([`util::spectral`]).
//! * Power (flux) Φ in W, radiant intensity in W/sr, irradiance in W/m², radiance in W/(m² sr).
//! * Directions `wo` and `wi` point *away* from the surface; a stored photon keeps `wi`, the
//!   direction towards where it came from.
//! * Every random number is derived from the seed and a photon, pixel or sample index, so a
//!   render repeats bit for bit with any thread count.
//!
//! ## Swapping a filter or a roulette rule
//! Both are types: implement [`photon::estimate::PhotonFilter`] (or
//! [`photon::roulette::InteractionRule`]) and name it in
//! [`pipeline::schedule::render_schedule_with`]; the filter's value goes in the world
//! (`examples/custom_filter.rs`, `examples/custom_rule.rs`):
//! ```
//! use bevy_ecs::prelude::*;
//! use photonmap::photon::estimate::{CausticFilter, PhotonFilter};
//! use photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::pipeline::schedule::render_schedule_with;
//! use photonmap::photon::roulette::MaxPower;
//!
//! /// Epanechnikov: w = 1 − d²/r², whose disk integral is half the disk's area.
//! struct Epanechnikov;
//! impl PhotonFilter for Epanechnikov {
//!     fn weight(&self, d2: f32, r2: f32) -> f32 { (1.0 - d2 / r2).max(0.0) }
//!     fn normalisation(&self) -> f32 { 0.5 }
//! }
//!
//! let mut world = World::new();
//! photonmap::scenes::cornell_box(&mut world);
//! photonmap::pipeline::driver::set_camera_size(&mut world, 8, 8);
//! let settings = photonmap::pipeline::settings::RenderSettings {
//!     global_photons: 1000, caustic_photons: 10_000, spp: 1, gather_rays: 1,
//!     ..Default::default()
//! };
//! let mut schedule = render_schedule_with::<MaxPower, Epanechnikov>(&settings);
//! world.insert_resource(CausticFilter(Epanechnikov));
//! prepare_world(&mut world, settings, Default::default(), Default::default());
//! run(&mut world, &mut schedule, Some(1)).unwrap();
//! ```
//!
//! ## Swapping a stage
//! A stage is one system; [`pipeline::stage::Stages::replace_stage`] swaps it for a
//! function of your own in one call, timed like the rest. Here the global map's bounce
//! rule gives way to one that absorbs every photon, and its time is in the report:
//! ```
//! use bevy_ecs::prelude::*;
//! use photonmap::photon::store::{Global, StoredPhotons};
//! use photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::pipeline::schedule::render_schedule;
//! use photonmap::pipeline::sets::RenderSet;
//! use photonmap::pipeline::stage::Stages;
//! use photonmap::photon::roulette::MaxPower;
//! use photonmap::systems::bounce::trace_photon_bounces;
//!
//! /// A bounce rule that absorbs every photon at its first hit: no global map at all.
//! fn absorb_everything(mut commands: Commands) {
//!     commands.insert_resource(StoredPhotons::<Global>::default());
//! }
//!
//! let mut world = World::new();
//! photonmap::scenes::cornell_box(&mut world);
//! let settings = photonmap::pipeline::settings::RenderSettings {
//!     global_photons: 1000, caustic_photons: 1000, spp: 1, gather_rays: 1,
//!     ..Default::default()
//! };
//! let mut schedule = render_schedule(&settings);
//! prepare_world(&mut world, settings, Default::default(), Default::default());
//! schedule
//!     .replace_stage(&mut world, trace_photon_bounces::<Global, MaxPower>,
//!                    RenderSet::Bounce, absorb_everything)
//!     .unwrap();
//! run(&mut world, &mut schedule, Some(1)).unwrap();
//! assert_eq!(world.resource::<StoredPhotons<Global>>().len(), 0);
//! let times = world.resource::<photonmap::util::report::StageTimes>();
//! assert!(times.named("absorb_everything").is_some());
//! ```
//!
//! The render stage is a schedule of its own, run once per camera tile: take the render's
//! plugins unfinished ([`pipeline::schedule::builder`]), swap the stage in `tiles`, then
//! finish. Here direct light gives way to a system that adds none:
//! ```
//! use bevy_ecs::prelude::*;
//! use photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::pipeline::schedule::builder;
//! use photonmap::pipeline::sets::TileSet;
//! use photonmap::pipeline::stage::Stages;
//! use photonmap::systems::direct_light::direct_light;
//! use photonmap::render::visible::{Direct, Radiance};
//!
//! /// Direct light switched off: its column stays empty (zero).
//! fn no_direct_light(mut column: ResMut<Radiance<Direct>>) {
//!     column.values.clear();
//! }
//!
//! let mut world = World::new();
//! photonmap::scenes::cornell_box(&mut world);
//! photonmap::pipeline::driver::set_camera_size(&mut world, 8, 8);
//! let settings = photonmap::pipeline::settings::RenderSettings {
//!     global_photons: 1000, caustic_photons: 1000, spp: 1, gather_rays: 1,
//!     ..Default::default()
//! };
//! prepare_world(&mut world, settings.clone(), Default::default(), Default::default());
//! let mut plugins = builder(&settings);
//! plugins.tiles.replace_stage(&mut world, direct_light, TileSet::Shade, no_direct_light).unwrap();
//! let mut schedule = plugins.finish();
//! run(&mut world, &mut schedule, Some(1)).unwrap();
//! let times = world.resource::<photonmap::util::report::StageTimes>();
//! assert!(times.named("direct_light").is_none());
//! assert!(times.named("no_direct_light").is_some());
//! ```
//!
//! ## Adding an effect
//! An effect is a [`pipeline::plugin::RenderPlugin`]: one file that adds its stages and
//! registers its columns, and one [`pipeline::plugin::RenderBuilder::add`] line;
//! `examples/ambient_occlusion.rs` adds an ambient-occlusion layer that way.

#![warn(missing_docs)]
#[cfg(feature = "cli")]
pub mod app;
pub mod geometry;
pub mod lights;
pub mod materials;
pub mod media;
pub mod photon;
pub mod pipeline;
pub mod progressive;
pub mod render;
pub mod scene;
pub mod util;

#[path = "../systems/mod.rs"]
pub mod systems;

#[path = "../scenes/mod.rs"]
pub mod scenes;

/// Linear Rec.709 RGB; used for power (W), radiance (W/(m² sr)) and albedo alike.
pub type Spectrum = glam::Vec3;

/// What a scene author or a stage swapper needs, in one `use photonmap::prelude::*`.
pub mod prelude {
    pub use crate::Spectrum;
    pub use crate::lights::light::Light;
    pub use crate::media::medium::Medium;
    pub use crate::photon::estimate::{CausticFilter, Filter, PhotonFilter};
    pub use crate::photon::roulette::{InteractionRule, MaxPower, TotalPower};
    pub use crate::pipeline::driver::{prepare_world, run};
    pub use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
    pub use crate::pipeline::schedule::{builder, render_schedule, render_schedule_with};
    pub use crate::pipeline::sets::{RenderSet, TileSet};
    pub use crate::pipeline::settings::RenderSettings;
    pub use crate::pipeline::stage::{Stages, stage};
    pub use crate::render::film::{Film, OutputPaths};
    pub use crate::scene::components::{
        Camera, Emissive, Label, Material, SurfaceBundle, Transform, TriangleMesh,
    };
    pub use crate::scene::loader::load_gltf;
    pub use crate::util::error::Error;
    pub use crate::util::report::{Progress, RenderStats, StageTimes};
}
