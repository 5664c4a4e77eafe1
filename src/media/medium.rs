//! Participating media: a homogeneous medium filling all space outside closed objects
//! (`scenes[0].extras.medium` in glTF), and the Henyey-Greenstein phase function.
//!
//! | parameter | unit | meaning |
//! |---|---|---|
//! | `sigma_a` | 1/m | absorption coefficient per RGB channel |
//! | `sigma_s` | 1/m | scattering coefficient per RGB channel |
//! | `g` | - | Henyey-Greenstein asymmetry in (-1, 1); 0 = isotropic, > 0 forward |
//!
//! Directions in the phase function are directions of travel: `cos θ` is the cosine
//! between the incoming and the outgoing direction of travel.

use std::f32::consts::PI;

use bevy_ecs::prelude::Resource;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::Spectrum;
use crate::util::math::Frame;

/// A homogeneous medium (validated at load: coefficients finite and >= 0, |g| < 1).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Medium {
    /// Absorption coefficient σ_a, 1/m.
    pub sigma_a: Spectrum,
    /// Scattering coefficient σ_s, 1/m.
    pub sigma_s: Spectrum,
    /// Henyey-Greenstein asymmetry g.
    pub g: f32,
}

impl Medium {
    /// The medium as a path carrying `w` sees it: itself, or at one wavelength its
    /// coefficients' upsampled values ([`crate::util::spectral::Wavelength::tint`]) in every
    /// channel.
    #[inline]
    pub fn seen_by(&self, w: crate::util::spectral::Wavelength) -> Medium {
        match w {
            crate::util::spectral::Wavelength::Rgb => *self,
            _ => Medium {
                sigma_a: w.tint(self.sigma_a),
                sigma_s: w.tint(self.sigma_s),
                g: self.g,
            },
        }
    }

    /// Extinction σ_t = σ_a + σ_s, 1/m.
    #[inline]
    pub fn sigma_t(&self) -> Spectrum {
        self.sigma_a + self.sigma_s
    }

    /// Single-scattering albedo σ_s / σ_t (0 where σ_t = 0).
    #[inline]
    pub fn albedo(&self) -> Spectrum {
        let t = self.sigma_t();
        Spectrum::new(
            if t.x > 0.0 { self.sigma_s.x / t.x } else { 0.0 },
            if t.y > 0.0 { self.sigma_s.y / t.y } else { 0.0 },
            if t.z > 0.0 { self.sigma_s.z / t.z } else { 0.0 },
        )
    }

    /// Beer-Lambert transmittance exp(−σ_t d) over `d` metres per channel. A channel with
    /// σ_t = 0 transmits fully over any distance, d = ∞ included; the others transmit 0 there.
    #[inline]
    pub fn transmittance(&self, d: f32) -> Spectrum {
        crate::util::math::beer_lambert(self.sigma_t(), d)
    }

    /// The channel mean of σ_t, 1/m: zero when the medium does nothing at all.
    #[inline]
    pub fn sampling_sigma(&self) -> f32 {
        self.sigma_t().element_sum() / 3.0
    }

    // ---- Free flights: the single-sample channel mixture ----
    // A flight picks a channel c uniformly and samples t with density σ_t,c e^(−σ_t,c t), so
    // the flight's pdf is the mixture p(t) = ⅓ Σ_j σ_t,j e^(−σ_t,j t) and every channel's
    // weight stays bounded (a single mean σ as the pdf gives unbounded weights to the
    // channels far from it).

    /// A free-flight distance, m, from two uniforms: `u_channel` picks the channel, `u` the
    /// distance; ∞ when the chosen channel has σ_t = 0.
    #[inline]
    pub fn sample_distance(&self, u_channel: f32, u: f32) -> f32 {
        let c = ((u_channel * 3.0) as usize).min(2);
        let s = self.sigma_t()[c];
        if s > 0.0 {
            -(1.0 - u).ln() / s
        } else {
            f32::INFINITY
        }
    }

    /// Throughput factor per channel of a collision at `t`:
    /// σ_t,k e^(−σ_t,k t) / (⅓ Σ_j σ_t,j e^(−σ_t,j t)).
    #[inline]
    pub fn collision_weight(&self, t: f32) -> Spectrum {
        let f = self.sigma_t() * self.transmittance(t);
        f / (f.element_sum() / 3.0)
    }

    /// Throughput factor per channel of a flight that passes a segment of `d` metres:
    /// e^(−σ_t,k d) / (⅓ Σ_j e^(−σ_t,j d)).
    #[inline]
    pub fn pass_weight(&self, d: f32) -> Spectrum {
        let tr = self.transmittance(d);
        tr / (tr.element_sum() / 3.0)
    }

    /// Checks the parameters; the reason on failure.
    pub fn validate(&self) -> Result<(), String> {
        use crate::util::math::is_valid_sample as ok;
        if !ok(self.sigma_a) || !ok(self.sigma_s) {
            return Err("medium sigma_a and sigma_s must be finite and non-negative".into());
        }
        if !(self.g.is_finite() && self.g.abs() < 1.0) {
            return Err(format!("medium g = {} must be in (-1, 1)", self.g));
        }
        Ok(())
    }
}

/// Henyey-Greenstein phase function value (1/sr) for the cosine between the directions
/// of travel; integrates to 1 over the sphere.
#[inline]
pub fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let denom = (1.0 + g * g - 2.0 * g * cos_theta).max(1e-12);
    (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
}

/// Samples a new direction of travel from HG around the current direction `d`; the pdf
/// equals [`henyey_greenstein`] of the returned cosine.
#[inline]
pub fn sample_henyey_greenstein(d: Vec3, g: f32, u: Vec2) -> Vec3 {
    let cos_theta = if g.abs() < 1e-3 {
        1.0 - 2.0 * u.x
    } else {
        let s = (1.0 - g * g) / (1.0 + g - 2.0 * g * u.x);
        ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
    };
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Frame::from_normal(d).to_world(Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta))
}
