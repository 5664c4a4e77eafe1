//! glTF materials in photonmap's terms (`../shared/refs/README.md`):
//! `KHR_materials_transmission` > 0 → glass with `KHR_materials_ior` (default 1.5) and
//! `KHR_materials_volume` absorption; metallic 1 → mirror with reflectance baseColor;
//! metallic 0 → Lambertian with albedo baseColor; metallic m between → the seed's mixed
//! surface, diffuse (1 − m) baseColor and mirror m baseColor (glTF's metal/dielectric mix
//! at roughness 0 without the dielectric's Fresnel layer; roughness is not read yet: rough
//! lobes are still to come); emission = emissiveFactor ·
//! `KHR_materials_emissive_strength`, front side. Checked by `crate::validate`'s rules.

use crate::Spectrum;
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
        Material::Glass { ior, absorption }
    } else {
        let metallic = pbr.metallic_factor();
        if !metallic.is_finite() {
            return Err(format!("metallicFactor {metallic} must be a number"));
        }
        match metallic.clamp(0.0, 1.0) {
            1.0 => Material::Mirror { reflectance: color },
            0.0 => Material::Diffuse { albedo: color },
            m => Material::Mixed {
                diffuse: color * (1.0 - m),
                specular: color * m,
            },
        }
    };
    validate::material(&material)?;
    let e = Spectrum::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    validate::emission(e)?;
    let emission = (e.max_element() > 0.0).then_some(e);
    Ok((material, emission))
}
