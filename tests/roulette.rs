//! Russian roulette is unbiased: the mean scattered power equals reflectance x power, per
//! channel, for chromatic reflectances; and the survival probability is Jensen's max rule.

use photonmap::Spectrum;
use photonmap::photon::roulette::{InteractionRule, MaxPower, TotalPower};
use photonmap::util::rng::{Domain, Rng};

#[test]
fn survival_probability_is_the_max_rule() {
    let d = Spectrum::new(0.9, 0.3, 0.1);
    let phi = Spectrum::new(1.0, 2.0, 0.5);
    // max(0.9, 0.6, 0.05) / max(1, 2, 0.5) = 0.45
    assert!((MaxPower::probability(d, phi) - 0.45).abs() < 1e-6);
    assert_eq!(MaxPower::probability(d, Spectrum::ZERO), 0.0);
    assert_eq!(MaxPower::probability(Spectrum::ONE, phi), 1.0);
}

#[test]
fn roulette_preserves_mean_power_for_chromatic_albedos() {
    let mut rng = Rng::new(42, Domain::GlobalPhotons, 0);
    for (d, phi) in [
        (Spectrum::new(0.9, 0.3, 0.1), Spectrum::new(1.0, 2.0, 0.5)),
        (Spectrum::new(0.05, 0.8, 0.4), Spectrum::new(3.0, 0.1, 1.0)),
        (Spectrum::new(0.999, 0.999, 0.999), Spectrum::ONE),
    ] {
        let n = 400_000;
        let mut sum = Spectrum::ZERO;
        for _ in 0..n {
            if let Some(out) = MaxPower::roulette(d, phi, rng.uniform()) {
                sum += out;
            }
        }
        let mean = sum / n as f32;
        let want = d * phi;
        // Each trial scatters Φ d / P with probability P, so the mean's relative sigma is
        // sqrt((1 - P) / (P n)) in every channel (0.17%, 0.40% and 0.005% here); 3 sigma.
        let p = MaxPower::probability(d, phi) as f64;
        let bound = 3.0 * ((1.0 - p) / (p * n as f64)).sqrt();
        for c in 0..3 {
            assert!(
                ((mean[c] / want[c] - 1.0).abs() as f64) < bound,
                "d {d} phi {phi}: mean {mean} vs {want} (bound {bound})"
            );
        }
    }
}

#[test]
fn zero_albedo_absorbs_everything() {
    assert!(MaxPower::roulette(Spectrum::ZERO, Spectrum::ONE, 0.0).is_none());
}

#[test]
fn total_power_rule_is_unbiased_too() {
    let d = Spectrum::new(0.9, 0.3, 0.1);
    let phi = Spectrum::new(1.0, 2.0, 0.5);
    // (0.9 + 0.6 + 0.05) / 3.5
    assert!((TotalPower::probability(d, phi) - 1.55 / 3.5).abs() < 1e-6);
    let mut rng = Rng::new(43, Domain::GlobalPhotons, 0);
    let n = 400_000;
    let mut sum = Spectrum::ZERO;
    for _ in 0..n {
        if let Some(out) = TotalPower::roulette(d, phi, rng.uniform()) {
            sum += out;
        }
    }
    let mean = sum / n as f32;
    // Relative sigma sqrt((1 - P) / (P n)) = 0.18% (P = 0.443); 3 sigma.
    let p = TotalPower::probability(d, phi) as f64;
    let bound = 3.0 * ((1.0 - p) / (p * n as f64)).sqrt();
    for c in 0..3 {
        assert!(
            (((mean[c] / (d * phi)[c] - 1.0).abs()) as f64) < bound,
            "{mean} (bound {bound})"
        );
    }
}

/// The seed's three-way roulette: over a fine grid of ξ (exact, no noise) each lobe's mean
/// power is Φ d and Φ s per channel, and the probabilities are the rule's P_d, P_s (both
/// divided by P_d + P_s where the max rule makes it exceed 1, here with d + s < 1 in
/// every channel); for both rules.
#[test]
fn three_way_roulette_keeps_each_lobes_mean_power() {
    use photonmap::photon::roulette::Lobe;
    fn check<R: InteractionRule>(d: Spectrum, s: Spectrum, phi: Spectrum) {
        let n = 1_000_000;
        let (mut sd, mut ss, mut nd, mut ns) = (glam::DVec3::ZERO, glam::DVec3::ZERO, 0u32, 0u32);
        for i in 0..n {
            match R::choose(d, s, phi, (i as f32 + 0.5) / n as f32) {
                Some((Lobe::Diffuse, p)) => (sd, nd) = (sd + p.as_dvec3(), nd + 1),
                Some((Lobe::Specular, p)) => (ss, ns) = (ss + p.as_dvec3(), ns + 1),
                None => {}
            }
        }
        let (sd, ss) = ((sd / n as f64).as_vec3(), (ss / n as f64).as_vec3());
        let (pd, ps) = (R::probability(d, phi), R::probability(s, phi));
        let norm = (pd + ps).max(1.0);
        assert!((nd as f32 / n as f32 - pd / norm).abs() < 1e-5, "{} P_d", R::NAME);
        assert!((ns as f32 / n as f32 - ps / norm).abs() < 1e-5, "{} P_s", R::NAME);
        for (got, want) in [(sd, d * phi), (ss, s * phi)] {
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() <= 1e-4 * (1.0 + want[c]),
                    "{}: {got} vs {want}",
                    R::NAME
                );
            }
        }
    }
    let phi = Spectrum::new(1.0, 2.0, 0.5);
    for (d, s) in [
        // P_d + P_s < 1.
        (Spectrum::new(0.5, 0.2, 0.1), Spectrum::new(0.2, 0.3, 0.1)),
        // d + s < 1 per channel, but max(d Φ)/max Φ + max(s Φ)/max Φ = 0.9 + 0.45 > 1.
        (Spectrum::new(0.05, 0.9, 0.1), Spectrum::new(0.9, 0.05, 0.5)),
        // A pure mirror and a pure diffuser: the one-lobe roulette.
        (Spectrum::ZERO, Spectrum::splat(0.8)),
        (Spectrum::splat(0.8), Spectrum::ZERO),
    ] {
        check::<MaxPower>(d, s, phi);
        check::<TotalPower>(d, s, phi);
    }
}
