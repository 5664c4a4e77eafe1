//! Render stage, set `Shade`: caustics at every visible point, ρ/π E_c from the caustic
//! map's k nearest photons weighted by the filter `F`, or Σ f_r Φ / πr² at a glossy point
//! (path class L S+ D).
//!
//! Reads: [`VisiblePoints`], [`PhotonMap<Caustic>`], [`CausticFilter<F>`], [`Searches`],
//! [`EstimateParams`], [`CameraParams`]. Writes:
//! [`Radiance<Caustics>`] (empty in the global and volume views); [`Searches`] says which
//! photons count. Runs only when the
//! caustic map was built. Cost: one k-NN query and filter a visible point.

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use std::f32::consts::PI;

use crate::photon::estimate::{CausticFilter, PhotonFilter, glossy_radiance, irradiance};
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::EstimateParams;
use crate::photon::search::Searches;
use crate::photon::store::Caustic;
use crate::render::camera_path::CameraParams;
use crate::render::camera_path::ShowMap;
use crate::render::visible::{Caustics, Radiance, VisiblePoints};

/// Fills [`Radiance<Caustics>`] for the tile's visible points.
pub fn caustic_radiance<F: PhotonFilter>(
    points: Res<VisiblePoints>,
    map: Res<PhotonMap<Caustic>>,
    filter: Res<CausticFilter<F>>,
    searches: Res<Searches>,
    estimates: Res<EstimateParams>,
    cam: Res<CameraParams>,
    mut out: ResMut<Radiance<Caustics>>,
) {
    out.values.clear();
    if matches!(cam.show, None | Some(ShowMap::Caustic)) && !map.is_empty() {
        let (search, estimate) = (searches.caustic, estimates.caustic_estimate);
        let p = &*points;
        (0..p.len())
            .into_par_iter()
            .map_init(KnnScratch::default, |scratch, i| {
                if let Some(g) = p.glossy_point(i) {
                    let (k, r2) = (search.k, search.max_r2);
                    return glossy_radiance(&map, &g, 0, k, r2, &filter.0, scratch);
                }
                let (x, n) = (p.origin[i].p, p.n_surface[i]);
                // ρ applied photon by photon: a single-wavelength photon by ρ at its wavelength.
                let albedo = p.material[i].diffuse_albedo();
                irradiance(
                    &map,
                    x,
                    n,
                    search.k,
                    search.max_r2,
                    (estimate, albedo),
                    &filter.0,
                    scratch,
                ) / PI
            })
            .collect_into_vec(&mut out.values);
    }
}
