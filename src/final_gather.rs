//! Final gathering (Jensen 1996): the indirect diffuse light at a visible point, from
//! cosine-distributed gather rays (at a glossy point, rays sampled from its BSDF) whose
//! first diffuse hit returns the global map's estimate ρ'/π E_g there (at a glossy hit,
//! Σ f_r Φ / πr²) (the map holds that point's complete incident light, direct
//! photons included), or the precomputed irradiance of the nearest radiance photon
//! (Christensen 1999). Gather rays follow mirrors and glass by the shared specular rule;
//! emitters and caustic paths they see add nothing (shadow rays and the caustic map hold
//! those paths).

use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::bsdf::TransportMode;
use crate::estimate::{
    Estimate, Filter, GlossyPoint, Search, cached_irradiance, glossy_radiance, irradiance,
};
use crate::geometry::{Origin, SceneGeometry};
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::math::Frame;
use crate::medium::Medium;
use crate::nested::MediumStack;
use crate::photon::{Global, Irradiance};
use crate::rng::Rng;
use crate::sampling::cosine_hemisphere;

/// Uniform sample `i` of `n` over a √n × √n grid of [0, 1)² (uniform past the grid).
#[inline]
fn stratified(i: u32, n: u32, rng: &mut Rng) -> Vec2 {
    let side = (n as f32).sqrt().floor().max(1.0) as u32;
    let j = rng.uniform2();
    if i < side * side {
        (Vec2::new((i % side) as f32, (i / side) as f32) + j) / side as f32
    } else {
        j
    }
}

/// Specular bounces a final-gather ray follows before it gives up.
pub const GATHER_SPECULAR_DEPTH: u32 = 8;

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
}

impl FinalGather<'_> {
    /// Mean over `n` gather rays (stratified over a √n × √n grid, uniform past it) of the
    /// radiance arriving at `o` from the hemisphere of `ns`, weighted cos/π: the irradiance
    /// from indirect light over π, W/(m² sr). A Lambertian point of albedo ρ reflects ρ
    /// times it.
    pub fn incident(
        &self,
        (o, ng, ns, stack): (Origin, Vec3, Vec3, MediumStack),
        n: u32,
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let frame = Frame::from_normal(ns);
        let mut sum = Spectrum::ZERO;
        for i in 0..n {
            let u = stratified(i, n, rng);
            let wi = frame.to_world(cosine_hemisphere(u));
            if wi.dot(ng) <= 0.0 {
                continue;
            }
            sum += self.radiance(self.geom.spawn(o, ng, wi), wi, stack, rng, scratch);
        }
        // Estimator L cos/π / (cos/π) = L, averaged over the rays.
        sum / n.max(1) as f32
    }

    /// Mean over `n` gather rays sampled from a glossy point's BSDF (stratified as
    /// [`Self::incident`]) of f_r L |cos| / pdf: the radiance it reflects (or transmits)
    /// towards `g.wo` from indirect light, W/(m² sr). `o` and `ng` as for
    /// [`Self::incident`], `stacks` the volumes on the viewer's side and past the surface
    /// (where a refracted ray travels).
    pub fn glossy(
        &self,
        g: &GlossyPoint,
        (o, ng, stacks): (Origin, Vec3, [MediumStack; 2]),
        n: u32,
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let mut sum = Spectrum::ZERO;
        for i in 0..n {
            let u = stratified(i, n, rng);
            let mode = TransportMode::Radiance;
            let Some(s) = g
                .material
                .sample_glossy(None, g.wo, g.ns, ng, g.eta, rng.uniform(), u, mode)
            else {
                continue;
            };
            let stack = stacks[s.transmitted as usize];
            sum += s.weight * self.radiance(self.geom.spawn(o, ng, s.wi), s.wi, stack, rng, scratch);
        }
        sum / n.max(1) as f32
    }

    /// Radiance returned along a gather ray: the global map's estimate at its first
    /// diffuse or glossy hit, through any mirrors and glass on the way (at a mixed surface,
    /// its diffuse part's estimate plus what its mirror part reflects). `stack`: the
    /// volumes the ray starts in. Media only attenuate the segments (light they scatter
    /// onto the gathering point is the `MEDIUM_LAST` estimate).
    fn radiance(
        &self,
        mut o: Vec3,
        mut d: Vec3,
        mut stack: MediumStack,
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let mut beta = Spectrum::ONE;
        let mut sum = Spectrum::ZERO;
        for _ in 0..GATHER_SPECULAR_DEPTH {
            let Some(hit) = self.geom.intersect(o, d, f32::INFINITY) else {
                return sum;
            };
            if let Some(m) = self.geom.volumes.medium(&stack, self.medium) {
                beta *= m.transmittance(hit.t);
            }
            let sp = self.geom.surface_point(&hit);
            let wo = -d;
            let front = wo.dot(sp.ng) >= 0.0;
            let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
            let n_query = if front { sp.n_surface } else { -sp.n_surface };
            let m = self.geom.record(&sp).material;
            let (eta, beyond) = match self.geom.volumes.crossing(&stack, sp.surface, front) {
                Ok(c) => c,
                Err(passed) => {
                    // A false hit: straight on.
                    stack = passed;
                    o = self.geom.spawn(sp.origin(), ng, d);
                    continue;
                }
            };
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
                return sum + beta * glossy_radiance(self.global, &g, 0, k, r2, &Filter::None, scratch);
            }
            if !m.is_specular() {
                let e = self
                    .irradiance
                    .and_then(|c| cached_irradiance(c, sp.p, n_query, self.search.max_r2, scratch))
                    .unwrap_or_else(|| self.global_irradiance(sp.p, n_query, scratch));
                sum += beta * m.diffuse_albedo() / std::f32::consts::PI * e;
                if !m.has_specular() {
                    return sum;
                }
            }
            let Some(s) = m.sample_specular(wo, ns, ng, eta, rng.uniform(), TransportMode::Radiance) else {
                return sum;
            };
            beta *= s.weight;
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

    /// The global map's irradiance estimate at `p` (normal `n`), W/m².
    pub fn global_irradiance(&self, p: Vec3, n: Vec3, scratch: &mut KnnScratch) -> Spectrum {
        irradiance(
            self.global,
            p,
            n,
            self.search.k,
            self.search.max_r2,
            self.estimate,
            &Filter::None,
            scratch,
        )
    }
}
