//! Render stage, set `Shade`: direct light at every visible point by shadow rays
//! ([`crate::render::direct`]), ρ/π E_direct, or Σ f_r L cos / pdf at a glossy point (path class
//! L D; the environment's sampled there by MIS with the glossy lobe).
//!
//! Reads: [`VisiblePoints`], [`CameraTile`] (each point's sample sequences),
//! [`SceneGeometry`], [`LightSet`], [`Medium`] (if simulated), [`CameraParams`]. Writes: [`Radiance<Direct>`] (empty in the `--show` views).
//! Cost: visible points · (point lights + shadow_rays · area lights) rays.

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use std::f32::consts::PI;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::media::medium::Medium;
use crate::render::camera_path::CameraParams;
use crate::render::direct::{direct_irradiance, glossy_reflected};
use crate::render::visible::{CameraTile, Direct, Radiance, VisiblePoints};
use crate::scene::effects::{Effects, active_medium};
use crate::util::rng::Domain;

/// Fills [`Radiance<Direct>`] for the tile's visible points.
#[allow(clippy::too_many_arguments)]
pub fn direct_light(
    points: Res<VisiblePoints>,
    tile: Res<CameraTile>,
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    cam: Res<CameraParams>,
    mut out: ResMut<Radiance<Direct>>,
) {
    out.values.clear();
    if cam.show.is_none() {
        let medium = active_medium(medium.as_deref(), effects.as_deref());
        let p = &*points;
        (0..p.len())
            .into_par_iter()
            .map(|i| {
                let mut points = tile.sequence.points(Domain::DirectLight, p.key[i], tile.spp);
                let at = (p.origin[i], p.ng[i], p.ns[i]);
                let (m, rays) = (p.material[i], cam.shadow_rays);
                // Shadow rays cross the media from the point's volumes on, through null
                // interfaces; any other boundary blocks them.
                let medium = (&p.stack[i][0], medium);
                if m.is_glossy() {
                    let seen = (m, p.wo[i], p.eta[i]);
                    return glossy_reflected(&geom, &lights, medium, rays, at, seen, &mut points, None);
                }
                let e = direct_irradiance(&geom, &lights, medium, rays, at, &mut points);
                m.diffuse_albedo() / PI * e
            })
            .collect_into_vec(&mut out.values);
    }
}
