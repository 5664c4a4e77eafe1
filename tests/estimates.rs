//! Radiance-estimate filters and the disk estimate against closed forms on synthetic photon
//! distributions: a constant density (every filter unbiased), photons from behind or off
//! the tangent plane (rejected by the disk), and a half-plane caustic edge (the
//! differential filter keeps it sharper than the box).

mod common;

use glam::Vec3;
use photonmap::Spectrum;
use photonmap::photon::estimate::{Estimate, Filter, irradiance};
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::store::{Caustic, StoredPhotons};

const N: usize = 400; // grid side: N² photons on [0, 1]², total power 1 W.

/// A regular grid of photons on z = `z` over [0, 1]² (x < `x_max`), arriving along `wi`.
fn grid(stored: &mut StoredPhotons<Caustic>, z: f32, x_max: f32, wi: Vec3) {
    let phi = Spectrum::splat(1.0 / (N * N) as f32);
    for i in 0..N {
        for j in 0..N {
            let p = Vec3::new((i as f32 + 0.5) / N as f32, (j as f32 + 0.5) / N as f32, z);
            if p.x < x_max {
                stored.push(p, phi, wi, wi, 0);
            }
        }
    }
}

fn estimate(map: &PhotonMap<Caustic>, p: Vec3, k: usize, est: Estimate, filter: Filter) -> f32 {
    irradiance(
        map,
        p,
        Vec3::Z,
        k,
        1.0,
        (est, photonmap::Spectrum::ONE),
        &filter,
        &mut KnnScratch::default(),
    )
    .x
}

#[test]
fn every_filter_is_unbiased_on_a_constant_density() {
    let mut s = StoredPhotons::default();
    grid(&mut s, 0.0, 2.0, Vec3::Z);
    let map = PhotonMap::build(&s);
    let p = Vec3::new(0.5, 0.5, 0.0);
    for filter in [Filter::None, Filter::Cone, Filter::Gaussian, Filter::Differential] {
        for est in [Estimate::Sphere, Estimate::Disk] {
            let e = estimate(&map, p, 5000, est, filter);
            assert!(
                (e - 1.0).abs() < 0.01,
                "{filter:?}/{est:?}: E = {e}, expected 1 W/m²"
            );
        }
    }
}

#[test]
fn filter_weights_integrate_to_their_normalisation() {
    // Midpoint rule over the unit disk: (1/π) ∫ w dA = normalisation.
    for filter in [Filter::None, Filter::Cone, Filter::Gaussian] {
        let n = 2000;
        let mut sum = 0.0f64;
        for i in 0..n {
            let t = (i as f64 + 0.5) / n as f64; // radius in [0, 1]
            sum += filter.weight((t * t) as f32, 1.0) as f64 * 2.0 * t / n as f64;
        }
        let norm = filter.normalisation() as f64;
        assert!((sum / norm - 1.0).abs() < 1e-3, "{filter:?}: {sum} vs {norm}");
    }
}

#[test]
fn disk_rejects_back_side_and_off_plane_photons() {
    let mut s = StoredPhotons::default();
    grid(&mut s, 0.0, 2.0, Vec3::Z);
    // Same density arriving from behind the surface: rejected by both estimates.
    grid(&mut s, 0.0, 2.0, -Vec3::Z);
    // A parallel layer 2 cm above (a thin wall's other surface): only the disk rejects it.
    grid(&mut s, 0.02, 2.0, Vec3::Z);
    let map = PhotonMap::build(&s);
    let p = Vec3::new(0.5, 0.5, 0.0);
    let disk = estimate(&map, p, 10_000, Estimate::Disk, Filter::None);
    let sphere = estimate(&map, p, 10_000, Estimate::Sphere, Filter::None);
    assert!((disk - 1.0).abs() < 0.02, "disk estimate {disk}, expected 1");
    assert!(
        sphere > 1.5,
        "sphere estimate {sphere} should count the second layer"
    );
}

/// 10-90% width of the edge of a half-plane caustic (bright for x < 0.5).
fn edge_width(map: &PhotonMap<Caustic>, filter: Filter) -> f32 {
    let xs: Vec<f32> = (0..=400).map(|i| 0.3 + 0.4 * i as f32 / 400.0).collect();
    let e: Vec<f32> = xs
        .iter()
        .map(|&x| estimate(map, Vec3::new(x, 0.5, 0.0), 400, Estimate::Sphere, filter))
        .collect();
    let crossing = |level: f32| xs[e.iter().position(|&v| v < level).expect("edge")];
    crossing(0.1) - crossing(0.9)
}

#[test]
fn differential_filter_keeps_a_caustic_edge_sharper_than_the_box() {
    let mut s = StoredPhotons::default();
    grid(&mut s, 0.0, 0.5, Vec3::Z);
    let map = PhotonMap::build(&s);
    let (w_box, w_diff) = (
        edge_width(&map, Filter::None),
        edge_width(&map, Filter::Differential),
    );
    eprintln!("10-90% edge width: box {w_box:.4} m, differential {w_diff:.4} m");
    assert!(w_diff < 0.7 * w_box, "differential {w_diff} vs box {w_box}");
}

#[test]
fn k_nearest_box_estimate_on_random_photons_is_k_over_k_minus_one_unless_the_boundary_photon_is_left_out() {
    // 200 000 photons uniformly at random on [0, 1]² (Poisson-like, not a lattice), 1 W in
    // all: E = 1 W/m². With r the k-th photon's distance, Σ_k Φ / π r² has expectation
    // k/(k − 1) (1.0204 at k = 50), and the k − 1 photons inside r give 1: what the volume
    // estimate does ([`boundary_photon`]). Means over 4000 queries in [0.2, 0.8]² (disks of
    // radius 0.009, nearly disjoint), standard error from their spread, 4σ (about 0.9%).
    use photonmap::photon::estimate::{boundary_photon, nearest_photons};
    use photonmap::util::rng::{Domain, Rng};
    let n = 200_000;
    let mut rng = Rng::new(9, Domain::GlobalPhotons, 0);
    let mut s = StoredPhotons::<Caustic>::default();
    for _ in 0..n {
        let u = rng.uniform2();
        s.push(
            Vec3::new(u.x, u.y, 0.0),
            Spectrum::splat(1.0 / n as f32),
            Vec3::Z,
            Vec3::Z,
            0,
        );
    }
    let map = PhotonMap::build(&s);
    let mut scratch = KnnScratch::default();
    let k = 50;
    let check = |what: &str, v: Vec<f64>, expected: f64| {
        let (m, se) = common::mean_and_se(&v);
        eprintln!("{what}: mean {m:.4} ± {se:.4}, expected {expected:.4}");
        assert!(
            (m - expected).abs() <= 4.0 * se,
            "{what}: mean E = {m:.4} ± {se:.4}, expected {expected:.4}"
        );
    };
    let queries: Vec<Vec3> = (0..4000)
        .map(|_| {
            let u = rng.uniform2();
            Vec3::new(0.2 + 0.6 * u.x, 0.2 + 0.6 * u.y, 0.0)
        })
        .collect();
    let estimates = |filter: Filter, scratch: &mut KnnScratch| -> Vec<f64> {
        queries
            .iter()
            .map(|&p| {
                irradiance(
                    &map,
                    p,
                    Vec3::Z,
                    k,
                    1.0,
                    (Estimate::Sphere, photonmap::Spectrum::ONE),
                    &filter,
                    scratch,
                )
                .x as f64
            })
            .collect()
    };
    check(
        "box, k nearest",
        estimates(Filter::None, &mut scratch),
        k as f64 / (k - 1) as f64,
    );
    check("cone, k nearest", estimates(Filter::Cone, &mut scratch), 1.0);
    let inside = queries
        .iter()
        .map(|&p| {
            let r2 = nearest_photons(&map, p, Vec3::Z, k, 1.0, &mut scratch);
            let skip = boundary_photon(&scratch, r2);
            assert!(skip.is_some(), "a k-limited search has a boundary photon");
            let sum: f32 = scratch
                .found()
                .filter(|(i, _)| Some(*i) != skip)
                .map(|(i, _)| map.power(i).x)
                .sum();
            (sum / (std::f32::consts::PI * r2)) as f64
        })
        .collect();
    check("box, boundary photon left out", inside, 1.0);
}

#[test]
fn the_share_of_a_ball_within_a_plane_matches_monte_carlo() {
    // Points uniform in the unit ball (rejection from the cube), counted on the near side
    // of the plane x = h: the share within 4σ of the binomial noise, and exactly 1/2 at
    // h = 0 and 1 at h ≥ r.
    use photonmap::photon::volume_estimate::ball_share_within;
    assert!((ball_share_within(0.0, 1.0) - 0.5).abs() < 1e-6);
    assert_eq!(ball_share_within(1.0, 1.0), 1.0);
    let mut rng = photonmap::util::rng::Rng::new(3, photonmap::util::rng::Domain::Pixel, 0);
    let points: Vec<glam::Vec3> =
        std::iter::repeat_with(|| glam::Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0)
            .filter(|p| p.length_squared() <= 1.0)
            .take(200_000)
            .collect();
    for h in [0.1f32, 0.4, 0.8] {
        let share = points.iter().filter(|p| p.x <= h).count() as f64 / points.len() as f64;
        let want = ball_share_within(h, 1.0) as f64;
        let sigma = (want * (1.0 - want) / points.len() as f64).sqrt();
        assert!(
            (share - want).abs() < 4.0 * sigma,
            "h {h}: {share} of the ball vs {want}"
        );
    }
}

#[test]
fn the_volume_estimate_counts_the_segments_side_of_a_surface_in_the_medium() {
    // Volume photons of uniform density on both sides of the plane y = 0 (a floor or a
    // lamp inside one medium: the medium goes on behind it), and camera segments ending
    // on it from above. At points within the search radius of the plane the estimate
    // counts the cut ball above it with the cut ball's kernel: the density, as away from
    // it. Counting the photons behind the plane over the cut volume read 1.36x the density
    // there (the lamp's back in `medium_scattering_at_albedo_0_95` glowed 4% too bright).
    // Both ways of choosing the radius: the k nearest of all (a thin medium, σ_t 0) and
    // the half-split (a dense one, σ_t 1000 /m, `CLUSTER_RADIUS`).
    use photonmap::photon::store::Volume;
    use photonmap::photon::volume_estimate::{SegmentSide, in_scattered_radiance};
    let (n, sets, queries, k) = (400_000, 24u64, 1000, 50);
    let density = n as f64 / 8.0;
    let mut ratios = [Vec::new(), Vec::new()];
    for set in 0..sets {
        let mut rng = photonmap::util::rng::Rng::new(5, photonmap::util::rng::Domain::Pixel, set);
        let mut stored = StoredPhotons::<Volume>::default();
        for i in 0..n {
            let p = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
            // Odd photons in the other half of the paths (`flags::volume::HALF`).
            let half = (i % 2) as u8 * photonmap::photon::store::flags::volume::HALF;
            stored.push(p, Spectrum::splat(1.0), Vec3::Y, Vec3::ZERO, half);
        }
        let map = PhotonMap::build_owned(stored);
        let mut scratch = KnnScratch::default();
        for (ratio, sigma_t) in ratios.iter_mut().zip([0.0, 1000.0]) {
            let mut sum = 0.0f64;
            for _ in 0..queries {
                // k = 50 reaches r ≈ 0.08 m: points 0 .. 0.05 m above the plane, on the
                // segment from 1 m above down to it.
                let x = Vec3::new(rng.uniform() - 0.5, 0.05 * rng.uniform(), rng.uniform() - 0.5);
                let d = Vec3::new(0.0, -1.0, 0.0);
                let side = SegmentSide::of_segment(x - d * (1.0 - x.y), d, 1.0, [Vec3::ZERO, Vec3::Y]);
                let at = (x, d, 0.0, sigma_t);
                let l = in_scattered_radiance(&map, at, (k, 1.0), (&side, rng.uniform() < 0.5), &mut scratch);
                sum += l.x as f64 * 4.0 * std::f64::consts::PI;
            }
            ratio.push(sum / queries as f64 / density);
        }
    }
    for (ratio, sigma_t) in ratios.iter().zip([0.0, 1000.0]) {
        // The sets are independent: 3σ of their mean, which must be under 1.5%.
        let (m, se) = common::mean_and_se(ratio);
        eprintln!("σ_t {sigma_t}: estimate / density {m:.4} ± {se:.4} next to the plane");
        assert!(
            3.0 * se < 0.015,
            "σ_t {sigma_t}: 3σ = {:.4}: add queries",
            3.0 * se
        );
        assert!(
            (m - 1.0).abs() < 3.0 * se,
            "σ_t {sigma_t}: estimate / density {m:.4} ± {se:.4} next to the plane"
        );
    }
}
