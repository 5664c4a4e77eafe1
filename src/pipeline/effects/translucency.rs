//! Translucency by the dipole (Jensen et al. 2001): irradiance samples on the surfaces of
//! the volumes the translucency plan gives to diffusion, lit by shadow rays and by the
//! global photons' deposits; camera paths and gather rays read their exitance (no column
//! of its own: the light is counted where those paths end).

use bevy_ecs::prelude::*;

use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::RenderSet;
use crate::pipeline::stage::stage;
use crate::scene::effects::translucency_enabled;
use crate::systems::sample_subsurface::sample_subsurface_irradiance;

/// The dipole's irradiance samples.
pub struct Translucency;

impl RenderPlugin for Translucency {
    fn build(&self, r: &mut RenderBuilder) {
        r.schedule.add_systems(
            stage(RenderSet::BuildMaps, sample_subsurface_irradiance).run_if(translucency_enabled),
        );
    }
}
