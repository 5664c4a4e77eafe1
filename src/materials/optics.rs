//! The optics every material shares: mirror reflection, Snell refraction, the dielectric
//! Fresnel reflectance and the transport mode that says what a path carries. Directions
//! point away from the surface (`wo`, `wi`); `eta` is n_transmitted / n_incident.

use glam::Vec3;

/// What a path carries across an interface (Veach's thesis §5.2; pbrt-v4's TransportMode).
/// Radiance divided by n² is invariant across a lossless refraction, so a camera path
/// scales by (η_i/η_t)² when it refracts; photons carry flux and need no such factor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    /// A path from the camera: the quantity is radiance.
    Radiance,
    /// A path from a light: the quantity is power (importance is transported back).
    Importance,
}

/// Mirror reflection about the shading normal, falling back to the geometric normal when
/// the shading normal would send the ray into the surface.
#[inline]
pub fn specular_reflection(wo: Vec3, ns: Vec3, ng: Vec3) -> Vec3 {
    let r = reflect(wo, ns);
    if r.dot(ng) > 0.0 { r } else { reflect(wo, ng) }
}

/// Mirror reflection of `wo` about `n`.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

/// Refraction of `wo` through a surface with normal `n` on the side of `wo`, where
/// `eta` = n_transmitted / n_incident. `None` on total internal reflection.
#[inline]
pub fn refract(wo: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = wo.dot(n);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wo / eta + (cos_i / eta - cos_t) * n).normalize())
}

/// Unpolarised Fresnel reflectance of a dielectric interface for incident cosine
/// `cos_i` >= 0 and relative index `eta` = n_t / n_i; 1 on total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_parl * r_parl + r_perp * r_perp)).clamp(0.0, 1.0)
}

/// Veach's adjoint factor for importance transport at a vertex with shading normal `ns` and
/// geometric normal `ng`: |ωo·n_s| |ωi·n_g| / (|ωo·n_g| |ωi·n_s|); 1 on flat surfaces, and
/// 1 where a cosine vanishes (grazing directions, which carry no power).
#[inline]
pub fn shading_normal_adjoint(wo: Vec3, wi: Vec3, ns: Vec3, ng: Vec3) -> f32 {
    let den = wo.dot(ng).abs() * wi.dot(ns).abs();
    if den > 0.0 {
        wo.dot(ns).abs() * wi.dot(ng).abs() / den
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_matches_closed_forms() {
        // Normal incidence: ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5.
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        // Grazing incidence reflects everything; beyond the critical angle inside: TIR.
        assert!(fresnel_dielectric(0.0, 1.5) > 0.999);
        assert_eq!(fresnel_dielectric(0.3, 1.0 / 1.5), 1.0);
        // ior 1: invisible interface.
        assert!(fresnel_dielectric(0.5, 1.0) < 1e-12);
    }

    #[test]
    fn refraction_obeys_snell() {
        let n = Vec3::Z;
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let wt = refract(wo, n, 1.5).unwrap();
        let sin_t = (1.0 - wt.z * wt.z).sqrt();
        assert!((0.6 - 1.5 * sin_t).abs() < 1e-5 && wt.z < 0.0);
        assert!(refract(wo, n, 1.0 / 1.5 * 0.5).is_none());
    }
}
