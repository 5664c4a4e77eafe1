//! Same seed and settings give bit-identical images with 1 and 2 threads and with any
//! camera-tile size, and a different seed gives a different image.

mod common;

use bevy_ecs::prelude::*;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::film::Film;

fn render_default(threads: usize, seed: u64) -> Film {
    render_tiled(threads, seed, RenderSettings::default().tile_samples).0
}

/// The default scene at 32x32, 2 spp, with tiles of `tile_samples` camera samples; also
/// the visible points the last tile held.
fn render_tiled(threads: usize, seed: u64, tile_samples: u32) -> (Film, usize) {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 32, 32);
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 20_000,
        spp: 2,
        gather_rays: 4,
        seed,
        tile_samples,
        ..RenderSettings::default()
    };
    let film = common::render_threads(&mut world, settings, Some(threads));
    let points = world.resource::<photonmap::render::visible::VisiblePoints>();
    (film, points.samples())
}

fn bits(f: &Film) -> Vec<u32> {
    f.pixels
        .iter()
        .flat_map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn the_image_does_not_depend_on_the_tile_size() {
    // One pixel a tile (1024 tiles), 5 pixels (a tile boundary mid-row, a short last
    // tile), and the whole frame in one tile.
    let (whole, samples) = render_tiled(2, 7, 1 << 15);
    assert_eq!(samples, 32 * 32 * 2, "one tile holds the frame");
    for tile_samples in [1, 10] {
        let (tiled, samples) = render_tiled(2, 7, tile_samples);
        assert!(
            samples <= tile_samples.max(2) as usize,
            "a tile holds {samples} samples"
        );
        assert_eq!(bits(&tiled), bits(&whole), "tiles of {tile_samples} samples");
    }
}

#[test]
fn one_and_two_threads_give_identical_bytes() {
    let a = render_default(1, 7);
    let b = render_default(2, 7);
    assert_eq!(bits(&a), bits(&b));
    // Written files are identical too.
    let dir = std::env::temp_dir().join(format!("photonmap-det-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    photonmap::render::exr::write_exr(&dir.join("a.exr"), &a, None).unwrap();
    photonmap::render::exr::write_exr(&dir.join("b.exr"), &b, None).unwrap();
    assert_eq!(
        std::fs::read(dir.join("a.exr")).unwrap(),
        std::fs::read(dir.join("b.exr")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
    let c = render_default(2, 8);
    assert_ne!(bits(&a), bits(&c), "the seed must matter");
}
