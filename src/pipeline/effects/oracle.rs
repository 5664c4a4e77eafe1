//! The path-tracing oracle (`--method path`): the scene's validation and geometry, the film
//! by unbiased path tracing with next-event estimation and MIS, the files; no photon pass.

use bevy_ecs::prelude::*;

use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::RenderSet;
use crate::pipeline::stage::stage;
use crate::systems::build_bvh::build_scene_bvh;
use crate::systems::path_trace::render_path_traced;
use crate::systems::validate_scene::{scene_is_valid, validate_scene};
use crate::systems::write_film::write_film;

/// Path tracing instead of photon mapping.
pub struct Oracle;

impl RenderPlugin for Oracle {
    fn build(&self, r: &mut RenderBuilder) {
        use RenderSet::*;
        r.schedule.add_systems((
            (
                stage(BuildScene, validate_scene),
                stage(BuildScene, build_scene_bvh).run_if(scene_is_valid),
            )
                .chain(),
            stage(Render, render_path_traced),
            stage(Write, write_film),
        ));
    }
}
