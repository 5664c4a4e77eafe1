//! Render stage, set `Shade`: the media's glow. Along every camera segment through a
//! scattering medium, the ray march ([`crate::render::march`]: single scattering by shadow rays, multiple
//! scattering from the volume map); at every visible point, light the medium scattered
//! onto it (global photons flagged `MEDIUM_LAST`, read directly: gather rays only see
//! surfaces), path class L … M S* D.
//!
//! Reads: [`VisiblePoints`] (its segments carry their medium), [`PhotonMap<Volume>`] and [`PhotonMap<Global>`]
//! (if built), [`Searches`], [`SceneGeometry`], [`LightSet`], `Medium` (shadow rays
//! leaving a volume cross it), [`MediaParams`], [`CameraParams`], [`Seed`]. Writes:
//! [`InScattered`] (per segment) and [`Radiance<Media>`] (per visible point); in the
//! volume view only the volume map's part, in the surface-map views nothing. Runs only
//! when media are simulated (the scene's, or scattering inside closed meshes). Cost: segments · march_steps · (emitters rays +
//! one k-NN query), plus one k-NN query a visible point.

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use std::f32::consts::PI;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::media::medium::Medium;
use crate::photon::estimate::{Filter, glossy_radiance, medium_last_irradiance};
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::Searches;
use crate::photon::store::{Global, Volume, flags};
use crate::render::camera_path::CameraParams;
use crate::render::camera_path::ShowMap;
use crate::render::march::March;
use crate::render::march::MediaParams;
use crate::render::visible::{InScattered, Media, Radiance, VisiblePoints};
use crate::scene::effects::{Effects, active_medium};
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng};

/// Fills [`InScattered`] and [`Radiance<Media>`] for the tile.
#[allow(clippy::too_many_arguments)]
pub fn march_media(
    points: Res<VisiblePoints>,
    volume: Option<Res<PhotonMap<Volume>>>,
    global: Option<Res<PhotonMap<Global>>>,
    searches: Res<Searches>,
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    media_params: Res<MediaParams>,
    seed: Res<Seed>,
    cam: Res<CameraParams>,
    mut in_scattered: ResMut<InScattered>,
    mut on_surfaces: ResMut<Radiance<Media>>,
    mut stats: ResMut<crate::util::report::RenderStats>,
) {
    in_scattered.values.clear();
    on_surfaces.values.clear();
    let (show, p) = (cam.show, &*points);
    if matches!(show, None | Some(ShowMap::Volume)) {
        let march = March {
            geom: &geom,
            lights: &lights,
            volume: volume.as_deref().filter(|m| !m.is_empty()),
            steps: media_params.march_steps,
            search: searches.volume,
            single_scattering: show.is_none(),
            outside: active_medium(medium.as_deref(), effects.as_deref()),
        };
        let s = &p.segments;
        (0..s.sample.len())
            .into_par_iter()
            .map_init(KnnScratch::default, |scratch, i| {
                let mut rng = Rng::new(seed.0, Domain::MarchMedia, s.key[i]);
                let medium = (&s.medium[i], &s.stack[i], s.wavelength[i], s.planes[i]);
                march.in_scattered(s.origin[i], s.dir[i], s.length[i], medium, &mut rng, scratch)
            })
            .collect_into_vec(&mut in_scattered.values);
    }
    // The light the medium scattered onto visible points is read from the global map's
    // `MEDIUM_LAST` photons: with none of them, the estimate is zero and not searched.
    let map = global.as_deref().filter(|m| !m.is_empty());
    let medium_last = map.is_some_and(|m| m.has_photon_with(flags::surface::MEDIUM_LAST));
    if show.is_none() && map.is_some() {
        let n = p.len() as u64;
        let (run, skipped) = if medium_last { (n, 0) } else { (0, n) };
        stats.count_searches("medium_last_irradiance", run, skipped);
    }
    if let (None, Some(map), true) = (show, map, medium_last) {
        let g = searches.global;
        (0..p.len())
            .into_par_iter()
            .map_init(KnnScratch::default, |scratch, i| {
                if let Some(q) = p.glossy_point(i) {
                    let last = flags::surface::MEDIUM_LAST;
                    return glossy_radiance(map, &q, last, g.k, g.max_r2, &Filter::None, scratch);
                }
                let (x, n, albedo) = (p.origin[i].p, p.n_surface[i], p.material[i].diffuse_albedo());
                medium_last_irradiance(map, (x, n, albedo), g.k, g.max_r2, scratch) / PI
            })
            .collect_into_vec(&mut on_surfaces.values);
    }
}
