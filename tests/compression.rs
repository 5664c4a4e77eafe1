//! The compact photon map (at most 15 bytes a photon: quantised position, RGBE power, octahedral
//! direction) against the stored photons' full-precision positions and powers: the radiance
//! estimates agree to well under 0.5% RMS.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::geometry::bvh::SceneGeometry;
use photonmap::photon::estimate::{Estimate, Filter, irradiance};
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::store::{Global, StoredPhotons};
use photonmap::pipeline::settings::RenderSettings;

/// The same estimate by brute force over the full-precision positions and powers.
fn exact(stored: &StoredPhotons<Global>, p: Vec3, n: Vec3, k: usize, max_r2: f32) -> Vec3 {
    let mut near: Vec<(f32, usize)> = (0..stored.len())
        .filter(|&i| stored.direction(i).dot(n) > photonmap::photon::estimate::NORMAL_AGREEMENT)
        .map(|i| (stored.position[i].distance_squared(p), i))
        .filter(|(d, _)| *d < max_r2)
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(k);
    let r2 = if near.len() == k { near[k - 1].0 } else { max_r2 };
    near.iter().map(|(_, i)| stored.power[*i]).sum::<Vec3>() / (std::f32::consts::PI * r2)
}

#[test]
fn compact_photons_change_the_estimate_by_under_half_a_percent() {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 2, 2);
    common::render(
        &mut world,
        RenderSettings {
            global_photons: 50_000,
            caustic_photons: 1000,
            spp: 1,
            ..Default::default()
        },
    );
    let stored = world.resource::<StoredPhotons<Global>>();
    let map = world.resource::<PhotonMap<Global>>();
    let r = 0.1 * world.resource::<SceneGeometry>().bounds.radius;
    let (mut sq, mut sum, mut n) = (0.0f64, 0.0f64, 0);
    let mut scratch = KnnScratch::default();
    for i in (0..stored.len()).step_by(stored.len() / 300) {
        let (p, nrm) = (stored.position[i], stored.direction(i));
        let a = irradiance(
            map,
            p,
            nrm,
            50,
            r * r,
            (Estimate::Sphere, photonmap::Spectrum::ONE),
            &Filter::None,
            &mut scratch,
        );
        let b = exact(stored, p, nrm, 50, r * r);
        for c in 0..3 {
            sq += ((a[c] - b[c]) as f64).powi(2);
            sum += b[c] as f64;
            n += 1;
        }
    }
    let rel_rmse = (sq / n as f64).sqrt() / (sum / n as f64);
    eprintln!(
        "compact vs full-precision estimate: relative RMSE {:.4}% over {} estimates",
        rel_rmse * 100.0,
        n / 3
    );
    assert!(rel_rmse < 0.005, "relative RMSE {rel_rmse}");
}
