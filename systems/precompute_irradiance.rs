//! Stage `BuildMaps` (after the global map): fast final gathering after Christensen
//! ("Faster photon map global illumination", 1999). Every n-th global photon becomes a
//! radiance photon that stores the irradiance estimate at its position and its surface
//! normal; final-gather rays then look up the nearest radiance photon with a matching
//! normal (a k = 1 search) instead of running a full k-nearest estimate.
//!
//! Reads: [`PhotonMap<Global>`], [`StoredPhotons<Global>`], [`Searches`], [`RenderSettings`].
//! Writes: [`PhotonMap<Irradiance>`]. Cost: n / stride k-NN estimates.

use std::time::Instant;

use bevy_ecs::prelude::*;
use glam::Vec3;
use rayon::prelude::*;

use crate::estimate::{Filter, Searches, irradiance};
use crate::geometry::SceneGeometry;
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::photon::{Global, Irradiance, StoredPhotons, flags};
use crate::report::{Stage, StageTimes};
use crate::settings::RenderSettings;

/// Builds [`PhotonMap<Irradiance>`] from every `settings.irradiance_stride`-th global photon.
pub fn precompute_irradiance(
    global: Res<PhotonMap<Global>>,
    stored: Res<StoredPhotons<Global>>,
    geom: Res<SceneGeometry>,
    searches: Res<Searches>,
    settings: Res<RenderSettings>,
    mut times: ResMut<StageTimes>,
    mut commands: Commands,
) {
    let start = Instant::now();
    let stride = settings.irradiance_stride.max(1) as usize;
    let g = searches.global;
    // Estimated in Morton order of position: neighbouring queries touch the same leaves,
    // which keeps the map in cache (the set, and so every estimate, is unchanged).
    // Photons on glossy surfaces keep their incident direction, not a normal: they are
    // no radiance photons (a glossy gather hit runs its own estimate).
    let mut picked: Vec<usize> = (0..stored.len())
        .step_by(stride)
        .filter(|&i| stored.flags[i] & flags::surface::INCIDENT == 0)
        .collect();
    let (lo, size) = (geom.bounds.center - geom.bounds.radius, 2.0 * geom.bounds.radius);
    picked.par_sort_by_cached_key(|&i| morton_key((stored.position[i] - lo) / size));
    let e: Vec<_> = picked
        .par_iter()
        .map_init(KnnScratch::default, |scratch, &i| {
            irradiance(
                &global,
                stored.position[i],
                stored.dir[i],
                g.k,
                g.max_r2,
                (settings.global_estimate, crate::Spectrum::ONE),
                &Filter::None,
                scratch,
            )
        })
        .collect();
    let mut cache = StoredPhotons::<Irradiance>::default();
    cache.position = picked.par_iter().map(|&i| stored.position[i]).collect();
    cache.dir = picked.par_iter().map(|&i| stored.dir[i]).collect();
    cache.flags = vec![0; picked.len()];
    cache.power = e;
    commands.insert_resource(PhotonMap::build(&cache));
    times.record(Stage::PrecomputeIrradiance, start.elapsed());
}

/// Morton (Z-order) key of a point in the unit cube, 10 bits an axis.
fn morton_key(u: Vec3) -> u32 {
    let spread = |c: f32| {
        let mut x = (c.clamp(0.0, 1.0) * 1023.0) as u32;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    spread(u.x) | (spread(u.y) << 1) | (spread(u.z) << 2)
}
