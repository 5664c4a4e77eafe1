//! The skeleton of a photon-mapped render: the scene's build (validation, geometry,
//! translucency plan, projection maps, effects analysis, the estimates' searches), camera
//! paths, direct light by shadow rays (column `direct`, class L D), the composite and the
//! files.

use bevy_ecs::prelude::*;

use crate::pipeline::plugin::{RenderBuilder, RenderPlugin};
use crate::pipeline::sets::{RenderSet, TileSet};
use crate::pipeline::stage::stage;
use crate::render::visible::{Direct, Radiance};
use crate::systems::analyze_effects::analyze_scene_effects;
use crate::systems::build_bvh::build_scene_bvh;
use crate::systems::build_projection_maps::build_projection_maps;
use crate::systems::composite::composite;
use crate::systems::direct_light::direct_light;
use crate::systems::plan_searches::plan_searches;
use crate::systems::plan_translucency::plan_translucency;
use crate::systems::trace_camera_paths::trace_camera_paths;
use crate::systems::validate_scene::{scene_is_valid, validate_scene};
use crate::systems::write_film::write_film;

/// Scene, camera paths, direct light, composite, files.
pub struct Base;

impl RenderPlugin for Base {
    fn build(&self, r: &mut RenderBuilder) {
        use RenderSet::*;
        r.schedule.add_systems(
            (
                stage(BuildScene, validate_scene),
                (
                    stage(BuildScene, build_scene_bvh),
                    stage(BuildScene, plan_translucency),
                    stage(BuildScene, build_projection_maps),
                    stage(BuildScene, analyze_scene_effects),
                    stage(BuildScene, plan_searches),
                )
                    .chain()
                    .run_if(scene_is_valid),
            )
                .chain(),
        );
        r.schedule.add_systems(stage(Write, write_film));
        r.tiles.add_systems((
            stage(TileSet::TraceCameraPaths, trace_camera_paths),
            stage(TileSet::Shade, direct_light),
            stage(TileSet::Composite, composite),
        ));
        r.column::<Radiance<Direct>>();
    }
}
