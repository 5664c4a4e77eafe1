//! The oracle is unbiased at any depth: a semi-infinite, index-matched slab of isotropic
//! scatterers at single-scattering albedo ϖ = 0.99 reflects the share Chandrasekhar's plane
//! albedo A(μ₀) = 1 − H(μ₀) √(1 − ϖ) of a distant source's flux at incidence cosine μ₀
//! (Chandrasekhar, *Radiative Transfer*, 1960, §38, with H his H-function).
//!
//! Measured by reciprocity: under a uniform sky of radiance L the slab sends radiance
//! L·A(μ) towards a direction of cosine μ (the BRDF is symmetric, so the radiance towards
//! ω integrates the same lobe the albedo for incidence ω does). The sky is an emissive
//! sphere around the slab; the slab is 60 mean free paths thick (transmission e^(−60/ℓ_d)
//! with ℓ_d = 1/√(3(1 − ϖ)) = 5.8 mean free paths: 3e-5) and 600 wide, seen at its centre.
//! The oracle with no depth cap must match; capped at 64 vertices it must be dark (the
//! paths at ϖ = 0.99 are hundreds of vertices long), which shows the test can fail.

mod common;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use photonmap::Spectrum;
use photonmap::pipeline::settings::{Method, RenderSettings};
use photonmap::scene::components::{Camera, Emissive, Interior, Material, SurfaceBundle};
use photonmap::scenes::{cuboid, icosphere};

const ALBEDO: f64 = 0.99;
/// Extinction, 1/m: a mean free path is 0.1 m.
const SIGMA_T: f32 = 10.0;

/// Chandrasekhar's H-function for isotropic scattering at albedo `w`, on Gauss-Legendre
/// nodes of [0, 1]: the fixed point of 1/H(μ) = √(1 − w) + (w/2) ∫₀¹ μ' H(μ') / (μ + μ') dμ'
/// (his eq. 38.30's stable form), iterated until it moves by less than 1e-13. Returns the
/// interpolator μ ↦ H(μ) (the same iteration at any μ, from the converged nodes).
fn chandrasekhar_h(w: f64) -> impl Fn(f64) -> f64 {
    let (x, wt) = gauss_legendre_01(64);
    // The right-hand side at μ, for H given at the nodes.
    let step = move |mu: f64, h: &[f64], x: &[f64], wt: &[f64]| {
        let s: f64 = x
            .iter()
            .zip(wt)
            .zip(h)
            .map(|((&m, &q), &hm)| q * m * hm / (mu + m))
            .sum();
        1.0 / ((1.0 - w).sqrt() + 0.5 * w * s)
    };
    let mut h = vec![1.0; x.len()];
    for _ in 0..100_000 {
        let next: Vec<f64> = x.iter().map(|&mu| step(mu, &h, &x, &wt)).collect();
        let moved = next
            .iter()
            .zip(&h)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        h = next;
        if moved < 1e-13 {
            break;
        }
    }
    move |mu: f64| step(mu, &h, &x, &wt)
}

/// `n`-point Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre
/// polynomial's roots).
fn gauss_legendre_01(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut w) = (Vec::new(), Vec::new());
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                (p0, p1) = (p1, p2);
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x.push(0.5 * (1.0 - z));
        w.push(1.0 / ((1.0 - z * z) * dp * dp));
    }
    (x, w)
}

#[test]
fn the_h_function_meets_its_closed_form_moment() {
    // ∫₀¹ H dμ = (2/w)(1 − √(1 − w)) (Chandrasekhar eq. 38.40, the zeroth moment).
    let (x, wt) = gauss_legendre_01(64);
    for w in [0.5, 0.9, 0.99] {
        let h = chandrasekhar_h(w);
        let moment: f64 = x.iter().zip(&wt).map(|(&m, &q)| q * h(m)).sum();
        let exact = 2.0 / w * (1.0 - (1.0 - w).sqrt());
        assert!((moment - exact).abs() < 1e-6, "w {w}: {moment} vs {exact}");
    }
    // H grows with μ from H(0) = 1.
    let h = chandrasekhar_h(0.99);
    assert!((h(0.0) - 1.0).abs() < 1e-9 && h(0.5) > 1.0 && h(1.0) > h(0.5));
}

/// The slab under a sky of radiance 1, seen at its centre from the direction of cosine
/// `mu`; the oracle at `max_depth` (`None`: unbounded). Returns the pixels' mean and the
/// standard error of that mean.
fn slab_radiance(mu: f32, max_depth: Option<u32>, seed: u64) -> (f64, f64) {
    let mut world = World::new();
    let (t, half) = (60.0 / SIGMA_T, 600.0 / SIGMA_T / 2.0);
    let albedo = ALBEDO as f32;
    world.spawn((
        SurfaceBundle::new(
            "slab",
            cuboid(Vec3::new(-half, -t, -half), Vec3::new(half, 0.0, half), false),
            Material::Glass {
                ior: 1.0,
                absorption: Spectrum::splat((1.0 - albedo) * SIGMA_T),
            },
        ),
        Interior {
            scattering: Spectrum::splat(albedo * SIGMA_T),
            ..Default::default()
        },
    ));
    world.spawn((
        SurfaceBundle::new(
            "sky",
            icosphere(Vec3::ZERO, 4.0 * half, 2, true),
            Material::Diffuse {
                albedo: Spectrum::ZERO,
            },
        ),
        Emissive {
            radiance: Spectrum::ONE,
            two_sided: false,
        },
    ));
    let dir = Vec3::new((1.0 - mu * mu).sqrt(), mu, 0.0);
    world.spawn(Camera::look_at(dir * 2.0, Vec3::ZERO, 0.02, 32, 32));
    let settings = RenderSettings {
        method: Method::Path,
        spp: 1024,
        max_depth,
        seed,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let px: Vec<f64> = film
        .pixels
        .iter()
        .map(|p| p.as_dvec3().dot(DVec3::ONE) / 3.0)
        .collect();
    common::mean_and_se(&px)
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (about 20 s in release): cargo test --release --features full-tests"
)]
fn the_unbounded_oracle_reflects_chandrasekhars_plane_albedo_at_albedo_0_99() {
    let h = chandrasekhar_h(ALBEDO);
    for (mu, seed) in [(1.0f32, 1u64), (0.5, 2)] {
        let exact = 1.0 - h(mu as f64) * (1.0 - ALBEDO).sqrt();
        let (got, se) = slab_radiance(mu, None, seed);
        println!("mu {mu}: oracle {got:.4} ± {se:.4}, A(mu) = {exact:.4}");
        assert!(se < 0.01 * exact, "too noisy to test: {se}");
        assert!(
            (got - exact).abs() < 3.0 * se,
            "mu {mu}: {got} vs {exact} (3σ = {})",
            3.0 * se
        );
    }
    // Capped at 64 vertices the long paths are cut: dark by far more than the noise.
    let exact = 1.0 - h(1.0) * (1.0 - ALBEDO).sqrt();
    let (capped, se) = slab_radiance(1.0, Some(64), 3);
    println!("capped at 64: {capped:.4} ± {se:.4}");
    assert!(
        exact - capped > 5.0 * se,
        "a depth cap of 64 should show: {capped} vs {exact}"
    );
}
