//! Render stage driver, set `Render`: the film from the first camera (its `--crop` window,
//! else the frame), one [`CameraTile`]
//! after another, each run through the tile schedule
//! (the plugins' tile stages: trace camera paths, shade, composite).
//!
//! Reads: [`Camera`], [`CameraParams`], [`OutputParams`], [`Seed`], [`SampleSequence`] (if set: a progressive pass's;
//! otherwise samples 0..spp under the render's seed), [`Progress`]. Writes: [`Film`] and
//! [`Aovs`] (through the tile schedule's `composite`), [`CameraTile`], [`VisiblePoints`] and the radiance
//! columns (left holding the last tile). Cost: that of the tile schedule; the driver
//! itself only clears columns between tiles.

use bevy_ecs::prelude::*;

use crate::render::aov::{AovMode, Aovs, OutputParams};
use crate::render::camera_path::CameraParams;
use crate::render::columns::RadianceColumns;
use crate::render::film::Film;
use crate::render::visible::{CameraTile, VisiblePoints};
use crate::render::window::PixelWindow;
use crate::scene::components::Camera;
use crate::util::report::Progress;
use crate::util::rng::Seed;
use crate::util::sampler::SampleSequence;

/// An exclusive system that renders the film tile by tile with `tiles`, a schedule over
/// the current [`CameraTile`] whose shading systems fill `columns` (see
/// [`crate::pipeline::plugin`]).
pub fn render_tiles(mut tiles: Schedule, columns: RadianceColumns) -> impl FnMut(&mut World) {
    move |world: &mut World| {
        world.insert_resource(columns.clone());
        let camera = world.query::<&Camera>().iter(world).next().copied();
        let Some(camera) = camera else {
            world.insert_resource(Film::default());
            return;
        };
        let cam = *world.resource::<CameraParams>();
        let (spp, tile_samples) = (cam.spp.max(1), cam.tile_samples);
        let aov = world.resource::<OutputParams>().aov;
        let sequence = world
            .get_resource::<SampleSequence>()
            .copied()
            .unwrap_or(SampleSequence {
                seed: world.resource::<Seed>().0,
                first: 0,
            });
        let window = cam.crop.unwrap_or(PixelWindow::full(camera.width, camera.height));
        let (width, pixels) = (camera.width, window.len());
        insert_render_resources(world, window.width(), window.height(), aov, &columns);
        let per_tile = CameraTile::pixels_for(tile_samples, spp);
        let bar = world.resource::<Progress>().bar(pixels as u64, "rendering");
        for first in (0..pixels).step_by(per_tile as usize) {
            let count = per_tile.min(pixels - first);
            world.insert_resource(CameraTile {
                first,
                count,
                width,
                window,
                spp,
                sequence,
            });
            // A column whose system does not run this render reads as zero.
            for c in &columns.entries {
                c.reset(world);
            }
            tiles.run(world);
            bar.inc(count as u64);
        }
        bar.finish_and_clear();
    }
}

/// Inserts what the tile schedule reads and writes besides the scene and maps: a black
/// `width` x `height` film, its layers unless `aov` is none (one extra layer per AOV-only
/// column of `columns`), and empty visible points and columns.
pub fn insert_render_resources(
    world: &mut World,
    width: u32,
    height: u32,
    aov: AovMode,
    columns: &RadianceColumns,
) {
    world.insert_resource(Film::new(width, height));
    match aov {
        AovMode::All => world.insert_resource(Aovs::with_layers(width, height, &columns.aov_names())),
        AovMode::None => {
            world.remove_resource::<Aovs>();
        }
    }
    world.insert_resource(VisiblePoints::default());
    for c in &columns.entries {
        c.reset(world);
    }
}
