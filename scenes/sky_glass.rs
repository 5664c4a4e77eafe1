//! `sky-glass`: a glass sphere and a chrome sphere on a table under an open sky with a low
//! sun, lit by nothing but the environment: the sun's caustic through the glass, the sky
//! in the chrome, soft skylight in the shadows. The sky is generated here
//! ([`sky_map`]: a gradient from a pale horizon to a blue zenith, a dim ground, a sun disk
//! with a glow) and shipped as `scenes/sky-glass-sky.exr` by `photonmap export`.

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{cuboid, icosphere, surface};
use crate::Spectrum;
use crate::lights::environment::{Environment, EnvironmentMap};
use crate::scene::components::{Camera, Material};
use crate::scene::loader::SceneDefaults;

/// 300 000 global and 500 000 caustic photons, 60 and 80 in each estimate.
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(300_000),
    caustic_photons: Some(500_000),
    k: Some(60),
    k_caustic: Some(80),
    max_radius: None,
};

/// The sky map's size, texels (0.7° a texel).
pub const SKY_SIZE: (u32, u32) = (512, 256);

/// Unit direction towards the sun: 32° above the horizon, behind the spheres and a little
/// to the left seen from the camera (which looks along −Z), so the caustic and the
/// shadows fall towards the camera.
pub fn sun_direction() -> Vec3 {
    let (elevation, azimuth) = (32f32.to_radians(), 200f32.to_radians());
    Vec3::new(
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
        elevation.cos() * azimuth.cos(),
    )
}

/// Angular radius of the sun disk, rad (about 1.5°, three times the real sun's, so the
/// 0.7° texels resolve it).
const SUN_RADIUS: f32 = 0.026;
/// Radiance of the sun disk, W/(m² sr): its irradiance at normal incidence is
/// L π sin² r ≈ 3.7 W/m², about twice the sky's on the table.
const SUN_RADIANCE: Spectrum = Spectrum::new(1750.0, 1620.0, 1400.0);

/// The sky's radiance along unit direction `d`, W/(m² sr): above the horizon, from
/// (0.55, 0.6, 0.68) at the horizon to (0.12, 0.22, 0.5) at the zenith, with a glow around
/// the sun; below, a ground of (0.16, 0.15, 0.11) hazing into (0.42, 0.45, 0.48) at the
/// horizon.
fn sky_radiance(d: Vec3) -> Spectrum {
    let cos_sun = d.dot(sun_direction());
    let angle = cos_sun.clamp(-1.0, 1.0).acos();
    let sun = if angle < SUN_RADIUS {
        SUN_RADIANCE
    } else {
        Spectrum::ZERO
    };
    if d.y < 0.0 {
        // Distant ground, lighter towards the horizon (haze).
        let haze = (-(-d.y) / 0.08).exp();
        return Spectrum::new(0.16, 0.15, 0.11) * (1.0 - haze) + Spectrum::new(0.42, 0.45, 0.48) * haze + sun;
    }
    let t = d.y.sqrt();
    let horizon = Spectrum::new(0.55, 0.6, 0.68);
    let zenith = Spectrum::new(0.12, 0.22, 0.5);
    let glow = Spectrum::new(1.0, 0.85, 0.6) * (0.8 * (-angle / 0.12).exp() + 0.15 * (-angle / 0.6).exp());
    horizon * (1.0 - t) + zenith * t + glow + sun
}

/// The sky as an equirectangular map of [`SKY_SIZE`], each texel the mean of 4 x 4
/// directions across it (so the sun disk's edge is anti-aliased).
pub fn sky_map() -> EnvironmentMap {
    let (w, h) = SKY_SIZE;
    let probe = EnvironmentMap::uniform(Spectrum::ZERO);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let mut sum = Spectrum::ZERO;
            for k in 0..16 {
                let (dx, dy) = ((k % 4) as f32 + 0.5, (k / 4) as f32 + 0.5);
                let uv = glam::Vec2::new((x + dx / 4.0) / w as f32, (y + dy / 4.0) / h as f32);
                sum += sky_radiance(probe.direction(uv));
            }
            sum / 16.0
        })
        .collect();
    EnvironmentMap::new(w, h, texels, 1.0, 0.0)
}

/// Spawns the table, the spheres, the camera and the sky.
pub fn sky_glass(world: &mut World) {
    world.spawn(surface(
        "table",
        cuboid(Vec3::new(-1.2, -0.06, -0.9), Vec3::new(1.2, 0.0, 0.7), false),
        Material::Diffuse {
            albedo: Spectrum::new(0.62, 0.5, 0.38),
        },
    ));
    world.spawn(surface(
        "glass sphere",
        icosphere(Vec3::new(-0.2, 0.16, -0.1), 0.16, 4, false),
        Material::Glass {
            ior: 1.5,
            absorption: Spectrum::ZERO,
        },
    ));
    world.spawn(surface(
        "chrome sphere",
        icosphere(Vec3::new(0.24, 0.12, -0.28), 0.12, 4, false),
        Material::Mirror {
            reflectance: Spectrum::new(0.9, 0.9, 0.92),
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.1, 0.36, 1.3),
        Vec3::new(0.0, 0.12, -0.25),
        0.62,
        480,
        320,
    ));
    world.insert_resource(Environment(sky_map()));
}
