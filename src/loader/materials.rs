//! glTF materials in photonmap's terms (`../shared/refs/README.md`), roughness r and
//! α = r²:
//!
//! * `KHR_materials_transmission` > 0 → glass with `KHR_materials_ior` (default 1.5) and
//!   `KHR_materials_volume` absorption: smooth (exact Fresnel) for r ≤
//!   [`SMOOTH_ROUGHNESS`], else rough glass (Walter et al. 2007);
//! * smooth (r ≤ [`SMOOTH_ROUGHNESS`]): metallic 1 → mirror with reflectance baseColor
//!   (constant: no Schlick rise at grazing angles, as the references); metallic 0 →
//!   Lambertian with albedo baseColor; metallic m between → the seed's mixed surface,
//!   diffuse (1 − m) baseColor and mirror m baseColor (the dielectric's smooth Fresnel
//!   layer is noted, not rendered);
//! * rough: the glTF metallic-roughness BRDF ([`MetalRough`]) with `KHR_materials_specular`
//!   (F0 = min(((η − 1)/(η + 1))² · specularColorFactor, 1) · specularFactor, F90 =
//!   specularFactor) and `KHR_materials_ior`; metallic 0 with specularFactor 0 is exactly
//!   Lambertian and loads as such (the shared scenes' walls);
//! * emission = emissiveFactor · `KHR_materials_emissive_strength`, front side.
//!
//! Checked by `crate::validate`'s rules.

use crate::Spectrum;
use crate::glossy::{MetalRough, SMOOTH_ROUGHNESS};
use crate::scene::Material;
use crate::validate;

/// The material and the emitted radiance (W/(m² sr), if any) of a glTF material.
pub fn translate(m: &gltf::Material) -> std::result::Result<(Material, Option<Spectrum>), String> {
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let color = Spectrum::new(base[0], base[1], base[2]);
    if !color.is_finite() || color.min_element() < 0.0 {
        return Err("baseColorFactor must be finite and non-negative".into());
    }
    let color = color.min(Spectrum::ONE);
    let roughness = pbr.roughness_factor();
    if !roughness.is_finite() {
        return Err(format!("roughnessFactor {roughness} must be a number"));
    }
    let roughness = roughness.clamp(0.0, 1.0);
    let alpha = roughness * roughness;
    let smooth = roughness <= SMOOTH_ROUGHNESS;
    let material = if m.transmission().is_some_and(|t| t.transmission_factor() > 0.0) {
        let ior = m.ior().unwrap_or(1.5);
        // KHR_materials_volume: Beer-Lambert σ = -ln(attenuationColor) / attenuationDistance.
        let absorption = m.volume().map_or(Spectrum::ZERO, |v| {
            let c = Spectrum::from(v.attenuation_color()).clamp(Spectrum::splat(1e-6), Spectrum::ONE);
            let dist = v.attenuation_distance();
            if dist.is_finite() && dist > 0.0 {
                -c.map(f32::ln) / dist
            } else {
                Spectrum::ZERO
            }
        });
        if smooth {
            Material::Glass { ior, absorption }
        } else {
            Material::RoughGlass {
                ior,
                alpha,
                absorption,
            }
        }
    } else {
        let metallic = pbr.metallic_factor();
        if !metallic.is_finite() {
            return Err(format!("metallicFactor {metallic} must be a number"));
        }
        let metallic = metallic.clamp(0.0, 1.0);
        let (factor, tint) = m.specular().map_or((1.0, [1.0; 3]), |s| {
            (s.specular_factor(), s.specular_color_factor())
        });
        let tint = Spectrum::from(tint);
        if !factor.is_finite() || !tint.is_finite() || tint.min_element() < 0.0 {
            return Err("KHR_materials_specular factors must be finite and non-negative".into());
        }
        let factor = factor.clamp(0.0, 1.0);
        let ior = m.ior().unwrap_or(1.5);
        match metallic {
            1.0 if smooth => Material::Mirror { reflectance: color },
            0.0 if smooth || factor == 0.0 => Material::Diffuse { albedo: color },
            m if smooth => Material::Mixed {
                diffuse: color * (1.0 - m),
                specular: color * m,
            },
            metallic => Material::Rough(MetalRough {
                base: color,
                metallic,
                alpha,
                f0: (tint * ((ior - 1.0) / (ior + 1.0)).powi(2)).min(Spectrum::ONE) * factor,
                f90: factor,
            }),
        }
    };
    validate::material(&material)?;
    let e = Spectrum::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    validate::emission(e)?;
    let emission = (e.max_element() > 0.0).then_some(e);
    Ok((material, emission))
}
