//! Glowing volumes (`Interior::emission`, W/(m³ sr)): the radiance a camera sees through an
//! emitting, absorbing slab against its closed form, the power their photons carry against
//! 4π ε V, and a glowing block in a box (its light on the walls, scattered inside it, and
//! on the floor it stands in) against the oracle.

mod common;

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};
use photonmap::Spectrum;
use photonmap::lights::emitter::LightSet;
use photonmap::photon::emission::emitted_photons;
use photonmap::photon::store::{Global, PhotonRays};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::{Camera, Emissive, Interior, Material, SurfaceBundle};
use photonmap::scenes::cuboid;

/// Emission ε of the test volumes, W/(m³ sr).
const GLOW: Spectrum = Spectrum::new(2.0, 3.0, 4.0);

/// A glowing volume inside a boundary of index 1 (a null interface: no refraction, no
/// reflection), absorbing `sigma_a` and scattering `sigma_s`, 1/m.
fn glowing(
    name: &str,
    mesh: photonmap::scene::components::TriangleMesh,
    sigma_a: Spectrum,
    sigma_s: Spectrum,
) -> (SurfaceBundle, Interior) {
    (
        SurfaceBundle::new(
            name,
            mesh,
            Material::Glass {
                ior: 1.0,
                absorption: sigma_a,
            },
        ),
        Interior {
            scattering: sigma_s,
            emission: GLOW,
            ..Default::default()
        },
    )
}

#[test]
fn a_glowing_absorbing_slab_seen_face_on_shows_its_closed_form() {
    // A slab 0.3 m thick, absorbing σ_a = (0, 3, 8) /m, seen from 2 m in front of it: a
    // pixel looking along d crosses l = 0.3 / |d_z| of it and sees
    // L = ε (1 − e^(−σ_a l)) / σ_a (ε l where σ_a = 0). Nothing else is in the scene: no
    // noise but the pixel jitter's change of l (below 1e-4 at 0.1 rad off the axis).
    let (thick, sigma_a) = (0.3, Spectrum::new(0.0, 3.0, 8.0));
    let build = || {
        let mut world = World::new();
        world.spawn(glowing(
            "slab",
            cuboid(
                Vec3::new(-2.0, -2.0, -thick / 2.0),
                Vec3::new(2.0, 2.0, thick / 2.0),
                false,
            ),
            sigma_a,
            Spectrum::ZERO,
        ));
        world.spawn(Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, 0.2, 8, 8));
        world
    };
    let cam = Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, 0.2, 8, 8);
    let want = |x: u32, y: u32| {
        let (_, d) = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
        let l = thick / d.z.abs();
        Spectrum::from_array(std::array::from_fn(|c| {
            if sigma_a[c] > 0.0 {
                GLOW[c] * (1.0 - (-sigma_a[c] * l).exp()) / sigma_a[c]
            } else {
                GLOW[c] * l
            }
        }))
    };
    let settings = RenderSettings {
        global_photons: 2000,
        caustic_photons: 2000,
        spp: 4,
        ..RenderSettings::default()
    };
    let mut world = build();
    let photon = common::render(&mut world, settings).pixels.clone();
    let mut world = build();
    let (oracle, _) = common::path_trace(&mut world, 4, 3);
    for (what, film) in [("photon mapping", &photon), ("oracle", &oracle.pixels)] {
        for y in 0..8 {
            for x in 0..8 {
                let (got, w) = (film[(y * 8 + x) as usize], want(x, y));
                let ratio = got / w;
                assert!(
                    (ratio - Spectrum::ONE).abs().max_element() < 1e-3,
                    "{what}, pixel ({x}, {y}): {got} vs the closed form {w} (ratio {ratio})"
                );
            }
        }
    }
}

#[test]
fn the_photons_of_a_glowing_volume_carry_four_pi_epsilon_v() {
    // A cube of side 0.5 turned about two axes (its bounding box holds it loosely, so the
    // photons' origins are rejection-sampled): the light's power is 4π ε V by the
    // divergence theorem, and the photons emitted carry it in sum. Their sum is
    // 4π ε V_box · (accepted / attempts): a binomial share, relative standard error
    // √((1 − a) / accepted) for acceptance a.
    let side = 0.5f32;
    let turn = Quat::from_rotation_y(0.6) * Quat::from_rotation_x(0.4);
    let mut mesh = cuboid(Vec3::splat(-side / 2.0), Vec3::splat(side / 2.0), false);
    for p in &mut mesh.positions {
        *p = turn * *p + Vec3::new(0.1, 0.2, -0.3);
    }
    let mut world = World::new();
    world.spawn(glowing("cube", mesh, Spectrum::splat(0.5), Spectrum::ZERO));
    world.spawn(SurfaceBundle::new(
        "room",
        cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    world.spawn(Camera::look_at(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 1.0, 4, 4));
    let settings = RenderSettings {
        global_photons: 100_000,
        caustic_photons: 1000,
        spp: 1,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let want = GLOW.as_dvec3() * (4.0 * std::f64::consts::PI * (side as f64).powi(3));
    let power = world.resource::<LightSet>().power[0].as_dvec3();
    assert!(
        ((power / want) - glam::DVec3::ONE).abs().max_element() < 1e-5,
        "the light's power {power} is not 4π ε V = {want}"
    );
    let photons = emitted_photons::<Global>(&world);
    let sum: glam::DVec3 = photons.iter().map(|p| p.power.as_dvec3()).sum();
    let accepted = photons.len() as f64;
    let a = accepted / world.resource::<PhotonRays<Global>>().emitted as f64;
    let sigma = ((1.0 - a) / accepted).sqrt();
    let ratio = sum / want;
    eprintln!("photon power / 4π ε V = {ratio:.5} (acceptance {a:.3}, σ {sigma:.5})");
    assert!(
        a > 0.2 && a < 0.9,
        "acceptance {a}: the cube does not test the rejection"
    );
    assert!(
        (ratio - glam::DVec3::ONE).abs().max_element() < 4.0 * sigma,
        "the photons carry {ratio} times 4π ε V (σ {sigma})"
    );
}

/// The grey box (half-size 1 m, albedo 0.5) with a block standing on its floor (its base
/// 1 cm under it), scattering σ_s 2, absorbing σ_a 0.5 /m, g 0.3, glowing `glow`, and the
/// camera looking down at it from the front.
fn box_with_block(glow: Spectrum) -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "room",
        cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    let block = cuboid(Vec3::new(-0.3, -1.01, -0.3), Vec3::new(0.3, -0.4, 0.3), false);
    let (surface, interior) = glowing("block", block, Spectrum::splat(0.5), Spectrum::splat(2.0));
    world.spawn((
        surface,
        Interior {
            g: 0.3,
            emission: glow,
            ..interior
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.2, 0.95),
        Vec3::new(0.0, -0.6, 0.0),
        1.2,
        32,
        32,
    ));
    world
}

#[test]
fn a_glowing_scattering_block_in_a_box_agrees_with_the_oracle() {
    // The block glows and nothing else lights the box: its light reaches the walls through
    // its boundary (the caustic map: no shadow ray samples a volume), the floor inside it
    // directly (the caustic map too), the camera along its rays (emission, exact), its own
    // inside by scattering (the volume map, first collisions included) and the rest by
    // final gathering. Every layer but the volume one agrees with the oracle within noise.
    // The volume layer is bounded on its own. A k-nearest ball of radius r centred h < r
    // inside a face holds the photons on its side only (3/16 of it is missing on average
    // over that layer), so a ray crossing a block of depth ℓ would lose about
    // 2 · (3/16) · r / ℓ of its in-scattering (r ≈ 3 cm, ℓ ≈ 0.6 m: 2%; 3.0% measured
    // without the correction); the march divides by the ball's share inside the planes
    // the segment starts and ends on. What is left is the density's gradient across the
    // ball (its kept part's centroid is up to 3r/8 off its centre): bounded at 2.5%.
    use photonmap::render::aov::PathClass;
    let settings = RenderSettings {
        global_photons: 400_000,
        caustic_photons: 400_000,
        spp: 16,
        ..RenderSettings::default()
    };
    let (pm, pt) = common::agrees_less(
        "glowing block",
        || box_with_block(GLOW),
        settings,
        1024,
        &[PathClass::Volume],
    );
    common::volume_layer_within(&pm, &pt, 0.025);
    let e = PathClass::Emission as usize;
    assert!(
        pm[e] > 0.2 * pm.iter().sum::<f64>(),
        "the block's glow is not seen: {pm:?}"
    );
}

#[test]
fn a_light_inside_a_scattering_block_agrees_with_the_oracle() {
    // The block dark, a small light inside it facing down: the march's shadow rays start
    // in the segment's volumes (and cross the block's index-1 boundary, a null interface),
    // so the light's single scattering in the block is by shadow rays, and its photons do
    // not store their first collision (a glowing volume's do: no shadow ray samples it).
    // The volume layer is bounded as in the glowing block's test (the density falls
    // towards the faces here: 1.9% high measured, 2.5% allowed).
    use photonmap::render::aov::PathClass;
    let build = || {
        let mut world = box_with_block(Spectrum::ZERO);
        world.spawn((
            SurfaceBundle::new(
                "light",
                common::square(0.1, -0.5, false),
                Material::Diffuse {
                    albedo: Spectrum::ZERO,
                },
            ),
            Emissive {
                radiance: Spectrum::splat(20.0),
                two_sided: false,
            },
        ));
        world
    };
    let settings = RenderSettings {
        global_photons: 400_000,
        caustic_photons: 200_000,
        spp: 16,
        ..RenderSettings::default()
    };
    let (pm, pt) = common::agrees_less("light in a block", build, settings, 1024, &[PathClass::Volume]);
    common::volume_layer_within(&pm, &pt, 0.025);
}
