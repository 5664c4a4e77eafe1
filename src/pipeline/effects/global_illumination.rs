//! Indirect light by final gathering (Jensen): the global photon pass (also the source of
//! the volume photons and of the flux entering translucent volumes), the global map, the
//! irradiance precomputed at its photons, and gather rays at visible points (column
//! `indirect`, class L … D S* D).

use std::marker::PhantomData;

use bevy_ecs::prelude::*;

use crate::photon::roulette::InteractionRule;
use crate::photon::store::Global;
use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::{
    RenderSet, TileSet, map_built, map_emitted, map_traced, precomputed_irradiance_enabled,
};
use crate::pipeline::stage::stage;
use crate::render::visible::{Indirect, Radiance};
use crate::scene::effects::global_pass_enabled;
use crate::systems::bounce::trace_photon_bounces;
use crate::systems::build_maps::build_photon_map;
use crate::systems::emit::emit_photons;
use crate::systems::final_gather::final_gather;
use crate::systems::precompute_irradiance::precompute_irradiance;

/// The global map and final gathering, photons bounced with rule `R`.
pub struct GlobalIllumination<R>(PhantomData<R>);

impl<R> Default for GlobalIllumination<R> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

impl<R: InteractionRule> RenderPlugin for GlobalIllumination<R> {
    fn build(&self, r: &mut RenderBuilder) {
        use RenderSet::*;
        r.schedule.add_systems((
            stage(Emit, emit_photons::<Global>).run_if(global_pass_enabled),
            stage(Bounce, trace_photon_bounces::<Global, R>).run_if(map_emitted::<Global>),
            // After the caustic map: a build that consumes its photons frees them first.
            stage(BuildMaps, build_photon_map::<Global>)
                .after(build_photon_map::<crate::photon::store::Caustic>)
                .run_if(map_traced::<Global>),
            stage(BuildMaps, precompute_irradiance)
                .after(build_photon_map::<Global>)
                .run_if(precomputed_irradiance_enabled),
        ));
        r.tiles.add_systems(
            stage(TileSet::Shade, final_gather)
                .after(crate::systems::direct_light::direct_light)
                .run_if(map_built::<Global>),
        );
        r.column::<Radiance<Indirect>>();
    }
}
