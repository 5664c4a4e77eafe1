//! The render schedule: the table of contents of a render.
//!
//! ```text
//! BuildScene → Emit → Bounce → BuildMaps → Render → Write
//!                                            │ per camera tile:
//!                                            └ TraceCameraPaths → Shade → Composite
//! ```
//! Each set's postcondition is documented on its variant. Optional effects are gated by
//! named run conditions, so a scene without specular surfaces never traces a caustic
//! photon or allocates a caustic map. The render stage is a schedule of its own
//! ([`tile_schedule`]), run once per [`CameraTile`](crate::render::visible::CameraTile) so its visible points stay bounded.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::photon::estimate::{Filter, PhotonFilter};
use crate::photon::kdtree::PhotonMap;
use crate::photon::store::{Caustic, Global, MapLayout, PhotonPass, PhotonRays, StoredPhotons};
use crate::photon::tracing::Interaction;
use crate::pipeline::settings::Method;
use crate::pipeline::settings::RenderSettings;
use crate::scene::effects::{
    Effects, caustics_enabled, global_pass_enabled, media_enabled, translucency_enabled,
};
use crate::systems::analyze_effects::analyze_scene_effects;
use crate::systems::bounce::{InteractionRule, MaxPower, TotalPower, trace_photon_bounces};
use crate::systems::build_bvh::build_scene_bvh;
use crate::systems::build_maps::{build_photon_map, build_volume_map};
use crate::systems::build_projection_maps::build_projection_maps;
use crate::systems::caustic_radiance::caustic_radiance;
use crate::systems::composite::composite;
use crate::systems::direct_light::direct_light;
use crate::systems::emit::emit_photons;
use crate::systems::final_gather::final_gather;
use crate::systems::march_media::march_media;
use crate::systems::path_trace::render_path_traced;
use crate::systems::plan_searches::plan_searches;
use crate::systems::plan_translucency::plan_translucency;
use crate::systems::precompute_irradiance::precompute_irradiance;
use crate::systems::render_tiles::render_tiles;
use crate::systems::sample_subsurface::sample_subsurface_irradiance;
use crate::systems::trace_camera_paths::trace_camera_paths;
use crate::systems::validate_scene::{scene_is_valid, validate_scene};
use crate::systems::write_film::write_film;

/// The coarse phases of a render, run in this order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum RenderSet {
    /// After this set, the scene obeys `crate::scene::validate` (or `InvalidScene` says why not and
    /// nothing later runs), `SceneGeometry`, `LightSet` and every light's `ProjectionMaps`
    /// exist, `Effects` says which optional effects will run, and why, and `Searches` which
    /// photons each estimate counts.
    BuildScene,
    /// After this set, each enabled map has its `PhotonRays` leaving the lights.
    Emit,
    /// After this set, every photon has been stored or absorbed (`StoredPhotons`).
    Bounce,
    /// After this set, each enabled map is a balanced kd-tree (`PhotonMap`).
    BuildMaps,
    /// After this set, the `Film` holds the rendered radiance (every tile through
    /// [`tile_schedule`], or the oracle's path tracing).
    Render,
    /// After this set, the requested files are on disk.
    Write,
}

/// The render stage's sets, run in this order for each
/// [`CameraTile`](crate::render::visible::CameraTile).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TileSet {
    /// After this set, `VisiblePoints` holds the tile's camera samples, the visible points
    /// their paths reached through mirrors and glass, and the medium segments they crossed.
    TraceCameraPaths,
    /// After this set, each shading system has written its `Radiance` column (direct
    /// light, caustics filtered by `F`, final gathering, the medium's glow); a column whose
    /// effect is off stays empty.
    Shade,
    /// After this set, the tile's pixels of `Film` hold the mean of their samples, and
    /// invalid samples are counted in `RenderStats`.
    Composite,
}

/// Run condition: the map was built.
pub fn map_built<M: MapLayout>(map: Option<Res<PhotonMap<M>>>) -> bool {
    map.is_some()
}

/// The render stage for one camera tile, the caustic estimate filtered by `F`:
///
/// | set | system | writes |
/// |---|---|---|
/// | `TraceCameraPaths` | [`trace_camera_paths`] | `VisiblePoints` |
/// | `Shade` | [`direct_light`] | `Radiance<Direct>` |
/// | `Shade` (caustic map built) | [`caustic_radiance::<F>`](caustic_radiance) | `Radiance<Caustics>` |
/// | `Shade` (global map built) | [`final_gather`] | `Radiance<Indirect>` |
/// | `Shade` (medium simulated) | [`march_media`] | `InScattered`, `Radiance<Media>` |
/// | `Composite` | [`composite`] | the tile's `Film` pixels |
///
/// To swap one of them, remove it from this schedule, add yours in the same set, and pass
/// the schedule to [`render_schedule_with_tiles`].
pub fn tile_schedule<F: PhotonFilter>() -> Schedule {
    use TileSet::*;
    let mut s = Schedule::default();
    s.set_executor(SingleThreadedExecutor::new());
    s.configure_sets((TraceCameraPaths, Shade, Composite).chain());
    s.add_systems((
        trace_camera_paths.in_set(TraceCameraPaths),
        (
            direct_light,
            caustic_radiance::<F>.run_if(map_built::<Caustic>),
            final_gather.run_if(map_built::<Global>),
            march_media.run_if(media_enabled),
        )
            .chain()
            .in_set(Shade),
        composite.in_set(Composite),
    ));
    s
}

/// Run condition: the map's emission stage ran.
pub fn map_emitted<M: PhotonPass>(rays: Option<Res<PhotonRays<M>>>) -> bool {
    rays.is_some()
}

/// Run condition: final gathering uses precomputed irradiance and the global map exists,
/// holding no single-wavelength photon (a cached irradiance could not apply the gather
/// hit's reflectance at each photon's wavelength, nor keep negative channels).
pub fn precomputed_irradiance_enabled(
    settings: Res<RenderSettings>,
    map: Option<Res<PhotonMap<Global>>>,
    effects: Option<Res<Effects>>,
) -> bool {
    settings.irradiance_stride > 0
        && settings.gather_rays > 0
        && map.is_some_and(|m| !m.is_empty() && !m.has_spectral())
        && effects.is_some_and(|e| e.indirect_diffuse.on)
}

/// Run condition: the map's photons were traced.
pub fn map_traced<M: MapLayout>(stored: Option<Res<StoredPhotons<M>>>) -> bool {
    stored.is_some()
}

/// The render schedule for `settings`: build the scene, both photon passes, render, write.
/// Choices made at build time (the method, the interaction rule) pick which systems go in;
/// `--method path` runs only `BuildScene`, `Render` (the path-tracing oracle) and `Write`.
/// The caustic filter is `settings.filter` (the world's `CausticFilter<Filter>`, which
/// [`prepare_world`] inserts).
pub fn render_schedule(settings: &RenderSettings) -> Schedule {
    schedule_until(settings, RenderSet::Write)
}

/// [`render_schedule`] with only the sets up to and including `last`: for benches and
/// tests that stop after the photon maps (`BuildMaps`) and run one stage on their own.
pub fn schedule_until(settings: &RenderSettings, last: RenderSet) -> Schedule {
    schedule_sets(settings, RenderSet::BuildScene, last)
}

/// [`render_schedule`] with only the sets from `first` to `last`, inclusive: a progressive
/// pass runs `Emit` to `Render` on a scene built once.
pub fn schedule_sets(settings: &RenderSettings, first: RenderSet, last: RenderSet) -> Schedule {
    match settings.interaction {
        Interaction::Max => build::<MaxPower>(settings, tile_schedule::<Filter>(), first, last),
        Interaction::Total => build::<TotalPower>(settings, tile_schedule::<Filter>(), first, last),
    }
}

/// [`render_schedule`] with the photon bounce's Russian-roulette rule `R` and the caustic
/// estimate's filter `F` given as types: a user's rule or filter goes in here, with its
/// value inserted as `CausticFilter(f)` (see `examples/custom_filter.rs`). The command line
/// maps to the same call; `settings.interaction` and `settings.filter` are not read.
pub fn render_schedule_with<R: InteractionRule, F: PhotonFilter>(settings: &RenderSettings) -> Schedule {
    build::<R>(
        settings,
        tile_schedule::<F>(),
        RenderSet::BuildScene,
        RenderSet::Write,
    )
}

/// [`render_schedule_with`] with the render stage given as a tile schedule (usually
/// [`tile_schedule`] with a system swapped).
pub fn render_schedule_with_tiles<R: InteractionRule>(
    settings: &RenderSettings,
    tiles: Schedule,
) -> Schedule {
    build::<R>(settings, tiles, RenderSet::BuildScene, RenderSet::Write)
}

/// The schedule's systems, set by set, from `first` to `last`.
fn build<R: InteractionRule>(
    settings: &RenderSettings,
    tiles: Schedule,
    first: RenderSet,
    last: RenderSet,
) -> Schedule {
    use RenderSet::*;
    let mut s = Schedule::default();
    s.set_executor(SingleThreadedExecutor::new());
    s.configure_sets((BuildScene, Emit, Bounce, BuildMaps, Render, Write).chain());
    // An invalid scene stops after validation (`run` returns the error).
    s.configure_sets((Emit, Bounce, BuildMaps, Render, Write).run_if(scene_is_valid));
    let upto = |set: RenderSet| first as u8 <= set as u8 && set as u8 <= last as u8;
    if settings.method == Method::Path {
        // The oracle: the scene, then the film by path tracing; no photon pass, no maps.
        if upto(BuildScene) {
            s.add_systems(
                (validate_scene, build_scene_bvh.run_if(scene_is_valid))
                    .chain()
                    .in_set(BuildScene),
            );
        }
        if upto(Render) {
            s.add_systems(render_path_traced.in_set(Render));
        }
        if upto(Write) {
            s.add_systems(write_film.in_set(Write));
        }
        return s;
    }
    if upto(BuildScene) {
        s.add_systems(
            (
                validate_scene,
                (
                    build_scene_bvh,
                    plan_translucency,
                    build_projection_maps,
                    analyze_scene_effects,
                    plan_searches,
                )
                    .chain()
                    .run_if(scene_is_valid),
            )
                .chain()
                .in_set(BuildScene),
        );
    }
    if upto(Emit) {
        s.add_systems((
            emit_photons::<Global>.in_set(Emit).run_if(global_pass_enabled),
            emit_photons::<Caustic>.in_set(Emit).run_if(caustics_enabled),
        ));
    }
    if upto(Bounce) {
        s.add_systems((
            trace_photon_bounces::<Global, R>
                .in_set(Bounce)
                .run_if(map_emitted::<Global>),
            trace_photon_bounces::<Caustic, R>
                .in_set(Bounce)
                .run_if(map_emitted::<Caustic>),
        ));
    }
    if upto(BuildMaps) {
        s.add_systems((
            // After the caustic map: a build that consumes its photons frees them first.
            build_photon_map::<Global>
                .in_set(BuildMaps)
                .after(build_photon_map::<Caustic>)
                .run_if(map_traced::<Global>),
            build_photon_map::<Caustic>
                .in_set(BuildMaps)
                .run_if(map_traced::<Caustic>),
            precompute_irradiance
                .in_set(BuildMaps)
                .after(build_photon_map::<Global>)
                .run_if(precomputed_irradiance_enabled),
            build_volume_map.in_set(BuildMaps).run_if(media_enabled),
            sample_subsurface_irradiance
                .in_set(BuildMaps)
                .run_if(translucency_enabled),
        ));
    }
    if upto(Render) {
        s.add_systems(render_tiles(tiles).in_set(Render));
    }
    if upto(Write) {
        s.add_systems(write_film.in_set(Write));
    }
    s
}
