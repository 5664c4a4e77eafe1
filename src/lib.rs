//! # photonmap
//!
//! An offline global-illumination renderer built on Henrik Wann Jensen's two-pass photon
//! mapping, organised as a data-oriented ECS on `bevy_ecs`.
//!
//! * **Pass 1** (view independent): [`systems::emit`] sends photons from every light,
//!   [`systems::bounce`] traces them with Russian roulette and stores them at diffuse hits,
//!   [`systems::build_maps`] balances each map into an implicit-heap kd-tree ([`kdtree`]).
//! * **Pass 2** (render), one camera tile at a time: [`systems::trace_camera_paths`] follows
//!   camera rays through mirrors and glass to visible points ([`visible`]); direct light,
//!   the caustic map, final gathering against the global map and the medium's glow each
//!   write their own radiance column; [`systems::composite`] sums them into the film and
//!   [`systems::write_film`] writes the EXR and PNG.
//! * **The oracle** (`--method path`): [`path`] is an unbiased path tracer over the same
//!   scene, emitters and materials and none of the photon maps; the test suite judges the
//!   photon mapper against it.
//!
//! The stages are systems in one [`bevy_ecs::schedule::Schedule`], ordered by the
//! [`pipeline::RenderSet`] sets; [`pipeline::render_schedule_with`] is the table of
//! contents:
//!
//! | set (postcondition) | systems, in order |
//! |---|---|
//! | `BuildScene`: the scene is valid; geometry, lights, projection maps, `Effects` and the estimates' `Searches` exist | [`systems::validate_scene`], [`systems::build_bvh`], [`systems::build_projection_maps`], [`systems::analyze_effects`], [`systems::plan_searches`] |
//! | `Emit`: each enabled map has photons leaving the lights | [`systems::emit`] (global, caustic) |
//! | `Bounce`: every photon stored or absorbed, with rule `R` | [`systems::bounce`] (global, caustic) |
//! | `BuildMaps`: balanced kd-trees | [`systems::build_maps`] (global, caustic, volume), [`systems::precompute_irradiance`] |
//! | `Render`: the film holds the radiance | [`systems::render_tiles`] runs [`pipeline::tile_schedule`] per camera tile (or [`systems::path_trace`] for `--method path`): |
//! | ↳ `TraceCameraPaths`: the tile's visible points and medium segments | [`systems::trace_camera_paths`] |
//! | ↳ `Shade`: one radiance column per effect | [`systems::direct_light`], [`systems::caustic_radiance`] (filter `F`), [`systems::final_gather`], [`systems::march_media`] |
//! | ↳ `Composite`: the tile's pixels | [`systems::composite`] |
//! | `Write`: the files are on disk | [`systems::write_film`] |
//!
//! Each system adds its wall time to [`report::StageTimes`] under its own name (the
//! render stage's systems summed over tiles).
//! Scenes, lights, materials and cameras are entities with components ([`scene`]); photons
//! live in structure-of-arrays resources ([`photon`]), never one entity each.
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
//! S mirror or glass, M a scattering in the medium), each class by exactly one term:
//!
//! | path class (ending at x) | counted by |
//! |---|---|
//! | L_e seen directly (through S*) | the camera path |
//! | L D | shadow rays (through the medium's transmittance) |
//! | L S+ D | the caustic map (caustic pass: no medium events) |
//! | L … M S* D | global photons flagged `MEDIUM_LAST`, read directly at x |
//! | L … D S* D | final gathering: gather rays through S* to a diffuse x₂ and the global map's estimate there (gather rays that reach an emitter, directly or through S*, add nothing: the two rows above hold those paths) |
//! | L M (along a camera segment) | ray-marched shadow rays |
//! | L (D, S or M)+ M (along a camera segment) | the volume map: global photons after their first flight, L S+ M from the caustic pass |
//!
//! The oracle ([`path`]) counts all of them with one estimator, and `tests/transport.rs`
//! compares the two class by class.
//!
//! ## Conventions (stated once, used everywhere)
//! * Lengths in metres; glTF's right-handed frame with +Y up; a camera looks down its local -Z.
//! * Colours are linear Rec.709 RGB, each channel transported independently ([`Spectrum`]);
//!   past a dispersive glass a path carries one wavelength in nm instead ([`spectral`]).
//! * Power (flux) Φ in W, radiant intensity in W/sr, irradiance in W/m², radiance in W/(m² sr).
//! * Directions `wo` and `wi` point *away* from the surface; a stored photon keeps `wi`, the
//!   direction towards where it came from.
//! * Every random number is derived from the seed and a photon, pixel or sample index, so a
//!   render repeats bit for bit with any thread count.
//!
//! ## Swapping a filter or a roulette rule
//! Both are types: implement [`estimate::PhotonFilter`] (or
//! [`systems::bounce::InteractionRule`]) and name it in [`pipeline::render_schedule_with`];
//! the filter's value goes in the world (`examples/custom_filter.rs`,
//! `examples/custom_rule.rs`):
//! ```
//! use bevy_ecs::prelude::*;
//! use photonmap::photon::estimate::{CausticFilter, PhotonFilter};
//! use photonmap::pipeline::schedule::render_schedule_with, photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::systems::bounce::MaxPower;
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
//! A stage is one system; remove it from the schedule and add a function of your own in the
//! same set. Here the global map's bounce rule is replaced by one that absorbs every photon:
//! ```
//! use bevy_ecs::prelude::*;
//! use bevy_ecs::schedule::ScheduleCleanupPolicy;
//! use photonmap::photon::store::{Global, StoredPhotons};
//! use photonmap::pipeline::schedule::{render_schedule, RenderSet}, photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::systems::bounce::{trace_photon_bounces, MaxPower};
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
//!     .remove_systems_in_set(trace_photon_bounces::<Global, MaxPower>, &mut world,
//!                            ScheduleCleanupPolicy::RemoveSystemsOnly)
//!     .unwrap();
//! schedule.add_systems(absorb_everything.in_set(RenderSet::Bounce));
//! run(&mut world, &mut schedule, Some(1)).unwrap();
//! assert_eq!(world.resource::<StoredPhotons<Global>>().len(), 0);
//! ```
//!
//! The render stage is a schedule of its own ([`pipeline::tile_schedule`], run once per
//! camera tile), so one of its systems is swapped the same way; here direct light gives
//! way to a system that adds none:
//! ```
//! use bevy_ecs::prelude::*;
//! use bevy_ecs::schedule::ScheduleCleanupPolicy;
//! use photonmap::pipeline::schedule::{render_schedule_with_tiles, tile_schedule, TileSet}, photonmap::pipeline::driver::{prepare_world, run};
//! use photonmap::systems::{bounce::MaxPower, direct_light::direct_light};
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
//! let mut tiles = tile_schedule::<photonmap::photon::estimate::Filter>();
//! tiles
//!     .remove_systems_in_set(direct_light, &mut world, ScheduleCleanupPolicy::RemoveSystemsOnly)
//!     .unwrap();
//! tiles.add_systems(no_direct_light.in_set(TileSet::Shade));
//! let mut schedule = render_schedule_with_tiles::<MaxPower>(&settings, tiles);
//! run(&mut world, &mut schedule, Some(1)).unwrap();
//! let times = world.resource::<photonmap::util::report::StageTimes>();
//! assert!(times.stages.iter().all(|(name, _)| name != "direct_light"));
//! ```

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
    pub use crate::pipeline::driver::{prepare_world, run};
    pub use crate::pipeline::schedule::{RenderSet, render_schedule, render_schedule_with};
    pub use crate::pipeline::settings::RenderSettings;
    pub use crate::render::film::{Film, OutputPaths};
    pub use crate::scene::components::{
        Camera, Emissive, Label, Material, SurfaceBundle, Transform, TriangleMesh,
    };
    pub use crate::scene::loader::load_gltf;
    pub use crate::systems::bounce::{InteractionRule, MaxPower, TotalPower};
    pub use crate::util::error::Error;
    pub use crate::util::report::{Progress, RenderStats, StageTimes};
}
