//! Stage `BuildScene` (after the BVH, before scene analysis): every light's projection
//! maps for both photon maps ([`crate::lights::projection`]).
//!
//! Reads: [`SceneGeometry`], [`LightSet`], `Medium`, [`EmissionParams`]. Writes:
//! [`ProjectionMaps`], each light's coverage in [`RenderStats`]. Cost: 1024 cone tests per
//! light and target (per triangle of an area light); well under a millisecond for the
//! shared scenes.

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::{Emitter, LightSet};
use crate::lights::light::Light;
use crate::lights::projection::ProjectionMaps;
use crate::media::medium::Medium;
use crate::photon::emission::Aiming;
use crate::photon::emission::EmissionParams;
use crate::util::report::RenderStats;

/// Builds [`ProjectionMaps`] and reports each light's coverage.
pub fn build_projection_maps(
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    medium: Option<Res<Medium>>,
    emission_params: Res<EmissionParams>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let unbounded_medium = medium.is_some_and(|m| m.sampling_sigma() > 0.0);
    let maps = ProjectionMaps::build(
        &geom,
        &lights,
        unbounded_medium,
        emission_params.aim == Aiming::Rejection,
    );
    stats.light_coverage = lights
        .emitters
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let kind = match e {
                Emitter::Area(_) => "area",
                Emitter::Volume(_) => "volume",
                Emitter::Environment(_) => "environment",
                Emitter::Punctual(Light::Point { .. }) => "point",
                Emitter::Punctual(Light::Spot { .. }) => "spot",
                Emitter::Punctual(Light::Directional { .. }) => "directional",
            };
            (
                format!("{kind} light {i}"),
                maps.global[i].coverage,
                maps.caustic[i].coverage,
            )
        })
        .collect();
    commands.insert_resource(maps);
}
