//! Same seed and settings give bit-identical images with 1 and 2 threads, and a different
//! seed gives a different image.

mod common;

use bevy_ecs::prelude::*;
use photonmap::film::Film;
use photonmap::settings::RenderSettings;

fn render_default(threads: usize, seed: u64) -> Film {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 32, 32);
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 20_000,
        spp: 2,
        gather_rays: 4,
        seed,
        ..RenderSettings::default()
    };
    common::render_threads(&mut world, settings, Some(threads))
}

#[test]
fn one_and_two_threads_give_identical_bytes() {
    let a = render_default(1, 7);
    let b = render_default(2, 7);
    let bits = |f: &Film| {
        f.pixels
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    // Written files are identical too.
    let dir = std::env::temp_dir().join(format!("photonmap-det-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    a.write_exr(&dir.join("a.exr")).unwrap();
    b.write_exr(&dir.join("b.exr")).unwrap();
    assert_eq!(
        std::fs::read(dir.join("a.exr")).unwrap(),
        std::fs::read(dir.join("b.exr")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
    let c = render_default(2, 8);
    assert_ne!(bits(&a), bits(&c), "the seed must matter");
}
