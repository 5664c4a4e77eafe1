//! Stage `BuildMaps` (after the global photons are traced): the dipole's irradiance samples
//! on every diffusion volume's surface and their exitance ([`crate::render::subsurface`]).
//!
//! Reads: [`SceneGeometry`], [`LightSet`], [`SubsurfaceDeposits`] (the global pass's),
//! `Medium` (if simulated), [`CameraParams`], [`Seed`], `TranslucencyPlan`. Writes: [`crate::render::subsurface::Subsurface`]. Runs under the
//! translucency effect. Cost: per point, one shadow ray per punctual light and
//! 16 × `shadow_rays` per area light, a 16-nearest search of the deposits, and a sum over
//! the points within the dipole's reach (a few hundred to a few thousand).

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::media::medium::Medium;
use crate::photon::deposits::SubsurfaceDeposits;
use crate::render::camera_path::CameraParams;
use crate::render::subsurface::{Sources, build};
use crate::scene::effects::{Effects, active_medium};
use crate::scene::translucency::TranslucencyPlan;
use crate::util::report::RenderStats;
use crate::util::rng::Seed;

/// Builds [`crate::render::subsurface::Subsurface`].
#[allow(clippy::too_many_arguments)]
pub fn sample_subsurface_irradiance(
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    deposits: Option<Res<SubsurfaceDeposits>>,
    plan: Option<Res<TranslucencyPlan>>,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    seed: Res<Seed>,
    cam: Res<CameraParams>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let none = SubsurfaceDeposits::default();
    let no_plan = TranslucencyPlan::default();
    let src = Sources {
        plan: plan.as_deref().unwrap_or(&no_plan),
        lights: &lights,
        medium: active_medium(medium.as_deref(), effects.as_deref()),
        deposits: deposits.as_deref().unwrap_or(&none),
        shadow_rays: cam.shadow_rays,
        seed: seed.0,
    };
    let subsurface = build(&geom, &src);
    for c in &subsurface.clouds {
        stats.stored.push((
            format!(
                "subsurface irradiance samples (volume {}, spacing {:.2e} m)",
                c.volume, c.spacing
            ),
            c.position.len() as u64,
        ));
    }
    commands.insert_resource(subsurface);
}
