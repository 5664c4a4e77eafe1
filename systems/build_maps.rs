//! Stage `BuildMaps`: balances each map's stored photons into a kd-tree.
//!
//! Reads: [`StoredPhotons<M>`]. Writes: [`PhotonMap<M>`]. Cost: O(n log n).

use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::kdtree::PhotonMap;
use crate::photon::{MapKind, StoredPhotons};
use crate::report::StageTimes;

/// Builds [`PhotonMap<M>`] from [`StoredPhotons<M>`].
pub fn build_photon_map<M: MapKind>(
    stored: Res<StoredPhotons<M>>,
    mut times: ResMut<StageTimes>,
    mut commands: Commands,
) {
    let start = Instant::now();
    commands.insert_resource(PhotonMap::<M>::build(&stored));
    times.record(&format!("build_{}_map", M::NAME), start.elapsed());
}
