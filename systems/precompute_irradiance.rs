//! Stage `BuildMaps` (after the global map): fast final gathering after Christensen
//! ("Faster photon map global illumination", 1999). Every n-th global photon becomes a
//! radiance photon that stores the irradiance estimate at its position and its surface
//! normal; final-gather rays then look up the nearest radiance photon with a matching
//! normal (a k = 1 search) instead of running a full k-nearest estimate.
//!
//! In a progressive pass (fixed radius, the disk estimate) each radiance photon's estimate
//! is divided by the share of its disk the surface covers ([`crate::photon::coverage`]):
//! the disk reaching past an edge would read low there. (The gather hits that find no
//! radiance photon within the radius run an uncorrected estimate.)
//!
//! Reads: [`PhotonMap<Global>`], [`Searches`], [`EstimateParams`], [`GatherParams`],
//! [`SceneGeometry`] (the coverage's probes). Writes: [`PhotonMap<Irradiance>`]. Cost: n /
//! stride k-NN estimates, and in a progressive pass 2 × `coverage::PROBES` short rays each.

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::photon::coverage::disk_coverage;
use crate::photon::estimate::{Estimate, Filter, irradiance};
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::EstimateParams;
use crate::photon::search::{Search, Searches};
use crate::photon::store::{Global, Irradiance, StoredPhotons, flags};
use crate::render::final_gather::GatherParams;

/// Builds [`PhotonMap<Irradiance>`] from every `gather.irradiance_stride`-th photon of the
/// global map, in slot order.
pub fn precompute_irradiance(
    global: Res<PhotonMap<Global>>,
    searches: Res<Searches>,
    estimates: Res<EstimateParams>,
    gather: Res<GatherParams>,
    geom: Res<SceneGeometry>,
    mut commands: Commands,
) {
    let stride = gather.irradiance_stride.max(1);
    let g = searches.global;
    // The probes measure the disk estimate's slab; the sphere estimate counts a ball.
    let corrected = g.k == Search::ALL && estimates.global_estimate == Estimate::Disk;
    // Every stride-th slot of the map: slots run leaf by leaf, so neighbouring queries
    // touch the same leaves and the map stays in cache. Photons on glossy surfaces keep
    // their incident direction, not a normal: they are no radiance photons (a glossy
    // gather hit runs its own estimate).
    let picked: Vec<u32> = (0..global.len() as u32)
        .step_by(stride as usize)
        .filter(|&i| global.photon_flags(i) & flags::surface::INCIDENT == 0)
        .collect();
    let mut cache = StoredPhotons::<Irradiance>::default();
    cache.position = picked.par_iter().map(|&i| global.position(i)).collect();
    cache.dir = picked.par_iter().map(|&i| global.dir_code(i)).collect();
    cache.flags = vec![0; picked.len()];
    cache.power = (0..picked.len())
        .into_par_iter()
        .map_init(KnnScratch::default, |scratch, j| {
            let (x, n) = (cache.position[j], cache.direction(j));
            let e = irradiance(
                &global,
                x,
                n,
                g.k,
                g.max_r2,
                (estimates.global_estimate, crate::Spectrum::ONE),
                &Filter::None,
                scratch,
            );
            if corrected {
                // One turn of the probes per radiance photon, spread by the golden ratio.
                let turn = (j as f64 * 0.618_033_988_749_895).fract() as f32;
                e / disk_coverage(&geom, x, n, g.max_r2.sqrt(), turn)
            } else {
                e
            }
        })
        .collect();
    drop(picked);
    commands.insert_resource(PhotonMap::build(&cache));
}
