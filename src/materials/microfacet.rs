//! The Trowbridge-Reitz (GGX) microfacet distribution, isotropic, with height-correlated
//! Smith masking-shadowing (Heitz 2014, "Understanding the masking-shadowing function") and
//! sampling of the visible normals (Heitz 2018, "Sampling the GGX distribution of visible
//! normals"). Directions are in the local shading frame (normal +Z) and point away from
//! the surface; `alpha` is glTF's roughness squared.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

/// An isotropic GGX distribution of microfacet normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    /// Width α (glTF: roughness²), > 0.
    pub alpha: f32,
}

impl Ggx {
    /// D(h), the density of microfacet normals per unit projected area and solid angle,
    /// 1/sr: α² / (π ((α² − 1) cos²θ_h + 1)²); ∫ D(h) cos θ_h dω_h = 1.
    #[inline]
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        // (α² − 1) cos²θ + 1 = sin²θ + α² cos²θ, with sin²θ from the tangential components:
        // through 1 − cos²θ it cancels near the peak (and 1 − α² rounds to 1 for α < 2.4e-4).
        let t = (h.x * h.x + h.y * h.y) + a2 * (h.z * h.z);
        a2 / (PI * t * t)
    }

    /// Smith's Λ(w) = (√(1 + α² tan²θ) − 1) / 2 (infinite at grazing).
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 <= 0.0 {
            return f32::INFINITY;
        }
        let tan2 = ((1.0 - cos2) / cos2).max(0.0);
        0.5 * ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0)
    }

    /// Masking G1(w) = 1 / (1 + Λ(w)).
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    #[inline]
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// The distribution of normals visible from `wo` (wo.z > 0), 1/sr:
    /// D_wo(h) = G1(wo) max(0, wo·h) D(h) / cos θ_o, which integrates to 1 over h.
    #[inline]
    pub fn d_visible(&self, wo: Vec3, h: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(h).max(0.0) * self.d(h) / wo.z
    }

    /// A microfacet normal sampled from [`Self::d_visible`] for `wo` (wo.z > 0) with `u` in
    /// [0, 1)²: Heitz 2018, the view direction stretched to the unit-roughness
    /// configuration, a point on the projected hemisphere, unstretched.
    #[inline]
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-7)).normalize()
    }
}

/// Schlick's Fresnel weight (1 − cos)⁵, the share of F90 in F = F0 + (F90 − F0)(1 − cos)⁵.
#[inline]
pub fn schlick_weight(cos: f32) -> f32 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint quadrature over the hemisphere in (cos θ, φ).
    fn hemisphere(n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..n {
            // Denser near the pole, where a narrow lobe lives: cos θ = 1 − s², ds.
            let s = (i as f64 + 0.5) / n as f64;
            let c = 1.0 - s * s;
            let jac = 2.0 * s / n as f64;
            let sin = (1.0 - c * c).max(0.0).sqrt();
            for j in 0..n {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n as f64;
                let w = Vec3::new((sin * phi.cos()) as f32, (sin * phi.sin()) as f32, c as f32);
                sum += f(w) * jac * 2.0 * std::f64::consts::PI / n as f64;
            }
        }
        sum
    }

    #[test]
    fn projected_normals_cover_the_surface_once() {
        // ∫ D(h) cos θ_h dω_h = 1 (the microsurface projects onto the macrosurface).
        for alpha in [0.05f32, 0.2, 0.5, 1.0] {
            let g = Ggx { alpha };
            let i = hemisphere(800, |h| g.d(h) as f64 * h.z as f64);
            assert!((i - 1.0).abs() < 2e-3, "alpha {alpha}: {i}");
        }
    }

    #[test]
    fn visible_normals_project_onto_the_view() {
        // Smith's identity: ∫ G1(wo) max(0, wo·h) D(h) dω_h = cos θ_o, so D_wo integrates to 1.
        for alpha in [0.1f32, 0.4, 1.0] {
            let g = Ggx { alpha };
            for cos_o in [0.95f32, 0.5, 0.1] {
                let wo = Vec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
                let i = hemisphere(800, |h| g.d_visible(wo, h) as f64);
                assert!((i - 1.0).abs() < 3e-3, "alpha {alpha} cos {cos_o}: {i}");
            }
        }
    }

    #[test]
    fn smith_masking_matches_its_closed_form() {
        // G1 at α = 1, θ = 60°: tan² = 3, Λ = (√4 − 1)/2 = 0.5, G1 = 2/3.
        let g = Ggx { alpha: 1.0 };
        let w = Vec3::new(3f32.sqrt() / 2.0, 0.0, 0.5);
        assert!((g.g1(w) - 2.0 / 3.0).abs() < 1e-6);
        assert_eq!(g.g1(Vec3::Z), 1.0);
        // Height-correlated G2 lies between the uncorrelated product and the min.
        let wi = Vec3::new(0.6, 0.0, 0.8);
        let g2 = g.g2(w, wi);
        assert!(g2 >= g.g1(w) * g.g1(wi) - 1e-6 && g2 <= g.g1(w).min(g.g1(wi)) + 1e-6);
    }
}
