//! Render stage driver, set `Render`: the film from the first camera, one [`CameraTile`]
//! after another, each run through the tile schedule
//! ([`crate::pipeline::schedule::tile_schedule`]: trace camera paths, shade, composite).
//!
//! Reads: [`Camera`], [`CameraParams`], [`OutputParams`], [`Seed`], [`SampleSequence`] (if set: a progressive pass's;
//! otherwise samples 0..spp under the render's seed), [`Progress`]. Writes: [`Film`] and
//! [`Aovs`] (through the tile schedule's `composite`), [`CameraTile`], [`VisiblePoints`] and the radiance
//! columns (left holding the last tile). Cost: that of the tile schedule; the driver
//! itself only clears columns between tiles.

use bevy_ecs::prelude::*;

use crate::render::aov::{AovMode, Aovs, OutputParams};
use crate::render::camera_path::CameraParams;
use crate::render::film::Film;
use crate::render::visible::{
    CameraTile, Caustics, Direct, InScattered, Indirect, Media, Radiance, VisiblePoints,
};
use crate::scene::components::Camera;
use crate::util::report::Progress;
use crate::util::rng::Seed;
use crate::util::sampler::SampleSequence;

/// An exclusive system that renders the film tile by tile with `tiles`, a schedule over
/// the current [`CameraTile`] (see [`crate::pipeline::schedule::tile_schedule`]).
pub fn render_tiles(mut tiles: Schedule) -> impl FnMut(&mut World) {
    move |world: &mut World| {
        let camera = world.query::<&Camera>().iter(world).next().copied();
        let Some(camera) = camera else {
            world.insert_resource(Film::default());
            return;
        };
        let cam = world.resource::<CameraParams>();
        let (spp, tile_samples) = (cam.spp.max(1), cam.tile_samples);
        let aov = world.resource::<OutputParams>().aov;
        let sequence = world
            .get_resource::<SampleSequence>()
            .copied()
            .unwrap_or(SampleSequence {
                seed: world.resource::<Seed>().0,
                first: 0,
            });
        let (width, pixels) = (camera.width, camera.width * camera.height);
        insert_render_resources(world, camera.width, camera.height, aov);
        let per_tile = CameraTile::pixels_for(tile_samples, spp);
        let bar = world.resource::<Progress>().bar(pixels as u64, "rendering");
        for first in (0..pixels).step_by(per_tile as usize) {
            let count = per_tile.min(pixels - first);
            world.insert_resource(CameraTile {
                first,
                count,
                width,
                spp,
                sequence,
            });
            // A column whose system does not run this render reads as zero.
            world.resource_mut::<Radiance<Direct>>().values.clear();
            world.resource_mut::<Radiance<Caustics>>().values.clear();
            world.resource_mut::<Radiance<Indirect>>().values.clear();
            world.resource_mut::<Radiance<Media>>().values.clear();
            world.resource_mut::<InScattered>().values.clear();
            tiles.run(world);
            bar.inc(count as u64);
        }
        bar.finish_and_clear();
    }
}

/// Inserts what the tile schedule reads and writes besides the scene and maps: a black
/// `width` x `height` film, its layers unless `aov` is none, and empty visible points and
/// columns.
pub fn insert_render_resources(world: &mut World, width: u32, height: u32, aov: AovMode) {
    world.insert_resource(Film::new(width, height));
    match aov {
        AovMode::All => world.insert_resource(Aovs::new(width, height)),
        AovMode::None => {
            world.remove_resource::<Aovs>();
        }
    }
    world.insert_resource(VisiblePoints::default());
    world.insert_resource(Radiance::<Direct>::default());
    world.insert_resource(Radiance::<Caustics>::default());
    world.insert_resource(Radiance::<Indirect>::default());
    world.insert_resource(Radiance::<Media>::default());
    world.insert_resource(InScattered::default());
}
