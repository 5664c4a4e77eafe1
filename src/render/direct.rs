//! Direct light at a surface point: shadow rays to every emitter, the one term of the
//! render computed without photons (path class L D, and L G at a camera path's glossy
//! vertex, weighted against the path's continuation).

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::{Origin, SceneGeometry};
use crate::lights::emitter::{Emitter, LightSet};
use crate::media::medium::Medium;
use crate::media::nested::MediumStack;
use crate::util::sampler::PointSource;
use crate::util::sampling::power_heuristic;
use crate::util::spectral::Wavelength;

/// Irradiance (W/m²) at the surface point `o` (geometric normal `ng`, shading normal `ns`,
/// both on the lit side) from every emitter, by shadow rays: one per point light, spot
/// and sun, `shadow_rays` per area light and for the environment (soft shadows; the
/// environment's by [`crate::lights::environment::EnvironmentMap::sample_towards`]), each attenuated by the media it
/// crosses from the volumes of `stack` on (`outside`: the scene's medium), through null
/// interfaces ([`SceneGeometry::transmittance`]). A Lambertian surface of albedo ρ
/// reflects ρ/π times it. Shadow ray j of light e samples the light at `points`' point j
/// of stream e.
pub fn direct_irradiance(
    geom: &SceneGeometry,
    lights: &LightSet,
    medium: (&MediumStack, Option<&Medium>),
    shadow_rays: u32,
    at: (Origin, Vec3, Vec3),
    points: &mut impl PointSource,
) -> Spectrum {
    direct_reflected(
        geom,
        lights,
        medium,
        shadow_rays,
        at,
        points,
        |_| Spectrum::ONE,
        Companion::None,
    )
}

/// A glossy point's BSDF sampling, the strategy shadow rays share its light with
/// ([`Companion`]).
pub struct BsdfSampling<'a> {
    /// A direction from a lobe uniform and two more (`None`: no sample).
    pub sample: &'a dyn Fn(f32, glam::Vec2) -> Option<Vec3>,
    /// Its solid-angle density, 1/sr, times the samples taken ([`Companion::Continued`]:
    /// the branches a camera path splits into there).
    pub pdf: &'a dyn Fn(Vec3) -> f32,
}

/// Stream bit of the lobe uniforms of [`BsdfSampling`] (beside each emitter's stream).
const COMPANION_STREAM: u32 = 1 << 31;

/// How shadow rays share a point's reflected direct light with its BSDF sampling.
pub enum Companion<'a> {
    /// Shadow rays alone; the environment's drawn about `ns`'s cosine (a Lambertian point).
    None,
    /// Shadow rays alone; the environment's drawn from a one-sample mixture with the
    /// BSDF's sampling ([`crate::lights::environment::EnvironmentMap::sample_mixed`]).
    Mixture(&'a BsdfSampling<'a>),
    /// The camera path goes on from the point by samples of this BSDF sampling, which add
    /// the emission they meet weighted against the shadow rays: each shadow ray to an area
    /// light or the environment is weighted by the power heuristic against them
    /// ([`crate::util::sampling::power_heuristic`], the light's `shadow_rays` samples
    /// against the density [`BsdfSampling::pdf`] gives, which counts the samples). With
    /// the volumes past a transmitting surface (rough glass), shadow rays sample the far
    /// side too, from there.
    Continued(&'a BsdfSampling<'a>, Option<&'a MediumStack>),
}

/// Radiance (W/(m² sr)) reflected by the surface point `o` from every emitter's direct
/// light, by the shadow rays of [`direct_irradiance`], each weighted by the BRDF `f(ωi)`
/// (1/sr) towards the viewer: Σ f L cos / pdf, shared with the point's BSDF sampling as
/// `companion` says ([`Companion`]). Light from behind the surface is sampled only where
/// the companion passes the volumes there (rough glass on a camera path).
#[allow(clippy::too_many_arguments)]
pub fn direct_reflected(
    geom: &SceneGeometry,
    lights: &LightSet,
    (stack, outside): (&MediumStack, Option<&Medium>),
    shadow_rays: u32,
    (o, ng, ns): (Origin, Vec3, Vec3),
    points: &mut impl PointSource,
    f: impl Fn(Vec3) -> Spectrum,
    companion: Companion,
) -> Spectrum {
    let mut e = Spectrum::ZERO;
    for (stream, emitter) in lights.emitters.iter().enumerate() {
        let m = if matches!(emitter, Emitter::Area(_) | Emitter::Environment(_)) {
            shadow_rays.max(1)
        } else {
            1
        };
        for j in 0..m {
            let u = points.point(stream as u32, j, m);
            let ls = match (emitter, &companion) {
                // The sky: its distribution mixed with the point's BSDF sampling (the
                // cosine about ns at a Lambertian point).
                (Emitter::Environment(env), Companion::Mixture(b)) => {
                    let lobe = points.point(stream as u32 | COMPANION_STREAM, j, m).x;
                    env.sample_mixed(u, |v| (b.sample)(lobe, v), b.pdf)
                        .and_then(crate::lights::emitter::LightSample::from_environment)
                }
                (Emitter::Environment(env), Companion::None) => env
                    .sample_towards(ns, u)
                    .and_then(crate::lights::emitter::LightSample::from_environment),
                _ => emitter.sample_li(geom, o.p, u),
            };
            let Some(ls) = ls else {
                continue;
            };
            // The viewer's side, or the far side of a transmitting surface.
            let (cos, side, volumes) = match companion {
                Companion::Continued(_, Some(beyond)) if ng.dot(ls.wi) < 0.0 => (-ns.dot(ls.wi), -ng, beyond),
                _ => (ns.dot(ls.wi), ng, stack),
            };
            if cos <= 0.0 || side.dot(ls.wi) <= 0.0 {
                continue;
            }
            let mis = match companion {
                Companion::Continued(b, _) => power_heuristic(m as f32 * ls.pdf, (b.pdf)(ls.wi)),
                _ => 1.0,
            };
            let origin = geom.spawn(o, side, ls.wi);
            let t = geom.transmittance((origin, ls.wi, ls.dist), volumes, outside, Wavelength::Rgb);
            if t.max_element() > 0.0 {
                e += t * ls.li_over_pdf * f(ls.wi) * (cos * mis / m as f32);
            }
        }
    }
    e
}

/// [`direct_reflected`] at a point of glossy material `m` seen from `wo` (relative index
/// `eta`), f its BSDF and its BSDF sampling the companion: `continued` `None` at a
/// visible point ([`Companion::Mixture`]), or the `n` samples a camera path goes on from
/// the point by and the volumes past rough glass ([`Companion::Continued`]).
#[allow(clippy::too_many_arguments)]
pub fn glossy_reflected(
    geom: &SceneGeometry,
    lights: &LightSet,
    medium: (&MediumStack, Option<&Medium>),
    shadow_rays: u32,
    (o, ng, ns): (Origin, Vec3, Vec3),
    (m, wo, eta): (crate::materials::bsdf::Material, Vec3, f32),
    points: &mut impl PointSource,
    continued: Option<(u32, Option<&MediumStack>)>,
) -> Spectrum {
    let mode = crate::materials::optics::TransportMode::Radiance;
    let f = |wi| m.f_glossy(wo, wi, ns, eta, mode);
    let sample = |lobe: f32, u: glam::Vec2| {
        m.sample_glossy(None, wo, ns, ng, eta, lobe, u, mode)
            .map(|s| s.wi)
    };
    let n = continued.map_or(1, |c| c.0) as f32;
    let pdf = |wi| n * m.pdf_glossy(wo, wi, ns, eta);
    let bsdf = BsdfSampling {
        sample: &sample,
        pdf: &pdf,
    };
    let companion = match continued {
        Some((_, beyond)) => Companion::Continued(&bsdf, beyond),
        None => Companion::Mixture(&bsdf),
    };
    direct_reflected(
        geom,
        lights,
        medium,
        shadow_rays,
        (o, ng, ns),
        points,
        f,
        companion,
    )
}
