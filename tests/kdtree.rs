//! The balanced kd-tree's k-NN query equals brute force, including on clustered and
//! coincident photons, k larger than the map, and an empty map.

use glam::Vec3;
use photonmap::Spectrum;
use photonmap::photon::kdtree::{KnnScratch, PhotonMap};
use photonmap::photon::store::{Global, StoredPhotons};
use photonmap::util::rng::{Domain, Rng};

fn map_of(points: &[Vec3]) -> PhotonMap<Global> {
    let mut s = StoredPhotons::<Global>::default();
    for p in points {
        s.push(*p, Spectrum::ONE, Vec3::Y, Vec3::Y, 0);
    }
    PhotonMap::build(&s)
}

/// Sorted squared distances of the k nearest within `max_d2`, by brute force over the map's
/// own (quantised) positions.
fn brute(map: &PhotonMap<Global>, q: Vec3, k: usize, max_d2: f32) -> Vec<f32> {
    let mut d: Vec<f32> = (0..map.len() as u32)
        .map(|i| map.position(i).distance_squared(q))
        .filter(|&d| d < max_d2)
        .collect();
    d.sort_by(f32::total_cmp);
    d.truncate(k);
    d
}

fn check(points: &[Vec3], queries: &[Vec3], k: usize, max_d2: f32) {
    let map = map_of(points);
    assert_eq!(map.len(), points.len());
    let mut scratch = KnnScratch::default();
    for q in queries {
        map.knn(*q, k, max_d2, &mut scratch, |_| true);
        let mut got: Vec<f32> = scratch.found().map(|(_, d)| d).collect();
        got.sort_by(f32::total_cmp);
        assert_eq!(got, brute(&map, *q, k, max_d2), "query {q}, k {k}");
    }
}

fn random_points(n: usize, seed: u64) -> Vec<Vec3> {
    let mut r = Rng::new(seed, Domain::Pixel, 0);
    (0..n)
        .map(|_| Vec3::new(r.uniform(), r.uniform(), r.uniform()))
        .collect()
}

#[test]
fn knn_matches_brute_force_on_random_photons() {
    let pts = random_points(5000, 1);
    let qs = random_points(200, 2);
    for k in [1, 8, 50] {
        check(&pts, &qs, k, f32::INFINITY);
        check(&pts, &qs, k, 0.01);
    }
}

#[test]
fn knn_matches_brute_force_on_clustered_and_coincident_photons() {
    let mut pts = random_points(1000, 3)
        .into_iter()
        .map(|p| p * 0.001 + Vec3::splat(0.5))
        .collect::<Vec<_>>();
    pts.extend(std::iter::repeat_n(Vec3::new(0.2, 0.3, 0.4), 3000));
    pts.extend(random_points(500, 4));
    let qs: Vec<Vec3> = random_points(50, 5)
        .into_iter()
        .chain([Vec3::new(0.2, 0.3, 0.4), Vec3::splat(0.5)])
        .collect();
    for k in [1, 20, 100] {
        check(&pts, &qs, k, f32::INFINITY);
    }
}

#[test]
fn k_larger_than_the_map_and_empty_map() {
    let pts = random_points(10, 6);
    check(&pts, &random_points(20, 7), 50, f32::INFINITY);
    let empty = map_of(&[]);
    let mut scratch = KnnScratch::default();
    assert_eq!(empty.knn(Vec3::ZERO, 10, 1.0, &mut scratch, |_| true), 1.0);
    assert!(scratch.is_empty());
}

#[test]
fn accept_predicate_filters_before_counting() {
    let pts = random_points(2000, 8);
    let map = map_of(&pts);
    let mut scratch = KnnScratch::default();
    // Accept only photons in the upper half: the result equals brute force over that half
    // (k = 1 takes its own path: the radius tightens at every find).
    for (q, k) in [
        (Vec3::splat(0.5), 30),
        (Vec3::splat(0.5), 1),
        (Vec3::new(0.3, 0.2, 0.7), 1),
    ] {
        map.knn(q, k, f32::INFINITY, &mut scratch, |i| map.position(i).y > 0.5);
        let mut got: Vec<f32> = scratch.found().map(|(_, d)| d).collect();
        got.sort_by(f32::total_cmp);
        let mut want: Vec<f32> = (0..map.len() as u32)
            .filter(|&i| map.position(i).y > 0.5)
            .map(|i| map.position(i).distance_squared(q))
            .collect();
        want.sort_by(f32::total_cmp);
        want.truncate(k);
        assert_eq!(got, want, "q {q}, k {k}");
    }
}

#[test]
fn quantised_positions_are_within_a_ten_thousandth_of_the_photon_spacing() {
    // Positions are quantised to 16 bits over their leaf's box, so the error scales with the
    // local photon spacing (n^-1/3 in a unit cube), not with the map's extent.
    for (n, seed) in [(1000, 9), (100_000, 10)] {
        let pts = random_points(n, seed);
        let map = map_of(&pts);
        let spacing = (n as f32).powf(-1.0 / 3.0);
        let mut scratch = KnnScratch::default();
        let worst = pts
            .iter()
            .map(|p| map.knn(*p, 1, f32::INFINITY, &mut scratch, |_| true).sqrt())
            .fold(0.0, f32::max);
        eprintln!("n {n}: worst quantisation error {worst:.3e} m, spacing {spacing:.3e} m");
        assert!(worst < 1e-4 * spacing, "n {n}: error {worst} m");
    }
}
