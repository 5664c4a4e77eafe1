//! Stage `BuildScene`: decides how each scattering volume behind a smooth dielectric
//! boundary is rendered, by the dipole or by photon tracing
//! ([`crate::scene::translucency`]).
//!
//! Reads: [`SceneGeometry`], `Light` components, [`TranslucencyParams`].
//! Writes: [`TranslucencyPlan`]. Cost: one enclosed-volume sum and a point-in-volume test per
//! other triangle, per scattering volume (none in most scenes).

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::light::Light;
use crate::scene::translucency::{Translucency, TranslucencyParams, TranslucencyPlan};

/// Writes [`TranslucencyPlan`] for the scene's volumes under [`TranslucencyParams`].
pub fn plan_translucency(
    geom: Res<SceneGeometry>,
    lights: Query<&Light>,
    params: Res<TranslucencyParams>,
    mut commands: Commands,
) {
    let lights: Vec<Light> = lights.iter().copied().collect();
    commands.insert_resource(TranslucencyPlan {
        volumes: Translucency::for_scene(&geom, &lights, &params),
    });
}
