//! Stage benches on the default scene: one criterion group per stage, each with its
//! throughput, and the peers side by side in the same run:
//!
//! * `emit`: photons emitted per second;
//! * `bounce`: global photon paths per second, and the same run counted in ray segments;
//! * `obvhs_raw`: closest-hit rays per second of the bare obvhs CWBVH on the very segment
//!   rays the global photon pass traces (`photon_segment_rays`): the floor for photon
//!   tracing;
//! * `build_map`: kd-tree balancing at 1e4..1e7 photons (n log n);
//! * `knn`: k = 20/50/100 queries on 1e5 and 1e6 photons, ours against `kiddo`'s
//!   ImmutableKdTree on the same positions;
//! * `caustic_estimate`: caustic k-NN queries plus the cone filter per second, at the
//!   caustic photons' own positions on the default scene's map;
//! * `precompute_irradiance`: global photons whose irradiance is precomputed per second;
//! * `render_stage`: each system of the render stage on one 64x64 tile of the default
//!   scene (camera paths, direct light, caustic estimate, final gathering, composite), in
//!   visible points per second, and the whole stage in camera samples and gather rays;
//! * `march_media`: the ray march on the default scene filled with fog (σ_s = 0.4/m,
//!   σ_a = 0.1/m), in camera segments per second;
//! * `sample_subsurface`: the dipole's irradiance samples and their exitance on the marble
//!   scene's figure (`crate::render::subsurface`), in samples per second.
//!
//! Run: `cargo bench --bench stages` (add `-- knn` to run one group).

use std::num::NonZero;

use bevy_ecs::prelude::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use obvhs::ray::RayHit;
use photonmap::geometry::bvh::SceneGeometry;
use photonmap::geometry::triangle::ShearedRay;
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::roulette::MaxPower;
use photonmap::photon::store::{Global, StoredPhotons};
use photonmap::photon::tracing::photon_segment_rays;
use photonmap::pipeline::driver::prepare_world;
use photonmap::pipeline::schedule::schedule_until;
use photonmap::pipeline::sets::RenderSet;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::systems::bounce::trace_photon_bounces;
use photonmap::systems::emit::emit_photons;
use photonmap::util::report::RenderStats;
use photonmap::util::rng::{Domain, Rng};

const PHOTONS: u32 = 200_000;

/// The default scene with geometry, effects and `n` emitted global photons.
fn world_with_photons(n: u32) -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    let settings = RenderSettings {
        global_photons: n,
        ..RenderSettings::default()
    };
    // The render's own plugins, through emission.
    let mut s = schedule_until(&settings, RenderSet::Emit);
    prepare_world(&mut world, settings, Default::default(), Default::default());
    s.run(&mut world);
    world
}

fn emission(c: &mut Criterion) {
    let mut world = world_with_photons(PHOTONS);
    let mut emit = Schedule::default();
    emit.add_systems(emit_photons::<Global>);
    let mut g = c.benchmark_group("emit");
    g.throughput(Throughput::Elements(PHOTONS as u64));
    g.bench_function("global_photons", |b| b.iter(|| emit.run(&mut world)));
    g.finish();
}

fn photon_tracing(c: &mut Criterion) {
    let mut world = world_with_photons(PHOTONS);
    let mut trace = Schedule::default();
    trace.add_systems(trace_photon_bounces::<Global, MaxPower>);
    trace.run(&mut world);
    let segments = world
        .resource::<RenderStats>()
        .photon_segments
        .last()
        .map_or(0, |s| s.1);
    let mut g = c.benchmark_group("bounce");
    g.sample_size(20);
    g.throughput(Throughput::Elements(PHOTONS as u64));
    g.bench_function("photon_paths", |b| b.iter(|| trace.run(&mut world)));
    g.throughput(Throughput::Elements(segments));
    g.bench_function("photon_segments", |b| b.iter(|| trace.run(&mut world)));
    g.finish();

    // Peer: the bare CWBVH, closest hit only, on the very segment rays the pass traces.
    let segment_rays = photon_segment_rays::<Global, MaxPower>(&world);
    assert_eq!(segment_rays.len() as u64, segments);
    let geom = world.resource::<SceneGeometry>();
    let bvh = geom.bvh.as_ref().expect("scene has triangles");
    let mut g = c.benchmark_group("obvhs_raw");
    g.sample_size(20);
    g.throughput(Throughput::Elements(segment_rays.len() as u64));
    g.bench_function("closest_hit", |b| {
        b.iter(|| {
            use rayon::prelude::*;
            segment_rays
                .par_iter()
                .map(|&(o, d)| {
                    let ray = geom.bvh_ray(o, d, f32::INFINITY);
                    let sheared = ShearedRay::new(ray.origin, ray.direction);
                    let mut hit = RayHit::none();
                    bvh.ray_traverse(ray, &mut hit, |r, id| {
                        sheared
                            .intersect(&geom.tris[id], r.tmax)
                            .map_or(f32::INFINITY, |h| h.t)
                    });
                    hit.t
                })
                .sum::<f32>()
        })
    });
    g.finish();
}

fn random_photons(n: usize, seed: u64) -> StoredPhotons<Global> {
    let mut r = Rng::new(seed, Domain::Pixel, 0);
    let mut s = StoredPhotons::default();
    for _ in 0..n {
        s.push(
            Vec3::new(r.uniform(), r.uniform(), r.uniform()),
            Vec3::ONE,
            Vec3::Y,
            Vec3::Y,
            0,
        );
    }
    s
}

fn map_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("build_map");
    g.sample_size(10);
    for n in [10_000usize, 100_000, 1_000_000, 10_000_000] {
        let stored = random_photons(n, 1);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &stored, |b, s| {
            b.iter(|| PhotonMap::build(s))
        });
    }
    g.finish();
}

fn knn(c: &mut Criterion) {
    let queries: Vec<Vec3> = random_photons(10_000, 2).position;
    let mut g = c.benchmark_group("knn");
    for n in [100_000usize, 1_000_000] {
        let map = PhotonMap::build(&random_photons(n, 3));
        // kiddo indexes the very positions our map stores (after quantisation).
        let pts: Vec<[f32; 3]> = (0..map.len() as u32)
            .map(|i| map.position(i).to_array())
            .collect();
        let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&pts).expect("kiddo build");
        for k in [20usize, 50, 100] {
            g.throughput(Throughput::Elements(queries.len() as u64));
            g.bench_with_input(BenchmarkId::new(format!("photonmap/{n}"), k), &k, |b, &k| {
                let mut scratch = KnnScratch::default();
                b.iter(|| {
                    queries
                        .iter()
                        .map(|q| map.knn(*q, k, f32::INFINITY, &mut scratch, |_| true))
                        .sum::<f32>()
                })
            });
            g.bench_with_input(BenchmarkId::new(format!("kiddo/{n}"), k), &k, |b, &k| {
                let qty = NonZero::new(k).unwrap();
                b.iter(|| {
                    queries
                        .iter()
                        .map(|q| {
                            // Unsorted, like ours: the estimates need the set, not the order.
                            tree.query(&q.to_array())
                                .nearest_n::<SquaredEuclidean<f32>>(qty)
                                .unsorted()
                                .execute()
                                .len()
                        })
                        .sum::<usize>()
                })
            });
        }
    }
    g.finish();
}

/// The default scene at 64x64 (one camera tile at 1 spp), after its photon pass and map
/// builds; `fog` fills it with a medium.
fn rendered_default_scene(gather_rays: u32, fog: bool) -> World {
    let size = 64u32;
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    photonmap::pipeline::driver::set_camera_size(&mut world, size, size);
    if fog {
        world.insert_resource(photonmap::media::medium::Medium {
            sigma_a: Vec3::splat(0.1),
            sigma_s: Vec3::splat(0.4),
            g: 0.0,
        });
    }
    let settings = RenderSettings {
        spp: 1,
        gather_rays,
        ..RenderSettings::default()
    };
    let mut maps = schedule_until(&settings, RenderSet::BuildMaps);
    prepare_world(&mut world, settings, Default::default(), Default::default());
    maps.run(&mut world);
    world
}

/// `world` (from [`rendered_default_scene`]) with its one tile's visible points traced.
fn traced_tile(world: &mut World) {
    use photonmap::render::visible::CameraTile;
    let (w, h) = photonmap::pipeline::driver::camera_size(world);
    world.insert_resource(CameraTile {
        first: 0,
        count: w * h,
        width: w,
        window: photonmap::render::window::PixelWindow::full(w, h),
        spp: 1,
        sequence: Default::default(),
    });
    let columns = photonmap::pipeline::schedule::builder(world.resource::<RenderSettings>()).columns;
    photonmap::systems::render_tiles::insert_render_resources(
        world,
        w,
        h,
        photonmap::render::aov::AovMode::All,
        &columns,
    );
    world.insert_resource(columns);
    let mut trace = Schedule::default();
    trace.add_systems(photonmap::systems::trace_camera_paths::trace_camera_paths);
    trace.run(world);
}

fn caustic_estimate(c: &mut Criterion) {
    use photonmap::photon::estimate::{Estimate, Filter, filtered_irradiance, nearest_photons};
    use photonmap::photon::store::Caustic;
    let world = rendered_default_scene(1, false);
    let map = world.resource::<PhotonMap<Caustic>>();
    let settings = world.resource::<RenderSettings>();
    let max_r = settings
        .estimate_params()
        .search_radius(world.resource::<SceneGeometry>().bounds.radius);
    let stride = (map.len() / 20_000).max(1);
    let queries: Vec<(Vec3, Vec3)> = (0..map.len())
        .step_by(stride)
        .map(|i| (map.position(i as u32), map.dir(i as u32)))
        .collect();
    let k = settings.k_caustic as usize;
    let mut g = c.benchmark_group("caustic_estimate");
    g.sample_size(20);
    g.throughput(Throughput::Elements(queries.len() as u64));
    g.bench_function("knn_and_cone_filter", |b| {
        b.iter(|| {
            use rayon::prelude::*;
            queries
                .par_iter()
                .map_init(KnnScratch::default, |scratch, &(p, n)| {
                    let r2 = nearest_photons(map, p, n, k, max_r * max_r, scratch);
                    filtered_irradiance(
                        map,
                        p,
                        n,
                        r2,
                        (Estimate::Sphere, photonmap::Spectrum::ONE),
                        &Filter::Cone,
                        scratch,
                    )
                    .x
                })
                .sum::<f32>()
        })
    });
    g.finish();
}

fn precompute(c: &mut Criterion) {
    let mut world = rendered_default_scene(1, false);
    let photons = world.resource::<PhotonMap<Global>>().len();
    let stride = world.resource::<RenderSettings>().irradiance_stride.max(1) as usize;
    let mut stage = Schedule::default();
    stage.add_systems(photonmap::systems::precompute_irradiance::precompute_irradiance);
    let mut g = c.benchmark_group("precompute_irradiance");
    g.sample_size(10);
    g.throughput(Throughput::Elements((photons / stride) as u64));
    g.bench_function("irradiance_photons", |b| b.iter(|| stage.run(&mut world)));
    g.finish();
}

fn render_stage(c: &mut Criterion) {
    use photonmap::systems::{caustic_radiance, composite, direct_light, final_gather, trace_camera_paths};
    let (size, gather_rays) = (64u32, 16u32);
    let mut world = rendered_default_scene(gather_rays, false);
    traced_tile(&mut world);
    let points = world
        .resource::<photonmap::render::visible::VisiblePoints>()
        .len() as u64;
    let plugins = photonmap::pipeline::schedule::builder(world.resource::<RenderSettings>());
    let mut g = c.benchmark_group("render_stage");
    g.sample_size(10);
    let mut bench = |name: &str, mut stage: Schedule, n: u64| {
        g.throughput(Throughput::Elements(n));
        g.bench_function(name, |b| b.iter(|| stage.run(&mut world)));
    };
    bench(
        "trace_camera_paths",
        alone(trace_camera_paths::trace_camera_paths),
        (size * size) as u64,
    );
    bench("direct_light", alone(direct_light::direct_light), points);
    bench(
        "caustic_radiance",
        alone(caustic_radiance::caustic_radiance::<photonmap::photon::estimate::Filter>),
        points,
    );
    bench("final_gather", alone(final_gather::final_gather), points);
    bench(
        "final_gather_rays",
        alone(final_gather::final_gather),
        points * gather_rays as u64,
    );
    bench("composite", alone(composite::composite), points);
    // The whole stage: every tile through the render's own tile schedule.
    let whole = alone(photonmap::systems::render_tiles::render_tiles(
        plugins.tiles,
        plugins.columns,
    ));
    bench("whole_stage_camera_samples", whole, (size * size) as u64);
    g.finish();
}

/// A schedule of one system.
fn alone<M>(system: impl IntoScheduleConfigs<bevy_ecs::system::ScheduleSystem, M>) -> Schedule {
    let mut s = Schedule::default();
    s.add_systems(system);
    s
}

fn march_media(c: &mut Criterion) {
    let mut world = rendered_default_scene(16, true);
    traced_tile(&mut world);
    let segments = world
        .resource::<photonmap::render::visible::VisiblePoints>()
        .segments
        .sample
        .len();
    let mut stage = alone(photonmap::systems::march_media::march_media);
    let mut g = c.benchmark_group("march_media");
    g.sample_size(10);
    g.throughput(Throughput::Elements(segments as u64));
    g.bench_function("camera_segments", |b| b.iter(|| stage.run(&mut world)));
    g.finish();
}

fn sample_subsurface(c: &mut Criterion) {
    let mut world = World::new();
    photonmap::scenes::marble::marble(&mut world);
    let settings = RenderSettings::default();
    let mut maps = schedule_until(&settings, RenderSet::BuildMaps);
    prepare_world(&mut world, settings, Default::default(), Default::default());
    maps.run(&mut world);
    let samples: usize = world
        .resource::<photonmap::render::subsurface::Subsurface>()
        .clouds
        .iter()
        .map(|c| c.position.len())
        .sum();
    let mut stage = alone(photonmap::systems::sample_subsurface::sample_subsurface_irradiance);
    let mut g = c.benchmark_group("sample_subsurface");
    g.sample_size(10);
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("irradiance_samples", |b| b.iter(|| stage.run(&mut world)));
    g.finish();
}

criterion_group!(
    benches,
    emission,
    photon_tracing,
    map_build,
    knn,
    caustic_estimate,
    precompute,
    render_stage,
    march_media,
    sample_subsurface
);
criterion_main!(benches);
