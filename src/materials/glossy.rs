//! Glossy scattering: the glTF metallic-roughness BRDF (glTF 2.0 Appendix B with
//! `KHR_materials_specular` and `KHR_materials_ior`) and the rough dielectric BSDF of
//! Walter et al. 2007, both on the GGX distribution of [`crate::materials::microfacet`] and sampled by
//! its visible normals. Directions are local (shading normal +Z), point away from the
//! surface, and `wo` lies on the +Z side (the caller turns the frame to it).
//!
//! The metallic-roughness BRDF, with g = (1 − |wo·h|)⁵ and h the half vector:
//!
//! f = (1 − m)(1 − max F_d) ρ/π + D G2 / (4 cos θ_o cos θ_i) · (m F_m + (1 − m) F_d),
//! F_m = ρ + (1 − ρ) g (the metal), F_d = F0 + (F90 − F0) g (the dielectric layer),
//!
//! ρ the base colour, m metallic, F0 = min(((η − 1)/(η + 1))² · specularColor, 1) ·
//! specular and F90 = specular. Its two lobes, the diffuse (first term) and the specular
//! (second), are what the photon pass's three-way roulette chooses between, with
//! probabilities from their directional albedos ([`MetalRough::lobe_albedos`], tabulated).

use std::f32::consts::PI;
use std::sync::OnceLock;

use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::materials::microfacet::{Ggx, schlick_weight};
use crate::materials::optics::{TransportMode, fresnel_dielectric, reflect, refract};
use crate::util::sampling::cosine_hemisphere;

/// Roughness (glTF's, α = roughness²) at or below which a surface is taken as perfectly
/// smooth: the exact specular path (mirror, glass, the caustic map) instead of a GGX lobe
/// too narrow for photon density estimation.
pub const SMOOTH_ROUGHNESS: f32 = 0.02;

/// Smallest α a lobe is evaluated with (keeps D finite in f32).
const MIN_ALPHA: f32 = 1e-4;

/// The glTF metallic-roughness BRDF with a GGX specular lobe (reflection on the side of
/// the shading normal the viewer is on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetalRough {
    /// Base colour ρ, linear, in [0, 1] per channel.
    pub base: Spectrum,
    /// Metallic m in [0, 1].
    pub metallic: f32,
    /// GGX width α = roughness², in (0, 1].
    pub alpha: f32,
    /// The dielectric layer's normal-incidence reflectance F0 (ior, specular colour and
    /// factor folded in), in [0, 1] per channel.
    pub f0: Spectrum,
    /// The dielectric layer's grazing reflectance F90 (the specular factor), in [0, 1].
    pub f90: f32,
}

/// Which of a glossy surface's lobes a sample took.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlossyLobe {
    /// The Lambertian base under the dielectric layer.
    Diffuse,
    /// The GGX lobe (reflection, or for a rough dielectric reflection and transmission).
    Specular,
}

/// A sampled direction of a glossy surface.
#[derive(Clone, Copy, Debug)]
pub struct GlossySample {
    /// Local direction of the scattered ray.
    pub wi: Vec3,
    /// f · |cos θ_i| / pdf per channel.
    pub weight: Spectrum,
    /// Solid-angle pdf of `wi`, 1/sr.
    pub pdf: f32,
    /// The ray crossed the interface.
    pub transmitted: bool,
}

impl MetalRough {
    fn ggx(&self) -> Ggx {
        Ggx {
            alpha: self.alpha.max(MIN_ALPHA),
        }
    }

    /// The specular lobe's Fresnel factor m F_m + (1 − m) F_d and the diffuse lobe's
    /// weight (1 − m)(1 − max F_d) at |wo·h| = `cos_h` (`KHR_materials_specular` takes the
    /// largest channel of the layer's Fresnel for the base, so a coloured specular layer
    /// does not tint the diffuse light).
    #[inline]
    fn fresnel(&self, cos_h: f32) -> (Spectrum, Spectrum) {
        let g = schlick_weight(cos_h);
        let metal = self.base + (Spectrum::ONE - self.base) * g;
        let dielectric = self.f0 + (Spectrum::splat(self.f90) - self.f0) * g;
        let m = self.metallic;
        (
            metal * m + dielectric * (1.0 - m),
            Spectrum::splat((1.0 - dielectric.max_element()) * (1.0 - m)),
        )
    }

    /// f(wo, wi) of one lobe, 1/sr (zero unless both directions are above the surface).
    #[inline]
    pub fn f_lobe(&self, lobe: GlossyLobe, wo: Vec3, wi: Vec3) -> Spectrum {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Spectrum::ZERO;
        }
        let h = (wo + wi).normalize();
        let (spec, diff) = self.fresnel(wo.dot(h));
        match lobe {
            GlossyLobe::Diffuse => diff * self.base / PI,
            GlossyLobe::Specular => {
                let g = self.ggx();
                spec * (g.d(h) * g.g2(wo, wi) / (4.0 * wo.z * wi.z))
            }
        }
    }

    /// f(wo, wi), both lobes, 1/sr.
    #[inline]
    pub fn f(&self, wo: Vec3, wi: Vec3) -> Spectrum {
        self.f_lobe(GlossyLobe::Diffuse, wo, wi) + self.f_lobe(GlossyLobe::Specular, wo, wi)
    }

    /// Directional albedos ∫ f_lobe cos θ_i dω_i of the diffuse and the specular lobe seen
    /// from `cos_o` (tabulated over cos θ_o and roughness; the Fresnel factors enter
    /// linearly, so two GGX tables serve every colour).
    pub fn lobe_albedos(&self, cos_o: f32) -> (Spectrum, Spectrum) {
        let t = AlbedoTables::get();
        let (ea, eb) = t.specular(cos_o, self.alpha.sqrt());
        let gd = t.diffuse(cos_o);
        let m = self.metallic;
        let metal = self.base * ea + Spectrum::splat(eb);
        let dielectric = self.f0 * ea + Spectrum::splat(self.f90 * eb);
        let spec = metal * m + dielectric * (1.0 - m);
        // max over channels of F0 + (F90 − F0) g is max F0 + (F90 − max F0) g (F90 is grey).
        let f0 = self.f0.max_element();
        let diff = self.base * ((1.0 - m) * (1.0 - f0 - (self.f90 - f0) * gd));
        (diff.max(Spectrum::ZERO), spec)
    }

    /// Samples `lobe` alone: cosine-weighted for the diffuse lobe, the visible normals for
    /// the specular one. The weight is f_lobe |cos| / pdf_lobe. `None` where the sample
    /// carries nothing (a reflection below the surface).
    #[inline]
    pub fn sample_lobe(&self, lobe: GlossyLobe, wo: Vec3, u: Vec2) -> Option<GlossySample> {
        match lobe {
            GlossyLobe::Diffuse => {
                let wi = cosine_hemisphere(u);
                if wi.z <= 0.0 {
                    return None;
                }
                let h = (wo + wi).normalize();
                let (_, diff) = self.fresnel(wo.dot(h));
                Some(GlossySample {
                    wi,
                    weight: diff * self.base,
                    pdf: wi.z / PI,
                    transmitted: false,
                })
            }
            GlossyLobe::Specular => {
                let g = self.ggx();
                let h = g.sample_visible(wo, u);
                let wi = reflect(wo, h);
                if wi.z <= 0.0 {
                    return None;
                }
                let (spec, _) = self.fresnel(wo.dot(h));
                Some(GlossySample {
                    wi,
                    weight: spec * (g.g2(wo, wi) / g.g1(wo)),
                    pdf: g.d_visible(wo, h) / (4.0 * wo.dot(h)),
                    transmitted: false,
                })
            }
        }
    }

    /// Solid-angle pdf of [`Self::sample_lobe`] for `lobe`, 1/sr.
    #[inline]
    pub fn pdf_lobe(&self, lobe: GlossyLobe, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match lobe {
            GlossyLobe::Diffuse => wi.z / PI,
            GlossyLobe::Specular => {
                let h = (wo + wi).normalize();
                self.ggx().d_visible(wo, h) / (4.0 * wo.dot(h))
            }
        }
    }

    /// The probability that [`Self::sample`] takes the specular lobe: its share of the two
    /// lobes' largest albedo channels.
    #[inline]
    pub fn specular_probability(&self, cos_o: f32) -> f32 {
        let (d, s) = self.lobe_albedos(cos_o);
        let (d, s) = (d.max_element(), s.max_element());
        if d + s > 0.0 { s / (d + s) } else { 0.5 }
    }

    /// Samples the whole BRDF: a lobe with [`Self::specular_probability`] (`u_lobe`), then
    /// its direction, weighted by f |cos| / pdf with the pdf of the mixture (one-sample MIS
    /// over the lobes, the balance heuristic).
    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<GlossySample> {
        let ps = self.specular_probability(wo.z);
        let lobe = if u_lobe < ps {
            GlossyLobe::Specular
        } else {
            GlossyLobe::Diffuse
        };
        let s = self.sample_lobe(lobe, wo, u)?;
        let pdf = self.pdf_mixture(wo, s.wi, ps);
        (pdf > 0.0).then(|| GlossySample {
            weight: self.f(wo, s.wi) * (s.wi.z / pdf),
            pdf,
            ..s
        })
    }

    /// Solid-angle pdf of [`Self::sample`], 1/sr.
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.pdf_mixture(wo, wi, self.specular_probability(wo.z))
    }

    #[inline]
    fn pdf_mixture(&self, wo: Vec3, wi: Vec3, ps: f32) -> f32 {
        ps * self.pdf_lobe(GlossyLobe::Specular, wo, wi)
            + (1.0 - ps) * self.pdf_lobe(GlossyLobe::Diffuse, wo, wi)
    }
}

/// The rough dielectric interface of Walter et al. 2007 (pbrt-v4's `DielectricBxDF`): GGX
/// microfacets, each a smooth interface with the exact unpolarised Fresnel reflectance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughDielectric {
    /// GGX width α = roughness², in (0, 1].
    pub alpha: f32,
    /// η_t / η_i for a ray crossing from the side of `wo` (the +Z side).
    pub eta: f32,
}

impl RoughDielectric {
    fn ggx(&self) -> Ggx {
        Ggx {
            alpha: self.alpha.max(MIN_ALPHA),
        }
    }

    /// The microfacet normal joining `wo` and `wi` (+Z side) and whether `wi` is a
    /// transmission; `None` for configurations no microfacet produces.
    #[inline]
    fn half(&self, wo: Vec3, wi: Vec3) -> Option<(Vec3, bool)> {
        if wo.z <= 0.0 || wi.z == 0.0 {
            return None;
        }
        let transmitted = wi.z < 0.0;
        let h = if transmitted { wo + wi * self.eta } else { wo + wi };
        if h.length_squared() == 0.0 {
            return None;
        }
        let h = h.normalize();
        let h = if h.z < 0.0 { -h } else { h };
        // Both directions on the microfacet's proper sides.
        if wo.dot(h) <= 0.0 || (wi.dot(h) * wi.z) <= 0.0 {
            return None;
        }
        Some((h, transmitted))
    }

    /// f(wo, wi), 1/sr: reflection D G2 F / (4 cos θ_o cos θ_i), transmission
    /// D G2 (1 − F) |wi·h| |wo·h| / (|cos θ_i| cos θ_o (wi·h + wo·h/η)²), divided by η² in
    /// radiance mode.
    #[inline]
    pub fn f(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        let Some((h, transmitted)) = self.half(wo, wi) else {
            return 0.0;
        };
        let g = self.ggx();
        let fr = fresnel_dielectric(wo.dot(h), self.eta);
        if !transmitted {
            return g.d(h) * g.g2(wo, wi) * fr / (4.0 * wo.z * wi.z);
        }
        let denom = (wi.dot(h) + wo.dot(h) / self.eta).powi(2);
        let ft = g.d(h) * g.g2(wo, wi) * (1.0 - fr) * (wi.dot(h) * wo.dot(h) / (wi.z * wo.z * denom)).abs();
        match mode {
            TransportMode::Radiance => ft / (self.eta * self.eta),
            TransportMode::Importance => ft,
        }
    }

    /// Solid-angle pdf of [`Self::sample`], 1/sr.
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some((h, transmitted)) = self.half(wo, wi) else {
            return 0.0;
        };
        let g = self.ggx();
        let fr = fresnel_dielectric(wo.dot(h), self.eta);
        if !transmitted {
            g.d_visible(wo, h) / (4.0 * wo.dot(h)) * fr
        } else {
            let denom = (wi.dot(h) + wo.dot(h) / self.eta).powi(2);
            g.d_visible(wo, h) * wi.dot(h).abs() / denom * (1.0 - fr)
        }
    }

    /// A visible normal for `u`, then reflection with probability F(wo·h) (`u_lobe`), else
    /// refraction through it; weight G2/G1 (over η² for a refraction in radiance mode).
    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<GlossySample> {
        let g = self.ggx();
        let h = g.sample_visible(wo, u);
        let fr = fresnel_dielectric(wo.dot(h), self.eta);
        let (wi, transmitted) = if u_lobe < fr {
            (reflect(wo, h), false)
        } else {
            (refract(wo, h, self.eta)?, true)
        };
        if (wi.z > 0.0) == transmitted || wi.z == 0.0 {
            return None;
        }
        let mut weight = g.g2(wo, wi) / g.g1(wo);
        if transmitted && mode == TransportMode::Radiance {
            weight /= self.eta * self.eta;
        }
        Some(GlossySample {
            wi,
            weight: Spectrum::splat(weight),
            pdf: self.pdf(wo, wi),
            transmitted,
        })
    }
}

/// Directional-albedo tables of the GGX lobe with Schlick's Fresnel, over cos θ_o and
/// roughness: E_a = ∫ D G2 / (4 cos θ_o cos θ_i) (1 − g) cos θ_i dω_i and E_b the same
/// with g, so a lobe with F = F0 + (F90 − F0) g has albedo F0 E_a + F90 E_b; and the
/// diffuse weight's G_d(cos θ_o) = ∫ g cos θ_i / π dω_i.
struct AlbedoTables {
    spec: Vec<(f32, f32)>,
    diffuse: Vec<f32>,
}

/// Nodes per axis of the tables.
const TABLE_N: usize = 32;
/// Stratified samples per axis for each node.
const TABLE_SAMPLES: usize = 32;

impl AlbedoTables {
    fn get() -> &'static AlbedoTables {
        static TABLES: OnceLock<AlbedoTables> = OnceLock::new();
        TABLES.get_or_init(Self::compute)
    }

    /// cos θ_o of node `i`: squared spacing, dense at grazing angles where the albedo
    /// bends most (bilinear on an even spacing was 11% off at cos 0.02, roughness 0.14).
    fn node_cos(i: usize) -> f32 {
        (i as f32 / (TABLE_N - 1) as f32).powi(2).max(1e-4)
    }

    fn compute() -> Self {
        let strata = |j: usize| {
            Vec2::new(
                ((j % TABLE_SAMPLES) as f32 + 0.5) / TABLE_SAMPLES as f32,
                ((j / TABLE_SAMPLES) as f32 + 0.5) / TABLE_SAMPLES as f32,
            )
        };
        let n = TABLE_SAMPLES * TABLE_SAMPLES;
        let mut spec = Vec::with_capacity(TABLE_N * TABLE_N);
        let mut diffuse = Vec::with_capacity(TABLE_N);
        for i in 0..TABLE_N {
            let c = Self::node_cos(i);
            let wo = Vec3::new((1.0 - c * c).sqrt(), 0.0, c);
            let mut gd = 0.0f64;
            for j in 0..n {
                let wi = cosine_hemisphere(strata(j));
                gd += schlick_weight(wo.dot((wo + wi).normalize())) as f64;
            }
            diffuse.push((gd / n as f64) as f32);
            for r in 0..TABLE_N {
                let rough = r as f32 / (TABLE_N - 1) as f32;
                let g = Ggx {
                    alpha: (rough * rough).max(MIN_ALPHA),
                };
                let (mut ea, mut eb) = (0.0f64, 0.0f64);
                for j in 0..n {
                    let h = g.sample_visible(wo, strata(j));
                    let wi = reflect(wo, h);
                    if wi.z <= 0.0 {
                        continue;
                    }
                    let w = (g.g2(wo, wi) / g.g1(wo)) as f64;
                    let s = schlick_weight(wo.dot(h)) as f64;
                    ea += w * (1.0 - s);
                    eb += w * s;
                }
                spec.push(((ea / n as f64) as f32, (eb / n as f64) as f32));
            }
        }
        AlbedoTables { spec, diffuse }
    }

    /// Fractional node index of `x` in [0, 1].
    fn locate(x: f32) -> (usize, f32) {
        let f = x.clamp(0.0, 1.0) * (TABLE_N - 1) as f32;
        let i = (f as usize).min(TABLE_N - 2);
        (i, f - i as f32)
    }

    /// (E_a, E_b) at cos θ_o and roughness, bilinear.
    fn specular(&self, cos_o: f32, rough: f32) -> (f32, f32) {
        let (i, fi) = Self::locate(cos_o.max(0.0).sqrt());
        let (j, fj) = Self::locate(rough);
        let at = |i: usize, j: usize| self.spec[i * TABLE_N + j];
        let lerp = |a: (f32, f32), b: (f32, f32), t: f32| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        lerp(
            lerp(at(i, j), at(i, j + 1), fj),
            lerp(at(i + 1, j), at(i + 1, j + 1), fj),
            fi,
        )
    }

    /// G_d at cos θ_o, linear.
    fn diffuse(&self, cos_o: f32) -> f32 {
        let (i, f) = Self::locate(cos_o.max(0.0).sqrt());
        self.diffuse[i] + (self.diffuse[i + 1] - self.diffuse[i]) * f
    }
}
