//! Russian roulette is unbiased: the mean scattered power equals reflectance x power, per
//! channel, for chromatic reflectances; and the survival probability is Jensen's max rule.

use photonmap::Spectrum;
use photonmap::rng::{Domain, Rng};
use photonmap::systems::bounce::{InteractionRule, MaxPower, TotalPower};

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
