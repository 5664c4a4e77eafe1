//! Participating media against closed forms: transmittance, Henyey-Greenstein sampling,
//! a purely absorbing medium, energy per scattering order, and effect gating.

mod common;

use std::f32::consts::PI;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::media::medium::{Medium, henyey_greenstein, sample_henyey_greenstein};
use photonmap::photon::kdtree::PhotonMap;
use photonmap::photon::store::{Global, StoredPhotons, Volume, flags};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::{Camera, Emissive, Label, Material, SurfaceBundle, Transform};
use photonmap::scenes::{icosphere, quad};
use photonmap::util::rng::{Domain, Rng};

fn absorbing(sigma: f32) -> Medium {
    Medium {
        sigma_a: Spectrum::splat(sigma),
        sigma_s: Spectrum::ZERO,
        g: 0.0,
    }
}

#[test]
fn photon_transmittance_through_an_absorbing_medium_is_exp_minus_sigma_d() {
    // Point light at the centre of a black sphere of radius 1 in a medium of σ_a = 0.5:
    // the power reaching the sphere is P exp(-0.5) (tessellation changes the distance
    // slightly: use the mean distance of the hits).
    let (sigma, intensity) = (0.5f32, 1.0f32);
    let mut world = World::new();
    world.spawn(SurfaceBundle {
        mesh: icosphere(Vec3::ZERO, 1.0, 4, true),
        transform: Transform::default(),
        material: Material::Diffuse {
            albedo: Spectrum::ZERO,
        },
        label: Label("black sphere".into()),
    });
    world.spawn(Light::Point {
        position: Vec3::ZERO,
        intensity: Spectrum::splat(intensity),
    });
    world.insert_resource(absorbing(sigma));
    let settings = RenderSettings {
        global_photons: 200_000,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let stored = world.resource::<StoredPhotons<Global>>();
    let got: f64 = stored.power.iter().map(|p| p.x as f64).sum();
    let expected: f64 = stored
        .position
        .iter()
        .map(|p| (-sigma * p.length()).exp() as f64)
        .sum::<f64>()
        / stored.len() as f64
        * (4.0 * PI * intensity) as f64;
    let rel = got / expected - 1.0;
    eprintln!(
        "transmitted power {got:.5} W vs {expected:.5} W ({:+.3}%)",
        rel * 100.0
    );
    // Free flights absorb a photon with probability 1 - T, independently (uniform random
    // numbers), so the surviving count is binomial: relative sigma sqrt((1 - T) / (T N)),
    // 0.18% for T = exp(-0.5) and N = 200 000 emitted; 3 sigma.
    let t = (-sigma).exp() as f64;
    let emitted: f64 = world
        .resource::<photonmap::util::report::RenderStats>()
        .emitted
        .iter()
        .map(|e| e.1 as f64)
        .sum();
    let bound = 3.0 * ((1.0 - t) / (t * emitted)).sqrt();
    assert!(
        rel.abs() < bound,
        "transmittance off by {:.3}% (bound {:.3}%)",
        rel * 100.0,
        bound * 100.0
    );
    assert!((absorbing(0.44).transmittance(2.0).x - (-0.88f32).exp()).abs() < 1e-6);
}

/// Henyey-Greenstein CDF in μ = cos θ: P(μ' <= μ).
fn hg_cdf(mu: f64, g: f64) -> f64 {
    if g.abs() < 1e-3 {
        return (mu + 1.0) / 2.0;
    }
    (1.0 - g * g) / (2.0 * g) * ((1.0 + g * g - 2.0 * g * mu).powf(-0.5) - 1.0 / (1.0 + g))
}

#[test]
fn henyey_greenstein_sampling_matches_its_pdf_chi_square() {
    let d = Vec3::new(0.3, -0.4, 0.866).normalize();
    for g in [0.0f32, 0.6, -0.3, 0.9] {
        let bins = 40;
        let n = 200_000;
        let mut counts = vec![0u32; bins];
        let mut rng = Rng::new(5, Domain::Pixel, (g * 100.0) as u64);
        for _ in 0..n {
            let w = sample_henyey_greenstein(d, g, rng.uniform2());
            assert!((w.length() - 1.0).abs() < 1e-4);
            let mu = w.dot(d).clamp(-1.0, 1.0);
            counts[(((mu + 1.0) / 2.0 * bins as f32) as usize).min(bins - 1)] += 1;
        }
        let mut chi2 = 0.0;
        for (b, &c) in counts.iter().enumerate() {
            let lo = -1.0 + 2.0 * b as f64 / bins as f64;
            let hi = lo + 2.0 / bins as f64;
            let e = n as f64 * (hg_cdf(hi, g as f64) - hg_cdf(lo, g as f64));
            chi2 += (c as f64 - e).powi(2) / e;
        }
        // 39 degrees of freedom: the 0.1% critical value is 72.1.
        eprintln!("g = {g}: chi2 = {chi2:.1}");
        assert!(chi2 < 72.1, "g = {g}: chi-square {chi2}");
        // The phase function integrates to 1 over the sphere.
        let integral: f32 = (0..2000)
            .map(|i| 2.0 * PI * henyey_greenstein(-1.0 + (i as f32 + 0.5) / 1000.0, g) / 1000.0)
            .sum();
        assert!((integral - 1.0).abs() < 2e-3, "g = {g}: ∫p = {integral}");
    }
}

fn emitter_world(medium: Option<Medium>) -> World {
    let mut world = World::new();
    let s = 0.5;
    world.spawn((
        SurfaceBundle {
            // Facing -Z, towards the camera at the origin.
            mesh: quad([
                Vec3::new(s, -s, 3.0),
                Vec3::new(-s, -s, 3.0),
                Vec3::new(-s, s, 3.0),
                Vec3::new(s, s, 3.0),
            ]),
            transform: Transform::default(),
            material: Material::Diffuse {
                albedo: Spectrum::ZERO,
            },
            label: Label("emitter".into()),
        },
        Emissive {
            radiance: Spectrum::new(1.0, 2.0, 3.0),
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(Vec3::ZERO, Vec3::Z, 0.05, 8, 8));
    if let Some(m) = medium {
        world.insert_resource(m);
    }
    world
}

#[test]
fn absorbing_medium_image_is_clear_image_times_transmittance() {
    let settings = RenderSettings {
        global_photons: 10_000,
        spp: 4,
        ..RenderSettings::default()
    };
    let clear = common::render(&mut emitter_world(None), settings.clone());
    let sigma = 0.3;
    let foggy = common::render(&mut emitter_world(Some(absorbing(sigma))), settings);
    let t = (-sigma * 3.0f32).exp();
    for (a, b) in clear.pixels.iter().zip(&foggy.pixels) {
        for c in 0..3 {
            assert!((b[c] / (a[c] * t) - 1.0).abs() < 0.005, "{b} vs {a} x {t}");
        }
    }
}

#[test]
fn infinite_medium_power_per_scattering_order_is_albedo_to_the_k_plus_one() {
    let a = 0.8f32;
    let mut world = World::new();
    world.spawn(Light::Point {
        position: Vec3::ZERO,
        intensity: Spectrum::ONE,
    });
    world.insert_resource(Medium {
        sigma_a: Spectrum::splat(1.0 - a),
        sigma_s: Spectrum::splat(a),
        g: 0.3,
    });
    let settings = RenderSettings {
        global_photons: 200_000,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings);
    let stored = world.resource::<StoredPhotons<Volume>>();
    let power = 4.0 * PI as f64;
    let emitted: f64 = world
        .resource::<photonmap::util::report::RenderStats>()
        .emitted
        .iter()
        .map(|e| e.1 as f64)
        .sum();
    for k in 1..=5u32 {
        let got: f64 = stored
            .power
            .iter()
            .zip(&stored.flags)
            .filter(|(_, f)| flags::volume::order(**f) == k)
            .map(|(p, _)| p.x as f64)
            .sum();
        let ak = (a as f64).powi(k as i32);
        // A photon after k scatterings arrives at its next collision with P a^k and is
        // stored with the scattered share of it, a P a^k (the volume estimate needs the
        // density σ_s · fluence, not σ_t · fluence).
        let expected = power * ak * a as f64;
        // Every photon keeps its power and survives each scattering with probability a
        // (independent uniforms), so the order-k count is binomial(N, a^k): relative sigma
        // sqrt((1 - a^k) / (N a^k)), 0.11% (k = 1) to 0.32% (k = 5); 3 sigma.
        let bound = 3.0 * ((1.0 - ak) / (emitted * ak)).sqrt();
        eprintln!(
            "order {k}: {got:.4} W vs {expected:.4} W (bound {:.2}%)",
            bound * 100.0
        );
        assert!(
            (got / expected - 1.0).abs() < bound,
            "order {k}: {got} vs {expected}"
        );
    }
    // The first flight from the light is never stored (single scattering is ray-marched).
    assert!(stored.flags.iter().all(|f| flags::volume::order(*f) >= 1));
}

#[test]
fn scenes_without_a_medium_allocate_no_volume_map() {
    let mut world = emitter_world(None);
    common::render(
        &mut world,
        RenderSettings {
            global_photons: 1000,
            spp: 1,
            ..RenderSettings::default()
        },
    );
    assert!(world.get_resource::<PhotonMap<Volume>>().is_none());
    assert!(world.get_resource::<StoredPhotons<Volume>>().is_none());
}

/// An absorbing glass sphere of ior 1 (no refraction, no Fresnel) of radius 1 at the
/// origin, absorption `sigma` per metre.
fn absorbing_glass(sigma: f32) -> SurfaceBundle {
    SurfaceBundle {
        mesh: icosphere(Vec3::ZERO, 1.0, 4, false),
        transform: Transform::default(),
        material: Material::Glass {
            ior: 1.0,
            absorption: Spectrum::new(sigma, 2.0 * sigma, 0.0),
        },
        label: Label("absorbing glass".into()),
    }
}

#[test]
fn glass_absorption_follows_beer_lambert_for_camera_rays_and_photons() {
    let sigma = 0.4f32;
    // Camera rays: an emitter behind the sphere seen through its centre (chord 2 m).
    let mut world = World::new();
    world.spawn(absorbing_glass(sigma));
    world.spawn((
        SurfaceBundle {
            mesh: quad([
                Vec3::new(1.0, -1.0, 3.0),
                Vec3::new(-1.0, -1.0, 3.0),
                Vec3::new(-1.0, 1.0, 3.0),
                Vec3::new(1.0, 1.0, 3.0),
            ]),
            transform: Transform::default(),
            material: Material::Diffuse {
                albedo: Spectrum::ZERO,
            },
            label: Label("emitter".into()),
        },
        Emissive {
            radiance: Spectrum::ONE,
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.0, -3.0),
        Vec3::ZERO,
        0.005,
        4,
        4,
    ));
    let film = common::render(
        &mut world,
        RenderSettings {
            global_photons: 1000,
            caustic_photons: 1000,
            spp: 4,
            ..RenderSettings::default()
        },
    );
    let expected = Spectrum::new((-2.0 * sigma).exp(), (-4.0 * sigma).exp(), 1.0);
    for p in &film.pixels {
        for c in 0..3 {
            assert!((p[c] / expected[c] - 1.0).abs() < 0.005, "{p} vs {expected}");
        }
    }
    // Photons: a point light on the axis, a black receiver behind the sphere; photons that
    // crossed the centre carry exp(-σ 2R) of their power. The sphere's index-1 boundary is
    // a null interface: the photons through it are direct ones, in the global map.
    let mut world = World::new();
    world.spawn(absorbing_glass(sigma));
    world.spawn(SurfaceBundle {
        mesh: quad([
            Vec3::new(3.0, -3.0, 1.5),
            Vec3::new(-3.0, -3.0, 1.5),
            Vec3::new(-3.0, 3.0, 1.5),
            Vec3::new(3.0, 3.0, 1.5),
        ]),
        transform: Transform::default(),
        material: Material::Diffuse {
            albedo: Spectrum::ZERO,
        },
        label: Label("receiver".into()),
    });
    world.spawn(Light::Point {
        position: Vec3::new(0.0, 0.0, -3.0),
        intensity: Spectrum::ONE,
    });
    // One diffuse surface sees no other: the global map is forced on to keep them.
    world.insert_resource(photonmap::scene::effects::EffectOverrides {
        force: vec![photonmap::scene::effects::EffectName::IndirectDiffuse],
        disable: Vec::new(),
    });
    common::render(
        &mut world,
        RenderSettings {
            global_photons: 200_000,
            caustic_photons: 200_000,
            ..RenderSettings::default()
        },
    );
    let direct = world.resource::<StoredPhotons<photonmap::photon::store::Global>>();
    let axis: Vec<Spectrum> = (0..direct.len())
        .filter(|&i| direct.position[i].truncate().length() < 0.05)
        .map(|i| direct.power[i])
        .collect();
    assert!(axis.len() > 10, "{} photons near the axis", axis.len());
    let clear = direct.power.iter().map(|p| p.z).fold(0.0f32, f32::max); // blue is not absorbed
    for p in axis {
        let t = p / clear;
        assert!(
            (t.x / expected.x - 1.0).abs() < 0.005 && (t.y / expected.y - 1.0).abs() < 0.005,
            "{t} vs {expected}"
        );
    }
}

/// A high-albedo medium fills the volume store past `max_volume_photons`: the store is
/// thinned (each photon kept with probability ½, twice its power, as often as needed) and
/// stays within the bound plus one wave, the total stored power keeps its closed form, and
/// the thinning is the same for any thread count.
#[test]
fn volume_store_is_bounded_without_bias_for_any_thread_count() {
    let a = 0.99f64;
    let run = |threads: usize| {
        let mut world = World::new();
        world.spawn(Light::Point {
            position: Vec3::ZERO,
            intensity: Spectrum::ONE,
        });
        world.insert_resource(Medium {
            sigma_a: Spectrum::splat(1.0 - a as f32),
            sigma_s: Spectrum::splat(a as f32),
            g: 0.0,
        });
        let settings = RenderSettings {
            global_photons: 20_000,
            max_volume_photons: 100_000,
            spp: 1,
            ..RenderSettings::default()
        };
        common::render_threads(&mut world, settings, Some(threads));
        world
    };
    let world = run(2);
    let stored = world.resource::<StoredPhotons<Volume>>();
    let stats = world.resource::<photonmap::util::report::RenderStats>();
    let p = stats
        .volume_keep_probability
        .iter()
        .find(|k| k.0 == "global")
        .expect("thinned")
        .1;
    let emitted: f64 = stats.emitted.iter().map(|e| e.1 as f64).sum();
    // Each path stores K photons after its first flight, P(K >= k) = a^k, each with
    // a · P0: E[K] = a/(1 − a) (≈ 2 M photons here, 1/p of them kept).
    let unthinned = emitted * a / (1.0 - a);
    assert!(stored.len() <= 100_000, "{} volume photons kept", stored.len());
    assert!(
        (stored.len() as f64 / (unthinned * p) - 1.0).abs() < 0.05,
        "{} kept of about {unthinned:.0} at p = {p}",
        stored.len()
    );
    let got: f64 = stored.power.iter().map(|c| c.x as f64).sum();
    let expected = 4.0 * std::f64::consts::PI * a * a / (1.0 - a);
    // Relative variance: the path count's, Var K / (N E[K]²) = 1/(a N), plus the thinning's,
    // (1/p − 1) / (number of photons before thinning); four sigma.
    let bound = 4.0 * (1.0 / (a * emitted) + (1.0 / p - 1.0) / unthinned).sqrt();
    eprintln!(
        "kept {} at p = {p}: {got:.2} W vs {expected:.2} W ({:+.2}%, bound {:.2}%)",
        stored.len(),
        (got / expected - 1.0) * 100.0,
        bound * 100.0
    );
    assert!((got / expected - 1.0).abs() < bound, "{got} vs {expected}");
    let one = run(1);
    let single = one.resource::<StoredPhotons<Volume>>();
    assert!(
        single.position == stored.position && single.power == stored.power,
        "the thinned store depends on the thread count"
    );
}
