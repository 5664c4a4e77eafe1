//! The one cap that remains on path length, the photon tracer's segment guard
//! (`max_photon_segments`: a photon trapped by total internal reflection in lossless glass
//! is never absorbed), never ends a photon of a shipped scene at its own photon counts;
//! camera paths and the oracle's have no cap by default (Russian roulette ends them), and
//! a cap set with `--max-depth` is counted in the report like the photons'.

mod common;

use bevy_ecs::prelude::*;
use photonmap::pipeline::driver::{render_world, set_camera_size};
use photonmap::pipeline::settings::{Method, RenderSettings};
use photonmap::util::report::RenderStats;

/// The render's counters for `world` at 24x24 under `settings`.
fn stats_of(mut world: World, settings: &RenderSettings) -> RenderStats {
    set_camera_size(&mut world, 24, 24);
    let world = render_world(
        world,
        None,
        settings,
        Default::default(),
        Default::default(),
        Default::default(),
        Some(2),
    )
    .expect("renders");
    world.resource::<RenderStats>().clone()
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (5 s in release, about 30 s in the dev profile): cargo test --release --features full-tests"
)]
fn no_shipped_scene_meets_a_path_cap() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut scenes: Vec<(String, World)> = Vec::new();
    for e in photonmap::scenes::registry() {
        let mut world = World::new();
        match (e.file, e.build) {
            (Some(f), _) => {
                photonmap::scene::loader::load_gltf(&root.join("scenes").join(f), &mut world).expect("loads");
            }
            (None, Some(build)) => build(&mut world),
            (None, None) => unreachable!("a scene has a file or a builder"),
        }
        scenes.push((e.name.to_string(), world));
    }
    if let Some(refs) = common::shared_refs() {
        for name in ["cornell-diffuse", "cornell-spheres", "cornell-fog"] {
            let mut world = World::new();
            photonmap::scene::loader::load_gltf(
                &refs.join("scenes").join(format!("{name}.gltf")),
                &mut world,
            )
            .expect("loads");
            scenes.push((name.to_string(), world));
        }
    }
    assert!(scenes.len() >= 7);
    for (name, world) in scenes {
        // The default photon counts: every photon a default render traces.
        let settings = RenderSettings {
            method: Method::Photon,
            spp: 1,
            gather_rays: 1,
            ..RenderSettings::default()
        };
        let s = stats_of(world, &settings);
        assert!(
            s.capped_photon_paths.iter().all(|(_, n)| *n == 0),
            "{name}: photon paths capped: {:?}",
            s.capped_photon_paths
        );
        assert!(
            !s.capped_photon_paths.is_empty(),
            "{name}: the counter is reported"
        );
        assert_eq!(s.capped_camera_paths, 0, "{name}: camera paths capped");
    }
    // Caps set low do end paths, and the report says so: the default scene's glass sphere
    // takes more than one specular bounce, and its photons more than two segments.
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    let settings = RenderSettings {
        max_depth: Some(1),
        global_photons: 2_000,
        caustic_photons: 2_000,
        spp: 1,
        gather_rays: 1,
        max_photon_segments: 2,
        ..RenderSettings::default()
    };
    let s = &stats_of(world, &settings);
    assert!(s.capped_camera_paths > 0);
    assert!(
        s.capped_photon_paths.iter().any(|(_, n)| *n > 0),
        "{:?}",
        s.capped_photon_paths
    );
}
