//! `fog-sphere`: the seed's glass sphere in fog. A box of fog (a volume of index 1 — a null
//! interface: no reflection, no refraction — scattering σ_s 0.35 /m, absorbing σ_a 0.02 /m,
//! Henyey-Greenstein g 0.3) stands on a white floor before a grey wall; inside it a glass
//! sphere (ior 1.5, priority 1: it owns its place in the fog) under a sun at 22° from the
//! vertical. The fog must be bounded: a directional light's light through an unbounded
//! medium would have zero transmittance. Sunlight crosses the box's top by shadow rays
//! (single scattering, the sphere's shadow in the fog); the sphere focuses a volume
//! caustic below it and a caustic on the floor; multiple scattering comes from the volume
//! map.

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{cuboid, icosphere, quad, surface};
use crate::Spectrum;
use crate::lights::light::Light;
use crate::media::nested::Interior;
use crate::scene::components::{Camera, Material};
use crate::scene::loader::SceneDefaults;

/// 200 000 photons in each map, 60 in each estimate.
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(200_000),
    caustic_photons: Some(200_000),
    k: Some(60),
    k_caustic: Some(60),
    max_radius: None,
};

/// The fog's scattering coefficient σ_s, 1/m.
pub const SIGMA_S: f32 = 0.35;
/// The fog's absorption coefficient σ_a, 1/m.
pub const SIGMA_A: f32 = 0.02;
/// Centre and radius of the glass sphere, m.
pub const SPHERE: (Vec3, f32) = (Vec3::new(0.0, 0.45, 0.0), 0.3);
/// Half-width and height of the fog box, m; its base is 1 cm under the floor (the floor
/// lies in the fog, no coincident faces).
pub const FOG: (f32, f32) = (1.0, 1.4);

/// Builds the scene into `world`.
pub fn fog_sphere(world: &mut World) {
    let grey = |a: f32| Material::Diffuse {
        albedo: Spectrum::splat(a),
    };
    world.spawn(surface(
        "floor",
        quad([
            Vec3::new(-1.6, 0.0, 1.6),
            Vec3::new(1.6, 0.0, 1.6),
            Vec3::new(1.6, 0.0, -1.6),
            Vec3::new(-1.6, 0.0, -1.6),
        ]),
        grey(0.6),
    ));
    world.spawn(surface(
        "wall",
        quad([
            Vec3::new(-1.6, 0.0, -1.4),
            Vec3::new(1.6, 0.0, -1.4),
            Vec3::new(1.6, 2.0, -1.4),
            Vec3::new(-1.6, 2.0, -1.4),
        ]),
        grey(0.35),
    ));
    let (w, h) = FOG;
    world.spawn((
        surface(
            "fog",
            cuboid(Vec3::new(-w, -0.01, -w), Vec3::new(w, h, w), false),
            Material::Glass {
                ior: 1.0,
                absorption: Spectrum::splat(SIGMA_A),
            },
        ),
        Interior {
            scattering: Spectrum::splat(SIGMA_S),
            g: 0.3,
            ..Default::default()
        },
    ));
    world.spawn((
        surface(
            "glass sphere",
            icosphere(SPHERE.0, SPHERE.1, 4, false),
            Material::Glass {
                ior: 1.5,
                absorption: Spectrum::ZERO,
            },
        ),
        Interior {
            priority: 1,
            ..Default::default()
        },
    ));
    world.spawn(Light::Directional {
        direction: Vec3::new(0.3, -1.0, -0.22).normalize(),
        irradiance: Spectrum::splat(4.0),
    });
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.9, 3.2),
        Vec3::new(0.0, 0.45, 0.0),
        0.62,
        256,
        256,
    ));
}
