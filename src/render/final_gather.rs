//! Final gathering (Jensen 1996): the indirect diffuse light at a visible point, from
//! cosine-distributed gather rays (at a glossy point, rays sampled from its BSDF) whose
//! first diffuse hit returns the global map's estimate ρ'/π E_g there (at a glossy hit,
//! Σ f_r Φ / πr²) (the map holds that point's complete incident light, direct
//! photons included), or the precomputed irradiance of the nearest radiance photon
//! (Christensen 1999). Gather rays follow mirrors and glass by the shared specular rule,
//! and glossy-specular lobes ([`crate::materials::bsdf::Material::glossy_specular`]) by
//! sampling their BSDF; emitters and caustic paths they see add nothing (shadow rays and the caustic map hold
//! those paths). A gather ray crossing a dispersive interface takes one wavelength there
//! and returns the film RGB of what it finds past it ([`crate::util::spectral`]).

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::{Origin, SceneGeometry};
use crate::materials::optics::TransportMode;
use crate::media::medium::Medium;
use crate::media::nested::MediumStack;
use crate::photon::estimate::{
    Estimate, Filter, GlossyPoint, cached_irradiance, glossy_radiance, irradiance,
};
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::Search;
use crate::photon::store::{Global, Irradiance};
use crate::util::math::Frame;
use crate::util::rng::Rng;
use crate::util::sampler::PointSource;
use crate::util::sampling::cosine_hemisphere;
use crate::util::spectral::Wavelength;

/// Specular bounces a final-gather ray follows before it gives up. 64, not 8: through a
/// rough glass sphere 8 lost 18% of the indirect layer (rays caught by total internal
/// reflection past the microfacets' spread); a roulette would be the principled bound.
pub const GATHER_SPECULAR_DEPTH: u32 = 64;

/// What final gathering reads.
pub struct FinalGather<'a> {
    /// Triangles and BVH.
    pub geom: &'a SceneGeometry,
    /// The global map.
    pub global: &'a PhotonMap<Global>,
    /// Precomputed irradiance at radiance photons, if built.
    pub irradiance: Option<&'a PhotonMap<Irradiance>>,
    /// The medium outside every volume, if simulated (media only attenuate gather rays).
    pub medium: Option<&'a Medium>,
    /// Which photons the global estimate counts (its radius also bounds the lookup of
    /// precomputed irradiance).
    pub search: Search,
    /// Photons the global estimate counts, of those found.
    pub estimate: Estimate,
    /// Gather rays take one wavelength at dispersive interfaces (the dispersion effect).
    pub spectral: bool,
    /// How they pick it.
    pub wavelengths: crate::util::spectral::WavelengthSampling,
    /// The diffusion volumes' irradiance samples, if built (the translucency effect).
    pub subsurface: Option<&'a crate::render::subsurface::Subsurface>,
    /// Bounces of gather rays off glossy-specular lobes.
    pub glossy_bounces: std::sync::atomic::AtomicU64,
}

impl FinalGather<'_> {
    /// Mean over `n` gather rays (ray j along `points`' point j of stream 0) of the
    /// radiance arriving at `o` from the hemisphere of `ns`, weighted cos/π: the irradiance
    /// from indirect light over π, W/(m² sr). A Lambertian point of albedo ρ reflects ρ
    /// times it. `w`: what the visible point's path carries (its gather rays keep its
    /// wavelength, see [`Self::radiance`]).
    pub fn incident(
        &self,
        (o, ng, ns, stack): (Origin, Vec3, Vec3, MediumStack),
        w: Wavelength,
        n: u32,
        (points, rng): (&mut impl PointSource, &mut Rng),
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let frame = Frame::from_normal(ns);
        let mut sum = Spectrum::ZERO;
        for i in 0..n {
            let u = points.point(0, i, n);
            let wi = frame.to_world(cosine_hemisphere(u));
            if wi.dot(ng) <= 0.0 {
                continue;
            }
            sum += self.radiance(self.geom.spawn(o, ng, wi), wi, (stack, w), rng, scratch);
        }
        // Estimator L cos/π / (cos/π) = L, averaged over the rays.
        sum / n.max(1) as f32
    }

    /// Mean over `n` gather rays sampled from a glossy point's BSDF (at points as
    /// [`Self::incident`]) of f_r L |cos| / pdf: the radiance it reflects (or transmits)
    /// towards `g.wo` from indirect light, W/(m² sr). `o` and `ng` as for
    /// [`Self::incident`], `stacks` the volumes on the viewer's side and past the surface
    /// (where a refracted ray travels), `w` as for [`Self::incident`].
    pub fn glossy(
        &self,
        g: &GlossyPoint,
        (o, ng, stacks): (Origin, Vec3, [MediumStack; 2]),
        w: Wavelength,
        n: u32,
        (points, rng): (&mut impl PointSource, &mut Rng),
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let mut sum = Spectrum::ZERO;
        for i in 0..n {
            let u = points.point(0, i, n);
            let mode = TransportMode::Radiance;
            let Some(s) = g
                .material
                .sample_glossy(None, g.wo, g.ns, ng, g.eta, rng.uniform(), u, mode)
            else {
                continue;
            };
            let stack = stacks[s.transmitted as usize];
            sum += s.weight * self.radiance(self.geom.spawn(o, ng, s.wi), s.wi, (stack, w), rng, scratch);
        }
        sum / n.max(1) as f32
    }

    /// Radiance returned along a gather ray: the global map's estimate at its first
    /// diffuse or glossy hit, through any mirrors, glass and glossy-specular lobes on the way (at a mixed surface,
    /// its diffuse part's estimate plus what its mirror part reflects). `stack`: the
    /// volumes the ray starts in; `w0`: what the gathering point's path carries. Media only
    /// attenuate the segments (light they scatter onto the gathering point is the
    /// `MEDIUM_LAST` estimate). From an RGB point, a ray that crosses a dispersive
    /// interface takes one wavelength there and returns the film RGB of what it finds past
    /// it; from a point of one wavelength, the ray keeps it (one wavelength a camera path)
    /// and returns RGB estimates scaled by its throughput at it, which the composite
    /// upsamples at that wavelength with the point's own estimates.
    fn radiance(
        &self,
        mut o: Vec3,
        mut d: Vec3,
        (mut stack, w0): (MediumStack, Wavelength),
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let mut beta = Spectrum::ONE;
        let mut sum = Spectrum::ZERO;
        let mut w = w0;
        let weigh = |w: Wavelength, beta: Spectrum, x: Spectrum| {
            if w0 == Wavelength::Rgb {
                w.weigh(beta, x)
            } else {
                beta * x
            }
        };
        for _ in 0..GATHER_SPECULAR_DEPTH {
            let Some(hit) = self.geom.intersect(o, d, f32::INFINITY) else {
                return sum;
            };
            if let Some(m) = self.geom.volumes.medium(&stack, self.medium) {
                beta *= m.seen_by(w).transmittance(hit.t);
            }
            let sp = self.geom.surface_point(&hit);
            let wo = -d;
            let front = wo.dot(sp.ng) >= 0.0;
            let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
            let n_query = if front { sp.n_surface } else { -sp.n_surface };
            let m = self.geom.record(&sp).material;
            if self.spectral
                && w == Wavelength::Rgb
                && self.geom.volumes.disperses_at(&stack, sp.surface, front)
            {
                (w, beta) = Wavelength::split_throughput(beta, rng.uniform(), self.wavelengths);
            }
            let (eta, beyond) = match self.geom.volumes.crossing(&stack, sp.surface, front, w) {
                Ok(c) => c,
                Err(passed) => {
                    // A false hit: straight on.
                    stack = passed;
                    o = self.geom.spawn(sp.origin(), ng, d);
                    continue;
                }
            };
            if m.glossy_specular(self.geom.glossy_specular_alpha) {
                // Through a narrow lobe as through a mirror, by sampling its BSDF (the light
                // it reflects straight from the emitters is the caustic map's).
                self.glossy_bounces
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let mode = TransportMode::Radiance;
                let Some(s) = m.sample_glossy(None, wo, ns, ng, eta, rng.uniform(), rng.uniform2(), mode)
                else {
                    return sum;
                };
                beta *= w.tint(s.weight);
                if s.transmitted {
                    stack = beyond;
                }
                d = s.wi;
                o = self.geom.spawn(sp.origin(), ng, d);
                continue;
            }
            if m.is_glossy() {
                let g = GlossyPoint {
                    p: sp.p,
                    ns,
                    n_surface: n_query,
                    wo,
                    eta,
                    material: m,
                };
                let (k, r2) = (self.search.k, self.search.max_r2);
                return sum
                    + weigh(
                        w,
                        beta,
                        glossy_radiance(self.global, &g, 0, k, r2, &Filter::None, scratch),
                    );
            }
            if !m.is_specular() {
                // ρ E: the cache's E times ρ (RGB photons only), or the estimate reflecting
                // each photon by ρ at its wavelength.
                let albedo = m.diffuse_albedo();
                let e = self
                    .irradiance
                    .and_then(|c| cached_irradiance(c, sp.p, n_query, self.search.max_r2, scratch))
                    .map(|e| albedo * e)
                    .unwrap_or_else(|| self.global_irradiance(sp.p, n_query, albedo, scratch));
                sum += weigh(w, beta, e / std::f32::consts::PI);
                if !m.has_specular() {
                    return sum;
                }
            }
            let Some(s) = m.sample_specular(wo, ns, ng, eta, rng.uniform(), TransportMode::Radiance) else {
                return sum;
            };
            if s.transmitted
                && let Some(cloud) =
                    crate::render::subsurface::entered(self.subsurface, &self.geom.volumes, &stack, &beyond)
            {
                // Into a diffusion volume, picked with probability F_t: its radiance
                // F_t M_o/(c π) over F_t.
                let f_t = 1.0 - crate::materials::optics::fresnel_dielectric(wo.dot(ns), eta);
                let l = cloud.radiance(sp.p, ng, wo.dot(ns)) / f_t.max(1e-6);
                return sum + weigh(w, beta, l);
            }
            beta *= w.tint(s.weight);
            if s.transmitted {
                stack = beyond;
            }
            d = s.wi;
            o = self.geom.spawn(sp.origin(), ng, d);
        }
        sum
    }

    /// The global map's radiance estimate at a glossy point, W/(m² sr).
    pub fn global_glossy(&self, g: &GlossyPoint, scratch: &mut KnnScratch) -> Spectrum {
        let (k, r2) = (self.search.k, self.search.max_r2);
        glossy_radiance(self.global, g, 0, k, r2, &Filter::None, scratch)
    }

    /// The global map's irradiance estimate at `p` (normal `n`), each photon reflected by
    /// `albedo` ([`irradiance`]), W/m².
    pub fn global_irradiance(
        &self,
        p: Vec3,
        n: Vec3,
        albedo: Spectrum,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        irradiance(
            self.global,
            p,
            n,
            self.search.k,
            self.search.max_r2,
            (self.estimate, albedo),
            &Filter::None,
            scratch,
        )
    }
}

/// Final gathering's parameters. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct GatherParams {
    /// Final-gather rays at the first diffuse hit of each camera sample. Default 16.
    pub gather_rays: u32,
    /// Final gathering looks up irradiance precomputed at every n-th global photon
    /// (Christensen); 0 runs a full k-NN estimate at every gather hit. Default 4.
    pub irradiance_stride: u32,
}
