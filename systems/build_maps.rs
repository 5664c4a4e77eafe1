//! Stage `BuildMaps`: balances each map's stored photons into a kd-tree.
//!
//! Reads: [`StoredPhotons<M>`] (and each pass's [`VolumeScatter`] for the volume map).
//! Writes: [`PhotonMap<M>`]. Cost: O(n log n).

use bevy_ecs::prelude::*;

use crate::photon::kdtree::PhotonMap;
use crate::photon::store::{
    Caustic, ConsumeStoredPhotons, Global, MapLayout, StoredPhotons, Volume, VolumeScatter,
};
use crate::render::final_gather::GatherParams;
use crate::util::report::RenderStats;

/// Builds [`PhotonMap<M>`] from [`StoredPhotons<M>`] (removing them under
/// [`ConsumeStoredPhotons`]).
pub fn build_photon_map<M: MapLayout>(
    mut stored: ResMut<StoredPhotons<M>>,
    consume: Option<Res<ConsumeStoredPhotons>>,
    gather: Res<GatherParams>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let map = if consume.is_some() {
        commands.remove_resource::<StoredPhotons<M>>();
        PhotonMap::<M>::build_owned(std::mem::take(&mut *stored))
    } else {
        PhotonMap::<M>::build(&stored)
    };
    let noted = stats.effects.iter().any(|(n, _)| n == "irradiance cache");
    if M::NAME == Global::NAME && map.has_spectral() && gather.irradiance_stride > 0 && !noted {
        stats.effects.push((
            "irradiance cache".into(),
            "off: the global map holds single-wavelength photons (gather hits apply their reflectance per photon)".into(),
        ));
    }
    commands.insert_resource(map);
}

/// Merges the volume photons of both passes (global first, then caustic) and balances
/// them into [`PhotonMap<Volume>`]; keeps the merged [`StoredPhotons<Volume>`].
pub fn build_volume_map(
    global: Option<Res<VolumeScatter<Global>>>,
    caustic: Option<Res<VolumeScatter<Caustic>>>,
    mut commands: Commands,
) {
    let mut stored = StoredPhotons::<Volume>::default();
    for part in [
        global.as_deref().map(|v| &v.photons),
        caustic.as_deref().map(|v| &v.photons),
    ]
    .into_iter()
    .flatten()
    {
        stored.extend_from(part);
    }
    commands.insert_resource(PhotonMap::<Volume>::build(&stored));
    commands.insert_resource(stored);
}
