//! Stage benches on the default scene (one criterion group per stage, with throughput).
//! Run: `cargo bench --bench stages`.

use bevy_ecs::prelude::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use photonmap::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::{Global, StoredPhotons};
use photonmap::pipeline::{RenderSet, prepare_world};
use photonmap::rng::{Domain, Rng};
use photonmap::settings::RenderSettings;
use photonmap::systems::{
    bounce::{MaxPower, trace_photon_bounces},
    build_bvh::build_scene_bvh,
    emit::emit_photons,
};

/// The default scene with its geometry built and `n` global photons emitted.
fn world_with_photons(n: u32) -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    let settings = RenderSettings {
        global_photons: n,
        ..RenderSettings::default()
    };
    prepare_world(&mut world, settings, Default::default(), Default::default());
    let mut s = Schedule::default();
    s.configure_sets((RenderSet::BuildScene, RenderSet::Emit).chain());
    s.add_systems((
        build_scene_bvh.in_set(RenderSet::BuildScene),
        emit_photons::<Global>.in_set(RenderSet::Emit),
    ));
    s.run(&mut world);
    world
}

fn photon_tracing(c: &mut Criterion) {
    let n = 100_000;
    let mut world = world_with_photons(n);
    let mut trace = Schedule::default();
    trace.add_systems(trace_photon_bounces::<Global, MaxPower>);
    let mut g = c.benchmark_group("bounce");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("global_photon_paths", |b| b.iter(|| trace.run(&mut world)));
    g.finish();
}

fn random_photons(n: usize) -> StoredPhotons<Global> {
    let mut r = Rng::new(1, Domain::Pixel, 0);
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

fn map_build_and_query(c: &mut Criterion) {
    let mut g = c.benchmark_group("build_map");
    g.sample_size(10);
    for n in [10_000usize, 100_000, 1_000_000] {
        let stored = random_photons(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &stored, |b, s| {
            b.iter(|| PhotonMap::build(s))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("knn");
    let map = PhotonMap::build(&random_photons(1_000_000));
    let queries: Vec<Vec3> = random_photons(1000).position;
    for k in [20usize, 50, 100] {
        g.throughput(Throughput::Elements(queries.len() as u64));
        g.bench_with_input(BenchmarkId::new("1e6", k), &k, |b, &k| {
            let mut scratch = KnnScratch::default();
            b.iter(|| {
                let mut acc = 0.0;
                for q in &queries {
                    acc += map.knn(*q, k, f32::INFINITY, &mut scratch, |_| true);
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, photon_tracing, map_build_and_query);
criterion_main!(benches);
