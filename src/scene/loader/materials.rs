//! glTF materials in photonmap's terms (`../shared/refs/README.md`), roughness r and
//! α = r²:
//!
//! * `KHR_materials_transmission` T > 0 → glass with `KHR_materials_ior` (default 1.5),
//!   below 1, tinted by baseColor or through a thin wall [`Material::Transmission`] (an
//!   interface of weight T beside a Lambertian base of weight 1 − T, glTF's mix without
//!   the interface's reflection over the base, which is noted); the surface bounds
//!   a solid with `KHR_materials_volume` of thickness above 0 (a sheet at thickness 0)
//!   or, without it, when its mesh is closed (Cycles' reading; glTF's would be
//!   thin-walled), and is a thin-walled sheet when its mesh is open, both decisions
//!   reported. Full transmission through a solid is
//!   smooth (exact Fresnel) for r ≤ [`crate::materials::glossy::SMOOTH_ROUGHNESS`], else rough glass
//!   (Walter et al. 2007); the closed mesh bounds a volume ([`crate::media::nested`]) whose
//!   extinction is `KHR_materials_volume`'s σ_t = −ln(attenuationColor) /
//!   attenuationDistance (1/m), all absorption unless a single-scattering albedo ρ is
//!   given: σ_s = ρ σ_t, σ_a = (1 − ρ) σ_t, with ρ from the draft
//!   `KHR_materials_volume_scatter` (`multiscatterColorFactor` c by its formula
//!   ρ = 1 − (4.09712 + 4.20863 c − √(9.59217 + 41.6808 c + 17.7126 c²))², and
//!   `scatterAnisotropy` as Henyey-Greenstein g) or, without it, from the material's
//!   `extras`: `{"scatter_albedo": [r, g, b], "anisotropy": g}` (ρ itself, unitless);
//!   `extras.priority` (an integer, default 0) orders overlapping volumes;
//!   `extras.volume_emission` (`[r, g, b]`, W/(m³ sr), default 0) makes the inside glow, an
//!   isotropic emitter of power 4π ε V;
//!   `KHR_materials_dispersion`'s dispersion (20 / V_d) makes the index vary with
//!   wavelength (n(λ) by [`crate::util::spectral::dispersive_ior`], n_d the ior);
//! * smooth (r ≤ `SMOOTH_ROUGHNESS`): metallic 1 → mirror with reflectance baseColor
//!   (constant: no Schlick rise at grazing angles, as the references); metallic 0 →
//!   Lambertian with albedo baseColor; metallic m between → the seed's mixed surface,
//!   diffuse (1 − m) baseColor and mirror m baseColor (the dielectric's smooth Fresnel
//!   layer is noted, not rendered);
//! * rough: the glTF metallic-roughness BRDF ([`crate::materials::glossy::MetalRough`]) with `KHR_materials_specular`
//!   (F0 = min(((η − 1)/(η + 1))² · specularColorFactor, 1) · specularFactor, F90 =
//!   specularFactor) and `KHR_materials_ior`; metallic 0 with specularFactor 0 is exactly
//!   Lambertian and loads as such (the shared scenes' walls);
//! * emission = emissiveFactor · `KHR_materials_emissive_strength`, from the front side, or
//!   from both for a `doubleSided` material;
//! * textures (base colour, metallic-roughness, normal, emissive), `alphaMode` MASK and vertex
//!   colours modulate the factors per hit ([`SurfaceTextures`]) through the same mapping
//!   ([`MaterialParams::material`]).
//!
//! Checked by `crate::scene::validate`'s rules.

use glam::Vec4;

use crate::Spectrum;
use crate::materials::texture::{MaterialParams, SurfaceTextures, TextureRef, Wrap, uv_transform};
use crate::media::nested::Interior;
use crate::scene::components::Material;
use crate::scene::validate;

/// A glTF material in photonmap's terms: the (untextured) material, the emitted radiance
/// (W/(m² sr), if any), and its textures, if it has any, alpha masking or vertex colours.
pub struct Translated {
    /// The material at the factors' values.
    pub material: Material,
    /// Emitted radiance, front side.
    pub emission: Option<Spectrum>,
    /// Texture slots (image indices are the glTF file's texture sources, resolved by the
    /// loader), `None` for a material the factors describe alone.
    pub textures: Option<SurfaceTextures>,
    /// What fills the volume a transmissive material bounds, beyond its absorption.
    pub interior: Option<Interior>,
    /// How the file's transmission was read, when glTF leaves it to the reader (the
    /// report's `scene_file.decisions`).
    pub decision: Option<String>,
    /// What of it is not rendered (the report's `scene_notes`).
    pub note: Option<String>,
}

/// The draft `KHR_materials_volume_scatter`'s single-scattering albedo of a
/// multiple-scattering colour `c` (per channel, in [0, 1]).
pub fn single_scattering_albedo(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    let s = 4.09712 + 4.20863 * c - (9.59217 + 41.6808 * c + 17.7126 * c * c).sqrt();
    (1.0 - s * s).clamp(0.0, 1.0)
}

#[derive(serde::Deserialize, Default)]
struct InteriorExtras {
    scatter_albedo: Option<[f32; 3]>,
    #[serde(default)]
    anisotropy: f32,
    #[serde(default)]
    priority: i32,
    volume_emission: Option<[f32; 3]>,
}

#[derive(serde::Deserialize)]
#[serde(rename_all = "camelCase")]
struct VolumeScatter {
    #[serde(default)]
    multiscatter_color_factor: [f32; 3],
    #[serde(default)]
    scatter_anisotropy: f32,
}

/// What a volume holds besides its extinction, from the draft extension or the material's
/// extras: the single-scattering albedo ρ, the phase asymmetry g, the priority and the
/// emission ε (W/(m³ sr)).
struct InteriorParams {
    albedo: Spectrum,
    g: f32,
    priority: i32,
    emission: Spectrum,
}

/// The volume's [`InteriorParams`] of `m`.
fn interior_of(m: &gltf::Material) -> std::result::Result<InteriorParams, String> {
    let extras: InteriorExtras = match m.extras() {
        Some(raw) => serde_json::from_str(raw.get()).map_err(|e| format!("material extras: {e}"))?,
        None => InteriorExtras::default(),
    };
    let (albedo, g) = match m.extension_value("KHR_materials_volume_scatter") {
        Some(v) => {
            let v: VolumeScatter = serde_json::from_value(v.clone())
                .map_err(|e| format!("KHR_materials_volume_scatter: {e}"))?;
            (
                Spectrum::from(v.multiscatter_color_factor).map(single_scattering_albedo),
                v.scatter_anisotropy,
            )
        }
        None => (
            extras.scatter_albedo.map_or(Spectrum::ZERO, Spectrum::from),
            extras.anisotropy,
        ),
    };
    if !albedo.is_finite() || albedo.min_element() < 0.0 || albedo.max_element() > 1.0 {
        return Err(format!("scatter albedo {albedo} must be in [0, 1]"));
    }
    if !(g.is_finite() && g.abs() < 1.0) {
        return Err(format!("scattering anisotropy {g} must be in (-1, 1)"));
    }
    let emission = extras.volume_emission.map_or(Spectrum::ZERO, Spectrum::from);
    if !emission.is_finite() || emission.min_element() < 0.0 {
        return Err(format!(
            "volume emission {emission} must be finite and non-negative"
        ));
    }
    Ok(InteriorParams {
        albedo,
        g,
        priority: extras.priority,
        emission,
    })
}

/// `KHR_materials_dispersion`'s dispersion (20 / V_d; 0 without the extension).
fn dispersion_of(m: &gltf::Material) -> std::result::Result<f32, String> {
    let Some(v) = m.extension_value("KHR_materials_dispersion") else {
        return Ok(0.0);
    };
    let d = match v.get("dispersion") {
        None => 0.0,
        Some(d) => d
            .as_f64()
            .ok_or_else(|| format!("KHR_materials_dispersion: dispersion {d} is not a number"))?
            as f32,
    };
    if !(d.is_finite() && d >= 0.0) {
        return Err(format!(
            "KHR_materials_dispersion: dispersion {d} must be finite and non-negative"
        ));
    }
    Ok(d)
}

/// Translates `m`; `vertex_colors`: the primitive has COLOR_0 (which multiplies the base
/// colour in glTF); `closed` tells whether the primitive's triangles enclose a volume
/// (every edge shared by two of them), asked only for a transmissive material without
/// `KHR_materials_volume`, which it decides.
pub fn translate(
    m: &gltf::Material,
    vertex_colors: bool,
    closed: impl FnOnce() -> bool,
) -> std::result::Result<Translated, String> {
    let pbr = m.pbr_metallic_roughness();
    let base = Vec4::from(pbr.base_color_factor());
    if !base.is_finite() || base.min_element() < 0.0 {
        return Err("baseColorFactor must be finite and non-negative".into());
    }
    let base = base.min(Vec4::ONE);
    let roughness = pbr.roughness_factor();
    if !roughness.is_finite() {
        return Err(format!("roughnessFactor {roughness} must be a number"));
    }
    let metallic = pbr.metallic_factor();
    if !metallic.is_finite() {
        return Err(format!("metallicFactor {metallic} must be a number"));
    }
    // KHR_materials_volume: extinction σ_t = -ln(attenuationColor) / attenuationDistance.
    let sigma_t = m.volume().map_or(Spectrum::ZERO, |v| {
        let c = Spectrum::from(v.attenuation_color()).clamp(Spectrum::splat(1e-6), Spectrum::ONE);
        let dist = v.attenuation_distance();
        if dist.is_finite() && dist > 0.0 {
            -c.map(f32::ln) / dist
        } else {
            Spectrum::ZERO
        }
    });
    let factor = m.transmission().map_or(0.0, |t| t.transmission_factor());
    if !factor.is_finite() {
        return Err(format!("transmissionFactor {factor} must be a number"));
    }
    let factor = factor.clamp(0.0, 1.0);
    let transmission = factor > 0.0;
    // glTF: transmission without KHR_materials_volume, or with thickness 0, is thin-walled.
    // Blender writes no volume extension for ordinary glass and Cycles renders a closed
    // glass mesh as a solid, so without the extension a closed mesh is read as a solid and
    // an open one as a sheet; with it, its thickness decides.
    let name = m
        .name()
        .map_or_else(|| format!("{}", m.index().unwrap_or(0)), str::to_string);
    let volume = m.volume().map(|v| v.thickness_factor() > 0.0);
    let (thin, decision) = match (transmission, volume) {
        (false, _) | (true, Some(true)) => (false, None),
        (true, Some(false)) => (true, None),
        (true, None) if closed() => (
            false,
            Some(format!(
                "material {name}: transmission without KHR_materials_volume on a closed mesh, read as a solid (as Cycles renders it; glTF would make it thin-walled)"
            )),
        ),
        (true, None) => (
            true,
            Some(format!(
                "material {name}: transmission without KHR_materials_volume on an open mesh, read as a thin-walled sheet"
            )),
        ),
    };
    let rough = pbr.roughness_factor() > crate::materials::glossy::SMOOTH_ROUGHNESS;
    let note = (transmission && rough && (factor < 1.0 || thin)).then(|| {
        format!(
            "material {name}: rough transmission {factor}{} rendered as full rough glass",
            if thin { " through a thin wall" } else { "" }
        )
    });
    let inside = interior_of(m)?;
    let absorption = sigma_t * (Spectrum::ONE - inside.albedo);
    let dispersion = dispersion_of(m)?;
    let interior = Interior {
        scattering: sigma_t * inside.albedo,
        g: inside.g,
        priority: inside.priority,
        dispersion,
        emission: inside.emission,
    };
    let interior = (transmission && !thin && interior != Interior::default()).then_some(interior);
    let (specular, tint) = m.specular().map_or((1.0, [1.0; 3]), |s| {
        (s.specular_factor(), s.specular_color_factor())
    });
    let tint = Spectrum::from(tint);
    if !specular.is_finite() || !tint.is_finite() || tint.min_element() < 0.0 {
        return Err("KHR_materials_specular factors must be finite and non-negative".into());
    }
    let params = MaterialParams {
        base,
        metallic: metallic.clamp(0.0, 1.0),
        roughness: roughness.clamp(0.0, 1.0),
        specular: specular.clamp(0.0, 1.0),
        specular_tint: tint,
        ior: m.ior().unwrap_or(1.5),
        transmission: factor,
        thin,
        absorption,
    };
    let material = params.untextured();
    validate::material(&material)?;
    let e = Spectrum::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    validate::emission(e)?;
    let emission = (e.max_element() > 0.0).then_some(e);

    let slot = |info: Option<(gltf::Texture, u32, Option<gltf::texture::TextureTransform>)>| {
        info.map(|(t, texcoord, xf)| {
            let sampler = t.sampler();
            let wrap = |w: gltf::texture::WrappingMode| match w {
                gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
                gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
                gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            };
            TextureRef {
                image: t.source().index() as u32,
                texcoord: xf.as_ref().and_then(|x| x.tex_coord()).unwrap_or(texcoord),
                wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
                nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
                transform: xf.map_or(glam::Mat3::IDENTITY, |x| {
                    uv_transform(x.offset(), x.rotation(), x.scale())
                }),
            }
        })
    };
    fn info(
        i: gltf::texture::Info<'_>,
    ) -> (
        gltf::Texture<'_>,
        u32,
        Option<gltf::texture::TextureTransform<'_>>,
    ) {
        let xf = i.texture_transform();
        (i.texture(), i.tex_coord(), xf)
    }
    let textures = SurfaceTextures {
        params,
        base_color: slot(pbr.base_color_texture().map(info)),
        metallic_roughness: slot(pbr.metallic_roughness_texture().map(info)),
        normal: m.normal_texture().and_then(|n| {
            let scale = n.scale();
            slot(Some((n.texture(), n.tex_coord(), None))).map(|t| (t, scale))
        }),
        emissive: slot(m.emissive_texture().map(info)),
        alpha_cutoff: (m.alpha_mode() == gltf::material::AlphaMode::Mask)
            .then(|| m.alpha_cutoff().unwrap_or(0.5)),
        vertex_colors,
    };
    let plain = textures.base_color.is_none()
        && textures.metallic_roughness.is_none()
        && textures.normal.is_none()
        && textures.emissive.is_none()
        && textures.alpha_cutoff.is_none()
        && !vertex_colors;
    Ok(Translated {
        material,
        emission,
        textures: (!plain).then_some(textures),
        interior,
        decision,
        note,
    })
}
