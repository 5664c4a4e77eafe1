//! Render stage, set `Shade`: indirect diffuse light at every visible point by final
//! gathering against the global map ([`crate::render::final_gather`], path class L … D S* D).
//! In the `--show global` view, the global map's estimate ρ/π E_g read directly instead.
//!
//! Reads: [`VisiblePoints`], [`CameraTile`] (each point's sample sequences),
//! [`PhotonMap<Global>`], [`PhotonMap<Irradiance>`] (if precomputed), [`Effects`] (whether the scene has interreflection), [`Searches`], [`SceneGeometry`],
//! [`Medium`] (if simulated), [`GatherParams`], [`EstimateParams`], [`CameraParams`], [`SpectralParams`], [`Seed`]. Writes: [`Radiance<Indirect>`], the
//! gather rays' glossy bounces in [`crate::util::report::RenderStats`]. Runs only
//! when the global map was built. Cost: visible points · gather_rays rays and lookups.

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use std::f32::consts::PI;

use crate::geometry::bvh::SceneGeometry;
use crate::media::medium::Medium;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::EstimateParams;
use crate::photon::search::Searches;
use crate::photon::store::{Global, Irradiance};
use crate::render::camera_path::CameraParams;
use crate::render::camera_path::ShowMap;
use crate::render::final_gather::FinalGather;
use crate::render::final_gather::GatherParams;
use crate::render::visible::{CameraTile, Indirect, Radiance, VisiblePoints};
use crate::scene::effects::{Effects, active_medium};
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng};
use crate::util::spectral::SpectralParams;

/// Fills [`Radiance<Indirect>`] for the tile's visible points.
#[allow(clippy::too_many_arguments)]
pub fn final_gather(
    points: Res<VisiblePoints>,
    tile: Res<CameraTile>,
    global: Res<PhotonMap<Global>>,
    irradiance: Option<Res<PhotonMap<Irradiance>>>,
    effects: Option<Res<Effects>>,
    searches: Res<Searches>,
    geom: Res<SceneGeometry>,
    medium: Option<Res<Medium>>,
    gather_params: Res<GatherParams>,
    estimates: Res<EstimateParams>,
    seed: Res<Seed>,
    cam: Res<CameraParams>,
    spectral: Res<SpectralParams>,
    mut out: ResMut<Radiance<Indirect>>,
    subsurface: Option<Res<crate::render::subsurface::Subsurface>>,
    mut stats: ResMut<crate::util::report::RenderStats>,
) {
    out.values.clear();
    let gather = FinalGather {
        geom: &geom,
        global: &global,
        irradiance: irradiance.as_deref().filter(|m| !m.is_empty()),
        medium: active_medium(medium.as_deref(), effects.as_deref()),
        search: searches.global,
        estimate: estimates.global_estimate,
        spectral: crate::scene::effects::spectral_enabled(effects.as_deref()),
        wavelengths: spectral.wavelengths,
        subsurface: subsurface.as_deref(),
        glossy_bounces: Default::default(),
    };
    let interreflection = effects.as_ref().is_some_and(|e| e.indirect_diffuse.on);
    let p = &*points;
    let albedo = |i: usize| p.material[i].diffuse_albedo();
    let show_global = cam.show == Some(ShowMap::Global);
    let gathers = cam.show.is_none() && interreflection && gather_params.gather_rays > 0;
    if !global.is_empty() && (show_global || gathers) {
        (0..p.len())
            .into_par_iter()
            .map_init(KnnScratch::default, |scratch, i| {
                let glossy = p.glossy_point(i);
                if show_global {
                    if let Some(g) = glossy {
                        return gather.global_glossy(&g, scratch);
                    }
                    return gather.global_irradiance(p.origin[i].p, p.n_surface[i], albedo(i), scratch) / PI;
                }
                let mut rng = Rng::new(seed.0, Domain::FinalGather, p.key[i]);
                let mut points = tile.sequence.points(Domain::FinalGather, p.key[i], tile.spp);
                let sources = (&mut points, &mut rng);
                if let Some(g) = glossy {
                    let at = (p.origin[i], p.ng[i], p.stack[i]);
                    return gather.glossy(
                        &g,
                        at,
                        p.wavelength[i],
                        gather_params.gather_rays,
                        sources,
                        scratch,
                    );
                }
                let at = (p.origin[i], p.ng[i], p.ns[i], p.stack[i][0]);
                albedo(i) * gather.incident(at, p.wavelength[i], gather_params.gather_rays, sources, scratch)
            })
            .collect_into_vec(&mut out.values);
    }
    stats.glossy.gather_bounces += gather.glossy_bounces.into_inner();
}
