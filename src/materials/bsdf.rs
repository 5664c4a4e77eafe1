//! Scattering at surfaces: the material model and the specular laws (reflection, Snell
//! refraction, unpolarised Fresnel reflectance). Directions point away from the surface.

use bevy_ecs::prelude::Component;
use glam::Vec3;

use crate::Spectrum;
use crate::materials::glossy::{GlossyLobe, GlossySample, MetalRough, RoughDielectric};
use crate::materials::optics::{TransportMode, fresnel_dielectric, refract, specular_reflection};
use crate::util::math::Frame;

/// Which glossy lobes light paths treat as specular ([`Material::glossy_specular`]). A
/// resource, read by [`crate::systems::build_bvh`] into
/// [`crate::geometry::bvh::SceneGeometry::glossy_specular_alpha`].
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct LobeParams {
    /// GGX width α = roughness² below which a lobe is glossy-specular; 0: none is.
    /// Default 0.16 (roughness 0.4).
    pub glossy_specular_alpha: f32,
}

/// The default of `--glossy-specular-roughness` ([`LobeParams`]), measured in
/// `docs/accuracy.md` (glossy light paths).
pub const GLOSSY_SPECULAR_ROUGHNESS: f32 = 0.4;

impl Default for LobeParams {
    fn default() -> Self {
        Self {
            glossy_specular_alpha: GLOSSY_SPECULAR_ROUGHNESS * GLOSSY_SPECULAR_ROUGHNESS,
        }
    }
}

/// How a surface scatters light. Parameters are validated at load; hot code trusts them.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian reflector on both sides; `albedo` in [0, 1] per channel.
    Diffuse {
        /// Hemispherical reflectance ρ.
        albedo: Spectrum,
    },
    /// The seed's surface: Lambertian reflection with coefficient `diffuse` and perfect
    /// mirror reflection with coefficient `specular` on both sides, `diffuse + specular`
    /// at most 1 per channel. Photons choose between the two (or absorption) by the
    /// three-way Russian roulette of [`crate::photon::roulette::InteractionRule::choose`].
    Mixed {
        /// Diffuse (Lambertian) reflectance d.
        diffuse: Spectrum,
        /// Specular (mirror) reflectance s.
        specular: Spectrum,
    },
    /// Perfect specular reflector on both sides, constant `reflectance` (no Fresnel term).
    Mirror {
        /// Reflectance per channel, in [0, 1].
        reflectance: Spectrum,
    },
    /// Smooth dielectric interface of a closed solid; the normal side is outside (ior 1).
    Glass {
        /// Index of refraction inside, > 0.
        ior: f32,
        /// Beer-Lambert absorption coefficient inside, 1/m per channel
        /// (KHR_materials_volume: -ln(attenuationColor) / attenuationDistance).
        absorption: Spectrum,
    },
    /// glTF's smooth transmission below 1, tinted, or through a thin wall: with weight
    /// `transmission` T a smooth dielectric interface (Fresnel reflection, and refraction
    /// into the closed solid it bounds or, `thin`, straight through a thin-walled sheet
    /// with one interface and no volume; what crosses is tinted by `base`, at each crossing),
    /// with weight 1 − T a Lambertian base of albedo `base` on both sides. glTF puts the
    /// interface's Fresnel reflection over the base too; here the base has no coat, as
    /// opaque smooth dielectrics have none.
    Transmission {
        /// Index of refraction (inside the solid, or of the sheet), > 0.
        ior: f32,
        /// Beer-Lambert absorption coefficient inside the solid, 1/m (zero for a sheet).
        absorption: Spectrum,
        /// Weight T of the interface, in (0, 1].
        transmission: f32,
        /// Lambertian albedo of the base, and a thin sheet's transmitted tint.
        base: Spectrum,
        /// A thin-walled sheet instead of the boundary of a solid.
        thin: bool,
    },
    /// The glTF metallic-roughness BRDF with a GGX lobe ([`MetalRough`]): glossy metal, or
    /// a Lambertian base under a rough dielectric layer; reflects on both sides.
    Rough(MetalRough),
    /// Rough dielectric interface of a closed solid (Walter et al. 2007, [`RoughDielectric`]);
    /// the normal side is outside (ior 1).
    RoughGlass {
        /// Index of refraction inside, > 0.
        ior: f32,
        /// GGX width α = roughness², in (0, 1].
        alpha: f32,
        /// Beer-Lambert absorption coefficient inside, 1/m per channel.
        absorption: Spectrum,
    },
}

impl Material {
    /// Lambertian reflectance (zero for specular and glossy materials).
    #[inline]
    pub fn diffuse_albedo(&self) -> Spectrum {
        match *self {
            Material::Diffuse { albedo } => albedo,
            Material::Mixed { diffuse, .. } => diffuse,
            Material::Transmission {
                transmission, base, ..
            } => base * (1.0 - transmission),
            _ => Spectrum::ZERO,
        }
    }

    /// The albedo AOV's value seen from `cos_o` (shading cosine of the viewer): the
    /// Lambertian reflectance, a glossy BRDF's directional albedo, 1 for rough glass.
    pub fn albedo(&self, cos_o: f32) -> Spectrum {
        match *self {
            Material::Rough(b) => {
                let (d, s) = b.lobe_albedos(cos_o);
                d + s
            }
            Material::RoughGlass { .. } => Spectrum::ONE,
            m => m.diffuse_albedo(),
        }
    }

    /// True for mirror and glass: surfaces with only delta lobes, that never store photons.
    #[inline]
    pub fn is_specular(&self) -> bool {
        match *self {
            Material::Mirror { .. } | Material::Glass { .. } => true,
            Material::Transmission { transmission, .. } => transmission >= 1.0,
            _ => false,
        }
    }

    /// True for the interfaces of a closed solid that refract into it (glass, rough glass,
    /// a solid's partial transmission): the surfaces that bound a volume
    /// ([`crate::media::nested::Volumes::add_surface`]).
    #[inline]
    pub fn bounds_volume(&self) -> bool {
        match *self {
            Material::Glass { .. } | Material::RoughGlass { .. } => true,
            Material::Transmission { thin, .. } => !thin,
            _ => false,
        }
    }

    /// True for glossy (rough metal, rough dielectric layer, rough glass) materials: they
    /// store photons with their incident direction, and estimates weight each by f_r.
    #[inline]
    pub fn is_glossy(&self) -> bool {
        matches!(self, Material::Rough(_) | Material::RoughGlass { .. })
    }

    /// True for glossy materials narrow enough to count as specular in light paths (GGX
    /// α below `alpha_max`, [`LobeParams`]): rough metal with no diffuse part and rough
    /// glass. Caustic photons go on through them to the next diffuse surface (L (S|G)+ D in
    /// the caustic map) and gather rays go on through them by sampling their BSDF, instead
    /// of reading a sparse photon estimate under a peaked lobe.
    #[inline]
    pub fn glossy_specular(&self, alpha_max: f32) -> bool {
        match *self {
            Material::Rough(b) => b.metallic >= 1.0 && b.alpha < alpha_max,
            Material::RoughGlass { alpha, .. } => alpha < alpha_max,
            _ => false,
        }
    }

    /// True where camera paths go on by sampling the BSDF, with next-event estimation at
    /// the vertex, instead of ending at a visible point: rough glass (whose photon
    /// estimates through a narrow transmission lobe are too sparse to read) and the
    /// glossy-specular lobes ([`Self::glossy_specular`] below `alpha_max`).
    #[inline]
    pub fn continues_camera_paths(&self, alpha_max: f32) -> bool {
        self.transmits_glossy() || self.glossy_specular(alpha_max)
    }

    /// True for materials that transmit through a non-delta lobe (rough glass): photons
    /// from both sides of the surface count.
    #[inline]
    pub fn transmits_glossy(&self) -> bool {
        matches!(self, Material::RoughGlass { .. })
    }

    /// True for surfaces with a delta lobe (mirror, glass, a mixed surface's mirror part):
    /// what caustics are made of.
    #[inline]
    pub fn has_specular(&self) -> bool {
        match *self {
            Material::Diffuse { .. } | Material::Rough(_) | Material::RoughGlass { .. } => false,
            Material::Mixed { specular, .. } => specular.max_element() > 0.0,
            Material::Mirror { .. } | Material::Glass { .. } | Material::Transmission { .. } => true,
        }
    }

    /// The reflectances the photon pass's three-way roulette weighs at a hit seen from
    /// `wo` (shading normal `ns` turned to it): (diffuse, specular) = (ρ, 0) Lambertian,
    /// (d, s) mixed, (0, r) mirror, (0, 1) glass and rough glass (Fresnel picks the way
    /// on), and a glossy BRDF's lobes' directional albedos at wo.
    #[inline]
    pub fn roulette_reflectances(&self, wo: Vec3, ns: Vec3) -> (Spectrum, Spectrum) {
        match *self {
            Material::Diffuse { albedo } => (albedo, Spectrum::ZERO),
            Material::Mixed { diffuse, specular } => (diffuse, specular),
            Material::Mirror { reflectance } => (Spectrum::ZERO, reflectance),
            Material::Glass { .. } | Material::RoughGlass { .. } => (Spectrum::ZERO, Spectrum::ONE),
            Material::Transmission {
                transmission, base, ..
            } => (base * (1.0 - transmission), Spectrum::splat(transmission)),
            Material::Rough(b) => b.lobe_albedos(wo.dot(ns).clamp(0.0, 1.0)),
        }
    }

    /// f(wo, wi) of a glossy material in world space, 1/sr (zero for other materials):
    /// `ns` is the shading normal turned to the side of `wo`, `eta` the relative index
    /// η_t / η_i of the interface seen from that side (rough glass: [`crate::media::nested`]).
    #[inline]
    pub fn f_glossy(&self, wo: Vec3, wi: Vec3, ns: Vec3, eta: f32, mode: TransportMode) -> Spectrum {
        let frame = Frame::from_normal(ns);
        let (lo, li) = (frame.to_local(wo), frame.to_local(wi));
        match *self {
            Material::Rough(b) => b.f(lo, li),
            Material::RoughGlass { alpha, .. } => {
                Spectrum::splat(RoughDielectric { alpha, eta }.f(lo, li, mode))
            }
            _ => Spectrum::ZERO,
        }
    }

    /// Solid-angle pdf of [`Self::sample_glossy`] for `wi`, 1/sr.
    #[inline]
    pub fn pdf_glossy(&self, wo: Vec3, wi: Vec3, ns: Vec3, eta: f32) -> f32 {
        let frame = Frame::from_normal(ns);
        let (lo, li) = (frame.to_local(wo), frame.to_local(wi));
        match *self {
            Material::Rough(b) => b.pdf(lo, li),
            Material::RoughGlass { alpha, .. } => RoughDielectric { alpha, eta }.pdf(lo, li),
            _ => 0.0,
        }
    }

    /// Samples a glossy material with `u_lobe` and `u` in [0, 1): its whole BSDF for `lobe`
    /// `None` (both lobes of a glossy BRDF by their mixture, weight f |cos| / pdf), or one
    /// lobe for the photon pass's roulette (weight f_lobe |cos| / pdf_lobe); rough glass
    /// has one lobe, reflection or refraction by Fresnel with `u_lobe`. `None` for other
    /// materials, and where the direction falls on the wrong side of the geometric normal
    /// `ng`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn sample_glossy(
        &self,
        lobe: Option<GlossyLobe>,
        wo: Vec3,
        ns: Vec3,
        ng: Vec3,
        eta: f32,
        u_lobe: f32,
        u: glam::Vec2,
        mode: TransportMode,
    ) -> Option<GlossySample> {
        let frame = Frame::from_normal(ns);
        let lo = frame.to_local(wo);
        if lo.z <= 0.0 {
            return None;
        }
        let s = match (*self, lobe) {
            (Material::Rough(b), None) => b.sample(lo, u_lobe, u)?,
            (Material::Rough(b), Some(lobe)) => b.sample_lobe(lobe, lo, u)?,
            (Material::RoughGlass { alpha, .. }, _) => {
                RoughDielectric { alpha, eta }.sample(lo, u_lobe, u, mode)?
            }
            _ => return None,
        };
        Self::to_world(s, &frame, ng)
    }

    /// A local sample in world space, dropped if the geometric surface disagrees with the
    /// shading frame about its side.
    #[inline]
    fn to_world(s: GlossySample, frame: &Frame, ng: Vec3) -> Option<GlossySample> {
        let wi = frame.to_world(s.wi);
        ((wi.dot(ng) > 0.0) != s.transmitted).then_some(GlossySample { wi, ..s })
    }
}

/// A smooth dielectric interface's lobes seen from `wo` (see [`Material::specular_lobes`]),
/// each weight times `scale` and the refraction's times `tint` too: reflection and
/// refraction by the Fresnel split, or reflection alone past the critical angle.
#[inline]
fn dielectric_lobes(
    (wo, ns, ng): (Vec3, Vec3, Vec3),
    eta: f32,
    mode: TransportMode,
    scale: Spectrum,
    tint: Spectrum,
) -> SpecularLobes {
    let reflected = SpecularSample {
        wi: specular_reflection(wo, ns, ng),
        weight: scale,
        transmitted: false,
    };
    match refract(wo, ns, eta).filter(|t| t.dot(ng) < 0.0) {
        None => [Some((reflected, 1.0)), None],
        Some(t) => {
            let f = fresnel_dielectric(wo.dot(ns), eta);
            let transmitted = SpecularSample {
                wi: t,
                weight: scale
                    * tint
                    * match mode {
                        TransportMode::Radiance => 1.0 / (eta * eta),
                        TransportMode::Importance => 1.0,
                    },
                transmitted: true,
            };
            [Some((reflected, f)), Some((transmitted, 1.0 - f))]
        }
    }
}

/// One sampled direction of a mirror or glass (a delta lobe).
#[derive(Clone, Copy, Debug)]
pub struct SpecularSample {
    /// Unit direction of the scattered ray, away from the surface.
    pub wi: Vec3,
    /// Throughput factor of the sample: f · |cos| / (pdf · P(lobe)) per channel.
    pub weight: Spectrum,
    /// The ray crossed the interface (refraction) instead of reflecting.
    pub transmitted: bool,
}

/// The delta lobes of a mirror or glass at one vertex, each with the probability
/// [`Material::sample_specular`] picks it with: a caller follows one, or every lobe with its
/// sample's weight times that probability (the camera pass's split at the first glass hits).
pub type SpecularLobes = [Option<(SpecularSample, f32)>; 2];

impl Material {
    /// The delta lobes of a mirror or glass seen from `wo`, with `ns`/`ng` the shading and
    /// geometric normals turned to the side of `wo` and `eta` the relative index η_t / η_i
    /// of the interface seen from that side (glass: [`crate::media::nested::Volumes::crossing`]): reflection, then refraction with the
    /// Fresnel split as their probabilities. A refraction that the shading normal bends to
    /// the wrong side of the geometric surface, or total internal reflection, leaves
    /// reflection alone with probability 1; a mixed surface's mirror part is its one lobe
    /// (weight s: the choice between its parts is the caller's). `None` for diffuse
    /// materials. The one rule every pass uses for mirrors and glass.
    #[inline]
    pub fn specular_lobes(
        &self,
        wo: Vec3,
        ns: Vec3,
        ng: Vec3,
        eta: f32,
        mode: TransportMode,
    ) -> Option<SpecularLobes> {
        match *self {
            Material::Diffuse { .. } | Material::Rough(_) | Material::RoughGlass { .. } => None,
            Material::Mixed { specular, .. } => Some([
                Some((
                    SpecularSample {
                        wi: specular_reflection(wo, ns, ng),
                        weight: specular,
                        transmitted: false,
                    },
                    1.0,
                )),
                None,
            ]),
            Material::Mirror { reflectance } => Some([
                Some((
                    SpecularSample {
                        wi: specular_reflection(wo, ns, ng),
                        weight: reflectance,
                        transmitted: false,
                    },
                    1.0,
                )),
                None,
            ]),
            Material::Glass { .. } => Some(dielectric_lobes(
                (wo, ns, ng),
                eta,
                mode,
                Spectrum::ONE,
                Spectrum::ONE,
            )),
            Material::Transmission {
                ior,
                transmission,
                base,
                thin: true,
                ..
            } => {
                // One interface of index `ior` in air, passed straight through: Fresnel
                // reflection F, transmission 1 − F tinted by the base, no bending and no
                // radiance scaling (air on both sides).
                let t = Spectrum::splat(transmission);
                let reflected = SpecularSample {
                    wi: specular_reflection(wo, ns, ng),
                    weight: t,
                    transmitted: false,
                };
                let f = fresnel_dielectric(wo.dot(ns).abs(), ior);
                let through = SpecularSample {
                    wi: -wo,
                    weight: t * base,
                    transmitted: true,
                };
                Some([Some((reflected, f)), Some((through, 1.0 - f))])
            }
            Material::Transmission {
                transmission, base, ..
            } => Some(dielectric_lobes(
                (wo, ns, ng),
                eta,
                mode,
                Spectrum::splat(transmission),
                base,
            )),
        }
    }

    /// Samples one of [`Self::specular_lobes`] with `u` in [0, 1): reflection when
    /// `u` < its probability (the Fresnel reflectance for glass), else refraction. `None`
    /// for diffuse materials.
    #[inline]
    pub fn sample_specular(
        &self,
        wo: Vec3,
        ns: Vec3,
        ng: Vec3,
        eta: f32,
        u: f32,
        mode: TransportMode,
    ) -> Option<SpecularSample> {
        match self.specular_lobes(wo, ns, ng, eta, mode)? {
            [Some((r, p)), Some((t, _))] => Some(if u < p { r } else { t }),
            [Some((r, _)), None] => Some(r),
            _ => None,
        }
    }
}
