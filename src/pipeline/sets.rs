//! The render's sets, each documented as its postcondition, and the run conditions that
//! gate optional stages. The stage table is in the crate docs.
//!
//! ```text
//! BuildScene → Emit → Bounce → BuildMaps → Render → Write
//!                                            │ per camera tile:
//!                                            └ TraceCameraPaths → Shade → Composite
//! ```
//! Optional effects are gated by named run conditions, so a scene without specular
//! surfaces never traces a caustic photon or allocates a caustic map. The render stage is
//! a schedule of its own, run once per [`CameraTile`](crate::render::visible::CameraTile)
//! so its visible points stay bounded.

use bevy_ecs::prelude::*;

use crate::photon::kdtree::PhotonMap;
use crate::photon::store::{Global, MapLayout, PhotonPass, PhotonRays, StoredPhotons};
use crate::render::final_gather::GatherParams;
use crate::scene::effects::Effects;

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
    /// After this set, the `Film` holds the rendered radiance (every tile through the
    /// render stage's schedule, or the oracle's path tracing).
    Render,
    /// After this set, the requested files are on disk.
    Write,
}

impl RenderSet {
    /// Every set, in run order.
    pub const ALL: [RenderSet; 6] = [
        RenderSet::BuildScene,
        RenderSet::Emit,
        RenderSet::Bounce,
        RenderSet::BuildMaps,
        RenderSet::Render,
        RenderSet::Write,
    ];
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

/// Run condition: the map's emission stage ran.
pub fn map_emitted<M: PhotonPass>(rays: Option<Res<PhotonRays<M>>>) -> bool {
    rays.is_some()
}

/// Run condition: final gathering uses precomputed irradiance and the global map exists,
/// holding no single-wavelength photon (a cached irradiance could not apply the gather
/// hit's reflectance at each photon's wavelength, nor keep negative channels).
pub fn precomputed_irradiance_enabled(
    gather: Option<Res<GatherParams>>,
    map: Option<Res<PhotonMap<Global>>>,
    effects: Option<Res<Effects>>,
) -> bool {
    gather.is_some_and(|g| g.irradiance_stride > 0 && g.gather_rays > 0)
        && map.is_some_and(|m| !m.is_empty() && !m.has_spectral())
        && effects.is_some_and(|e| e.indirect_diffuse.on)
}

/// Run condition: the map's photons were traced.
pub fn map_traced<M: MapLayout>(stored: Option<Res<StoredPhotons<M>>>) -> bool {
    stored.is_some()
}
