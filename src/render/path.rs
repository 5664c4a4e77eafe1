//! The path-tracing oracle (`--method path`): an unbiased unidirectional path tracer, the
//! project's independent judge of the photon mapper.
//!
//! * **Next-event estimation** at every diffuse and medium vertex: one emitter chosen in
//!   proportion to its power, one shadow ray. For area lights it is combined with BSDF or
//!   phase-function sampling by multiple importance sampling (power heuristic, Veach 1995);
//!   punctual and directional lights are delta lights that only next-event estimation
//!   reaches.
//! * **Mirrors and glass** by [`Material::sample_specular`] in [`TransportMode::Radiance`]:
//!   Fresnel picks reflection or refraction, and a refraction scales radiance by (η_i/η_t)².
//!   A mixed surface (diffuse d plus mirror s) takes its diffuse part with probability
//!   max d / (max d + max s), its mirror part otherwise, each weighted by the inverse.
//! * **Glossy surfaces** (rough metal and dielectric layers, rough glass) by their BSDF's
//!   sampling ([`Material::sample_glossy`]), with next-event estimation on the viewer's
//!   side (both sides of rough glass) weighted by f_r |cos| and MIS against the BSDF's pdf.
//! * **The medium** (homogeneous, filling all space outside closed objects) by free flights
//!   with the single-sample channel mixture (pbrt-v4's spectral MIS with one channel chosen
//!   uniformly): a flight samples t with σ_t,c of a uniformly chosen channel c, and every
//!   channel k of the throughput is multiplied at a collision at t by
//!   σ_s,k e^(−σ_t,k t) / (⅓ Σ_j σ_t,j e^(−σ_t,j t)) (absorption folded into the weight), and
//!   past the segment end d by e^(−σ_t,k d) / (⅓ Σ_j e^(−σ_t,j d)). Glass interiors are
//!   clear of the medium and attenuate by their Beer-Lambert absorption.
//! * **Russian roulette** on the throughput from vertex [`crate::render::roulette::RR_DEPTH`] on; `max_depth`
//!   vertices at most (64 by default, as the shared references).
//!
//! It shares the scene ([`SceneGeometry`]), the emitters ([`LightSet`]), the materials'
//! scattering and the film with the photon mapper, and nothing of the photon maps, the
//! photon pass or the medium march, so a bug there cannot hide in both.
//!
//! **What a unidirectional tracer cannot sample.** Light from a point, spot or directional
//! light that reaches a diffuse surface through mirrors or glass (L S+ D from a delta light:
//! a point light's caustic) has probability zero and is missing from the oracle's image;
//! build caustic test scenes with area lights. Caustics of small area lights are found only
//! when a BSDF-sampled ray happens to hit the light through the chain: right on average, and
//! noisy.

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::materials::bsdf::Material;
use crate::materials::optics::TransportMode;
use crate::media::medium::{Medium, henyey_greenstein, sample_henyey_greenstein};
use crate::media::nested::MediumStack;
use crate::render::aov::{PathClass, SampleValue};
use crate::render::roulette::roulette;
use crate::util::math::Frame;
use crate::util::rng::Rng;
use crate::util::sampling::{Distribution1D, cosine_hemisphere, power_heuristic};
use crate::util::spectral::{Wavelength, WavelengthSampling};

/// Everything a camera path of the oracle reads, borrowed from the world.
pub struct PathTracer<'a> {
    geom: &'a SceneGeometry,
    lights: &'a LightSet,
    /// The medium outside closed objects, if it scatters or absorbs at all.
    medium: Option<&'a Medium>,
    /// Longest path, in scattering vertices (surface and medium); `u32::MAX` for none.
    max_depth: u32,
    /// Paths the depth cap ended.
    capped: std::sync::atomic::AtomicU64,
    /// Next-event estimation picks an emitter in proportion to its power (sum of channels).
    light_pick: Distribution1D,
    /// The volumes camera rays start in.
    start: MediumStack,
    /// Paths take one wavelength at dispersive interfaces.
    spectral: bool,
    /// Paths take one wavelength at the camera.
    everywhere: bool,
    /// How they pick it.
    wavelengths: WavelengthSampling,
}

impl<'a> PathTracer<'a> {
    /// An oracle over the scene's geometry, emitters and medium, with paths of at most
    /// `max_depth` scattering vertices.
    pub fn new(
        geom: &'a SceneGeometry,
        lights: &'a LightSet,
        medium: Option<&'a Medium>,
        max_depth: u32,
    ) -> Self {
        // Shadow rays sample every emitter but volume lights, whose glow the paths add
        // along their segments.
        let weights: Vec<f32> = (lights.power.iter().zip(&lights.emitters))
            .map(|(p, e)| {
                if e.sampled_by_shadow_rays() {
                    p.element_sum()
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            geom,
            lights,
            medium: medium.filter(|m| m.sigma_t().max_element() > 0.0),
            max_depth,
            capped: Default::default(),
            light_pick: Distribution1D::new(&weights),
            start: MediumStack::OUTSIDE,
            spectral: false,
            everywhere: false,
            wavelengths: WavelengthSampling::Visible,
        }
    }

    /// The same tracer with spectral transport ([`crate::util::spectral`]): paths take one
    /// wavelength (picked by `wavelengths`) at dispersive interfaces when `on`, at the
    /// camera when `everywhere` too.
    pub fn spectral(self, on: bool, everywhere: bool, wavelengths: WavelengthSampling) -> Self {
        Self {
            spectral: on,
            everywhere: on && everywhere,
            wavelengths,
            ..self
        }
    }

    /// The same tracer for camera rays that start inside the volumes of `stack`
    /// ([`SceneGeometry::volumes_at`] the camera).
    pub fn starting_in(self, stack: MediumStack) -> Self {
        Self { start: stack, ..self }
    }

    /// Paths [`Self::radiance`] has ended at the depth cap so far.
    pub fn capped(&self) -> u64 {
        self.capped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Radiance arriving at `o` from direction −`d` (a camera ray from `o` along unit `d`),
    /// W/(m² sr): one sample of the path-space integral, split by [`PathClass`], with the
    /// albedo and first hit of the AOV layers ([`crate::render::aov`]).
    pub fn radiance(&self, o: Vec3, d: Vec3, rng: &mut Rng) -> SampleValue {
        let (mut o, mut d) = (o, d);
        let mut out = SampleValue::default();
        // Where the path is in the classification: still on the camera's specular prefix,
        // past the first diffuse point (and through mirrors and glass since), or settled.
        let mut class = Classify::Camera;
        let mut beta = Spectrum::ONE;
        // What the path carries: RGB, or one wavelength past a dispersive interface.
        let mut wl = Wavelength::Rgb;
        // What roulette scales β by: the density of the path's wavelength, so a β carrying
        // 1/p(λ) (hundreds) does not pin the survival probability at its cap.
        let mut rr_scale = 1.0f32;
        if self.everywhere {
            let u = rng.uniform();
            (wl, beta) = Wavelength::split_throughput(beta, u, self.wavelengths);
            rr_scale = self.wavelengths.sample(u).1;
        }
        // (η_t/η_i)² of every refraction so far: Russian roulette looks at the throughput
        // without the radiance scaling, which the way back out undoes.
        let mut eta_scale = 1.0f32;
        // The volumes the path is inside: the medium it travels in.
        let mut stack = self.start;
        // The last scattering vertex and the solid-angle pdf of the direction it sampled,
        // for MIS at emitters; `None` after the camera and after specular bounces.
        let mut prev: Option<(Vec3, f32)> = None;
        for depth in 0..=self.max_depth {
            if depth == self.max_depth {
                self.capped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                break;
            }
            let hit = self.geom.intersect(o, d, f32::INFINITY);
            let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
            if depth == 0
                && let Some(h) = hit
            {
                let sp = self.geom.surface_point(&h);
                let ns = if d.dot(sp.ng) <= 0.0 { sp.ns } else { -sp.ns };
                out.first_hit = Some((h.t, ns));
            }
            // ---- The segment: a glowing volume's emission along it, in full (its
            // attenuation is in the integral), then a free flight through its medium
            // (Beer-Lambert where nothing scatters) ----
            let glow = self.geom.volumes.emitted_along(&stack, t_hit, wl);
            if glow.max_element() > 0.0 {
                out.light[class.of_volume_emission() as usize] += wl.weigh(beta, glow);
            }
            match self
                .geom
                .volumes
                .medium(&stack, self.medium)
                .map(|m| m.seen_by(wl))
            {
                Some(m) if m.sigma_s.max_element() <= 0.0 => beta *= m.transmittance(t_hit),
                Some(m) => {
                    // The medium's own channel-mixture free flight, as the photon pass.
                    let (uc, u) = (rng.uniform(), rng.uniform());
                    let t = m.sample_distance(uc, u);
                    if t < t_hit {
                        // ---- A collision: scatter (absorption is in the weight) ----
                        beta *= m.albedo() * m.collision_weight(t);
                        let c = class.at_medium_collision();
                        class = Classify::Settled(c);
                        let x = o + d * t;
                        let ne = self.next_event(x, x, None, (&stack, wl), None, rng, |wi| {
                            let p = henyey_greenstein(wi.dot(d), m.g);
                            (Spectrum::splat(p), p)
                        });
                        out.light[c as usize] += wl.weigh(beta, ne);
                        let wi = sample_henyey_greenstein(d, m.g, rng.uniform2());
                        prev = Some((x, henyey_greenstein(wi.dot(d), m.g)));
                        (o, d) = (x, wi);
                        if !roulette(&mut beta, eta_scale * rr_scale, depth, rng) {
                            break;
                        }
                        continue;
                    }
                    if m.transmittance(t_hit).max_element() <= 0.0 {
                        break;
                    }
                    beta *= m.pass_weight(t_hit);
                }
                None => {}
            }
            let Some(hit) = hit else {
                // ---- Escaped: the environment, weighted against next-event estimation ----
                if let Some((e, env)) = self.lights.environment() {
                    let w = match prev {
                        Some((_, pdf_b)) => power_heuristic(pdf_b, self.light_pick.pmf(e) * env.pdf(d)),
                        None => 1.0,
                    };
                    out.light[class.of_emitter() as usize] += wl.weigh(beta, env.radiance(d) * w);
                }
                break;
            };
            let sp = self.geom.surface_point(&hit);
            let rec = self.geom.record(&sp);
            let wo = -d;
            let front = wo.dot(sp.ng) >= 0.0;
            let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
            // An RGB path meeting a dispersive interface takes one wavelength here.
            if self.spectral
                && wl == Wavelength::Rgb
                && self.geom.volumes.disperses_at(&stack, sp.surface, front)
            {
                let u = rng.uniform();
                (wl, beta) = Wavelength::split_throughput(beta, u, self.wavelengths);
                rr_scale = self.wavelengths.sample(u).1;
            }
            // The interface's relative index (at the path's wavelength) and the volumes past
            // it; a false hit (a volume's boundary inside a higher-priority one) is crossed
            // without interacting.
            let (eta, beyond) = match self.geom.volumes.crossing(&stack, sp.surface, front, wl) {
                Ok(c) => c,
                Err(passed) => {
                    stack = passed;
                    o = self.geom.spawn(sp.origin(), ng, d);
                    continue;
                }
            };
            // ---- Emission, weighted against next-event estimation ----
            if let Some(le) = rec.emission_towards(front) {
                let light = prev.and_then(|(p, pdf_b)| {
                    let (e, pdf) =
                        self.lights
                            .area_pdf(self.geom, (hit.prim, sp.uv), (p, sp.p), wo.dot(sp.ng))?;
                    Some(power_heuristic(pdf_b, self.light_pick.pmf(e) * pdf))
                });
                let w = light.unwrap_or(1.0);
                out.light[class.of_emitter() as usize] += wl.weigh(beta, le * w);
            }
            // A surface's diffuse part gets next-event estimation; then the path takes its
            // diffuse part with probability p_d (1 for a Lambertian surface, 0 for mirrors
            // and glass, max d / (max d + max s) for a mixed one) or its specular part.
            let m = rec.material;
            let albedo = m.diffuse_albedo();
            let p_diffuse = match m {
                Material::Diffuse { .. } => 1.0,
                Material::Mixed { .. } | Material::Transmission { .. } => {
                    let (diffuse, specular) = m.roulette_reflectances(wo, ns);
                    let (a, b) = (diffuse.max_element(), specular.max_element());
                    if a + b > 0.0 { a / (a + b) } else { 0.0 }
                }
                _ => 0.0,
            };
            let origin = |wi: Vec3| self.geom.spawn(sp.origin(), ng, wi);
            if m.is_glossy() {
                // ---- A glossy surface: next-event estimation and a BSDF-sampled bounce ----
                let mode = TransportMode::Radiance;
                // Camera paths go on through rough glass and glossy-specular lobes
                // (`Material::continues_camera_paths`), as through glass: before the first
                // visible point it is part of the camera's prefix (what it shows of the
                // lights is the emission class), as in the photon mapper.
                let prefix =
                    class == Classify::Camera && m.continues_camera_paths(self.geom.glossy_specular_alpha);
                // Past the first visible point a glossy-specular lobe counts as specular
                // (L G D is a caustic, as the photon mapper's caustic map holds it).
                let narrow = m.glossy_specular(self.geom.glossy_specular_alpha);
                let nee = match class {
                    Classify::Camera if prefix => PathClass::Emission,
                    Classify::Camera => {
                        out.albedo += wl.weigh(beta, m.albedo(wo.dot(ns)));
                        PathClass::Direct
                    }
                    Classify::Visible { .. } if narrow => PathClass::Caustic,
                    Classify::Visible { .. } => PathClass::Indirect,
                    Classify::Settled(c) => c,
                };
                // Rough glass's shadow rays sample both sides.
                let far = m
                    .transmits_glossy()
                    .then(|| (self.geom.spawn(sp.origin(), -ng, -ns), &beyond));
                let ne = self.next_event(sp.p, origin(ns), Some(ng), (&stack, wl), far, rng, |wi| {
                    let f = m.f_glossy(wo, wi, ns, eta, mode) * wi.dot(ns).abs();
                    (f, m.pdf_glossy(wo, wi, ns, eta))
                });
                out.light[nee as usize] += wl.weigh(beta, ne);
                let Some(s) = m.sample_glossy(None, wo, ns, ng, eta, rng.uniform(), rng.uniform2(), mode)
                else {
                    break;
                };
                class = match class {
                    Classify::Camera if prefix => Classify::Camera,
                    Classify::Camera => Classify::Visible { specular: false },
                    Classify::Visible { .. } if narrow => Classify::Visible { specular: true },
                    Classify::Visible { .. } => Classify::Settled(PathClass::Indirect),
                    settled => settled,
                };
                beta *= wl.tint(s.weight);
                // Next-event estimation samples the lights on both sides of rough glass, on
                // the viewer's of other glossy surfaces.
                prev = Some((sp.p, s.pdf));
                if s.transmitted {
                    stack = beyond;
                    eta_scale *= eta * eta;
                }
                (o, d) = (origin(s.wi), s.wi);
                if !roulette(&mut beta, eta_scale * rr_scale, depth, rng) {
                    break;
                }
                continue;
            }
            if p_diffuse > 0.0 {
                // ---- Next-event estimation ----
                let nee = match class {
                    Classify::Camera => {
                        out.albedo += wl.weigh(beta, albedo);
                        PathClass::Direct
                    }
                    Classify::Visible { .. } => PathClass::Indirect,
                    Classify::Settled(c) => c,
                };
                let ne = self.next_event(sp.p, origin(ns), Some(ng), (&stack, wl), None, rng, |wi| {
                    let cos = wi.dot(ns).max(0.0);
                    (Spectrum::splat(cos), p_diffuse * cos / PI)
                });
                out.light[nee as usize] += wl.weigh(beta, albedo / PI * ne);
            }
            let diffuse_lobe = p_diffuse >= 1.0 || (p_diffuse > 0.0 && rng.uniform() < p_diffuse);
            if diffuse_lobe {
                // ---- A cosine-sampled bounce ----
                class = match class {
                    Classify::Camera => Classify::Visible { specular: false },
                    Classify::Visible { .. } => Classify::Settled(PathClass::Indirect),
                    settled => settled,
                };
                let wi = Frame::from_normal(ns).to_world(cosine_hemisphere(rng.uniform2()));
                if wi.dot(ng) <= 0.0 {
                    break;
                }
                beta *= wl.tint(albedo) / p_diffuse;
                prev = Some((sp.p, p_diffuse * wi.dot(ns) / PI));
                (o, d) = (origin(wi), wi);
            } else {
                // ---- Mirror or glass, by the shared specular rule ----
                let Some(s) = m.sample_specular(wo, ns, ng, eta, rng.uniform(), TransportMode::Radiance)
                else {
                    break;
                };
                beta *= wl.tint(s.weight) / (1.0 - p_diffuse);
                if let Classify::Visible { .. } = class {
                    class = Classify::Visible { specular: true };
                }
                if s.transmitted {
                    stack = beyond;
                    eta_scale *= eta * eta;
                }
                prev = None;
                (o, d) = (self.geom.spawn(sp.origin(), ng, s.wi), s.wi);
            }
            if !roulette(&mut beta, eta_scale * rr_scale, depth, rng) {
                break;
            }
        }
        out
    }

    /// Next-event estimation from the scattering point `at` (shadow rays leave from
    /// `origin`): light arriving from one emitter, times `scatter(wi)` = (f, pdf), the
    /// scattering function's value (|cos θ| for a Lambertian surface, without its constant
    /// ρ/π; f_r |cos θ| for a glossy one; the phase function in the medium) and its
    /// sampling pdf for the MIS weight. `surface` is the geometric normal turned to the
    /// viewer for surface points (`None` for medium points), `stack` the volumes the point
    /// is in (the shadow ray crosses their medium, seen at the wavelength `wl` carries, and
    /// null interfaces: [`SceneGeometry::transmittance`]; any other surface blocks it).
    /// `far`: where shadow rays to the far side of a transmitting surface leave from and
    /// the volumes there (rough glass; `None`: the viewer's side only).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn next_event(
        &self,
        at: Vec3,
        origin: Vec3,
        surface: Option<Vec3>,
        (stack, wl): (&MediumStack, Wavelength),
        far: Option<(Vec3, &MediumStack)>,
        rng: &mut Rng,
        scatter: impl Fn(Vec3) -> (Spectrum, f32),
    ) -> Spectrum {
        if self.lights.emitters.is_empty() {
            return Spectrum::ZERO;
        }
        let (e, pick) = self.light_pick.sample(rng.uniform());
        let u = rng.uniform2();
        if pick <= 0.0 {
            return Spectrum::ZERO;
        }
        let Some(ls) = self.lights.emitters[e].sample_li(self.geom, at, u) else {
            return Spectrum::ZERO;
        };
        let (f, pdf_s) = scatter(ls.wi);
        let (origin, stack) = match (surface, far) {
            (Some(ng), Some(far)) if ng.dot(ls.wi) < 0.0 => far,
            (Some(ng), _) if ng.dot(ls.wi) <= 0.0 => return Spectrum::ZERO,
            _ => (origin, stack),
        };
        if f.max_element() <= 0.0 {
            return Spectrum::ZERO;
        }
        let tr = self
            .geom
            .transmittance((origin, ls.wi, ls.dist), stack, self.medium, wl);
        if tr.max_element() <= 0.0 {
            return Spectrum::ZERO;
        }
        let w = power_heuristic(pick * ls.pdf, pdf_s);
        tr * ls.li_over_pdf * (f * w / pick)
    }
}

/// A path's place in the [`PathClass`] classification as it is traced from the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Classify {
    /// Only mirrors and glass so far (E S*; S also rough glass and glossy-specular lobes).
    Camera,
    /// Past the first diffuse point x; `specular`: through mirrors or glass since.
    Visible {
        /// A mirror, glass or glossy-specular lobe was met after x.
        specular: bool,
    },
    /// The class is fixed by an event already met.
    Settled(PathClass),
}

impl Classify {
    /// The class of light from an emitter hit now.
    fn of_emitter(self) -> PathClass {
        match self {
            Classify::Camera => PathClass::Emission,
            Classify::Visible { specular: false } => PathClass::Direct,
            Classify::Visible { specular: true } => PathClass::Caustic,
            Classify::Settled(c) => c,
        }
    }

    /// The class of a glowing volume's light met now: past the first diffuse point it is
    /// the caustic map's (no shadow ray samples it).
    fn of_volume_emission(self) -> PathClass {
        match self {
            Classify::Camera => PathClass::Emission,
            Classify::Visible { .. } => PathClass::Caustic,
            Classify::Settled(c) => c,
        }
    }

    /// The class of everything after a scattering in the medium now.
    fn at_medium_collision(self) -> PathClass {
        match self {
            Classify::Settled(c) => c,
            _ => PathClass::Volume,
        }
    }
}
