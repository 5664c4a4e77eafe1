//! The hard-case suite: scenes that break naive renderers. Each renders at a small size
//! and asserts no NaN/Inf pixel (checked in `common::render`), no panic, and a physical
//! number where one exists.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::geometry::bvh::{Origin, SceneGeometry};
use photonmap::lights::emitter::LightSet;
use photonmap::lights::light::Light;
use photonmap::media::medium::Medium;
use photonmap::photon::emission::emitted_photons;
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::roulette::MaxPower;
use photonmap::photon::store::{Global, PhotonRays, StoredPhotons};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::direct::direct_irradiance;
use photonmap::render::film::Film;
use photonmap::scene::components::{
    Camera, Emissive, Label, Material, SurfaceBundle, Transform, TriangleMesh,
};
use photonmap::scene::effects::{EffectName, EffectOverrides, Effects};
use photonmap::scenes::{icosphere, quad};
use photonmap::systems::build_bvh::build_scene_bvh;
use photonmap::util::report::RenderStats;
use photonmap::util::rng::{Domain, Rng};

fn diffuse(albedo: f32) -> Material {
    Material::Diffuse {
        albedo: Spectrum::splat(albedo),
    }
}

fn surface(mesh: TriangleMesh, material: Material) -> SurfaceBundle {
    SurfaceBundle {
        mesh,
        transform: Transform::default(),
        material,
        label: Label("test".into()),
    }
}

fn plane(half: f32) -> TriangleMesh {
    quad([
        Vec3::new(-half, 0.0, half),
        Vec3::new(half, 0.0, half),
        Vec3::new(half, 0.0, -half),
        Vec3::new(-half, 0.0, -half),
    ])
}

/// Six outward-facing quads (counter-clockwise seen from outside): a closed box [-h, h]^3.
fn closed_box(h: f32) -> Vec<TriangleMesh> {
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * h;
    vec![
        quad([c(-1., -1., -1.), c(1., -1., -1.), c(1., -1., 1.), c(-1., -1., 1.)]),
        quad([c(-1., 1., -1.), c(-1., 1., 1.), c(1., 1., 1.), c(1., 1., -1.)]),
        quad([c(-1., -1., -1.), c(-1., 1., -1.), c(1., 1., -1.), c(1., -1., -1.)]),
        quad([c(-1., -1., 1.), c(1., -1., 1.), c(1., 1., 1.), c(-1., 1., 1.)]),
        quad([c(-1., -1., -1.), c(-1., -1., 1.), c(-1., 1., 1.), c(-1., 1., -1.)]),
        quad([c(1., -1., -1.), c(1., 1., -1.), c(1., 1., 1.), c(1., -1., 1.)]),
    ]
}

fn quick() -> RenderSettings {
    RenderSettings {
        global_photons: 20_000,
        caustic_photons: 20_000,
        spp: 2,
        gather_rays: 4,
        ..RenderSettings::default()
    }
}

fn cornell(width: u32) -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, width, width);
    world
}

/// Irradiance by shadow rays at `p` on a +Y-facing surface, from the rendered world's
/// lights.
fn direct_at(world: &World, p: Vec3) -> Spectrum {
    direct_irradiance(
        world.resource::<SceneGeometry>(),
        world.resource::<LightSet>(),
        (&photonmap::media::nested::MediumStack::OUTSIDE, None),
        world.resource::<RenderSettings>().shadow_rays,
        (Origin::exact(p), Vec3::Y, Vec3::Y),
        &mut Rng::new(1, Domain::Pixel, 0),
    )
}

#[test]
fn grazing_light_and_camera() {
    // cos θ = 1e-6 at the point (1, 0, 0) for a light 1e-6 m above the plane's origin.
    let mut world = World::new();
    world.spawn(surface(plane(2.0), diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, 1e-6, 0.0),
        intensity: Spectrum::ONE,
    });
    world.spawn(Camera::look_at(
        Vec3::new(-2.0, 1e-6, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        0.5,
        16,
        16,
    ));
    common::render(&mut world, quick());
    let e = direct_at(&world, Vec3::new(1.0, 0.0, 0.0));
    let r2 = 1.0 + 1e-12f32;
    let expected = 1e-6 / r2;
    assert!(
        (e.x / expected - 1.0).abs() < 1e-2,
        "grazing E {} vs {expected}",
        e.x
    );
}

#[test]
fn rays_leaving_a_surface_do_not_hit_it_and_box_corners_do_not_leak() {
    // At the origin, and 16 km away in f32 world coordinates (no render space: a Rust
    // scene placed there as is), where a coordinate's ulp is 2 mm: the offsets follow each
    // point's rounding-error bound, and the triangle test is watertight.
    for far in [Vec3::ZERO, Vec3::new(12_000.0, 5_000.0, 9_000.0)] {
        let mut world = World::new();
        for m in closed_box(1.0) {
            world.spawn(SurfaceBundle {
                transform: Transform(glam::Mat4::from_translation(far)),
                ..surface(m, diffuse(0.5))
            });
        }
        // Light outside the closed box, camera inside looking into a corner.
        world.spawn(Light::Point {
            position: far + Vec3::new(1.5, 1.5, 1.5),
            intensity: Spectrum::splat(100.0),
        });
        world.spawn(Camera::look_at(far, far + Vec3::new(1.0, 1.0, 1.0), 0.3, 16, 16));
        // Shadow rays spawned at the corner let nothing in, and neither do the photon
        // estimates: photons on the outside of the adjacent wall have a disagreeing normal.
        let film = common::render(&mut world, quick());
        assert_eq!(
            film.pixels.iter().map(|p| p.max_element()).fold(0.0, f32::max),
            0.0,
            "light leaked into the box at {far}"
        );
        let geom = world.resource::<SceneGeometry>();
        let mut rng = Rng::new(3, Domain::Pixel, 1);
        let inside = far + Vec3::new(0.1, 0.3, -0.2);
        for _ in 0..10_000 {
            // From random points of the floor (found by a ray, with their rounding error; 5 cm
            // or more from its edges, which a 2 mm grid would put on the walls), rays into
            // the box must not hit the floor itself.
            let target = far + Vec3::new(rng.uniform() * 1.9 - 0.95, -1.0, rng.uniform() * 1.9 - 0.95);
            let down = (target - inside).normalize();
            let floor = geom.intersect(inside, down, f32::INFINITY).expect("closed box");
            let p = geom.surface_point(&floor);
            let w = (Vec3::new(rng.uniform() - 0.5, 1e-3 + rng.uniform(), rng.uniform() - 0.5)).normalize();
            let hit = geom
                .intersect(geom.spawn(p.origin(), p.ng, w), w, f32::INFINITY)
                .unwrap_or_else(|| panic!("a ray from {} along {w} left the closed box", p.p));
            assert_ne!(
                geom.surface_of[hit.prim as usize], p.surface,
                "the ray from {} along {w} re-hit the floor",
                p.p
            );
        }
    }
}

fn scaled_cornell(scale: f32) -> World {
    let mut world = cornell(24);
    for mut m in world.query::<&mut TriangleMesh>().iter_mut(&mut world) {
        m.positions.iter_mut().for_each(|p| *p *= scale);
    }
    for mut c in world.query::<&mut Camera>().iter_mut(&mut world) {
        c.world_from_camera.w_axis = (c.world_from_camera.w_axis.truncate() * scale).extend(1.0);
    }
    world
}

#[test]
fn tiny_and_huge_scene_scales_give_the_same_image() {
    let s = quick();
    let reference = common::render(&mut scaled_cornell(1.0), s.clone());
    for scale in [1e-4f32, 1e4] {
        let film = common::render(&mut scaled_cornell(scale), s.clone());
        let (relmse, _) = film.error_against(&reference).unwrap();
        let ratio = photonmap::util::math::luminance(film.mean())
            / photonmap::util::math::luminance(reference.mean());
        assert!(
            (ratio - 1.0).abs() < 0.01,
            "scale {scale}: mean luminance ratio {ratio}"
        );
        assert!(relmse < 0.01, "scale {scale}: relMSE {relmse} against scale 1");
    }
}

#[test]
fn total_internal_reflection_trapped_photons_terminate() {
    // A point light inside a glass cube (ior n = 1.5, faces on the axes). Reflection off a
    // face only flips one component of the direction, so |d_x|, |d_y|, |d_z| never change,
    // and a photon can leave through a face only if its angle to that face's normal is
    // below critical: |d_i| > c = sqrt(1 - 1/n²) for some i. A photon with every |d_i| < c
    // is trapped by total internal reflection for good, and only the segment guard ends
    // it; the others leave by Fresnel-weighted refraction after a few reflections. The
    // trapped fraction of uniform directions is P(max |d_i| < c) = 1 - 3 (1 - c) (the
    // three escape-cone pairs are disjoint as 2c² > 1): 0.2361 for n = 1.5.
    let ior = 1.5f32;
    let max_segments = 200;
    let mut world = World::new();
    for m in closed_box(1.0) {
        world.spawn(surface(
            m,
            Material::Glass {
                ior,
                absorption: Spectrum::ZERO,
            },
        ));
    }
    world
        .spawn(surface(plane(5.0), diffuse(0.5)))
        .insert(Transform(glam::Mat4::from_translation(Vec3::new(0.0, -1.5, 0.0))));
    let light = Vec3::new(0.2, 0.3, 0.1);
    world.spawn(Light::Point {
        position: light,
        intensity: Spectrum::ONE,
    });
    // Camera inside the glass, too.
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::new(0.0, 0.0, -1.0),
        1.0,
        8,
        8,
    ));
    // The lone plane has no interreflection; force the global pass, whose photons these are.
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let s = RenderSettings {
        global_photons: 4000,
        max_photon_segments: max_segments,
        ..quick()
    };
    common::render(&mut world, s);
    // Each photon's segments: the pass's own rays, in photon order; a photon's first
    // segment is the only one that starts at the light.
    let segments = photonmap::photon::tracing::photon_segment_rays::<Global, MaxPower>(&world);
    let stats = world.resource::<RenderStats>();
    let counted: u64 = stats
        .photon_segments
        .iter()
        .filter(|e| e.0 == "global")
        .map(|e| e.1)
        .sum();
    assert_eq!(counted, segments.len() as u64);
    let mut per_photon: Vec<u32> = Vec::new();
    for (o, _) in &segments {
        if *o == light {
            per_photon.push(0);
        }
        *per_photon.last_mut().expect("a path starts at the light") += 1;
    }
    let dirs: Vec<Vec3> = emitted_photons::<Global>(&world).iter().map(|p| p.dir).collect();
    assert_eq!(per_photon.len(), dirs.len());
    let c = (1.0 - 1.0 / (ior * ior)).sqrt();
    // Within δ of the cone's edge Fresnel reflects over 60% (escape may take more than the
    // guard's 200 segments) or rounding decides: no prediction there.
    let delta = 0.002;
    let (mut trapped, mut checked) = (0usize, 0usize);
    for (d, &n) in dirs.iter().zip(&per_photon) {
        let m = d.abs().max_element();
        if (m - c).abs() < delta {
            continue;
        }
        checked += 1;
        if m < c {
            trapped += 1;
            assert_eq!(n, max_segments, "direction {d} is trapped, yet its path ended");
        } else {
            assert!(
                n < max_segments,
                "direction {d} escapes, yet hit the segment guard"
            );
        }
    }
    // Among the directions outside the band: P(max < c - δ) / (1 - P(c - δ < max < c + δ))
    // = (3 (c - δ) - 2) / (1 - 6 δ). Binomial noise of the count over uniform directions
    // (the emission is quasi-random, so this is an upper bound): 3 sigma.
    let f = trapped as f64 / checked as f64;
    let (c, delta) = (c as f64, delta as f64);
    let expected = (3.0 * (c - delta) - 2.0) / (1.0 - 6.0 * delta);
    let sigma = (expected * (1.0 - expected) / checked as f64).sqrt();
    eprintln!("trapped fraction {f:.4} vs {expected:.4} (sigma {sigma:.4})");
    assert!(
        (f - expected).abs() < 3.0 * sigma,
        "trapped fraction {f} vs {expected}"
    );
}

/// The settings of the glass-sphere tests: no final gathering (its noise would swamp them).
fn glass_settings() -> RenderSettings {
    RenderSettings {
        global_photons: 100_000,
        caustic_photons: 200_000,
        spp: 8,
        gather_rays: 0,
        ..quick()
    }
}

fn cornell_with_glass(ior: Option<f32>) -> World {
    let mut world = cornell(24);
    common::remove_specular(&mut world);
    if let Some(ior) = ior {
        world.spawn(surface(
            icosphere(Vec3::new(0.2, 0.1, 0.2), 0.1, 3, false),
            Material::Glass {
                ior,
                absorption: Spectrum::ZERO,
            },
        ));
    }
    world
}

// Failed once, and an older version (2% on the luminance ratio with final gathering on)
// passed only by its seed (seeds 2 and 3 gave 0.91 and 0.94): caustic emission retried a
// rejected direction with R4 point j + a·n, a fixed shift of the sequence, so attempts were
// under-counted and each caustic photon carried too much power (+77% at 200 000 photons,
// +11% at 800 000, varying with the count). With independent retries it passes.
//
// At ior 1.5 in the open box the photons carried 3.0% less than the sphere intercepts
// (4σ): counted, 2.7% of the intercepted power was light the sphere reflects out of the
// box's open front (1826 escaping photons after a specular bounce, 0.98 mW of the 1.08 mW
// missing); the shading normals' adjoint factor changed the total by 0.1%. The box is
// closed here, so every caustic photon ends on a diffuse surface.
#[test]
fn caustic_photons_carry_the_power_a_glass_sphere_intercepts() {
    // A sphere of index 1.0001 (a real interface whose Fresnel reflectance is 2.5e-9 and
    // whose refraction bends nothing measurable) and one of 1.5 (Fresnel reflection, total
    // internal reflection at the smooth-shaded level-3 mesh's facets) in the closed box:
    // lossless glass passes on all the power it intercepts.
    for ior in [1.0001, 1.5] {
        let mut glass = cornell_with_glass(Some(ior));
        close_the_box(&mut glass);
        common::render(&mut glass, glass_settings());
        let (got, want, rel_sigma) = caustic_and_intercepted_power(&glass);
        eprintln!(
            "ior {ior}: caustic power {got:.5} W vs intercepted {want:.5} W ({:+.2}%, sigma {:.2}%)",
            100.0 * (got / want - 1.0),
            rel_sigma * 100.0
        );
        assert!(
            (got / want - 1.0).abs() < 3.0 * rel_sigma,
            "ior {ior}: caustic photons carry {got} W, the sphere intercepts {want} W"
        );
    }
}

/// The Cornell box's open front (z = 0) closed by a white wall.
fn close_the_box(world: &mut World) {
    world.spawn(surface(
        photonmap::scenes::quad([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.556, 0.0, 0.0),
            Vec3::new(0.556, 0.5488, 0.0),
            Vec3::new(0.0, 0.5488, 0.0),
        ]),
        Material::Diffuse {
            albedo: Spectrum::splat(0.8),
        },
    ));
}

/// The caustic photons' power in the render just made in `world`, the power its glass
/// intercepts (by Monte Carlo from the light's definition: the 80 x 80 mm quad under the
/// ceiling, Lambertian emission downwards, Φ = π Le A, times the fraction of its rays whose
/// first hit is the glass), and the relative standard deviation of their ratio (each
/// side's noise binomial in its hit count, in quadrature).
fn caustic_and_intercepted_power(world: &World) -> (f64, f64, f64) {
    let le = Spectrum::new(39.216, 29.832, 14.404);
    let phi = std::f64::consts::PI * le.x as f64 * 0.08 * 0.08;
    let geom = world.resource::<SceneGeometry>();
    let mut rng = Rng::new(11, Domain::Pixel, 0);
    let (n, mut hits) = (400_000u32, 0u32);
    for _ in 0..n {
        let o = Vec3::new(
            0.238 + 0.08 * rng.uniform(),
            0.5483,
            0.2395 + 0.08 * rng.uniform(),
        );
        let c = photonmap::util::sampling::cosine_hemisphere(rng.uniform2());
        let d = Vec3::new(c.x, -c.z, c.y);
        if let Some(h) = geom.intersect(o + d * 1e-5, d, f32::INFINITY)
            && matches!(
                geom.record(&geom.surface_point(&h)).material,
                Material::Glass { .. }
            )
        {
            hits += 1;
        }
    }
    let p = hits as f64 / n as f64;
    let caustic = world.resource::<StoredPhotons<photonmap::photon::store::Caustic>>();
    let got: f64 = caustic.power.iter().map(|c| c.x as f64).sum();
    let emitted = world
        .resource::<RenderStats>()
        .emitted
        .iter()
        .find(|e| e.0 == "caustic")
        .unwrap()
        .1 as f64;
    let stored = caustic.len() as f64;
    let rel_sigma = ((1.0 - p) / (p * n as f64) + (1.0 - stored / emitted) / stored).sqrt();
    (got, phi * p, rel_sigma)
}

#[test]
fn glass_of_ior_one_is_invisible() {
    // An ior-1 sphere in air is a null interface: (1) it is no caustic target, so no
    // caustic map is built, and (2) light crosses it by shadow rays, so the image without
    // final gathering (whose noise would swamp the comparison; the glass could change
    // direct light and caustics only) equals the image without the sphere.
    let s = glass_settings();
    let mut glass = cornell_with_glass(Some(1.0));
    let with = common::render(&mut glass, s.clone());
    let without = common::render(&mut cornell_with_glass(None), s);
    assert!(
        glass
            .get_resource::<StoredPhotons<photonmap::photon::store::Caustic>>()
            .is_none_or(|c| c.is_empty()),
        "caustic photons for a null interface"
    );

    // (2) Both images use the same seed, so most camera samples coincide; the noise of the
    // mean difference is the standard error of the per-pixel differences (3 of them).
    let lum = |c: Spectrum| photonmap::util::math::luminance(c) as f64;
    let d: Vec<f64> = with
        .pixels
        .iter()
        .zip(&without.pixels)
        .map(|(a, b)| lum(*a) - lum(*b))
        .collect();
    let m = d.len() as f64;
    let mean = d.iter().sum::<f64>() / m;
    let se = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt();
    let base = lum(without.mean());
    eprintln!(
        "mean luminance {:.5} with vs {base:.5} without (difference {:+.3}%, 3 se {:.3}%)",
        lum(with.mean()),
        mean / base * 100.0,
        3.0 * se / base * 100.0
    );
    assert!(
        mean.abs() < 3.0 * se,
        "ior 1: luminance {} with the sphere vs {base} without",
        lum(with.mean())
    );
}

fn furnace(albedo: f32, settings: RenderSettings) -> (World, Film) {
    let mut world = World::new();
    world.spawn((
        surface(icosphere(Vec3::ZERO, 1.0, 2, true), diffuse(albedo)),
        Emissive {
            radiance: Spectrum::ONE,
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(Vec3::ZERO, Vec3::Z, 1.0, 4, 4));
    // A closed sphere always interreflects; force it so albedo 0 still builds its map.
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let film = common::render(&mut world, settings);
    (world, film)
}

#[test]
fn albedo_zero_absorbs_every_photon() {
    let (world, film) = furnace(0.0, quick());
    for p in &film.pixels {
        assert!((p.x - 1.0).abs() < 1e-3, "L = {p}, expected Le = 1");
    }
    assert!(
        world
            .resource::<StoredPhotons<Global>>()
            .flags
            .iter()
            .all(|f| f & photonmap::photon::store::flags::surface::DIRECT != 0)
    );
}

#[test]
fn albedo_near_one_terminates_and_conserves_energy() {
    use photonmap::pipeline::driver::prepare_world;
    use photonmap::pipeline::sets::RenderSet;
    use photonmap::systems::{
        analyze_effects::analyze_scene_effects, bounce::*, build_bvh::build_scene_bvh, build_projection_maps,
        emit::emit_photons,
    };
    let rho = 0.999f32;
    let mut world = World::new();
    world.spawn((
        surface(icosphere(Vec3::ZERO, 1.0, 2, true), diffuse(rho)),
        Emissive {
            radiance: Spectrum::ONE,
            two_sided: false,
        },
    ));
    // RR noise: N paths of geometric length (mean 1000) give a relative error of
    // 1/sqrt(N) = 0.7%, so 2% is a 3-sigma bound. Only the photon pass runs: the energy is
    // the stored power, no map or image is needed.
    let settings = RenderSettings {
        global_photons: 20_000,
        ..quick()
    };
    prepare_world(
        &mut world,
        settings.clone(),
        Default::default(),
        Default::default(),
    );
    let mut s = Schedule::default();
    s.configure_sets((RenderSet::BuildScene, RenderSet::Emit, RenderSet::Bounce).chain());
    s.add_systems((
        (
            build_scene_bvh,
            build_projection_maps::build_projection_maps,
            analyze_scene_effects,
        )
            .chain()
            .in_set(RenderSet::BuildScene),
        emit_photons::<Global>.in_set(RenderSet::Emit),
        trace_photon_bounces::<Global, MaxPower>.in_set(RenderSet::Bounce),
    ));
    s.run(&mut world);
    // Total stored power: Σ_k P ρ^k = P / (1 - ρ) with P = π Le A.
    let stored: f64 = world
        .resource::<StoredPhotons<Global>>()
        .power
        .iter()
        .map(|p| p.x as f64)
        .sum();
    let area: f64 = world
        .resource::<SceneGeometry>()
        .area
        .iter()
        .map(|a| *a as f64)
        .sum();
    let expected = std::f64::consts::PI * area / (1.0 - rho as f64);
    eprintln!("stored {stored:.1} W vs {expected:.1} W");
    assert!(
        (stored / expected - 1.0).abs() < 0.02,
        "stored {stored} vs {expected}"
    );
    // Russian roulette, not the segment guard, ended the paths: every segment ends in a
    // hit that survives with probability ρ, so a path has a geometric number of segments,
    // mean 1 / (1 - ρ) = 1000, standard deviation √ρ / (1 - ρ) ≈ 1000; the mean of N paths
    // is within 3 / √N = 2.1% of it (N = 20 000). The guard (10 000 segments) would cut it
    // by ρ^10000 / (1 - ρ) relative, e^-10: nothing.
    let stats = world.resource::<RenderStats>();
    let segments: u64 = stats.photon_segments.iter().map(|e| e.1).sum();
    let paths: u64 = stats.emitted.iter().map(|e| e.1).sum();
    let mean = segments as f64 / paths as f64;
    let expected_len = 1.0 / (1.0 - rho as f64);
    assert!(
        (mean / expected_len - 1.0).abs() < 3.0 / (paths as f64).sqrt(),
        "{mean} segments a path vs {expected_len}"
    );
}

#[test]
fn thousands_of_coincident_photons() {
    let mut s = StoredPhotons::<Global>::default();
    for _ in 0..50_000 {
        s.push(Vec3::splat(0.5), Spectrum::ONE, Vec3::Y, Vec3::Y, 0);
    }
    s.push(Vec3::ZERO, Spectrum::ONE, Vec3::Y, Vec3::Y, 0);
    // A pool of its own: the map build would otherwise queue behind renders of other tests
    // on the global pool, and the time bound would measure them.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let start = std::time::Instant::now();
    let map = pool.install(|| PhotonMap::build(&s));
    let mut scratch = KnnScratch::default();
    for _ in 0..200 {
        // Zero up to the quantisation of the leaf that also holds the outlier (0.5 m / 2^17).
        let r2 = map.knn(Vec3::splat(0.5), 50, 1.0, &mut scratch, |_| true);
        assert!(r2 < 1e-10, "radius² {r2}");
        assert_eq!(scratch.len(), 50);
    }
    assert!(
        start.elapsed().as_secs_f32() < 5.0,
        "coincident photons degrade the tree"
    );
}

#[test]
fn k_larger_than_the_photon_count() {
    // k far beyond the map: every estimate takes all photons within the maximum radius a,
    // so the precomputed irradiance at x is the photon count in the disk of radius a around
    // x times the photon power over π a², whose expectation is the disk's mean of the
    // point light's E = I H / (H² + s²)^(3/2) (H above the plane, s along it). Only direct
    // photons land: the lone plane reflects everything away.
    let (h, intensity) = (1.0f32, 2.0f32);
    let mut world = World::new();
    world.spawn(surface(plane(10.0), diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, h, 0.0),
        intensity: Spectrum::splat(intensity),
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 0.8, 8, 8));
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let s = RenderSettings {
        global_photons: 100_000,
        caustic_photons: 0,
        k_global: 1_000_000,
        k_caustic: 1_000_000,
        max_radius: 0.03,
        ..quick()
    };
    common::render(&mut world, s.clone());
    let stored = world.resource::<StoredPhotons<Global>>().len();
    assert!(stored < s.k_global as usize / 10, "{stored} photons");
    let a = s
        .estimate_params()
        .search_radius(world.resource::<SceneGeometry>().bounds.radius);
    let emitted: u64 = world.resource::<RenderStats>().emitted.iter().map(|e| e.1).sum();
    let photon_power = 4.0 * std::f64::consts::PI * intensity as f64 / emitted as f64;
    // The disk's mean irradiance by a polar midpoint rule (converged far below the noise).
    let disk_mean = |x: Vec3| {
        let n = 200;
        let mut sum = 0.0f64;
        for i in 0..n {
            let r = (i as f64 + 0.5) / n as f64 * a as f64;
            for j in 0..n {
                let phi = (j as f64 + 0.5) / n as f64 * std::f64::consts::TAU;
                let (qx, qz) = (x.x as f64 + r * phi.cos(), x.z as f64 + r * phi.sin());
                let d2 = (h as f64).powi(2) + qx * qx + qz * qz;
                sum += intensity as f64 * h as f64 / d2.powf(1.5) * r;
            }
        }
        sum * (a as f64 / n as f64) * (std::f64::consts::TAU / n as f64)
            / (std::f64::consts::PI * (a * a) as f64)
    };
    let cache = world.resource::<PhotonMap<photonmap::photon::store::Irradiance>>();
    let mut scratch = KnnScratch::default();
    // Radiance photons next to points at least 1 m apart, so the disks (a = 0.42 m) barely
    // overlap and the five checks are nearly independent.
    for target in [
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(2.5, 0.0, 0.0),
    ] {
        cache.knn(target, 1, 0.1, &mut scratch, |_| true);
        let (i, _) = scratch.found().next().expect("a radiance photon near the target");
        let (x, e) = (cache.position(i), cache.power(i).x as f64);
        let expected = disk_mean(x);
        // Poisson noise of the count (an upper bound: emission is quasi-random), 3 sigma,
        // plus the 0.4% of the RGBE encoding of the stored value.
        let count = expected * std::f64::consts::PI * (a * a) as f64 / photon_power;
        let bound = 3.0 / count.sqrt() + 0.004;
        eprintln!("at {x}: E {e:.4} vs {expected:.4} ({count:.0} photons, bound {bound:.3})");
        assert!(
            (e / expected - 1.0).abs() < bound,
            "at {x}: E {e} vs {expected} W/m²"
        );
    }
}

#[test]
fn empty_map_when_no_photon_lands() {
    let mut world = World::new();
    world.spawn(surface(plane(1.0), diffuse(0.5)));
    // A spot light pointing away from the plane: every photon escapes.
    world.spawn(Light::Spot {
        position: Vec3::Y,
        direction: Vec3::Y,
        intensity: Spectrum::ONE,
        cos_inner: 0.95,
        cos_outer: 0.9,
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 0.8, 8, 8));
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let film = common::render(&mut world, quick());
    assert!(world.resource::<PhotonMap<Global>>().is_empty());
    assert_eq!(film.mean(), Spectrum::ZERO);
}

#[test]
fn light_with_zero_power() {
    let mut world = cornell(8);
    for mut e in world.query::<&mut Emissive>().iter_mut(&mut world) {
        e.radiance = Spectrum::ZERO;
    }
    let film = common::render(&mut world, quick());
    assert_eq!(film.mean(), Spectrum::ZERO);
}

#[test]
fn light_inside_a_closed_object_does_not_leak() {
    let mut world = World::new();
    for m in closed_box(0.5) {
        world.spawn(surface(m, diffuse(0.8)));
    }
    world
        .spawn(surface(plane(5.0), diffuse(0.8)))
        .insert(Transform(glam::Mat4::from_translation(Vec3::new(0.0, -1.0, 0.0))));
    world.spawn(Light::Point {
        position: Vec3::ZERO,
        intensity: Spectrum::splat(10.0),
    });
    world.spawn(Camera::look_at(Vec3::new(2.0, 1.0, 2.0), Vec3::ZERO, 0.8, 16, 16));
    let film = common::render(&mut world, quick());
    assert_eq!(film.mean(), Spectrum::ZERO, "light escaped the closed box");
}

#[test]
fn point_light_exactly_on_a_surface() {
    let mut world = World::new();
    world.spawn(surface(plane(1.0), diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::ZERO,
        intensity: Spectrum::ONE,
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO, 0.8, 8, 8));
    common::render(&mut world, quick());
    let e = direct_at(&world, Vec3::new(0.5, 0.0, 0.0));
    assert_eq!(e, Spectrum::ZERO, "a light in the plane does not light the plane");
    assert!(direct_at(&world, Vec3::ZERO).is_finite());
}

#[test]
fn degenerate_and_zero_area_triangles_are_dropped() {
    let mut mesh = plane(1.0);
    let n = mesh.positions.len() as u32;
    mesh.positions
        .extend([Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::ONE]);
    mesh.indices
        .extend([[n, n + 1, n + 2], [n + 3, n + 3, n + 3], [n, n, n + 1]]);
    let mut world = World::new();
    world.spawn(surface(mesh, diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::Y,
        intensity: Spectrum::ONE,
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO, 0.8, 8, 8));
    common::render(&mut world, quick());
    assert_eq!(world.resource::<SceneGeometry>().len(), 2);
}

#[test]
fn flipped_normals_on_diffuse_walls_change_nothing() {
    let s = RenderSettings { spp: 8, ..quick() };
    let normal = common::render(&mut cornell_with_glass(None), s.clone());
    let mut world = cornell_with_glass(None);
    for (mut m, mat) in world
        .query::<(&mut TriangleMesh, &Material)>()
        .iter_mut(&mut world)
    {
        if !mat.is_specular() {
            m.indices.iter_mut().for_each(|t| t.swap(1, 2));
        }
    }
    // The light's emission is one-sided: flip it back so only the walls change.
    for (mut m, _) in world
        .query::<(&mut TriangleMesh, &Emissive)>()
        .iter_mut(&mut world)
    {
        m.indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    let flipped = common::render(&mut world, s);
    let ratio =
        photonmap::util::math::luminance(flipped.mean()) / photonmap::util::math::luminance(normal.mean());
    let (relmse, _) = flipped.error_against(&normal).unwrap();
    assert!(
        (ratio - 1.0).abs() < 0.02 && relmse < 0.02,
        "ratio {ratio}, relMSE {relmse}"
    );
}

#[test]
fn very_small_and_very_large_max_radius() {
    // The furnace (a closed emitting sphere, Le = 1, ρ = 0.5): with a radius of 1e-7 of the
    // scene no estimate finds a photon, so the image is emission plus direct light only,
    // L = Le + ρ Le = 1.5 (every direction from the wall sees emitting wall); with 1e3 the
    // radius never binds, the k nearest decide as usual, and L = Le / (1 - ρ) = 2.
    let rho = 0.5f32;
    for (r, expected) in [(1e-7f32, 1.0 + rho), (1e3, 1.0 / (1.0 - rho))] {
        let mut world = World::new();
        world.spawn((
            surface(icosphere(Vec3::ZERO, 1.0, 2, true), diffuse(rho)),
            Emissive {
                radiance: Spectrum::ONE,
                two_sided: false,
            },
        ));
        world.spawn(Camera::look_at(Vec3::ZERO, Vec3::Z, 1.0, 8, 8));
        let film = common::render(
            &mut world,
            RenderSettings {
                max_radius: r,
                spp: 4,
                ..quick()
            },
        );
        let px: Vec<f64> = film.pixels.iter().map(|p| p.x as f64).collect();
        let n = px.len() as f64;
        let mean = px.iter().sum::<f64>() / n;
        let sd = (px.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // 3 standard errors of the mean over the pixels (independent camera, shadow and
        // gather samples; the map's noise enters through the random points the gather rays
        // hit), plus the k-NN estimate's bias: E[Σ Φ / π r_k²] = k / (k - 1) of the truth,
        // +2% on the gathered half of L (+1% of L) at k = 50.
        let bias = if r > 1.0 {
            0.5 * expected as f64 / (quick().k_global as f64 - 1.0)
        } else {
            0.0
        };
        let bound = 3.0 * sd / n.sqrt() + bias;
        eprintln!("max radius {r}: L {mean:.4} vs {expected} (sd {sd:.4}, bound {bound:.4})");
        assert!(
            (mean - expected as f64).abs() < bound,
            "max radius {r}: L = {mean}, expected {expected}"
        );
    }
}

#[test]
fn single_pixel_and_one_by_n_images() {
    // A lone plane under a point light seen by a tilted pinhole: only direct light, exact
    // for a point light, L = ρ/π · I cos θ / d² along each camera ray. Each pixel is then
    // the mean of that closed form over the pixel's footprint, which the test integrates
    // itself from the camera's definition (vertical field of view, width / height aspect,
    // y down from the top row), so a wrong aspect, axis or pixel index in a 1xN or Nx1 image
    // lands on the wrong part of the plane.
    let (eye, yfov, rho, intensity) = (Vec3::new(0.0, 2.0, 2.0), 0.8f32, 0.5f32, 3.0f32);
    let light = Vec3::new(0.3, 1.0, -0.2);
    let radiance = |o: Vec3, d: Vec3| -> f64 {
        if d.y >= 0.0 {
            return 0.0;
        }
        let p = o + d * (-o.y / d.y);
        if p.x.abs() > 100.0 || p.z.abs() > 100.0 {
            return 0.0;
        }
        let wi = (light - p).as_dvec3();
        (rho * intensity) as f64 / std::f64::consts::PI * (wi.y / wi.length()) / wi.length_squared()
    };
    let z = eye.normalize(); // the camera looks at the origin down its -Z
    let x_axis = Vec3::Y.cross(z).normalize();
    let y_axis = z.cross(x_axis);
    let spp = 256; // 256 Sobol points over each pixel
    for (w, h) in [(1u32, 1u32), (1, 16), (16, 1)] {
        let mut world = World::new();
        world.spawn(surface(plane(100.0), diffuse(rho)));
        world.spawn(Light::Point {
            position: light,
            intensity: Spectrum::splat(intensity),
        });
        world.spawn(Camera::look_at(eye, Vec3::ZERO, yfov, w, h));
        let film = common::render(&mut world, RenderSettings { spp, ..quick() });
        assert_eq!((film.width, film.height), (w, h));
        assert_eq!(film.pixels.len(), (w * h) as usize);
        let tan = (0.5 * yfov).tan();
        let aspect = w as f32 / h as f32;
        for py in 0..h {
            for px in 0..w {
                // Midpoint rule over the footprint, 32 x 32 points: the mean and variance.
                let n = 32;
                let (mut sum, mut sq) = (0.0f64, 0.0f64);
                for i in 0..n {
                    for j in 0..n {
                        let sx = (px as f32 + (i as f32 + 0.5) / n as f32) / w as f32;
                        let sy = (py as f32 + (j as f32 + 0.5) / n as f32) / h as f32;
                        let d = ((2.0 * sx - 1.0) * tan * aspect * x_axis + (1.0 - 2.0 * sy) * tan * y_axis
                            - z)
                            .normalize();
                        let l = radiance(eye, d);
                        sum += l;
                        sq += l * l;
                    }
                }
                let m = (n * n) as f64;
                let (mean, var) = (sum / m, (sq / m - (sum / m).powi(2)).max(0.0));
                // 256 scrambled Sobol points are a scrambled (0,8,2)-net: at most twice
                // the variance of independent samples, 2 var / spp (Owen 1997): 3 of its
                // standard deviations, and 1e-4 for rounding.
                let bound = 3.0 * (2.0 * var / spp as f64).sqrt() + 1e-4 * mean;
                let got = film.pixels[(py * w + px) as usize].x as f64;
                assert!(
                    (got - mean).abs() <= bound,
                    "{w}x{h} pixel ({px}, {py}): L {got} vs {mean} (bound {bound})"
                );
            }
        }
    }
}

#[test]
fn a_single_photon() {
    let mut world = cornell(8);
    // Close the box's open front, so the lone photon cannot leave it unstored.
    world.spawn(surface(
        quad([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.556, 0.0, 0.0),
            Vec3::new(0.556, 0.5488, 0.0),
            Vec3::new(0.0, 0.5488, 0.0),
        ]),
        diffuse(0.5),
    ));
    common::render(
        &mut world,
        RenderSettings {
            global_photons: 1,
            caustic_photons: 1,
            ..quick()
        },
    );
    // The box's only light is the 80 x 80 mm quad of radiance Le: Φ = π Le A. A lone photon
    // carries all of it divided by the emission samples it took: one for the global map
    // (the light is inside the box: every direction reaches it), and for the caustic map
    // the emitted share of it, the light's caustic coverage, divided by the samples it took
    // in the marked cells to point at a sphere's bounds.
    let le = Spectrum::new(39.216, 29.832, 14.404);
    let phi = std::f32::consts::PI * le * 0.08 * 0.08;
    let close = |a: Spectrum, b: Spectrum| ((a - b).abs() / b).max_element() < 1e-4;
    let stats = world.resource::<RenderStats>().clone();
    let emitted = |m: &str| stats.emitted.iter().find(|e| e.0 == m).expect(m).1;
    assert_eq!(emitted("global"), 1);
    let global = emitted_photons::<Global>(&world);
    assert_eq!(global.len(), 1);
    assert!(close(global[0].power, phi), "{} vs {phi}", global[0].power);
    // Its first diffuse hit stores it, direct, with that power unchanged.
    let stored = world.resource::<StoredPhotons<Global>>();
    assert!(!stored.is_empty());
    assert_eq!(
        stored.flags[0] & photonmap::photon::store::flags::surface::DIRECT,
        photonmap::photon::store::flags::surface::DIRECT
    );
    assert!(close(stored.power[0], phi), "{} vs {phi}", stored.power[0]);
    let caustic = emitted_photons::<photonmap::photon::store::Caustic>(&world);
    assert_eq!(caustic.len(), 1);
    let n = emitted("caustic") as f32;
    assert!(n >= 1.0);
    let coverage = stats.light_coverage[0].2 as f32;
    assert!(coverage > 0.0 && coverage < 1.0, "caustic coverage {coverage}");
    assert!(
        close(caustic[0].power * n, phi * coverage),
        "{} x {n} vs {phi} x {coverage}",
        caustic[0].power
    );
}

#[test]
fn shading_normals_far_from_geometric_normals_leave_no_black_terminator() {
    // A coarse sphere (80 triangles) with smooth normals under a distant point light.
    let mut world = World::new();
    world.spawn(surface(icosphere(Vec3::ZERO, 1.0, 1, false), diffuse(0.8)));
    let light = Vec3::new(0.0, 100.0, 0.0);
    world.spawn(Light::Point {
        position: light,
        intensity: Spectrum::splat(1e4),
    });
    world.spawn(Camera::look_at(Vec3::new(3.0, 0.0, 0.0), Vec3::ZERO, 0.8, 8, 8));
    common::render(&mut world, quick());
    let geom = world.resource::<SceneGeometry>();
    let mut rng = Rng::new(9, Domain::Pixel, 0);
    let (mut lit, mut black) = (0, 0);
    for _ in 0..20_000 {
        // Random points on the sphere's facets (shoot rays at it from outside).
        let d = photonmap::util::sampling::uniform_sphere(rng.uniform2());
        let Some(hit) = geom.intersect(-d * 3.0, d, f32::INFINITY) else {
            continue;
        };
        let sp = geom.surface_point(&hit);
        let wi = (light - sp.p).normalize();
        if sp.ns.dot(wi) < 0.05 {
            continue; // the smooth surface itself turns away: legitimately dark
        }
        lit += 1;
        let o = geom.spawn(geom.shading_origin(&sp, sp.ng), sp.ng, wi);
        if !geom.unoccluded(o, wi, (light - o).length()) {
            black += 1;
        }
    }
    assert!(lit > 1000);
    assert!(
        (black as f64) < 0.002 * lit as f64,
        "{black} of {lit} smooth-lit points are self-shadowed"
    );
}

#[test]
fn medium_with_zero_extinction_is_no_medium() {
    let s = quick();
    let clear = common::render(&mut cornell(8), s.clone());
    let mut world = cornell(8);
    world.insert_resource(Medium {
        sigma_a: Spectrum::ZERO,
        sigma_s: Spectrum::ZERO,
        g: 0.0,
    });
    let film = common::render(&mut world, s);
    assert!(!world.resource::<Effects>().media.on);
    assert_eq!(
        film, clear,
        "sigma_t = 0 must render bit-identically to no medium"
    );
}

#[test]
fn medium_with_huge_extinction_is_opaque() {
    let mut world = cornell(8);
    world.insert_resource(Medium {
        sigma_a: Spectrum::splat(5e5),
        sigma_s: Spectrum::splat(5e5),
        g: 0.0,
    });
    let film = common::render(&mut world, quick());
    assert!(
        film.mean().max_element() < 1e-6,
        "sigma_t = 1e6: the camera 0.8 m away sees nothing, got {}",
        film.mean()
    );
}

#[test]
fn thousands_of_identical_triangles_and_a_far_outlier_vertex() {
    // 20 000 copies of one triangle (the BVH cannot split them) ...
    let mut mesh = plane(1.0);
    let n = mesh.positions.len() as u32;
    mesh.positions.extend([
        Vec3::new(-0.5, 0.1, -0.5),
        Vec3::new(0.5, 0.1, -0.5),
        Vec3::new(0.0, 0.1, 0.5),
    ]);
    mesh.indices
        .extend(std::iter::repeat_n([n, n + 2, n + 1], 20_000));
    // ... and a sliver with a vertex 100 km away, which must not collapse the rest.
    let mut far = plane(0.1);
    far.positions[0] = Vec3::new(-1e5, 0.0, 0.0);
    let mut world = World::new();
    world.spawn(surface(mesh, diffuse(0.5)));
    world.spawn(surface(far, diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::Y,
        intensity: Spectrum::ONE,
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO, 0.8, 8, 8));
    common::render(&mut world, quick());
    let geom = world.resource::<SceneGeometry>();
    // Straight down (an exactly axis-aligned ray onto a flat node) and tilted.
    for d in [-Vec3::Y, Vec3::new(0.01, -1.0, 0.02).normalize()] {
        let hit = geom
            .intersect(Vec3::new(0.7, 1.0, -0.6), d, f32::INFINITY)
            .expect("the plane must stay hittable");
        assert!((hit.t - 1.0).abs() < 1e-3, "t = {}", hit.t);
    }
}

#[test]
fn a_nan_sample_is_counted_and_kept_out_of_the_image() {
    // A plane whose albedo turns NaN after validation (a test-only stage) under a point
    // light fills the frame: every camera sample is invalid. Both methods count
    // them, and no NaN reaches the film. (Every other test asserts the count is 0.)
    use photonmap::pipeline::driver::{prepare_world, run};
    use photonmap::pipeline::schedule::render_schedule;
    use photonmap::pipeline::sets::RenderSet;
    use photonmap::pipeline::settings::Method;
    use photonmap::render::film::OutputPaths;
    use photonmap::util::report::{Progress, RenderStats};
    for method in [Method::Photon, Method::Path] {
        let mut world = World::new();
        world.spawn(surface(
            quad([
                Vec3::new(-5.0, -5.0, 0.0),
                Vec3::new(5.0, -5.0, 0.0),
                Vec3::new(5.0, 5.0, 0.0),
                Vec3::new(-5.0, 5.0, 0.0),
            ]),
            diffuse(0.5),
        ));
        world.spawn(Light::Point {
            position: Vec3::new(0.0, 0.0, 0.5),
            intensity: Spectrum::ONE,
        });
        world.spawn(Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, 0.5, 4, 4));
        let settings = RenderSettings {
            method,
            spp: 2,
            ..quick()
        };
        // The NaN goes in after validation, which would refuse it.
        let mut schedule = render_schedule(&settings);
        schedule.add_systems(poison_albedo.after(build_scene_bvh).before(RenderSet::Emit));
        prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
        run(&mut world, &mut schedule, None).expect("render");
        let film = world.resource::<photonmap::render::film::Film>();
        assert_eq!(film.non_finite_pixels(), 0, "{method:?}: a NaN reached the film");
        assert_eq!(
            world.resource::<RenderStats>().non_finite_samples,
            4 * 4 * 2,
            "{method:?}: every sample of the NaN emitter is counted"
        );
        if method == Method::Photon {
            let first = world
                .resource::<RenderStats>()
                .first_invalid
                .clone()
                .expect("recorded");
            assert_eq!(
                (first.kind.as_str(), first.at, first.sample),
                ("camera sample", [0, 0], 0)
            );
            assert!(
                first.path.len() >= 2 && first.path[1].contains("Diffuse"),
                "{:?}",
                first.path
            );
        }
    }
}

/// Test-only stage: every surface's albedo becomes NaN, after the scene was validated.
fn poison_albedo(mut geom: ResMut<SceneGeometry>) {
    for s in &mut geom.surfaces {
        s.material = diffuse(f32::NAN);
    }
}

/// Scene validation refuses what the stages could not trust, whatever the scene's source,
/// naming the entity: a NaN albedo, an ior of 0, an index out of range, a light direction
/// that is not a unit vector, a mesh placed beyond f32's reach, a 0x0 camera.
#[test]
fn invalid_bundles_are_refused_by_validation_naming_the_entity() {
    use photonmap::pipeline::driver::{prepare_world, run};
    use photonmap::pipeline::schedule::render_schedule;
    use photonmap::render::film::OutputPaths;
    use photonmap::util::error::Error;
    use photonmap::util::report::Progress;
    let glass = |ior: f32| Material::Glass {
        ior,
        absorption: Spectrum::ZERO,
    };
    let mut bad_index = plane(1.0);
    bad_index.indices[0][2] = 99;
    type Spawn = Box<dyn Fn(&mut World)>;
    let cases: Vec<(&str, Spawn, &str)> = vec![
        (
            "nan-albedo",
            Box::new(|w: &mut World| {
                w.spawn(SurfaceBundle::new("nan-albedo", plane(1.0), diffuse(f32::NAN)));
            }),
            "albedo",
        ),
        (
            "zero-ior",
            Box::new(move |w: &mut World| {
                w.spawn(SurfaceBundle::new("zero-ior", plane(1.0), glass(0.0)));
            }),
            "ior 0",
        ),
        (
            "bad-index",
            Box::new(move |w: &mut World| {
                w.spawn(SurfaceBundle::new("bad-index", bad_index.clone(), diffuse(0.5)));
            }),
            "index 99 out of range",
        ),
        (
            "camera",
            Box::new(|w: &mut World| {
                w.spawn(Camera::look_at(Vec3::Y, Vec3::ZERO, 0.8, 0, 0));
            }),
            "image size 0x0",
        ),
    ];
    for (entity, spawn, reason) in cases {
        let mut world = World::new();
        world.spawn(surface(plane(1.0), diffuse(0.5)));
        world.spawn(Light::Point {
            position: Vec3::Y,
            intensity: Spectrum::ONE,
        });
        world.spawn(Camera::look_at(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 0.8, 4, 4));
        spawn(&mut world);
        let settings = quick();
        let mut schedule = render_schedule(&settings);
        prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
        match run(&mut world, &mut schedule, None) {
            Err(e @ Error::InvalidScene { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains(entity) && msg.contains(reason), "{msg}");
            }
            other => panic!("{entity}: expected an invalid scene, got {other:?}"),
        }
        assert!(
            world.get_resource::<SceneGeometry>().is_none(),
            "{entity}: stages ran on it"
        );
    }
}

/// Test-only stage: one emitted global photon's power becomes NaN, after the scene was
/// validated and the photons emitted (photon 7 gets a run of its own).
fn poison_photon_7(rays: Option<ResMut<PhotonRays<Global>>>) {
    if let Some(mut rays) = rays {
        assert!(
            rays.runs.len() == 1 && rays.len() > 8,
            "one light, more than 8 photons"
        );
        let run = rays.runs[0];
        let bad = photonmap::photon::store::EmitterRun {
            first: 7,
            sample: 7,
            power: Spectrum::new(0.1, f32::NAN, 0.1),
            ..run
        };
        let rest = photonmap::photon::store::EmitterRun {
            first: 8,
            sample: 8,
            ..run
        };
        rays.runs.extend([bad, rest]);
    }
}

#[test]
fn an_injected_nan_photon_is_counted_once_and_located() {
    use photonmap::pipeline::driver::{prepare_world, run};
    use photonmap::pipeline::schedule::render_schedule;
    use photonmap::pipeline::sets::RenderSet;
    use photonmap::render::film::OutputPaths;
    use photonmap::util::report::Progress;
    let mut world = World::new();
    world.spawn(surface(plane(1.0), diffuse(0.5)));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, 1.0, 0.0),
        intensity: Spectrum::ONE,
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 0.8, 8, 8));
    // The lone plane has no interreflection; force the global pass, whose photon is poisoned.
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    let settings = quick();
    let mut schedule = render_schedule(&settings);
    schedule.add_systems(poison_photon_7.after(RenderSet::Emit).before(RenderSet::Bounce));
    prepare_world(&mut world, settings, OutputPaths::default(), Progress::default());
    run(&mut world, &mut schedule, None).expect("render");
    let stats = world.resource::<RenderStats>();
    let count = |map: &str| {
        stats
            .non_finite_photons
            .iter()
            .find(|(m, _)| m == map)
            .map(|(_, n)| *n)
    };
    assert_eq!(count("global"), Some(1), "{:?}", stats.non_finite_photons);
    let first = stats.first_invalid.clone().expect("recorded");
    assert_eq!((first.kind.as_str(), first.at), ("global photon", [7, 0]));
    assert!(
        first.value[1].is_nan() && first.path[2].contains("emission"),
        "{first:?}"
    );
    assert_eq!(
        stats.non_finite_samples, 0,
        "the bad photon reached no camera sample"
    );
    assert_eq!(world.resource::<Film>().non_finite_pixels(), 0);
}
