//! Stage `BuildScene` (last): which photons each estimate counts, from the settings: the
//! k nearest within the maximum radius (a fraction of the scene's bounding sphere). A
//! progressive render replaces it before each pass with that pass's radii
//! ([`crate::progressive::passes`]).
//!
//! Reads: [`SceneGeometry`] (the bounding sphere), [`RenderSettings`]. Writes:
//! [`Searches`]. Cost: none.

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::photon::estimate::Searches;
use crate::pipeline::settings::RenderSettings;

/// Inserts [`Searches`] from the settings.
pub fn plan_searches(geom: Res<SceneGeometry>, settings: Res<RenderSettings>, mut commands: Commands) {
    commands.insert_resource(Searches::from_settings(&settings, geom.bounds.radius));
}
