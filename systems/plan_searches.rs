//! Stage `BuildScene` (last): which photons each estimate counts, from its parameters: the
//! k nearest within the maximum radius (a fraction of the scene's bounding sphere). A
//! progressive render replaces it before each pass with that pass's radii
//! ([`crate::pipeline`]'s render driver).
//!
//! Reads: [`SceneGeometry`] (the bounding sphere), [`EstimateParams`]. Writes:
//! [`Searches`]. Cost: none.

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::photon::search::{EstimateParams, Searches};

/// Inserts [`Searches`] from the [`EstimateParams`].
pub fn plan_searches(geom: Res<SceneGeometry>, params: Res<EstimateParams>, mut commands: Commands) {
    commands.insert_resource(Searches::from_params(&params, geom.bounds.radius));
}
