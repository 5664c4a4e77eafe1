//! A scene authored as entity bundles, with no file: a grey floor under a point light,
//! seen from straight above. Renders it with the library and checks the pixel under the
//! light against the closed form L = (ρ/π) I / h² (direct light only: a lone plane has no
//! interreflection and no caustics, which the report says).
//!
//! `cargo run --release --example bundle_scene`

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::prelude::*;
use photonmap::scenes::quad;

fn main() -> Result<(), photonmap::util::error::Error> {
    let (albedo, intensity, height) = (0.6f32, 20.0f32, 2.0f32);
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "floor",
        quad([
            Vec3::new(-10.0, 0.0, 10.0),
            Vec3::new(10.0, 0.0, 10.0),
            Vec3::new(10.0, 0.0, -10.0),
            Vec3::new(-10.0, 0.0, -10.0),
        ]),
        Material::Diffuse {
            albedo: Spectrum::splat(albedo),
        },
    ));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, height, 0.0),
        intensity: Spectrum::splat(intensity),
    });
    // Straight down from beside the light (a camera at the light would not shadow it: point
    // lights are not geometry), a narrow field of view onto the spot under it.
    world.spawn(Camera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, 0.05, 9, 9));

    let settings = RenderSettings {
        spp: 4,
        ..RenderSettings::default()
    };
    let mut schedule = render_schedule(&settings);
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, None)?;

    let film = world.resource::<Film>();
    let centre = film.pixels[(film.width * (film.height / 2) + film.width / 2) as usize];
    let expected = albedo / std::f32::consts::PI * intensity / (height * height);
    println!(
        "radiance under the light: {} W/(m² sr), closed form {expected}",
        centre.x
    );
    for (effect, why) in &world.resource::<RenderStats>().effects {
        println!("  {effect}: {why}");
    }
    // The 9x9 image spans ±0.075 m on the floor: cos³ falls off by under 0.5% there.
    assert!(
        (centre.x / expected - 1.0).abs() < 5e-3,
        "{} vs {expected}",
        centre.x
    );
    Ok(())
}
