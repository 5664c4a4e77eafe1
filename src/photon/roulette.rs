//! Russian roulette (Jensen's chromatic rule and its alternatives): the probability that a
//! photon of power Φ takes a lobe of reflectance r, written once as a throughput ratio
//! (the survivor carries Φ r / P), and the three-way choice at a surface. A rule is a
//! type, so a new one is tried without touching the tracer (`examples/custom_rule.rs`).

use serde::Serialize;

use crate::Spectrum;

/// Which rule turns reflectance and photon power into a survival probability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Interaction {
    /// P = max(r Φ) / max(Φ) (Jensen's chromatic rule).
    Max,
    /// P = Σ r Φ / Σ Φ (the total-power alternative).
    Total,
}

/// A Russian-roulette rule: the probability that a photon of power `phi` takes a lobe of
/// reflectance `r`. Implement it to try a new bounce rule without touching the tracer.
pub trait InteractionRule: Send + Sync + 'static {
    /// Name for reports.
    const NAME: &'static str;

    /// Survival probability of the lobe, in [0, 1].
    fn probability(r: Spectrum, phi: Spectrum) -> f32;

    /// Russian roulette over one lobe (a scattering in the medium, of albedo `r`) with
    /// uniform `xi` in [0, 1): the scattered power Φ r / P if `xi < P`, or `None` if the
    /// photon is absorbed. Unbiased for any P > 0 wherever r > 0.
    #[inline]
    fn roulette(r: Spectrum, phi: Spectrum, xi: f32) -> Option<Spectrum> {
        let p = Self::probability(r, phi);
        (xi < p).then(|| phi * r / p)
    }

    /// The seed's three-way Russian roulette at a surface with diffuse reflectance `d` and
    /// specular reflectance `s` (either may be zero) for uniform `xi` in [0, 1): diffuse
    /// reflection if `xi` < P_d, specular if P_d ≤ `xi` < P_d + P_s, else absorption, with
    /// P_d = [`Self::probability`]`(d, Φ)` and P_s likewise, both divided by P_d + P_s where
    /// that exceeds 1 (the max rule can give that even with d + s < 1 per channel). Returns
    /// the lobe and its probability P: the photon goes on with Φ f |cos| / (pdf P), the
    /// lobe's sample weight over P, which is Φ d / P_d (Φ s / P_s) for the seed's constant
    /// lobes, so the expected power of each lobe is kept: unbiased wherever the lobe's
    /// reflectance is non-zero. For angle-dependent lobes `d` and `s` are their
    /// directional albedos at the photon's incident direction.
    #[inline]
    fn choose_lobe(d: Spectrum, s: Spectrum, phi: Spectrum, xi: f32) -> Option<(Lobe, f32)> {
        let (mut pd, mut ps) = (Self::probability(d, phi), Self::probability(s, phi));
        let sum = pd + ps;
        if sum > 1.0 {
            (pd, ps) = (pd / sum, ps / sum);
        }
        if xi < pd {
            Some((Lobe::Diffuse, pd))
        } else if xi < pd + ps {
            Some((Lobe::Specular, ps))
        } else {
            None
        }
    }

    /// [`Self::choose_lobe`] for constant lobes: the lobe and the power it carries on,
    /// Φ d / P_d or Φ s / P_s.
    #[inline]
    fn choose(d: Spectrum, s: Spectrum, phi: Spectrum, xi: f32) -> Option<(Lobe, Spectrum)> {
        let (lobe, p) = Self::choose_lobe(d, s, phi, xi)?;
        Some(match lobe {
            Lobe::Diffuse => (lobe, phi * d / p),
            Lobe::Specular => (lobe, phi * s / p),
        })
    }
}

/// The lobe a photon leaves a surface by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// Lambertian reflection (a glossy BRDF's diffuse base).
    Diffuse,
    /// Mirror reflection or glass (reflection or refraction, picked by Fresnel), or a
    /// glossy surface's GGX lobe.
    Specular,
}

/// Jensen's chromatic rule: P = max(r_r Φ_r, r_g Φ_g, r_b Φ_b) / max(Φ_r, Φ_g, Φ_b).
pub struct MaxPower;
impl InteractionRule for MaxPower {
    const NAME: &'static str = "max";
    #[inline]
    fn probability(r: Spectrum, phi: Spectrum) -> f32 {
        let m = phi.max_element();
        if m > 0.0 {
            ((r * phi).max_element() / m).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// The total-power rule: P = (r_r Φ_r + r_g Φ_g + r_b Φ_b) / (Φ_r + Φ_g + Φ_b).
pub struct TotalPower;
impl InteractionRule for TotalPower {
    const NAME: &'static str = "total";
    #[inline]
    fn probability(r: Spectrum, phi: Spectrum) -> f32 {
        let m = phi.element_sum();
        if m > 0.0 {
            ((r * phi).element_sum() / m).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}
