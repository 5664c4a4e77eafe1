//! `marble`: the seed's light behind translucent marble. A lathe-turned figure 12 cm tall
//! (a chess queen: a foot, a slender stem, a thin collar, a flared crown and a ball) of
//! Jensen et al.'s (2001) measured marble (σ_s' 2.19-3.00 /mm, σ_a 0.0021-0.0071 /mm, index
//! 1.5) on a dark table, lit from behind by a spot and from the front by a dim lamp. Its
//! mean chord spans about 40 reduced mean free paths, so the dipole renders it
//! ([`crate::render::subsurface`]); the thin collar and the stem glow with the light that diffused
//! through them, warmer where thicker (blue is absorbed first).

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{lathe, quad, surface};
use crate::Spectrum;
use crate::lights::light::Light;
use crate::media::nested::Interior;
use crate::scene::components::{Camera, Emissive, Material};
use crate::scene::loader::SceneDefaults;

/// 200 000 global photons; few caustic ones (only the marble's surface reflection makes
/// caustics).
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(200_000),
    caustic_photons: Some(50_000),
    k: Some(50),
    k_caustic: Some(50),
    max_radius: None,
};

/// Marble's absorption coefficient σ_a, 1/m (Jensen et al. 2001, Table 1).
pub const SIGMA_A: Spectrum = Spectrum::new(2.1, 4.1, 7.1);
/// Marble's reduced scattering coefficient σ_s', 1/m (isotropic here: g = 0).
pub const SIGMA_S: Spectrum = Spectrum::new(2190.0, 2620.0, 3000.0);
/// Marble's index of refraction.
pub const IOR: f32 = 1.5;

/// Turns of the lathe.
const SEGMENTS: usize = 96;

/// The figure's profile (r, y), m, counter-clockwise from the foot's centre to the top of
/// the ball.
fn profile() -> Vec<(f32, f32)> {
    let mut p = vec![(0.0, 0.0), (0.030, 0.0), (0.030, 0.005)];
    // The foot's rounded shoulder, then the stem narrowing to 6 mm radius.
    for i in 1..=6 {
        let a = std::f32::consts::FRAC_PI_2 * i as f32 / 6.0;
        p.push((0.024 + 0.006 * a.cos(), 0.005 + 0.006 * a.sin()));
    }
    for i in 1..=12 {
        let t = i as f32 / 12.0;
        p.push((0.024 - 0.018 * t.powf(0.6), 0.011 + 0.052 * t));
    }
    // The collar: a disk 3 mm thick reaching 20 mm out.
    p.extend([
        (0.0062, 0.066),
        (0.019, 0.0665),
        (0.020, 0.068),
        (0.019, 0.0695),
        (0.0062, 0.070),
    ]);
    // The crown flaring from the neck.
    for i in 1..=10 {
        let t = i as f32 / 10.0;
        p.push((0.0062 + 0.0098 * t * t, 0.070 + 0.028 * t));
    }
    p.extend([(0.0165, 0.099), (0.0120, 0.1005), (0.0065, 0.1015)]);
    // The ball on top, radius 8 mm, from where it meets the crown to the axis.
    let (c, r) = (0.1085f32, 0.008f32);
    let a0 = ((0.1015 - c) / r).asin();
    for i in 0..=12 {
        let a = a0 + (std::f32::consts::FRAC_PI_2 - a0) * i as f32 / 12.0;
        p.push((if i == 12 { 0.0 } else { r * a.cos() }, c + r * a.sin()));
    }
    p
}

/// Builds the scene into `world`.
pub fn marble(world: &mut World) {
    world.spawn(surface(
        "table",
        quad([
            Vec3::new(-0.6, 0.0, 0.6),
            Vec3::new(0.6, 0.0, 0.6),
            Vec3::new(0.6, 0.0, -0.6),
            Vec3::new(-0.6, 0.0, -0.6),
        ]),
        Material::Diffuse {
            albedo: Spectrum::new(0.12, 0.1, 0.09),
        },
    ));
    world.spawn(surface(
        "backdrop",
        quad([
            Vec3::new(-0.6, 0.0, -0.6),
            Vec3::new(0.6, 0.0, -0.6),
            Vec3::new(0.6, 0.8, -0.6),
            Vec3::new(-0.6, 0.8, -0.6),
        ]),
        Material::Diffuse {
            albedo: Spectrum::splat(0.05),
        },
    ));
    // The figure stands 0.5 mm into the table (no coincident faces).
    world.spawn((
        surface(
            "marble queen",
            lathe(&profile(), SEGMENTS, Vec3::new(0.0, -0.0005, 0.0)),
            Material::Glass {
                ior: IOR,
                absorption: SIGMA_A,
            },
        ),
        Interior {
            scattering: SIGMA_S,
            ..Default::default()
        },
    ));
    // The backlight: a spot 35 cm behind and above, aimed at the collar.
    let from = Vec3::new(0.05, 0.16, -0.35);
    world.spawn(Light::Spot {
        position: from,
        direction: (Vec3::new(0.0, 0.07, 0.0) - from).normalize(),
        intensity: Spectrum::new(6.0, 5.6, 5.0),
        cos_inner: 10f32.to_radians().cos(),
        cos_outer: 14f32.to_radians().cos(),
    });
    // A dim square lamp above the camera, facing down.
    let (y, h, z) = (0.45, 0.06, 0.25);
    world.spawn((
        surface(
            "lamp",
            quad([
                Vec3::new(-h, y, z - h),
                Vec3::new(h, y, z - h),
                Vec3::new(h, y, z + h),
                Vec3::new(-h, y, z + h),
            ]),
            Material::Diffuse {
                albedo: Spectrum::ZERO,
            },
        ),
        Emissive {
            radiance: Spectrum::new(1.0, 1.05, 1.15),
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.09, 0.34),
        Vec3::new(0.0, 0.058, 0.0),
        0.42,
        384,
        384,
    ));
}
