//! Helpers shared by the integration tests: build a world, run the schedule, read results.
#![allow(dead_code)]

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use photonmap::film::{Film, OutputPaths};
use photonmap::pipeline::{prepare_world, render_schedule, run};
use photonmap::report::Progress;
use photonmap::scene::Camera;
use photonmap::settings::RenderSettings;

/// Runs the default schedule on `world` with `settings` and `threads`, no files written.
pub fn render_threads(world: &mut World, settings: RenderSettings, threads: Option<usize>) -> Film {
    let mut schedule = render_schedule(&settings);
    prepare_world(world, settings, OutputPaths::default(), Progress::default());
    run(world, &mut schedule, threads).expect("render");
    let film = world.resource::<Film>().clone();
    assert_eq!(film.non_finite_pixels(), 0, "NaN or Inf in a test image");
    film
}

/// Sets the size of every camera in `world`.
pub fn set_resolution(world: &mut World, width: u32, height: u32) {
    let mut q = world.query::<&mut Camera>();
    for mut c in q.iter_mut(world) {
        c.width = width;
        c.height = height;
    }
}

/// `../shared/refs` beside the repository, if present (it is in CI, not in a fresh clone).
pub fn shared_refs() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/refs");
    if p.join("scenes").is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/refs is absent (a fresh clone); CI has it");
        None
    }
}

/// [`render_threads`] on all cores.
pub fn render(world: &mut World, settings: RenderSettings) -> Film {
    render_threads(world, settings, None)
}

/// Despawns every mirror and glass mesh (the default box then has diffuse surfaces only).
pub fn remove_specular(world: &mut World) {
    let specular: Vec<Entity> = world
        .query::<(Entity, &photonmap::scene::Material)>()
        .iter(world)
        .filter(|(_, m)| m.is_specular())
        .map(|(e, _)| e)
        .collect();
    for e in specular {
        world.despawn(e);
    }
}
