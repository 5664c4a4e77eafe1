//! Light from the environment (issue 34, work in progress): closed forms under a uniform
//! sky, for the oracle and for photon mapping's direct light.

mod common;

use std::f32::consts::PI;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::environment::{Environment, EnvironmentMap};
use photonmap::pipeline::settings::{Method, RenderSettings};
use photonmap::scene::components::{Camera, Material, Projection, SurfaceBundle};

/// A 20 x 20 m diffuse plane of albedo `rho` at y = 0 under a uniform sky of radiance `l`,
/// seen from straight above through a narrow camera.
fn plane_under_sky(rho: f32, l: Spectrum) -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "plane",
        common::square(10.0, 0.0, true),
        Material::Diffuse {
            albedo: Spectrum::splat(rho),
        },
    ));
    world.spawn(Camera {
        world_from_camera: glam::Mat4::from_rotation_translation(
            glam::Quat::from_rotation_x(-PI / 2.0),
            Vec3::new(0.3, 1.0, 0.2),
        ),
        projection: Projection::Perspective { yfov: 0.02 },
        width: 4,
        height: 4,
    });
    world.insert_resource(Environment(EnvironmentMap::uniform(l)));
    world
}

#[test]
fn a_plane_under_a_uniform_sky_reflects_rho_l() {
    // The plane sees the whole upper hemisphere: E = π L, so L_out = ρ L; nothing else
    // lights it (gather rays that escape add nothing: shadow rays hold the sky's direct
    // light).
    let (rho, l) = (0.5f32, Spectrum::new(1.0, 2.0, 3.0));
    for method in [Method::Path, Method::Photon] {
        let mut world = plane_under_sky(rho, l);
        let settings = RenderSettings {
            method,
            spp: 1024,
            global_photons: 10_000,
            caustic_photons: 0,
            shadow_rays: 4,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        let mean = film.mean();
        let want = l * rho;
        // 16 pixels of 1024 cosine-weighted-or-sky-sampled samples: well under 1%.
        assert!(
            ((mean - want).abs() / want).max_element() < 0.01,
            "{method:?}: {mean} against {want}"
        );
    }
}

#[test]
fn a_diffuse_sphere_alone_under_a_uniform_sky_reflects_rho_l_everywhere() {
    // A flat-shaded icosphere (convex: no facet sees another) of albedo ρ under a uniform
    // sky: every point has E = π L, so L_out = ρ L at every pixel that sees the sphere,
    // and L at every pixel that sees the sky; the photon mapper (with the global map
    // forced on, whose gather rays all escape) and the oracle alike.
    let (rho, l) = (0.6f32, Spectrum::new(0.5, 1.0, 2.0));
    for method in [Method::Path, Method::Photon] {
        let mut world = World::new();
        let mut ball = photonmap::scenes::icosphere(Vec3::ZERO, 1.0, 3, false);
        ball.normals.clear();
        world.spawn(SurfaceBundle::new(
            "ball",
            ball,
            Material::Diffuse {
                albedo: Spectrum::splat(rho),
            },
        ));
        // 16 x 16 pixels over ±1.5 m at the sphere: the central 6 x 6 (±0.56 m, within
        // 0.6 m of the axis) see only the sphere, the corners (over 1.9 m out) only sky.
        world.spawn(Camera {
            world_from_camera: glam::Mat4::from_translation(Vec3::new(0.0, 0.0, 30.0)),
            projection: Projection::Orthographic { ymag: 1.5 },
            width: 16,
            height: 16,
        });
        world.insert_resource(Environment(EnvironmentMap::uniform(l)));
        world.insert_resource(photonmap::scene::effects::EffectOverrides {
            force: vec![photonmap::scene::effects::EffectName::IndirectDiffuse],
            disable: vec![],
        });
        let settings = RenderSettings {
            method,
            spp: 256,
            global_photons: 20_000,
            caustic_photons: 0,
            shadow_rays: 4,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        let px = |x: u32, y: u32| film.pixels[(y * 16 + x) as usize];
        let mut centre = Spectrum::ZERO;
        for y in 5..11 {
            for x in 5..11 {
                centre += px(x, y) / 36.0;
            }
        }
        let want = l * rho;
        // 36 pixels of 256 · 4 samples, each ρ L cos / (cos/2π + 1/8π) over the mixture
        // of the cosine and the map's uniform sphere: a relative spread of about 25% a
        // sample, 0.4% over the 36 864, so 1% is 2.5σ or more (and the sky pixels are
        // exact).
        assert!(
            ((centre - want).abs() / want).max_element() < 0.01,
            "{method:?}: the sphere {centre} against {want}"
        );
        for (x, y) in [(0, 0), (15, 0), (0, 15), (15, 15)] {
            assert!(
                ((px(x, y) - l).abs() / l).max_element() < 1e-4,
                "{method:?}: sky pixel ({x}, {y}) {} against {l}",
                px(x, y)
            );
        }
    }
}

#[test]
fn the_camera_sees_the_sky_where_nothing_is() {
    let l = Spectrum::new(0.5, 0.25, 1.0);
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "plane",
        common::square(1.0, 0.0, true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    // Looking up, away from the plane.
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 2.0, 0.01),
        0.5,
        4,
        4,
    ));
    world.insert_resource(Environment(EnvironmentMap::uniform(l)));
    let settings = RenderSettings {
        spp: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings.clone());
    assert!(
        film.pixels.iter().all(|p| (*p - l).abs().max_element() < 1e-6),
        "{:?}",
        film.pixels[0]
    );
    // Not visible (`--env-visible off`): black, for compositing.
    world.resource_mut::<Environment>().0.visible = false;
    let film = common::render(&mut world, settings);
    assert!(
        film.pixels.iter().all(|p| *p == Spectrum::ZERO),
        "{:?}",
        film.pixels[0]
    );
}

#[test]
fn photons_from_a_uniform_sky_bring_pi_l_per_square_metre() {
    // The global map's photons on the plane within R = 1 m of its centre carry the
    // irradiance times the area, π L · π R², to within 3 standard errors of a sum of
    // photons (√Σw² over Σw).
    let (l, r) = (Spectrum::new(1.0, 2.0, 3.0), 1.0f32);
    let mut world = plane_under_sky(0.5, l);
    // A lone plane sees no other surface, so the analysis would leave the global map out.
    world.insert_resource(photonmap::scene::effects::EffectOverrides {
        force: vec![photonmap::scene::effects::EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let settings = RenderSettings {
        global_photons: 2_000_000,
        caustic_photons: 0,
        spp: 1,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let map = world.resource::<photonmap::photon::kdtree::PhotonMap<photonmap::photon::store::Global>>();
    let (mut got, mut squares) = (glam::DVec3::ZERO, 0.0f64);
    for i in 0..map.len() as u32 {
        let p = map.position(i);
        // On the top face (the map keeps the arrival side's normal): the sky below lights
        // the underside as much.
        if p.y.abs() < 1e-3 && p.x * p.x + p.z * p.z < r * r && map.dir(i).y > 0.0 {
            let w = map.power(i).as_dvec3();
            got += w;
            squares += w.y * w.y;
        }
    }
    let want = (l * PI * PI * r * r).as_dvec3();
    let se = squares.sqrt() / got.y;
    for c in 0..3 {
        assert!(
            (got[c] / want[c] - 1.0).abs() < 3.0 * se,
            "channel {c}: {} W against {} W (±{:.2}%)",
            got[c],
            want[c],
            100.0 * se
        );
    }
}

#[test]
fn a_camera_inside_a_closed_box_under_a_bright_sky_sees_nothing() {
    // No shadow ray reaches the sky through the walls and no photon of it gets inside.
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "box",
        photonmap::scenes::cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.8),
        },
    ));
    world.spawn(Camera::look_at(Vec3::ZERO, Vec3::new(0.3, -1.0, 0.2), 1.0, 8, 8));
    world.insert_resource(Environment(EnvironmentMap::uniform(Spectrum::splat(100.0))));
    let settings = RenderSettings {
        global_photons: 100_000,
        spp: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    assert!(
        film.pixels.iter().all(|p| *p == Spectrum::ZERO),
        "{:?}",
        film.mean()
    );
    let map = world.get_resource::<photonmap::photon::kdtree::PhotonMap<photonmap::photon::store::Global>>();
    // Every photon on the walls arrived on their outer side (the map keeps the arrival
    // side's normal, which points away from the centre outside).
    let map = map.expect("the walls see each other inside: a global map");
    assert!(!map.is_empty());
    let inside = (0..map.len() as u32)
        .filter(|&i| map.dir(i).dot(map.position(i)) < 0.0)
        .count();
    assert_eq!(inside, 0, "photons inside the box");
    // And the report says so.
    let stats = world.resource::<photonmap::util::report::RenderStats>();
    let line = stats
        .effects
        .iter()
        .find(|(k, _)| k == "environment")
        .map(|(_, v)| v.clone());
    assert!(
        line.as_deref()
            .is_some_and(|l| l.contains("lights nothing visible")),
        "{line:?}"
    );
}

#[test]
fn a_map_black_but_one_texel_lights_like_a_directional_light() {
    // A 64 x 32 map (nearest lookups) black but for texel (40, 9), of radiance L: the
    // plane under it gets E = L ∫ cos θ dω over the texel, as from a directional light of
    // that irradiance along the texel's centre direction (the texel is 5.6° across, so
    // the cosine varies over it by well under 1%: the closed form integrates it).
    let (w, h, tx, ty) = (64u32, 32u32, 40u32, 9u32);
    let l = Spectrum::new(30.0, 20.0, 10.0);
    let mut texels = vec![Spectrum::ZERO; (w * h) as usize];
    texels[(ty * w + tx) as usize] = l;
    let mut map = EnvironmentMap::new(w, h, texels, 1.0, 0.0);
    map.nearest = true;
    // ∫ cos θ dω over the texel, with θ from +Y (the plane's normal): the texel spans
    // polar angles [π ty/h, π (ty+1)/h] and 2π/w of azimuth: (2π/w) ∫ cos θ sin θ dθ.
    let (t0, t1) = (PI * ty as f32 / h as f32, PI * (ty + 1) as f32 / h as f32);
    let e = l * (2.0 * PI / w as f32) * 0.5 * (t1.sin().powi(2) - t0.sin().powi(2));
    let centre = map.direction(glam::Vec2::new(
        (tx as f32 + 0.5) / w as f32,
        (ty as f32 + 0.5) / h as f32,
    ));
    let cos = centre.y;
    let render = |world: &mut World| {
        let settings = RenderSettings {
            spp: 4096,
            shadow_rays: 4,
            global_photons: 10_000,
            caustic_photons: 0,
            ..RenderSettings::default()
        };
        common::render(world, settings).mean()
    };
    let mut under_map = plane_under_sky(0.5, Spectrum::ZERO);
    under_map.insert_resource(Environment(map));
    let mut under_sun = plane_under_sky(0.5, Spectrum::ZERO);
    under_sun.remove_resource::<Environment>();
    under_sun.spawn(photonmap::lights::light::Light::Directional {
        direction: -centre,
        irradiance: e / cos,
    });
    let (a, b) = (render(&mut under_map), render(&mut under_sun));
    // The sun's pixels are exact (ρ/π E). Half the map's shadow rays are cosine-
    // distributed (`sample_towards`), the other half pick among the bright texel and its
    // eight neighbours (each texel is weighted by its neighbourhood's maximum), so about
    // 1 in 18 of the 16 · 4096 · 4 lands on it: a standard error of √(17/262 144) = 0.8%,
    // and 3% is 3.7σ.
    let want = e * 0.5 / PI;
    assert!(
        ((b - want).abs() / want).max_element() < 1e-4,
        "sun {b} against {want}"
    );
    assert!(
        ((a - want).abs() / want).max_element() < 0.03,
        "map {a} against {want}"
    );
}

#[path = "common/gltf.rs"]
mod gltf_writer;

#[test]
fn a_scene_file_names_its_environment_map_and_flags_override_it() {
    use photonmap::scene::loader::options::{EnvironmentSource, EnvironmentSpec};
    use photonmap::scene::loader::{LoadOptions, load_gltf_with};
    let dir = std::env::temp_dir().join(format!("photonmap-env-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A 4 x 2 OpenEXR map, one colour, beside the scene that names it.
    let mut film = photonmap::render::film::Film::new(4, 2);
    film.pixels
        .iter_mut()
        .for_each(|p| *p = Spectrum::new(0.25, 0.5, 1.0));
    photonmap::render::exr::write_exr(&dir.join("sky.exr"), &film, None).unwrap();
    let mut doc = gltf_writer::scene(None);
    doc["scenes"][0]["extras"]["render"]["environment"] =
        serde_json::json!({"uri": "sky.exr", "strength": 2.0, "rotation": 90.0});
    let path = dir.join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let mut world = World::new();
    load_gltf_with(&path, &mut world, &LoadOptions::default()).unwrap();
    let env = &world.resource::<Environment>().0;
    assert_eq!((env.width, env.height), (4, 2));
    assert_eq!(env.radiance(Vec3::X), Spectrum::new(0.5, 1.0, 2.0));
    assert!((env.rotation - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    // A flag's colour replaces the file's map.
    let options = LoadOptions {
        environment: Some(EnvironmentSpec {
            source: EnvironmentSource::Colour([3.0, 3.0, 3.0]),
            strength: 1.0,
            rotation_degrees: 0.0,
            visible: false,
        }),
        ..LoadOptions::default()
    };
    let mut world = World::new();
    load_gltf_with(&path, &mut world, &options).unwrap();
    let env = &world.resource::<Environment>().0;
    assert_eq!(
        (env.width, env.radiance(Vec3::Y), env.visible),
        (1, Spectrum::splat(3.0), false)
    );
    // A map that is not there names itself.
    doc["scenes"][0]["extras"]["render"]["environment"] = serde_json::json!({"uri": "missing.hdr"});
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let e = load_gltf_with(&path, &mut World::new(), &LoadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("missing.hdr"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Two glass spheres (radius 0.25 m, 0.3 m apart, so their footprints overlap along many
/// directions) over a diffuse floor under a sky with a sun (a 32 x 16 map, one bright
/// 2 x 2 patch).
fn two_glass_spheres_under_a_sun() -> World {
    let mut world = plane_under_sky(0.5, Spectrum::ZERO);
    for x in [-0.15, 0.15] {
        world.spawn(SurfaceBundle::new(
            "glass",
            photonmap::scenes::icosphere(Vec3::new(x, 0.4, 0.0), 0.25, 3, false),
            Material::Glass {
                ior: 1.5,
                absorption: Spectrum::ZERO,
            },
        ));
    }
    let (w, h) = (32u32, 16u32);
    let mut texels = vec![Spectrum::new(0.2, 0.3, 0.5); (w * h) as usize];
    for (x, y) in [(9, 4), (10, 4), (9, 5), (10, 5)] {
        texels[y * w as usize + x] = Spectrum::splat(50.0);
    }
    world.insert_resource(Environment(EnvironmentMap::new(w, h, texels, 1.0, 0.0)));
    world
}

#[test]
fn sky_photons_aimed_at_footprints_carry_the_flux_rejection_sampling_finds() {
    // The caustic map's photons from the sky, aimed at the spheres' footprints (where two
    // overlap, a photon's weight divides out the doubled density), against the same
    // photons by rejection sampling over the whole disk (kept only if they meet a target):
    // the power entering the targets' bounding spheres within 3σ of the two sums, and
    // every aimed photon meeting one.
    use photonmap::photon::emission::{Aiming, emitted_photons};
    use photonmap::photon::store::Caustic;
    let power = |aim: Aiming| {
        let mut world = two_glass_spheres_under_a_sun();
        let settings = RenderSettings {
            global_photons: 0,
            caustic_photons: 60_000,
            spp: 1,
            emission: aim,
            ..RenderSettings::default()
        };
        common::render(&mut world, settings);
        let targets = world
            .resource::<photonmap::geometry::bvh::SceneGeometry>()
            .specular_bounds
            .clone();
        assert_eq!(targets.len(), 2);
        let photons = emitted_photons::<Caustic>(&world);
        let (mut sum, mut squares, mut missed) = (0.0f64, 0.0f64, 0usize);
        for p in &photons {
            if targets.iter().any(|s| s.hit_by(p.origin, p.dir)) {
                let w = photonmap::util::math::luminance(p.power) as f64;
                sum += w;
                squares += w * w;
            } else {
                missed += 1;
            }
        }
        (sum, squares.sqrt(), missed, photons.len())
    };
    let (aimed, aimed_se, aimed_missed, n) = power(Aiming::ProjectionMaps);
    let (rejected, rejected_se, _, _) = power(Aiming::Rejection);
    let sigma = (aimed_se * aimed_se + rejected_se * rejected_se).sqrt();
    eprintln!(
        "aimed {aimed:.4} W ± {aimed_se:.4}, rejection {rejected:.4} W ± {rejected_se:.4} ({:+.2}σ); aimed photons missing: {aimed_missed} of {n}",
        (aimed - rejected) / sigma
    );
    assert!((aimed - rejected).abs() < 3.0 * sigma);
    assert!(sigma < 0.01 * rejected, "add photons");
    assert!(
        aimed_missed * 1000 < n,
        "{aimed_missed} of {n} aimed photons miss"
    );
}
