//! Helpers shared by the integration tests: build a world, run the schedule, read results.
#![allow(dead_code)]

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use glam::DVec3;
use photonmap::Spectrum;
use photonmap::aov::Aovs;
use photonmap::film::{Film, OutputPaths};
use photonmap::pipeline::{prepare_world, render_schedule, run};
use photonmap::report::Progress;
use photonmap::report::RenderStats;
use photonmap::scene::{Camera, TriangleMesh};
use photonmap::settings::{Method, RenderSettings};

/// Runs the default schedule on `world` with `settings` and `threads`, no files written.
pub fn render_threads(world: &mut World, settings: RenderSettings, threads: Option<usize>) -> Film {
    let mut schedule = render_schedule(&settings);
    let progress = Progress::default();
    prepare_world(world, settings, OutputPaths::default(), progress);
    run(world, &mut schedule, threads).expect("render");
    let film = world.resource::<Film>().clone();
    assert_eq!(film.non_finite_pixels(), 0, "NaN or Inf in a test image");
    assert_eq!(
        world.resource::<RenderStats>().non_finite_samples,
        0,
        "camera samples dropped for a NaN, Inf or negative value"
    );
    let photons = &world.resource::<RenderStats>().non_finite_photons;
    assert!(
        photons.iter().all(|(_, n)| *n == 0),
        "photons ended for a NaN, Inf or negative power: {photons:?}"
    );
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

/// `../shared/refs` beside the repository, if present. A fresh clone has no such folder and
/// the reference tests skip with a message; under CI (the `CI` variable set) a missing
/// folder fails the test instead, so a broken checkout cannot pass by skipping.
pub fn shared_refs() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/refs");
    if p.join("scenes").is_dir() {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!(
            "CI is set but {} is missing: the reference tests cannot run",
            p.display()
        );
    } else {
        eprintln!("skipped: ../shared/refs is absent (a fresh clone); CI has it");
        None
    }
}

/// Runs `world` through the path-tracing oracle with `spp` samples a pixel: the film and
/// its layers, the variance of each pixel's mean among them.
pub fn path_trace(world: &mut World, spp: u32, seed: u64) -> (Film, Aovs) {
    let settings = RenderSettings {
        method: Method::Path,
        spp,
        seed,
        ..RenderSettings::default()
    };
    let film = render(world, settings);
    (film, world.resource::<Aovs>().clone())
}

/// Means of `b` x `b` pixel blocks of a film, row-major, in f64 per channel.
pub fn block_means(pixels: &[Spectrum], width: u32, height: u32, b: u32) -> Vec<DVec3> {
    let (bw, bh) = (width / b, height / b);
    let mut out = vec![DVec3::ZERO; (bw * bh) as usize];
    for y in 0..bh * b {
        for x in 0..bw * b {
            out[((y / b) * bw + x / b) as usize] += pixels[(y * width + x) as usize].as_dvec3();
        }
    }
    out.iter_mut().for_each(|m| *m /= (b * b) as f64);
    out
}

/// Variance of each block mean of independent pixels: the pixels' variances summed over
/// the block, over the block's pixel count squared.
pub fn block_variances(var: &Aovs, b: u32) -> Vec<DVec3> {
    block_means(&var.variance, var.width, var.height, b)
        .into_iter()
        .map(|v| v / (b * b) as f64)
        .collect()
}

/// Rec.709 luminance of an f64 colour.
pub fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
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

/// A horizontal square of half-size `s` (m) at height `y`, front facing +Y (`up`) or −Y.
pub fn square(s: f32, y: f32, up: bool) -> TriangleMesh {
    let mut q = photonmap::scenes::quad([
        glam::Vec3::new(-s, y, s),
        glam::Vec3::new(s, y, s),
        glam::Vec3::new(s, y, -s),
        glam::Vec3::new(-s, y, -s),
    ]);
    if !up {
        q.indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    q
}
