//! Stage `Bounce`: photon paths through the scene with Russian roulette.
//!
//! Reads: [`PhotonRays<M>`], [`SceneGeometry`], [`RenderSettings`]. Writes:
//! [`StoredPhotons<M>`]. Cost: ~3 ray segments per global photon path.
//!
//! At every hit Russian roulette chooses diffuse reflection, specular reflection or
//! transmission, or absorption, with the chromatic probabilities of Jensen's book:
//! P_d = max(d_r Φ_r, d_g Φ_g, d_b Φ_b) / max(Φ_r, Φ_g, Φ_b), likewise P_s, for ξ in [0, 1):
//! ξ < P_d diffuse, P_d <= ξ < P_d + P_s specular, else absorbed; the surviving power is
//! rescaled by d / P_d (or s / P_s), so the expected power is unchanged.
//! Photons are stored only at diffuse hits: the global map stores every diffuse hit,
//! direct photons included; the caustic map stores the first diffuse hit of an L S+ D path
//! and ends it there. Paths longer than `max_depth` segments end (trapped photons, e.g.
//! total internal reflection forever, cannot loop).

use std::time::Instant;

use bevy_ecs::prelude::*;
use glam::Vec3;
use rayon::prelude::*;

use crate::Spectrum;
use crate::bsdf::{Material, fresnel_dielectric, reflect, refract};
use crate::geometry::SceneGeometry;
use crate::math::Frame;
use crate::photon::{MapKind, PhotonRays, StoredPhotons, flags};
use crate::report::{Progress, RenderStats, StageTimes};
use crate::rng::{Domain, Rng};
use crate::sampling::cosine_hemisphere;
use crate::settings::RenderSettings;

/// Photons per work item; fixed, so the result does not depend on the thread count.
const CHUNK: usize = 4096;

/// A Russian-roulette rule: the probability that a photon of power `phi` takes a lobe of
/// reflectance `r`. Implement it to try a new bounce rule without touching the tracer.
pub trait InteractionRule: Send + Sync + 'static {
    /// Name for reports.
    const NAME: &'static str;

    /// Survival probability of the lobe, in [0, 1].
    fn probability(r: Spectrum, phi: Spectrum) -> f32;

    /// Russian roulette over one lobe with uniform `xi` in [0, 1): the scattered power
    /// Φ r / P if `xi < P`, or `None` if the photon is absorbed. Unbiased for any P > 0
    /// wherever r > 0.
    #[inline]
    fn roulette(r: Spectrum, phi: Spectrum, xi: f32) -> Option<Spectrum> {
        let p = Self::probability(r, phi);
        (xi < p).then(|| phi * r / p)
    }
}

/// Jensen's chromatic rule: P = max(r_r Φ_r, r_g Φ_g, r_b Φ_b) / max(Φ_r, Φ_g, Φ_b).
pub struct MaxPower;
impl InteractionRule for MaxPower {
    const NAME: &'static str = "max";
    #[inline]
    fn probability(r: Spectrum, phi: Spectrum) -> f32 {
        let m = phi.max_element();
        if m > 0.0 {
            ((r * phi).max_element() / m).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// The total-power rule: P = (r_r Φ_r + r_g Φ_g + r_b Φ_b) / (Φ_r + Φ_g + Φ_b).
pub struct TotalPower;
impl InteractionRule for TotalPower {
    const NAME: &'static str = "total";
    #[inline]
    fn probability(r: Spectrum, phi: Spectrum) -> f32 {
        let m = phi.element_sum();
        if m > 0.0 {
            ((r * phi).element_sum() / m).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// Traces the photons of map `M` with interaction rule `R` and stores them.
pub fn trace_photon_bounces<M: MapKind, R: InteractionRule>(
    rays: Res<PhotonRays<M>>,
    geom: Res<SceneGeometry>,
    settings: Res<RenderSettings>,
    progress: Res<Progress>,
    mut stats: ResMut<RenderStats>,
    mut times: ResMut<StageTimes>,
    mut commands: Commands,
) {
    let start = Instant::now();
    let domain = if M::CAUSTIC_PATHS_ONLY {
        Domain::CausticPhotons
    } else {
        Domain::GlobalPhotons
    };
    let bar = progress.bar(rays.len() as u64, &format!("{} photons", M::NAME));
    let chunks: Vec<(StoredPhotons<M>, u64)> = (0..rays.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = StoredPhotons::<M>::default();
            let mut segments = 0;
            let range = c * CHUNK..((c + 1) * CHUNK).min(rays.len());
            for i in range.clone() {
                let mut rng = Rng::new(settings.seed, domain, i as u64);
                segments += trace_path::<M, R>(
                    &geom,
                    rays.origin[i],
                    rays.dir[i],
                    rays.power[i],
                    settings.max_depth,
                    &mut rng,
                    &mut out,
                );
            }
            bar.inc(range.len() as u64);
            (out, segments)
        })
        .collect();
    bar.finish_and_clear();
    let mut stored = StoredPhotons::<M>::default();
    let mut segments = 0;
    for (mut part, s) in chunks {
        stored.append(&mut part);
        segments += s;
    }
    stats.stored.push((M::NAME.to_string(), stored.len() as u64));
    stats.photon_segments.push((M::NAME.to_string(), segments));
    commands.insert_resource(stored);
    times.record(&format!("trace_{}_photons", M::NAME), start.elapsed());
}

/// One photon path; returns the number of segments traced.
fn trace_path<M: MapKind, R: InteractionRule>(
    geom: &SceneGeometry,
    mut o: Vec3,
    mut d: Vec3,
    mut phi: Spectrum,
    max_depth: u32,
    rng: &mut Rng,
    out: &mut StoredPhotons<M>,
) -> u64 {
    let mut specular_bounces = 0u32;
    let mut diffuse_bounces = 0u32;
    for depth in 0..max_depth {
        let Some(hit) = geom.intersect(o, d, f32::INFINITY) else {
            return depth as u64 + 1;
        };
        let sp = geom.surface_point(&hit);
        let material = geom.record(&sp).material;
        // Orient the frame to the side the photon arrives from.
        let wo = -d;
        let (ng, ns) = if wo.dot(sp.ng) >= 0.0 {
            (sp.ng, sp.ns)
        } else {
            (-sp.ng, -sp.ns)
        };
        let xi = rng.uniform();
        match material {
            Material::Diffuse { albedo } => {
                if M::CAUSTIC_PATHS_ONLY {
                    if specular_bounces > 0 && diffuse_bounces == 0 {
                        out.push(sp.p, phi, wo, ns, flags::CAUSTIC);
                    }
                    return depth as u64 + 1;
                }
                let flag = if depth == 0 {
                    flags::DIRECT
                } else if diffuse_bounces == 0 {
                    flags::CAUSTIC
                } else {
                    0
                };
                out.push(sp.p, phi, wo, ns, flag);
                let Some(scattered) = R::roulette(albedo, phi, xi) else {
                    return depth as u64 + 1;
                };
                phi = scattered;
                let mut wi = Frame::from_normal(ns).to_world(cosine_hemisphere(rng.uniform2()));
                if wi.dot(ng) <= 0.0 {
                    wi = Frame::from_normal(ng).to_world(cosine_hemisphere(rng.uniform2()));
                }
                o = sp.spawn(wi);
                d = wi;
                diffuse_bounces += 1;
            }
            Material::Mirror { reflectance } => {
                let Some(scattered) = R::roulette(reflectance, phi, xi) else {
                    return depth as u64 + 1;
                };
                phi = scattered;
                let mut wi = reflect(wo, ns);
                if wi.dot(ng) <= 0.0 {
                    wi = reflect(wo, ng);
                }
                o = sp.spawn(wi);
                d = wi;
                specular_bounces += 1;
            }
            Material::Glass { ior } => {
                // s = 1 (no absorption): P_s = 1, the power is unchanged; Fresnel picks the lobe.
                let entering = wo.dot(sp.ng) >= 0.0;
                let eta = if entering { ior } else { 1.0 / ior };
                let f = fresnel_dielectric(wo.dot(ns), eta);
                let wi = match refract(wo, ns, eta) {
                    Some(t) if xi >= f => t,
                    _ => reflect(wo, ns),
                };
                o = sp.spawn(wi);
                d = wi;
                specular_bounces += 1;
            }
        }
    }
    max_depth as u64
}
