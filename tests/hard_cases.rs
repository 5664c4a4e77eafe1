//! The hard-case suite: scenes that break naive renderers. Each renders at a small size
//! and asserts no NaN/Inf pixel (checked in `common::render`), no panic, and a physical
//! number where one exists.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::effects::{EffectName, EffectOverrides, Effects};
use photonmap::film::Film;
use photonmap::geometry::SceneGeometry;
use photonmap::kdtree::{KnnScratch, PhotonMap};
use photonmap::lights::LightSet;
use photonmap::medium::Medium;
use photonmap::photon::{Global, StoredPhotons};
use photonmap::report::RenderStats;
use photonmap::rng::{Domain, Rng};
use photonmap::scene::{Camera, Emissive, Label, Light, Material, SurfaceBundle, Transform, TriangleMesh};
use photonmap::scenes::{icosphere, quad};
use photonmap::settings::RenderSettings;
use photonmap::systems::gather::Integrator;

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

/// Six inward-facing quads: a closed box [-h, h]^3.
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

fn integrator_check(world: &World, f: impl FnOnce(&Integrator)) {
    let settings = world.resource::<RenderSettings>().clone();
    let it = Integrator::direct_only(
        world.resource::<SceneGeometry>(),
        world.resource::<LightSet>(),
        &settings,
    );
    f(&it);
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
    integrator_check(&world, |it| {
        let p = Vec3::new(1.0, 0.0, 0.0);
        let e = it.direct_irradiance(p, Vec3::Y, Vec3::Y, &mut Rng::new(1, Domain::Pixel, 0));
        let r2 = 1.0 + 1e-12f32;
        let expected = 1e-6 / r2;
        assert!(
            (e.x / expected - 1.0).abs() < 1e-2,
            "grazing E {} vs {expected}",
            e.x
        );
    });
}

#[test]
fn rays_leaving_a_surface_do_not_hit_it_and_box_corners_do_not_leak() {
    let mut world = World::new();
    for m in closed_box(1.0) {
        world.spawn(surface(m, diffuse(0.5)));
    }
    // Light outside the closed box, camera inside looking into a corner.
    world.spawn(Light::Point {
        position: Vec3::new(1.5, 1.5, 1.5),
        intensity: Spectrum::splat(100.0),
    });
    world.spawn(Camera::look_at(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0), 0.3, 16, 16));
    // Shadow rays spawned at the corner let nothing in, and neither do the photon
    // estimates: photons on the outside of the adjacent wall have a disagreeing normal.
    let film = common::render(&mut world, quick());
    assert_eq!(
        film.pixels.iter().map(|p| p.max_element()).fold(0.0, f32::max),
        0.0,
        "light leaked into the box"
    );
    let geom = world.resource::<SceneGeometry>();
    let mut rng = Rng::new(3, Domain::Pixel, 1);
    for _ in 0..10_000 {
        // From random points of the floor, rays into the box must not hit the floor itself.
        let p = Vec3::new(rng.uniform() * 2.0 - 1.0, -1.0, rng.uniform() * 2.0 - 1.0);
        let w = (Vec3::new(rng.uniform() - 0.5, 1e-3 + rng.uniform(), rng.uniform() - 0.5)).normalize();
        let hit = geom
            .intersect(geom.spawn(p, Vec3::Y, w), w, f32::INFINITY)
            .expect("closed box");
        let q = geom.surface_point(&hit).p;
        assert!(q.y > -1.0 + 1e-6, "the ray from {p} re-hit the floor at {q}");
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
        let ratio = photonmap::math::luminance(film.mean()) / photonmap::math::luminance(reference.mean());
        assert!(
            (ratio - 1.0).abs() < 0.01,
            "scale {scale}: mean luminance ratio {ratio}"
        );
        assert!(relmse < 0.01, "scale {scale}: relMSE {relmse} against scale 1");
    }
}

#[test]
fn total_internal_reflection_trapped_photons_terminate() {
    let mut world = World::new();
    world.spawn(surface(
        icosphere(Vec3::ZERO, 1.0, 3, false),
        Material::Glass {
            ior: 1.5,
            absorption: Spectrum::ZERO,
        },
    ));
    world
        .spawn(surface(plane(5.0), diffuse(0.5)))
        .insert(Transform(glam::Mat4::from_translation(Vec3::new(0.0, -1.5, 0.0))));
    world.spawn(Light::Point {
        position: Vec3::new(0.2, 0.3, 0.1),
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
    let s = quick();
    common::render(&mut world, s.clone());
    let stats = world.resource::<RenderStats>();
    let emitted: u64 = stats.emitted.iter().map(|e| e.1).sum();
    let segments: u64 = stats.photon_segments.iter().map(|e| e.1).sum();
    assert!(segments <= emitted * s.max_photon_segments as u64);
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

#[test]
fn glass_of_ior_one_is_invisible() {
    // Light through the invisible sphere reaches the floor as caustic photons instead of
    // shadow rays: enough of them to compare.
    let s = RenderSettings {
        global_photons: 100_000,
        caustic_photons: 200_000,
        spp: 8,
        ..quick()
    };
    let without = common::render(&mut cornell_with_glass(None), s.clone());
    let with = common::render(&mut cornell_with_glass(Some(1.0)), s);
    let (relmse, _) = with.error_against(&without).unwrap();
    let ratio = photonmap::math::luminance(with.mean()) / photonmap::math::luminance(without.mean());
    assert!(
        (ratio - 1.0).abs() < 0.02 && relmse < 0.02,
        "ior 1: luminance ratio {ratio}, relMSE {relmse}"
    );
}

fn furnace(albedo: f32, settings: RenderSettings) -> (World, Film) {
    let mut world = World::new();
    world.spawn((
        surface(icosphere(Vec3::ZERO, 1.0, 2, true), diffuse(albedo)),
        Emissive {
            radiance: Spectrum::ONE,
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
            .all(|f| f & photonmap::photon::flags::DIRECT != 0)
    );
}

#[test]
fn albedo_near_one_terminates_and_conserves_energy() {
    use photonmap::pipeline::{RenderSet, prepare_world};
    use photonmap::systems::{
        analyze_effects::analyze_scene_effects, bounce::*, build_bvh::build_scene_bvh, emit::emit_photons,
    };
    let rho = 0.999f32;
    let mut world = World::new();
    world.spawn((
        surface(icosphere(Vec3::ZERO, 1.0, 2, true), diffuse(rho)),
        Emissive {
            radiance: Spectrum::ONE,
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
        (build_scene_bvh, analyze_scene_effects)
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
    // Russian roulette, not the segment guard, ended the paths.
    let stats = world.resource::<RenderStats>();
    let segments: u64 = stats.photon_segments.iter().map(|e| e.1).sum();
    assert!(segments < 20_000 * 1100, "{segments} segments");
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
    let s = RenderSettings {
        global_photons: 500,
        caustic_photons: 500,
        k_global: 100_000,
        k_caustic: 100_000,
        ..quick()
    };
    common::render(&mut cornell(8), s);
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
    integrator_check(&world, |it| {
        let e = it.direct_irradiance(
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::Y,
            Vec3::Y,
            &mut Rng::new(1, Domain::Pixel, 0),
        );
        assert_eq!(e, Spectrum::ZERO, "a light in the plane does not light the plane");
        let at = it.direct_irradiance(Vec3::ZERO, Vec3::Y, Vec3::Y, &mut Rng::new(1, Domain::Pixel, 0));
        assert!(at.is_finite());
    });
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
    let ratio = photonmap::math::luminance(flipped.mean()) / photonmap::math::luminance(normal.mean());
    let (relmse, _) = flipped.error_against(&normal).unwrap();
    assert!(
        (ratio - 1.0).abs() < 0.02 && relmse < 0.02,
        "ratio {ratio}, relMSE {relmse}"
    );
}

#[test]
fn very_small_and_very_large_max_radius() {
    for r in [1e-7f32, 1e3] {
        let film = common::render(
            &mut cornell(8),
            RenderSettings {
                max_radius: r,
                ..quick()
            },
        );
        assert!(film.mean().max_element() > 0.0);
    }
}

#[test]
fn single_pixel_and_one_by_n_images() {
    for (w, h) in [(1, 1), (1, 16), (16, 1)] {
        let mut world = cornell(1);
        common::set_resolution(&mut world, w, h);
        let film = common::render(&mut world, quick());
        assert_eq!(film.pixels.len(), (w * h) as usize);
    }
}

#[test]
fn a_single_photon() {
    common::render(
        &mut cornell(8),
        RenderSettings {
            global_photons: 1,
            caustic_photons: 1,
            ..quick()
        },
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
        let d = photonmap::sampling::uniform_sphere(rng.uniform2());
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
