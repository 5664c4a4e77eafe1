//! The shared cornell-spheres scene moved far from the world origin (a parent node's
//! translation, camera included) renders like the scene at the origin: the loader composes
//! node transforms in f64 and renders in a frame centred on the camera, rays meet
//! triangles watertight and leave them offset by their own rounding-error bound.
//!
//! Before these, 1.4 km away lost the contact shadows (relMSE 0.038 against the scene at
//! the origin, luminance −7%) and 15 km put holes in the walls (relMSE 1.8); the bounds,
//! 0.005 and 0.01, are the product's. Both renders use the same seed, so the difference is
//! what the position changes, not noise (two seeds differ by relMSE ~0.1 at these
//! settings: a far scene whose samples decorrelated would fail). Skipped with a message
//! when ../shared is absent outside CI.

mod common;

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use photonmap::Spectrum;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::film::Film;
use photonmap::scene::components::RenderOrigin;
use photonmap::scene::loader::load_gltf;

fn settings(seed: u64) -> RenderSettings {
    RenderSettings {
        global_photons: 50_000,
        caustic_photons: 100_000,
        spp: 8,
        gather_rays: 4,
        seed,
        ..RenderSettings::default()
    }
}

/// A copy of the glTF at `src` whose scene hangs under one node translated by `offset` (m).
fn translated(src: &Path, offset: [f64; 3], dir: &Path) -> PathBuf {
    let mut g: serde_json::Value = serde_json::from_slice(&std::fs::read(src).expect("read")).expect("json");
    let roots = g["scenes"][0]["nodes"].clone();
    let nodes = g["nodes"].as_array_mut().expect("nodes");
    nodes.push(serde_json::json!({ "name": "far", "translation": offset, "children": roots }));
    let parent = nodes.len() - 1;
    g["scenes"][0]["nodes"] = serde_json::json!([parent]);
    let path = dir.join(format!("far-{}.gltf", offset[0]));
    std::fs::write(&path, serde_json::to_vec(&g).expect("json")).expect("write");
    path
}

fn render(path: &Path, seed: u64) -> (Film, RenderOrigin) {
    let mut world = World::new();
    load_gltf(path, &mut world).expect("load");
    common::set_resolution(&mut world, 96, 96);
    let film = common::render(&mut world, settings(seed));
    (film, *world.resource::<RenderOrigin>())
}

/// mean((x − ref)² / (ref² + 0.01)) over pixels and channels, as ../shared/tools/compare.py.
fn rel_mse(x: &Film, reference: &Film) -> f64 {
    let n = x.pixels.len() as f64 * 3.0;
    x.pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, b): (&Spectrum, &Spectrum)| {
            (0..3)
                .map(|c| {
                    let (a, b) = (a[c] as f64, b[c] as f64);
                    (a - b).powi(2) / (b * b + 0.01)
                })
                .sum::<f64>()
        })
        .sum::<f64>()
        / n
}

#[test]
fn cornell_spheres_far_from_the_origin_renders_as_at_the_origin() {
    let Some(refs) = common::shared_refs() else {
        return;
    };
    let src = refs.join("scenes/cornell-spheres.gltf");
    let dir = std::env::temp_dir().join(format!("photonmap-far-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (at_origin, _) = render(&src, 1);
    for (offset, bound) in [
        ([1000.0, 200.0, 980.0], 0.005),
        ([10_600.0, 300.0, 10_600.0], 0.01),
    ] {
        let (far, origin) = render(&translated(&src, offset, &dir), 1);
        let e = rel_mse(&far, &at_origin);
        let km = (offset[0].powi(2) + offset[1].powi(2) + offset[2].powi(2)).sqrt() / 1000.0;
        eprintln!("{km:.1} km: relMSE {e:.2e} against the scene at the origin");
        assert!(
            (origin.0 - glam::DVec3::from(offset)).length() < 2.0,
            "render origin {:?} is not at the camera",
            origin.0
        );
        assert!(e <= bound, "{km:.1} km from the origin: relMSE {e:.2e} > {bound}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
