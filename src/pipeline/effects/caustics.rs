//! Caustics (L S+ D): photons aimed at specular objects by projection maps, stored at
//! their first diffuse hit after a mirror or glass, read by the caustic map's estimate
//! filtered by `F` (column `caustic`).

use std::marker::PhantomData;

use bevy_ecs::prelude::*;

use crate::photon::estimate::PhotonFilter;
use crate::photon::roulette::InteractionRule;
use crate::photon::store::Caustic;
use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::{RenderSet, TileSet, map_built, map_emitted, map_traced};
use crate::pipeline::stage::stage;
use crate::render::visible::{Caustics as CausticColumn, Radiance};
use crate::scene::effects::caustics_enabled;
use crate::systems::bounce::trace_photon_bounces;
use crate::systems::build_maps::build_photon_map;
use crate::systems::caustic_radiance::caustic_radiance;
use crate::systems::emit::emit_photons;

/// The caustic map, photons bounced with rule `R`, its estimate filtered by `F`.
pub struct Caustics<R, F>(PhantomData<(R, F)>);

impl<R, F> Default for Caustics<R, F> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

impl<R: InteractionRule, F: PhotonFilter> RenderPlugin for Caustics<R, F> {
    fn build(&self, r: &mut RenderBuilder) {
        use RenderSet::*;
        r.schedule.add_systems((
            stage(Emit, emit_photons::<Caustic>).run_if(caustics_enabled),
            stage(Bounce, trace_photon_bounces::<Caustic, R>).run_if(map_emitted::<Caustic>),
            stage(BuildMaps, build_photon_map::<Caustic>).run_if(map_traced::<Caustic>),
        ));
        r.tiles.add_systems(
            stage(TileSet::Shade, caustic_radiance::<F>)
                .after(crate::systems::direct_light::direct_light)
                .run_if(map_built::<Caustic>),
        );
        r.column::<Radiance<CausticColumn>>();
    }
}
