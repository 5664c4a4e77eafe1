//! Projection maps against plain rejection sampling, which is unbiased by construction:
//! the global photons' direct power and the caustic map's power arriving on the floor of
//! an area-lit and of a spot-lit scene agree within noise, and a spot aimed away from the
//! scene takes no photons and no time.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::photon::emission::Aiming;
use photonmap::photon::store::{Caustic, Global, MapLayout, StoredPhotons, flags};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::{Camera, Material, SurfaceBundle};
use photonmap::scenes::{cornell_box, icosphere, quad};
use photonmap::util::report::RenderStats;

/// Total power (sum of channels, W) of the photons of `M` on the floor (y ≈ 0, facing up)
/// that pass `keep`, and the variance of that total as a sum of independent photons.
fn floor_power<M: MapLayout>(world: &World, keep: impl Fn(u8) -> bool) -> (f64, f64) {
    let Some(s) = world.get_resource::<StoredPhotons<M>>() else {
        return (0.0, 0.0);
    };
    let (mut sum, mut sq) = (0.0, 0.0);
    for i in 0..s.len() {
        if s.position[i].y.abs() < 1e-4 && s.direction(i).y > 0.99 && keep(s.flags[i]) {
            let p = s.power[i].element_sum() as f64;
            sum += p;
            sq += p * p;
        }
    }
    (sum, sq)
}

/// Renders `build`'s scene with both emission modes and compares the floor's direct
/// global power and caustic power: |a − b| < 4 σ of the difference.
fn projection_matches_rejection(name: &str, build: impl Fn(&mut World)) -> [World; 2] {
    let worlds = [Aiming::ProjectionMaps, Aiming::Rejection].map(|emission| {
        let mut world = World::new();
        build(&mut world);
        common::set_resolution(&mut world, 4, 4);
        let settings = RenderSettings {
            global_photons: 100_000,
            caustic_photons: 100_000,
            spp: 1,
            gather_rays: 1,
            emission,
            ..RenderSettings::default()
        };
        common::render(&mut world, settings);
        world
    });
    for (what, get) in [
        (
            "direct global",
            (|w: &World| floor_power::<Global>(w, |f| f & flags::surface::DIRECT != 0))
                as fn(&World) -> (f64, f64),
        ),
        ("caustic", |w: &World| floor_power::<Caustic>(w, |_| true)),
    ] {
        let ((a, va), (b, vb)) = (get(&worlds[0]), get(&worlds[1]));
        let sigma = (va + vb).sqrt();
        eprintln!(
            "{name}, {what}: projection {a:.5} W, rejection {b:.5} W ({:+.2}%, 4 sigma {:.2}%)",
            (a / b - 1.0) * 100.0,
            400.0 * sigma / b
        );
        assert!(b > 0.0, "{name}: no {what} power on the floor");
        assert!(
            (a - b).abs() < 4.0 * sigma,
            "{name}, {what}: {a} vs {b} (sigma {sigma})"
        );
    }
    worlds
}

#[test]
fn area_lit_cornell_box_matches_rejection_sampling() {
    let [projected, _] = projection_matches_rejection("area light", cornell_box);
    let coverage = &projected.resource::<RenderStats>().light_coverage;
    // The light is inside the box: every direction reaches the scene; only a few reach the
    // spheres.
    assert_eq!(coverage.len(), 1);
    assert_eq!(coverage[0].1, 1.0);
    assert!(coverage[0].2 > 0.0 && coverage[0].2 < 0.5, "{coverage:?}");
}

/// A floor, a glass sphere on it, a spot aimed at the sphere and one aimed at the sky.
fn spot_scene(world: &mut World) {
    world.spawn(SurfaceBundle::new(
        "floor",
        quad([
            Vec3::new(-2.0, 0.0, 2.0),
            Vec3::new(2.0, 0.0, 2.0),
            Vec3::new(2.0, 0.0, -2.0),
            Vec3::new(-2.0, 0.0, -2.0),
        ]),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    world.spawn(SurfaceBundle::new(
        "glass",
        icosphere(Vec3::new(0.0, 0.3, 0.0), 0.3, 3, false),
        Material::Glass {
            ior: 1.5,
            absorption: Spectrum::ZERO,
        },
    ));
    // The upward spot is dim, so rejection sampling's 4096 tries for each of its photons
    // stay affordable in a test.
    // The aimed spot's wide cone reaches past the floor's bounding sphere, so both its maps
    // mark only part of it.
    for (position, direction, intensity, inner, outer) in [
        (
            Vec3::new(0.3, 3.5, 0.0),
            Vec3::new(-0.1, -1.0, 0.0).normalize(),
            10.0,
            1.0f32,
            1.2f32,
        ),
        (Vec3::new(0.0, 3.5, 0.5), Vec3::Y, 0.1, 0.3, 0.4),
    ] {
        world.spawn(Light::Spot {
            position,
            direction,
            intensity: Spectrum::splat(intensity),
            cos_inner: inner.cos(),
            cos_outer: outer.cos(),
        });
    }
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.0, 3.0), Vec3::ZERO, 0.8, 4, 4));
}

#[test]
fn spot_lit_scene_matches_rejection_sampling_and_the_upward_spot_costs_nothing() {
    let [projected, rejected] = projection_matches_rejection("spot lights", spot_scene);
    let coverage = &projected.resource::<RenderStats>().light_coverage;
    assert_eq!(coverage.len(), 2);
    assert!(coverage[0].1 > 0.5 && coverage[0].1 < 1.0, "{coverage:?}");
    assert!(coverage[0].2 > 0.0 && coverage[0].2 < 0.05, "{coverage:?}");
    assert_eq!(
        (coverage[1].1, coverage[1].2),
        (0.0, 0.0),
        "the upward spot reaches nothing"
    );
    // Rejection sampling spends 4096 tries on every photon of the upward spot (1% of the
    // budget: 40 tries a photon on average); the maps give it no photons at all.
    let emitted = |w: &World| {
        w.resource::<RenderStats>()
            .emitted
            .iter()
            .map(|e| e.1)
            .sum::<u64>()
    };
    assert!(
        emitted(&rejected) > 10 * emitted(&projected),
        "{} vs {} emission samples",
        emitted(&rejected),
        emitted(&projected)
    );
}

/// The floor and glass sphere of [`spot_scene`] under a point light outside the scene's
/// bounding sphere (so it emits into a cone at it, whose share of its power the coverage
/// folds in) and a slanted directional light (disk sectors).
fn point_and_directional_scene(world: &mut World) {
    spot_scene(world);
    let spots: Vec<Entity> = world
        .query::<(Entity, &Light)>()
        .iter(world)
        .map(|(e, _)| e)
        .collect();
    for e in spots {
        world.despawn(e);
    }
    world.spawn(Light::Point {
        position: Vec3::new(1.0, 4.0, 0.5),
        intensity: Spectrum::splat(10.0),
    });
    world.spawn(Light::Directional {
        direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
        irradiance: Spectrum::splat(1.0),
    });
}

#[test]
fn point_and_directional_lights_match_rejection_sampling() {
    let [projected, _] = projection_matches_rejection("point and directional", point_and_directional_scene);
    let coverage = &projected.resource::<RenderStats>().light_coverage;
    assert_eq!(coverage.len(), 2);
    // The point light emits only into the cone at the scene (under half its sphere); the
    // caustic cells are a small part of that.
    assert!(
        coverage[0].1 < 0.5 && coverage[0].2 > 0.0 && coverage[0].2 < coverage[0].1,
        "{coverage:?}"
    );
    assert!(coverage[1].2 > 0.0 && coverage[1].2 < 0.2, "{coverage:?}");
}
