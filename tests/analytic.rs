//! Closed-form checks: a point light over a plane (E = I cos θ / r²) and a diffuse
//! furnace (L = Le / (1 - ρ)).

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::geometry::bvh::{Origin, SceneGeometry};
use photonmap::lights::emitter::LightSet;
use photonmap::lights::light::Light;
use photonmap::photon::estimate::{Estimate, Filter, irradiance};
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::store::Global;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::direct::direct_irradiance;
use photonmap::scene::components::{Camera, Emissive, Label, Material, SurfaceBundle, Transform};
use photonmap::scene::effects::{EffectName, EffectOverrides};
use photonmap::scenes::{icosphere, quad};
use photonmap::util::rng::{Domain, Rng};

const H: f32 = 1.0;
const I: f32 = 2.0;

fn plane_world() -> World {
    let mut world = World::new();
    let s = 10.0;
    world.spawn(SurfaceBundle {
        mesh: quad([
            Vec3::new(-s, 0.0, s),
            Vec3::new(s, 0.0, s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(-s, 0.0, -s),
        ]),
        transform: Transform::default(),
        material: Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
        label: Label("plane".into()),
    });
    world.spawn(Light::Point {
        position: Vec3::new(0.0, H, 0.0),
        intensity: Spectrum::splat(I),
    });
    world
}

#[test]
fn point_light_over_plane_irradiance_from_photon_map_and_shadow_rays() {
    let mut world = plane_world();
    // A lone plane has no interreflection, so the analysis turns the global map off; this
    // test wants the map, so it forces it (and checks the analysis first).
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let settings = RenderSettings {
        global_photons: 1_000_000,
        caustic_photons: 0,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings.clone());
    let map = world.resource::<PhotonMap<Global>>();
    let geom = world.resource::<SceneGeometry>();
    let lights = world.resource::<LightSet>();
    let mut scratch = KnnScratch::default();
    let mut rng = Rng::new(1, Domain::Pixel, 0);
    for x in [0.0f32, 0.4, 0.8, 1.2] {
        let p = Vec3::new(x, 0.0, 0.3 * x);
        let r2 = (p - Vec3::new(0.0, H, 0.0)).length_squared();
        let expected = I * (H / r2.sqrt()) / r2;
        // Photon map: only direct photons reach the plane (reflected photons escape upwards).
        let e = irradiance(
            map,
            p,
            Vec3::Y,
            2000,
            0.25,
            (Estimate::Sphere, Spectrum::ONE),
            &Filter::None,
            &mut scratch,
        );
        let rel = (e.x / expected - 1.0).abs();
        eprintln!(
            "x = {x}: photon map E {} vs {expected} ({:+.3}%)",
            e.x,
            (e.x / expected - 1.0) * 100.0
        );
        assert!(
            rel < 0.02,
            "photon map at x = {x}: E = {} vs {expected} ({:.2}%)",
            e.x,
            rel * 100.0
        );
        // Shadow rays: exact for a point light.
        let at = (Origin::exact(p), Vec3::Y, Vec3::Y);
        let d = direct_irradiance(
            geom,
            lights,
            (&photonmap::media::nested::MediumStack::OUTSIDE, None),
            settings.shadow_rays,
            at,
            &mut rng,
        );
        assert!(
            (d.x / expected - 1.0).abs() < 1e-4,
            "direct at x = {x}: {} vs {expected}",
            d.x
        );
    }
}

#[test]
fn furnace_radiance_is_emission_over_one_minus_albedo() {
    let (rho, le) = (0.5f32, 1.0f32);
    let mut world = World::new();
    world.spawn((
        SurfaceBundle {
            mesh: icosphere(Vec3::ZERO, 1.0, 3, true),
            transform: Transform::default(),
            material: Material::Diffuse {
                albedo: Spectrum::splat(rho),
            },
            label: Label("furnace".into()),
        },
        Emissive {
            radiance: Spectrum::splat(le),
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.1, 0.05, 0.0),
        Vec3::new(0.1, 0.05, 1.0),
        1.2,
        8,
        8,
    ));
    let settings = RenderSettings {
        global_photons: 200_000,
        caustic_photons: 0,
        spp: 4,
        gather_rays: 16,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let expected = le / (1.0 - rho);
    let mean = film.mean();
    eprintln!("furnace mean {mean} vs {expected}");
    for c in 0..3 {
        assert!(
            (mean[c] / expected - 1.0).abs() < 0.02,
            "furnace mean {mean} vs {expected}"
        );
    }
    // Every pixel, not just the mean, sees the same radiance.
    for p in &film.pixels {
        assert!(
            (p.x / expected - 1.0).abs() < 0.06,
            "pixel {p} vs {expected}: {:?}",
            film.pixels.iter().map(|p| p.x).collect::<Vec<_>>()
        );
    }
}
