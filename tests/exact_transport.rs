//! Exact light transport in the photon mapper, item by item against closed forms: every
//! path counted once at its true weight.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::materials::optics::fresnel_dielectric;
use photonmap::photon::estimate::{Estimate, Filter, irradiance};
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::store::Caustic;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::{Camera, Emissive, Material, SurfaceBundle};
use photonmap::scenes::{cuboid, quad};

/// A 1.8 x 1.8 m floor at y = 0 (front up), emitting `le` when given.
fn floor(world: &mut World, albedo: f32, le: Option<f32>) {
    let mesh = quad([
        Vec3::new(-0.9, 0.0, 0.9),
        Vec3::new(0.9, 0.0, 0.9),
        Vec3::new(0.9, 0.0, -0.9),
        Vec3::new(-0.9, 0.0, -0.9),
    ]);
    let mut e = world.spawn(SurfaceBundle::new(
        "floor",
        mesh,
        Material::Diffuse {
            albedo: Spectrum::splat(albedo),
        },
    ));
    if let Some(le) = le {
        e.insert(Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        });
    }
}

/// A closed water slab (ior `n`) over x, z in [−1, 1], from y = −0.05 (below the floor: no
/// air gap) to y = 0.2, outward-facing.
fn water(world: &mut World, n: f32) {
    world.spawn(SurfaceBundle::new(
        "water",
        cuboid(Vec3::new(-1.0, -0.05, -1.0), Vec3::new(1.0, 0.2, 1.0), false),
        Material::Glass {
            ior: n,
            absorption: Spectrum::ZERO,
        },
    ));
}

#[test]
fn radiance_seen_through_water_is_divided_by_n_squared() {
    // An emitting black floor (ρ = 0, L_e) immersed in water, seen from the air through the
    // flat top: L = (1 − R(θ)) L_e / n² (Veach's thesis §5.2: L/n² crosses a lossless
    // interface unchanged). Without the factor the image is n² = 1.77 times too bright.
    // The camera pass splits both Fresnel branches at the first glass hits, so the only
    // noise is the pixel jitter: R(θ) at the pixel centre is within 1e-4 of its mean.
    let (n, le) = (1.33f32, 3.0f32);
    let mut world = World::new();
    floor(&mut world, 0.0, Some(le));
    water(&mut world, n);
    let camera = Camera::look_at(Vec3::new(0.2, 1.5, 1.2), Vec3::ZERO, 0.3, 8, 8);
    world.spawn(camera);
    let settings = RenderSettings {
        global_photons: 1000,
        caustic_photons: 1000,
        spp: 16,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    for y in 0..8 {
        for x in 0..8 {
            let (_, d) = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
            let expected = (1.0 - fresnel_dielectric(-d.y, n)) * le / (n * n);
            let got = film.at(x, y).x;
            assert!(
                (got / expected - 1.0).abs() < 1e-3,
                "pixel ({x}, {y}): {got} vs (1 − R) L_e / n² = {expected} (ratio {:.3})",
                got / expected
            );
        }
    }
}

#[test]
fn photons_through_water_keep_their_flux() {
    // A directional light 30° off the vertical over the same slab and a white floor in it:
    // the caustic map's irradiance on the floor is (1 − R(θ_i)) E_0, E_0 = E⊥ cos θ_i the
    // irradiance of the bare floor. Photons carry flux: no n² (the guard against applying
    // the camera's factor to them). 2000 photons an estimate at 9 points (0.2 m apart, far
    // from the slab's walls) give a relative standard error of 1/√18000 = 0.75%.
    let (n, e_perp) = (1.33f32, 2.0f32);
    let theta = 30f32.to_radians();
    let mut world = World::new();
    floor(&mut world, 0.8, None);
    water(&mut world, n);
    world.spawn(Light::Directional {
        direction: Vec3::new(theta.sin(), -theta.cos(), 0.0),
        irradiance: Spectrum::splat(e_perp),
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.5, 1.2), Vec3::ZERO, 0.3, 2, 2));
    let settings = RenderSettings {
        global_photons: 1000,
        caustic_photons: 2_000_000,
        spp: 1,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let map = world.resource::<PhotonMap<Caustic>>();
    let mut scratch = KnnScratch::default();
    let mut sum = 0.0f64;
    for i in -1..=1 {
        for j in -1..=1 {
            let p = Vec3::new(0.2 * i as f32, 0.0, 0.2 * j as f32);
            sum += irradiance(
                map,
                p,
                Vec3::Y,
                2000,
                0.04,
                (Estimate::Disk, Spectrum::ONE),
                &Filter::None,
                &mut scratch,
            )
            .x as f64;
        }
    }
    let got = sum / 9.0;
    let expected = ((1.0 - fresnel_dielectric(theta.cos(), n)) * e_perp * theta.cos()) as f64;
    eprintln!("caustic irradiance under water {got:.4} vs (1 − R) E_0 = {expected:.4}");
    assert!(
        (got / expected - 1.0).abs() < 3.0 * 0.0075,
        "caustic irradiance {got} vs {expected} ({:+.2}%)",
        100.0 * (got / expected - 1.0)
    );
}

#[test]
fn a_clear_channel_of_a_chromatic_medium_transmits_light_from_infinity() {
    // A directional light through an unbounded medium that absorbs green and blue
    // (σ_a = (0, 0.5, 1) /m) onto a floor: a light at infinity is extinguished in every
    // absorbing channel and reaches the floor unattenuated in the clear one, so the floor's
    // radiance is exactly (ρ/π E cos θ, 0, 0) (T(∞) = 1 where σ = 0). The camera sees it
    // through 1.5 m of the same medium: red unattenuated. Deterministic up to the pixel
    // jitter (a shadow ray a sample): bound 1e-3.
    use photonmap::media::medium::Medium;
    let (rho, e) = (0.5f32, 2.0f32);
    let theta = 20f32.to_radians();
    let mut world = World::new();
    floor(&mut world, rho, None);
    world.spawn(Light::Directional {
        direction: Vec3::new(theta.sin(), -theta.cos(), 0.0),
        irradiance: Spectrum::splat(e),
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.5, 0.01), Vec3::ZERO, 0.2, 4, 4));
    world.insert_resource(Medium {
        sigma_a: Spectrum::new(0.0, 0.5, 1.0),
        sigma_s: Spectrum::ZERO,
        g: 0.0,
    });
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 0,
        spp: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let expected = rho / std::f32::consts::PI * e * theta.cos();
    let got = film.mean();
    eprintln!("floor through a clear channel: {got} vs ({expected}, 0, 0)");
    assert!(
        (got.x / expected - 1.0).abs() < 1e-3 && got.y.abs() < 1e-6 && got.z.abs() < 1e-6,
        "floor radiance {got} vs ({expected}, 0, 0)"
    );
}
