//! The dipole diffusion approximation of subsurface scattering (Jensen, Marschner, Levoy
//! and Hanrahan 2001, "A Practical Model for Subsurface Light Transport"): in an optically
//! thick, highly scattering medium under a smooth dielectric boundary, the light that
//! enters at x_i and leaves at x_o a distance r away is
//! S(x_i, ω_i; x_o, ω_o) = F_t(ω_i) R_d(r) F_t(ω_o) / (c π): R_d is the diffuse reflectance
//! profile of a real point source one reduced mean free path below the surface and its
//! image above the extrapolated boundary, `c` normalises the exit lobe so that the
//! exitance leaving is exactly R_d times the flux entering (pbrt-v3's `SeparableBSSRDF`).
//!
//! | quantity | unit | meaning |
//! |---|---|---|
//! | σ_s' = σ_s (1 − g) | 1/m | reduced scattering coefficient |
//! | σ_t' = σ_a + σ_s' | 1/m | reduced extinction; 1/σ_t' the reduced mean free path z_r |
//! | α' = σ_s'/σ_t' | - | reduced albedo |
//! | σ_tr = √(3 σ_a σ_t') | 1/m | effective transport coefficient; 1/σ_tr the diffusion length |
//! | z_v = z_r (1 + 4A/3) | m | depth of the image source, A = (1 + F_dr)/(1 − F_dr) |
//! | R_d(r) | 1/m² | exitance per unit flux entering at distance r |
//!
//! Against a Monte Carlo random walk in a half-space of index 1.5 lit at normal incidence,
//! the total R_d (all scattering orders, not only the multiple ones: the dipole stands for
//! both there) is within 1% at α = 0.99 and 0.999 and the exit radiance within 2% at every
//! angle; at α = 0.9 it is 20% high, so [`crate::render::subsurface`] uses it only above
//! [`MIN_REDUCED_ALBEDO`].

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::materials::optics::fresnel_dielectric;
use crate::media::medium::Medium;

/// The reduced albedo α' below which the dipole is not used (its total reflectance is 20%
/// high at α = 0.9, within 1% from 0.99 up).
pub const MIN_REDUCED_ALBEDO: f32 = 0.95;

/// Share of the total diffuse reflectance a profile may leave out beyond its
/// [`Dipole::reach`].
pub const TAIL: f32 = 1e-3;

/// Jensen's fit of the diffuse Fresnel reflectance F_dr of a boundary of relative index
/// `eta` = n_inside / n_outside, seen from inside (Egan and Hilgeman 1979).
#[inline]
pub fn diffuse_fresnel_reflectance(eta: f32) -> f32 {
    -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta
}

/// The dipole of one medium under one boundary, per RGB channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dipole {
    /// Reduced albedo α'.
    pub albedo: Spectrum,
    /// Reduced extinction σ_t', 1/m.
    pub extinction: Spectrum,
    /// Effective transport coefficient σ_tr, 1/m.
    pub sigma_tr: Spectrum,
    /// Depth of the real source, z_r = 1/σ_t', m.
    z_r: Spectrum,
    /// Height of the image source above the surface, m.
    z_v: Spectrum,
    /// Relative index of the boundary, n_inside / n_outside.
    pub eta: f32,
    /// ∫ F_t(ω) cos θ dω / π over the outside hemisphere: the exit lobe's normalisation.
    exit_norm: f32,
}

impl Dipole {
    /// The dipole of `medium` (σ_a, σ_s, g) under a boundary of relative index `eta`.
    pub fn new(medium: &Medium, eta: f32) -> Self {
        let reduced_s = medium.sigma_s * (1.0 - medium.g);
        let extinction = medium.sigma_a + reduced_s;
        let albedo = reduced_s / extinction;
        let sigma_tr = (3.0 * medium.sigma_a * extinction).map(f32::sqrt);
        let f_dr = diffuse_fresnel_reflectance(eta);
        let a = (1.0 + f_dr) / (1.0 - f_dr);
        let z_r = extinction.recip();
        let z_v = z_r * (1.0 + 4.0 / 3.0 * a);
        // Midpoint rule over cos θ in 256 steps: 2 ∫ F_t(μ) μ dμ.
        let n = 256;
        let exit_norm = (0..n)
            .map(|i| {
                let mu = (i as f32 + 0.5) / n as f32;
                (1.0 - fresnel_dielectric(mu, eta)) * mu
            })
            .sum::<f32>()
            * 2.0
            / n as f32;
        Self {
            albedo,
            extinction,
            sigma_tr,
            z_r,
            z_v,
            eta,
            exit_norm,
        }
    }

    /// R_d(r), 1/m²: the exitance at distance `r` (m) from where a unit flux enters.
    #[inline]
    pub fn profile(&self, r: f32) -> Spectrum {
        let term = |z: Spectrum| {
            let d = (Spectrum::splat(r * r) + z * z).map(f32::sqrt);
            let sd = self.sigma_tr * d;
            z * (sd + 1.0) * (-sd).map(f32::exp) / (d * d * d)
        };
        self.albedo / (4.0 * PI) * (term(self.z_r) + term(self.z_v))
    }

    /// ∫ R_d dA over the disk of radius `rho` (m) around the entry point: since
    /// d/dd (−e^(−σ d)/d) = (σ d + 1) e^(−σ d)/d², this is
    /// α'/2 Σ_{z = z_r, z_v} (e^(−σ_tr z) − z e^(−σ_tr d)/d), d = √(ρ² + z²).
    pub fn within(&self, rho: f32) -> Spectrum {
        self.total() - self.beyond(rho)
    }

    /// ∫ R_d dA outside the disk of radius `rho`: α'/2 Σ z e^(−σ_tr d)/d.
    pub fn beyond(&self, rho: f32) -> Spectrum {
        let term = |z: Spectrum| {
            let d = (Spectrum::splat(rho * rho) + z * z).map(f32::sqrt);
            z * (-self.sigma_tr * d).map(f32::exp) / d
        };
        self.albedo * 0.5 * (term(self.z_r) + term(self.z_v))
    }

    /// The total diffuse reflectance R_d = ∫ R_d(r) dA =
    /// α'/2 (1 + e^(−4/3 A √(3(1−α')))) e^(−√(3(1−α'))) (Jensen et al. 2001, eq. 5).
    pub fn total(&self) -> Spectrum {
        self.albedo
            * 0.5
            * ((-self.sigma_tr * self.z_r).map(f32::exp) + (-self.sigma_tr * self.z_v).map(f32::exp))
    }

    /// The radius (m) beyond which every channel's profile holds less than [`TAIL`] of its
    /// total (bisection on [`Self::beyond`]).
    pub fn reach(&self) -> f32 {
        let want = self.total() * TAIL;
        let outside = |r: f32| {
            let b = self.beyond(r);
            b.x > want.x || b.y > want.y || b.z > want.z
        };
        let mut hi = self.z_v.max_element();
        while outside(hi) {
            hi *= 2.0;
        }
        let mut lo = 0.0;
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if outside(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    /// The shortest diffusion length 1/σ_tr over the channels, m.
    pub fn diffusion_length(&self) -> f32 {
        self.sigma_tr.max_element().recip()
    }

    /// The Fresnel transmittance into the medium from outside at incidence cosine `cos`.
    #[inline]
    pub fn transmittance(&self, cos: f32) -> f32 {
        1.0 - fresnel_dielectric(cos, self.eta)
    }

    /// Radiance leaving per unit exitance at exit cosine `cos`: F_t(cos)/(c π), 1/sr.
    #[inline]
    pub fn exit_lobe(&self, cos: f32) -> f32 {
        self.transmittance(cos) / (self.exit_norm * PI)
    }

    /// A direction leaving the surface (local frame, z the outward normal) from uniform
    /// `u`, cosine-distributed, and its weight F_t(cos)/c: the exit lobe's share of a
    /// photon's power, 1 on average.
    pub fn sample_exit(&self, u: Vec2) -> (Vec3, f32) {
        let d = crate::util::sampling::cosine_hemisphere(u);
        (d, self.transmittance(d.z) / self.exit_norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn marble() -> Dipole {
        // Jensen et al. 2001, Table 1, marble (per mm, here per m).
        let m = Medium {
            sigma_a: Spectrum::new(0.0021, 0.0041, 0.0071) * 1e3,
            sigma_s: Spectrum::new(2.19, 2.62, 3.00) * 1e3,
            g: 0.0,
        };
        Dipole::new(&m, 1.5)
    }

    #[test]
    fn the_profile_integrates_to_the_total_diffuse_reflectance() {
        let d = marble();
        // ∫ R_d 2π r dr by the midpoint rule on a log grid out to 20 reaches.
        let (mut sum, n) = (Spectrum::ZERO, 200_000);
        let (r0, r1) = (1e-7f64, 20.0 * d.reach() as f64);
        for i in 0..n {
            let (a, b) = (
                r0 * (r1 / r0).powf(i as f64 / n as f64),
                r0 * (r1 / r0).powf((i + 1) as f64 / n as f64),
            );
            let r = 0.5 * (a + b);
            sum += d.profile(r as f32) * (2.0 * std::f64::consts::PI * r * (b - a)) as f32;
        }
        let closed = d.total();
        for c in 0..3 {
            assert!((sum[c] / closed[c] - 1.0).abs() < 2e-3, "{sum} against {closed}");
        }
        // Jensen's formula for the total, written out for one channel.
        let (a, f) = (d.albedo.x, diffuse_fresnel_reflectance(1.5));
        let big_a = (1.0 + f) / (1.0 - f);
        let s = (3.0 * (1.0 - a)).sqrt();
        let eq5 = a / 2.0 * (1.0 + (-4.0 / 3.0 * big_a * s).exp()) * (-s).exp();
        assert!(
            (closed.x / eq5 - 1.0).abs() < 1e-4,
            "{} against eq. 5's {eq5}",
            closed.x
        );
        // The reach leaves TAIL of it out.
        let b = d.beyond(d.reach());
        assert!(b.max_element() <= TAIL * closed.max_element() * 1.001);
    }

    #[test]
    fn the_exit_lobe_carries_the_exitance() {
        let d = marble();
        // ∫ F_t/(cπ) cos dω over the hemisphere = 1, and the sampled weights average 1.
        let n = 100_000;
        let sum: f32 = (0..n)
            .map(|i| {
                let mu = (i as f32 + 0.5) / n as f32;
                d.exit_lobe(mu) * mu * 2.0 * PI / n as f32
            })
            .sum();
        assert!((sum - 1.0).abs() < 1e-3, "{sum}");
        let mut rng = crate::util::rng::Rng::new(1, crate::util::rng::Domain::Subsurface, 0);
        let mean: f32 = (0..n).map(|_| d.sample_exit(rng.uniform2()).1).sum::<f32>() / n as f32;
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
    }

    #[test]
    fn index_matched_boundaries_have_no_internal_reflection() {
        assert!(diffuse_fresnel_reflectance(1.0).abs() < 0.002);
        assert!((diffuse_fresnel_reflectance(1.5) - 0.597).abs() < 0.001);
    }
}
