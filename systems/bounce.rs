//! Stage `Bounce`: photon paths through the scene with Russian roulette.
//!
//! Reads: [`PhotonRays<M>`], [`SceneGeometry`], [`LightSet`], [`ProjectionMaps`],
//! [`RenderSettings`]. Writes: [`StoredPhotons<M>`], the pass's
//! [`crate::photon::store::VolumeScatter<M>`] in a scene with media, and (the global pass, under the translucency effect) [`SubsurfaceDeposits`].
//! Cost: ~3 ray segments per global photon path.
//!
//! At every hit Russian roulette chooses diffuse reflection, specular reflection or
//! transmission, or absorption, with the chromatic probabilities of Jensen's book:
//! P_d = max(d_r Φ_r, d_g Φ_g, d_b Φ_b) / max(Φ_r, Φ_g, Φ_b), likewise P_s, for ξ in [0, 1):
//! ξ < P_d diffuse, P_d <= ξ < P_d + P_s specular, else absorbed; the surviving power is
//! rescaled by d / P_d (or s / P_s), so the expected power is unchanged.
//! Photons are stored only at diffuse hits: the global map stores every diffuse hit,
//! direct photons included; the caustic map stores the first diffuse hit of an L S+ D path
//! and ends it there. Paths longer than `max_photon_segments` end (trapped photons, e.g.
//! total internal reflection forever, cannot loop).

use bevy_ecs::prelude::*;
use glam::Vec3;
use rayon::prelude::*;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::lights::projection::ProjectionMaps;
use crate::materials::bsdf::Material;
use crate::materials::glossy::GlossyLobe;
use crate::materials::optics::TransportMode;
use crate::media::medium::{Medium, sample_henyey_greenstein};
use crate::media::nested::MediumStack;
use crate::photon::emission::Emission;
use crate::photon::emission::EmissionParams;
use crate::photon::store::{PhotonPass, PhotonRays, StoredPhotons, Volume, VolumeScatter, flags};
use crate::photon::tracing::TracingParams;
use crate::render::subsurface::SubsurfaceDeposits;
use crate::scene::effects::Effects;
use crate::scene::translucency::TranslucencyPlan;
use crate::util::math::Frame;
use crate::util::math::is_valid_sample;
use crate::util::report::{InvalidValue, Progress, RenderStats};
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng, mix64};
use crate::util::sampling::cosine_hemisphere;
use crate::util::spectral::SpectralParams;
use crate::util::spectral::Wavelength;

/// Photons per work item; fixed, so the result does not depend on the thread count.
const CHUNK: usize = 4096;

/// Chunks traced between two checks of the volume store against
/// `RenderSettings::max_volume_photons`. When the store is over budget, each photon in it
/// is kept with probability ½ and twice its power, and the chunks after keep theirs with
/// half the probability of those before (power scaled to match): unbiased, and, decided
/// by a hash of the photon's index at these fixed boundaries, the same for any thread
/// count. Memory stays within the budget plus one wave's photons.
const VOLUME_WAVE: usize = 16;

/// Each photon of `vol` kept with probability ½ (decided by a hash of `seed`, `stream`,
/// `level` and its index), its power doubled.
fn thin_half(vol: StoredPhotons<Volume>, seed: u64, stream: u64, level: u32) -> StoredPhotons<Volume> {
    let key = mix64(seed ^ mix64(stream ^ mix64(level as u64 + 1)));
    let mut out = StoredPhotons::with_capacity(vol.len() / 2 + 1);
    for i in 0..vol.len() {
        if mix64(key ^ i as u64) >> 63 == 0 {
            out.position.push(vol.position[i]);
            out.power.push(vol.power[i] * 2.0);
            out.dir.push(vol.dir[i]);
            out.flags.push(vol.flags[i]);
            if !vol.lambda.is_empty() {
                out.lambda.push(vol.lambda[i]);
            }
        }
    }
    out
}

/// A Russian-roulette rule: the probability that a photon of power `phi` takes a lobe of
/// reflectance `r`. Implement it to try a new bounce rule without touching the tracer.
pub trait InteractionRule: Send + Sync + 'static {
    /// Name for reports.
    const NAME: &'static str;

    /// Survival probability of the lobe, in [0, 1].
    fn probability(r: Spectrum, phi: Spectrum) -> f32;

    /// Russian roulette over one lobe (a scattering in the medium, of albedo `r`) with
    /// uniform `xi` in [0, 1): the scattered power Φ r / P if `xi < P`, or `None` if the
    /// photon is absorbed. Unbiased for any P > 0 wherever r > 0.
    #[inline]
    fn roulette(r: Spectrum, phi: Spectrum, xi: f32) -> Option<Spectrum> {
        let p = Self::probability(r, phi);
        (xi < p).then(|| phi * r / p)
    }

    /// The seed's three-way Russian roulette at a surface with diffuse reflectance `d` and
    /// specular reflectance `s` (either may be zero) for uniform `xi` in [0, 1): diffuse
    /// reflection if `xi` < P_d, specular if P_d ≤ `xi` < P_d + P_s, else absorption, with
    /// P_d = [`Self::probability`]`(d, Φ)` and P_s likewise, both divided by P_d + P_s where
    /// that exceeds 1 (the max rule can give that even with d + s < 1 per channel). Returns
    /// the lobe and its probability P: the photon goes on with Φ f |cos| / (pdf P), the
    /// lobe's sample weight over P, which is Φ d / P_d (Φ s / P_s) for the seed's constant
    /// lobes, so the expected power of each lobe is kept: unbiased wherever the lobe's
    /// reflectance is non-zero. For angle-dependent lobes `d` and `s` are their
    /// directional albedos at the photon's incident direction.
    #[inline]
    fn choose_lobe(d: Spectrum, s: Spectrum, phi: Spectrum, xi: f32) -> Option<(Lobe, f32)> {
        let (mut pd, mut ps) = (Self::probability(d, phi), Self::probability(s, phi));
        let sum = pd + ps;
        if sum > 1.0 {
            (pd, ps) = (pd / sum, ps / sum);
        }
        if xi < pd {
            Some((Lobe::Diffuse, pd))
        } else if xi < pd + ps {
            Some((Lobe::Specular, ps))
        } else {
            None
        }
    }

    /// [`Self::choose_lobe`] for constant lobes: the lobe and the power it carries on,
    /// Φ d / P_d or Φ s / P_s.
    #[inline]
    fn choose(d: Spectrum, s: Spectrum, phi: Spectrum, xi: f32) -> Option<(Lobe, Spectrum)> {
        let (lobe, p) = Self::choose_lobe(d, s, phi, xi)?;
        Some(match lobe {
            Lobe::Diffuse => (lobe, phi * d / p),
            Lobe::Specular => (lobe, phi * s / p),
        })
    }
}

/// The lobe a photon leaves a surface by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// Lambertian reflection (a glossy BRDF's diffuse base).
    Diffuse,
    /// Mirror reflection or glass (reflection or refraction, picked by Fresnel), or a
    /// glossy surface's GGX lobe.
    Specular,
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

/// Traces the photons of map `M` with interaction rule `R` and stores them; in a scene with
/// a [`Medium`], also the volume photons of this pass ([`VolumeScatter<M>`]).
#[allow(clippy::too_many_arguments)]
pub fn trace_photon_bounces<M: PhotonPass, R: InteractionRule>(
    rays: Res<PhotonRays<M>>,
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    projection: Res<ProjectionMaps>,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    seed: Res<Seed>,
    params: (Res<EmissionParams>, Res<TracingParams>, Res<SpectralParams>),
    plan: Option<Res<TranslucencyPlan>>,
    progress: Res<Progress>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let (emission_params, tracing, spectral) = (&*params.0, &*params.1, &*params.2);
    let emission = Emission::new::<M>(&geom, &lights, &projection, seed.0);
    let pass = PassParams {
        seed: seed.0,
        emission: emission_params,
        tracing,
        spectral,
        plan: plan.as_deref(),
    };
    let ctx = PathContext::new::<M>(&geom, emission, medium.as_deref(), effects.as_deref(), &pass);
    let bar = progress.bar(rays.len() as u64, &format!("{} photons", M::NAME));
    // Per chunk: segments traced, invalid photons, the first invalid one.
    type Chunk = (u64, u64, Option<(usize, PhotonFault)>);
    let n_chunks = rays.len().div_ceil(CHUNK);
    let budget = tracing.max_volume_photons as usize;
    let mut volume = StoredPhotons::<Volume>::default();
    // Volume photons are kept with probability 2^-level (power × 2^level): see
    // `VOLUME_WAVE`.
    let mut level = 0u32;
    // Each wave's photons are moved into `stored` as the wave ends, so the pass never
    // holds its stored photons twice (chunks and their concatenation).
    let mut stored = StoredPhotons::<M>::default();
    let mut chunks: Vec<Chunk> = Vec::with_capacity(n_chunks);
    let mut deposits = SubsurfaceDeposits::default();
    for wave in (0..n_chunks).step_by(VOLUME_WAVE) {
        let traced: Vec<(StoredPhotons<M>, Chunk, StoredPhotons<Volume>, SubsurfaceDeposits)> =
            (wave..(wave + VOLUME_WAVE).min(n_chunks))
                .into_par_iter()
                .map(|c| {
                    // About two stored photons a global path in a closed diffuse scene.
                    let mut out = StoredPhotons::<M>::with_capacity(if M::CAUSTIC_PATHS_ONLY {
                        CHUNK / 4
                    } else {
                        2 * CHUNK
                    });
                    let mut vol = StoredPhotons::<Volume>::default();
                    let mut deposits = SubsurfaceDeposits::default();
                    let (mut segments, mut invalid, mut first) = (0, 0, None);
                    let range = c * CHUNK..((c + 1) * CHUNK).min(rays.len());
                    for i in range.clone() {
                        let mut fault = None;
                        let stores = (&mut out, &mut vol, &mut deposits);
                        segments += ctx.trace::<M, R>(&rays, i, stores, &mut |_, _| {}, &mut fault);
                        if let Some(f) = fault {
                            invalid += 1;
                            first = first.or(Some((i, f)));
                        }
                    }
                    for l in 0..level {
                        vol = thin_half(vol, seed.0, c as u64, l);
                    }
                    bar.inc(range.len() as u64);
                    (out, (segments, invalid, first), vol, deposits)
                })
                .collect();
        for (out, chunk, vol, deps) in traced {
            stored.append(out);
            volume.append(vol);
            deposits.append(deps);
            chunks.push(chunk);
        }
        while volume.len() > budget {
            volume = thin_half(volume, seed.0, u64::MAX, level);
            level += 1;
        }
    }
    bar.finish_and_clear();
    let segments = chunks.iter().map(|c| c.0).sum();
    stats
        .non_finite_photons
        .push((M::NAME.to_string(), chunks.iter().map(|c| c.1).sum()));
    stats.note_invalid(chunks.iter().find_map(|c| c.2).map(|(i, f)| InvalidValue {
        kind: format!("{} photon", M::NAME),
        at: [i as u64, f.segment],
        sample: 0,
        path: vec![
            format!("emitted (photon {i} of the {} pass, seed {})", M::NAME, seed.0),
            format!(
                "{} diffuse, {} specular and {} medium events",
                f.events[0], f.events[1], f.events[2]
            ),
            format!("invalid after the {}", f.after),
        ],
        value: f.power.to_array(),
    }));
    if level > 0 {
        stats
            .volume_keep_probability
            .push((M::NAME.to_string(), 0.5f64.powi(level as i32)));
    }
    stats.stored.push((M::NAME.to_string(), stored.len() as u64));
    let n = stored.len().max(1) as f64;
    let mean = stored
        .power
        .par_iter()
        .map(|p| p.element_sum() as f64)
        .sum::<f64>()
        / n;
    let var = stored
        .power
        .par_iter()
        .map(|p| (p.element_sum() as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    stats.photon_power.push((M::NAME.to_string(), mean, var));
    stats.photon_segments.push((M::NAME.to_string(), segments));
    if ctx.medium.is_some() || geom.volumes.scatters() {
        stats
            .stored
            .push((format!("volume (from the {} pass)", M::NAME), volume.len() as u64));
        commands.insert_resource(VolumeScatter::<M>::new(volume));
    }
    if ctx.diffusion && !M::CAUSTIC_PATHS_ONLY {
        stats
            .stored
            .push(("subsurface deposits".to_string(), deposits.position.len() as u64));
        commands.insert_resource(deposits);
    }
    commands.insert_resource(stored);
}

/// What every photon path of a pass reads.
struct PathContext<'a> {
    geom: &'a SceneGeometry,
    /// Regenerates the emitted photons.
    emission: Emission<'a>,
    /// The medium outside closed objects, if it can interact at all (σ_t > 0).
    medium: Option<&'a Medium>,
    max_depth: u32,
    /// The caustic pass stores L S+ M volume photons, so the global pass must not.
    volume_caustics_elsewhere: bool,
    /// Seed and stream domain of the pass's random numbers.
    seed: u64,
    domain: Domain,
    /// Photons take one wavelength at dispersive interfaces (the dispersion effect).
    spectral: bool,
    /// Every photon takes one wavelength at emission ([`SpectralParams::everywhere`]).
    everywhere: bool,
    /// Shift of the van der Corput sequence that picks the photons' wavelengths.
    lambda_shift: f32,
    /// How the wavelengths are picked.
    wavelengths: crate::util::spectral::WavelengthSampling,
    /// Photons entering a diffusion volume leave their flux there and are re-emitted (the
    /// translucency effect, [`crate::render::subsurface`]).
    diffusion: bool,
    /// Which volumes the dipole renders.
    plan: Option<&'a TranslucencyPlan>,
}

/// The parameters one photon pass reads.
pub struct PassParams<'a> {
    /// The pass's seed.
    pub seed: u64,
    /// Photon counts and aiming.
    pub emission: &'a EmissionParams,
    /// Path limits.
    pub tracing: &'a TracingParams,
    /// Wavelength sampling.
    pub spectral: &'a SpectralParams,
    /// Which volumes the dipole renders, once planned.
    pub plan: Option<&'a TranslucencyPlan>,
}

impl<'a> PathContext<'a> {
    fn new<M: PhotonPass>(
        geom: &'a SceneGeometry,
        emission: Emission<'a>,
        medium: Option<&'a Medium>,
        effects: Option<&Effects>,
        params: &PassParams<'a>,
    ) -> Self {
        PathContext {
            geom,
            emission,
            medium: crate::scene::effects::active_medium(medium, effects),
            max_depth: params.tracing.max_photon_segments,
            volume_caustics_elsewhere: params.emission.caustic_photons > 0
                && effects.is_some_and(|e| e.caustics.on),
            seed: params.seed,
            domain: if M::CAUSTIC_PATHS_ONLY {
                Domain::CausticPhotons
            } else {
                Domain::GlobalPhotons
            },
            spectral: crate::scene::effects::spectral_enabled(effects),
            everywhere: params.spectral.everywhere,
            wavelengths: params.spectral.wavelengths,
            diffusion: effects.is_some_and(|e| e.translucency.on),
            plan: params.plan,
            lambda_shift: crate::util::spectral::sequence_shift(
                params.seed,
                if M::CAUSTIC_PATHS_ONLY {
                    Domain::CausticPhotons
                } else {
                    Domain::GlobalPhotons
                },
            ),
        }
    }

    /// Traces photon `i` of `rays` with its own random stream; returns its segments (none
    /// for a photon no emission attempt sent towards the target).
    #[inline]
    fn trace<M: PhotonPass, R: InteractionRule>(
        &self,
        rays: &PhotonRays<M>,
        i: usize,
        stores: Stores<'_, M>,
        segment: &mut impl FnMut(Vec3, Vec3),
        fault: &mut Option<PhotonFault>,
    ) -> u64 {
        let Some(emitted) = self.emission.photon(rays, i) else {
            return 0;
        };
        let mut rng = Rng::new(self.seed, self.domain, i as u64);
        let u_lambda = crate::util::spectral::wavelength_u(self.lambda_shift, i as u64);
        let (w, power) = if self.spectral && self.everywhere {
            Wavelength::split_power(emitted.power, u_lambda, self.wavelengths)
        } else {
            (Wavelength::Rgb, emitted.power)
        };
        let photon = (emitted.origin, emitted.dir, power);
        let start = (emitted.start, emitted.from_volume_light);
        trace_path::<M, R>(
            self,
            photon,
            (w, u_lambda),
            start,
            &mut rng,
            stores,
            segment,
            fault,
        )
    }
}

/// The ray (origin, unit direction) of every segment the pass of `M` with rule `R`
/// traces, in order, from the world's [`PhotonRays<M>`]: the very rays of
/// [`trace_photon_bounces`], for benchmarking the bare BVH against the tracer.
pub fn photon_segment_rays<M: PhotonPass, R: InteractionRule>(world: &World) -> Vec<(Vec3, Vec3)> {
    let geom = world.resource::<SceneGeometry>();
    let rays = world.resource::<PhotonRays<M>>();
    let seed = world.resource::<Seed>().0;
    let emission = Emission::new::<M>(
        geom,
        world.resource::<LightSet>(),
        world.resource::<ProjectionMaps>(),
        seed,
    );
    let pass = PassParams {
        seed,
        emission: world.resource::<EmissionParams>(),
        tracing: world.resource::<TracingParams>(),
        spectral: world.resource::<SpectralParams>(),
        plan: world.get_resource::<TranslucencyPlan>(),
    };
    let ctx = PathContext::new::<M>(
        geom,
        emission,
        world.get_resource::<Medium>(),
        world.get_resource::<Effects>(),
        &pass,
    );
    let (mut out, mut vol) = (StoredPhotons::<M>::default(), StoredPhotons::<Volume>::default());
    let mut deposits = SubsurfaceDeposits::default();
    let mut segments = Vec::new();
    for i in 0..rays.len() {
        ctx.trace::<M, R>(
            rays,
            i,
            (&mut out, &mut vol, &mut deposits),
            &mut |o, d| segments.push((o, d)),
            &mut None,
        );
    }
    segments
}

/// Where a photon path leaves what it stores: its map's photons, volume photons, and flux
/// into diffusion volumes.
type Stores<'a, M> = (
    &'a mut StoredPhotons<M>,
    &'a mut StoredPhotons<Volume>,
    &'a mut SubsurfaceDeposits,
);

/// Where a photon's power turned invalid (NaN, infinite or negative): the path ends there.
#[derive(Clone, Copy, Debug)]
struct PhotonFault {
    /// The segment about to be traced or stored, 0 for the emitted photon.
    segment: u64,
    /// The vertex the power was computed at.
    after: &'static str,
    /// Diffuse, specular and medium events before it.
    events: [u32; 3],
    power: Spectrum,
}

/// One photon path (origin, direction, power, carrying `w`, starting in the volumes of
/// `stack`, the medium it travels in, and `from_volume_light`, from a light no shadow ray
/// samples); returns the number of segments traced. An RGB
/// photon takes the wavelength `sample_visible(u_lambda)` at its first dispersive
/// interface.
/// `segment` sees each segment's ray before it is traced. A power that turns NaN,
/// infinite or negative ends the path, with the place in `fault`; nothing invalid is stored.
#[allow(clippy::too_many_arguments)]
fn trace_path<M: PhotonPass, R: InteractionRule>(
    ctx: &PathContext,
    (mut o, mut d, mut phi): (Vec3, Vec3, Spectrum),
    (mut w, u_lambda): (Wavelength, f32),
    (mut stack, from_volume_light): (MediumStack, bool),
    rng: &mut Rng,
    (out, vol, deposits): Stores<'_, M>,
    segment: &mut impl FnMut(Vec3, Vec3),
    fault: &mut Option<PhotonFault>,
) -> u64 {
    let geom = ctx.geom;
    let mut specular_bounces = 0u32;
    let mut diffuse_bounces = 0u32;
    let mut medium_scatters = 0u32;
    let mut last_event_in_medium = false;
    let mut after = "emission";
    macro_rules! check {
        ($power:expr, $depth:expr) => {
            if !is_valid_sample($power) {
                *fault = Some(PhotonFault {
                    segment: $depth as u64,
                    after,
                    events: [diffuse_bounces, specular_bounces, medium_scatters],
                    power: $power,
                });
                return $depth as u64;
            }
        };
    }
    for depth in 0..ctx.max_depth {
        check!(phi, depth);
        segment(o, d);
        let hit = geom.intersect(o, d, f32::INFINITY);
        let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
        // ---- The segment: free flight through the medium it is in (Beer-Lambert where
        // nothing scatters) ----
        match geom.volumes.medium(&stack, ctx.medium).map(|m| m.seen_by(w)) {
            Some(m) if m.sigma_s.max_element() <= 0.0 => phi *= m.transmittance(t_hit),
            Some(m) => {
                let (uc, u) = (rng.uniform(), rng.uniform());
                let t = m.sample_distance(uc, u);
                if t < t_hit {
                    // An interaction at distance t: power reweighted for chromatic σ_t.
                    let phi_at = phi * m.collision_weight(t);
                    // Photons stored at every collision have density σ_t · fluence, while
                    // in-scattering needs σ_s · fluence: a stored photon carries the
                    // scattered share of its power, Φ σ_s/σ_t.
                    let phi_stored = phi_at * m.albedo();
                    after = "medium collision";
                    check!(phi_stored, depth + 1);
                    let x = o + d * t;
                    let path_before = specular_bounces + diffuse_bounces + medium_scatters;
                    let volume_caustic = specular_bounces > 0 && diffuse_bounces == 0 && medium_scatters == 0;
                    if M::CAUSTIC_PATHS_ONLY {
                        // L S+ M: a volume caustic; anything else belongs to the global pass.
                        if volume_caustic {
                            vol.push_carrying(x, phi_stored, -d, Vec3::ZERO, flags::surface::CAUSTIC, w);
                        }
                        return depth as u64 + 1;
                    }
                    // Not the first flight from a light shadow rays reach (its single
                    // scattering is ray-marched), and not a volume caustic when the caustic
                    // pass takes those.
                    if (path_before > 0 || from_volume_light)
                        && !(volume_caustic && ctx.volume_caustics_elsewhere)
                    {
                        vol.push_carrying(
                            x,
                            phi_stored,
                            -d,
                            Vec3::ZERO,
                            flags::volume::with_order(medium_scatters),
                            w,
                        );
                    }
                    let Some(scattered) = R::roulette(m.albedo(), phi_at, rng.uniform()) else {
                        return depth as u64 + 1;
                    };
                    phi = scattered;
                    after = "medium scattering";
                    d = sample_henyey_greenstein(d, m.g, rng.uniform2());
                    o = x;
                    medium_scatters += 1;
                    last_event_in_medium = true;
                    continue;
                }
                if t_hit.is_finite() {
                    phi *= m.pass_weight(t_hit);
                }
            }
            None => {}
        }
        after = if !stack.is_empty() {
            "segment in a volume"
        } else {
            "segment"
        };
        check!(phi, depth + 1);
        let Some(hit) = hit else {
            return depth as u64 + 1;
        };
        let sp = geom.surface_point(&hit);
        let material = geom.record(&sp).material;
        // Orient the frame to the side the photon arrives from.
        let wo = -d;
        let front = wo.dot(sp.ng) >= 0.0;
        // An RGB photon meeting a dispersive interface takes one wavelength here.
        if ctx.spectral && w == Wavelength::Rgb && geom.volumes.disperses_at(&stack, sp.surface, front) {
            (w, phi) = Wavelength::split_power(phi, u_lambda, ctx.wavelengths);
            after = "choice of a wavelength";
            check!(phi, depth + 1);
        }
        // The interface's relative index (at the photon's wavelength), and the volumes past
        // it; a false hit (a volume's boundary inside a higher-priority one) is crossed
        // without interacting.
        let (eta, beyond) = match geom.volumes.crossing(&stack, sp.surface, front, w) {
            Ok(c) => c,
            Err(passed) => {
                stack = passed;
                o = geom.spawn(sp.origin(), sp.ng, d);
                continue;
            }
        };
        let (ng, ns) = if wo.dot(sp.ng) >= 0.0 {
            (sp.ng, sp.ns)
        } else {
            (-sp.ng, -sp.ns)
        };
        // The normal photons keep: the surface's, before any normal map.
        let n_store = if wo.dot(sp.ng) >= 0.0 {
            sp.n_surface
        } else {
            -sp.n_surface
        };
        let xi = rng.uniform();
        // A textured surface stores at every texel, whatever its material there (mirror
        // texels too), each photon with its incident direction: the estimates at its diffuse
        // and glossy texels then see one population of the flux arriving at the surface.
        let textured = matches!(geom.surface_textures.get(sp.surface as usize), Some(Some(_)));
        if !material.is_specular() || textured {
            // A surface with a diffuse or glossy part stores the photon arriving (its full
            // power: the estimate applies f_r), then the roulette picks the way on. Glossy
            // surfaces keep its incident direction instead of the normal.
            let incident = if material.is_glossy() || textured {
                flags::surface::INCIDENT
            } else {
                0
            };
            if M::CAUSTIC_PATHS_ONLY {
                // L S+ D, and a volume light's first diffuse hit (no shadow ray reaches it).
                if (specular_bounces > 0 || from_volume_light) && diffuse_bounces == 0 {
                    out.push_carrying(sp.p, phi, wo, n_store, flags::surface::CAUSTIC | incident, w);
                }
            } else {
                let mut flag = if depth == 0 {
                    flags::surface::DIRECT
                } else if diffuse_bounces == 0 && medium_scatters == 0 {
                    flags::surface::CAUSTIC
                } else {
                    0
                };
                if last_event_in_medium {
                    flag |= flags::surface::MEDIUM_LAST;
                }
                out.push_carrying(sp.p, phi, wo, n_store, flag | incident, w);
            }
        }
        if M::CAUSTIC_PATHS_ONLY && !material.has_specular() {
            return depth as u64 + 1; // the caustic pass ends at its first non-specular surface
        }
        // The seed's roulette over the diffuse part d and the specular part s (a mirror's
        // reflectance, a mixed surface's s, a glossy BRDF's lobes' albedos at wo); glass
        // has s = 1, and Fresnel picks its lobe.
        let (d_part, s_part) = material.roulette_reflectances(wo, ns);
        let (d_part, s_part) = (w.tint(d_part), w.tint(s_part));
        let Some((lobe, p_lobe)) = R::choose_lobe(d_part, s_part, phi, xi) else {
            return depth as u64 + 1;
        };
        if material.is_glossy() {
            // ---- A glossy lobe: f_lobe |cos| / (pdf_lobe P_lobe) ----
            let glossy_lobe = match lobe {
                Lobe::Diffuse => GlossyLobe::Diffuse,
                Lobe::Specular => GlossyLobe::Specular,
            };
            let Some(s) = material.sample_glossy(
                Some(glossy_lobe),
                wo,
                ns,
                ng,
                eta,
                rng.uniform(),
                rng.uniform2(),
                TransportMode::Importance,
            ) else {
                return depth as u64 + 1;
            };
            phi = phi * w.tint(s.weight) / p_lobe;
            if s.transmitted {
                stack = beyond;
            }
            after = "glossy vertex";
            o = geom.spawn(sp.origin(), sp.ng, s.wi);
            d = s.wi;
            diffuse_bounces += 1;
            last_event_in_medium = false;
            continue;
        }
        match lobe {
            Lobe::Diffuse => {
                if M::CAUSTIC_PATHS_ONLY {
                    return depth as u64 + 1;
                }
                // No shading-normal adjoint here: it would make photon transport follow the
                // camera's shading-normal BSDF, which is not energy conserving (an albedo
                // 0.999 smooth furnace lost 60% over its ~1000 bounces), and pbrt's SPPM
                // leaves it out too; `transport::interreflection_off_a_coarse_smooth_shaded_
                // diffuse_sphere` agrees with the oracle without it (+0.55%, 2.5σ).
                phi = phi * d_part / p_lobe;
                after = "diffuse vertex";
                let mut wi = Frame::from_normal(ns).to_world(cosine_hemisphere(rng.uniform2()));
                if wi.dot(ng) <= 0.0 {
                    wi = Frame::from_normal(ng).to_world(cosine_hemisphere(rng.uniform2()));
                }
                o = geom.spawn(sp.origin(), sp.ng, wi);
                d = wi;
                diffuse_bounces += 1;
                last_event_in_medium = false;
            }
            Lobe::Specular => {
                // Mirrors and glass by the rule every pass uses, in importance mode (photons
                // carry flux: no 1/η² at a refraction). The roulette kept the photon with
                // P_s and scaled its power by s/P_s; for glass (s = 1, P_s = 1) the Fresnel
                // split picks reflection or refraction with the same uniform number.
                let m = material;
                let Some(s) = m.sample_specular(wo, ns, ng, eta, xi, TransportMode::Importance) else {
                    return depth as u64 + 1;
                };
                if let Some((v, plan)) = (s.transmitted && ctx.diffusion)
                    .then_some(ctx.plan)
                    .flatten()
                    .and_then(|plan| Some((plan.enters_diffusion(&geom.volumes, &stack, &beyond)?, plan)))
                {
                    // ---- Into a diffusion volume: the flux stays, R_d of it comes back out ----
                    if M::CAUSTIC_PATHS_ONLY {
                        return depth as u64 + 1; // the global pass carries this flux
                    }
                    let dipole = plan.diffusion(v).expect("a diffusion volume");
                    let phi_in = phi * w.tint(s.weight);
                    if specular_bounces + diffuse_bounces + medium_scatters > 0 || from_volume_light {
                        // Not straight from a light shadow rays sample (the points' direct
                        // irradiance holds that).
                        deposits.position.push(sp.p);
                        // In RGB, as the photon maps read a photon of one wavelength.
                        deposits.power.push(match w.nm() {
                            Some(l) => crate::util::spectral::film_rgb(l) * phi_in.x,
                            None => phi_in,
                        });
                        deposits.normal.push(ng);
                        deposits.volume.push(v);
                    }
                    let Some(back) = R::roulette(w.tint(dipole.total()), phi_in, rng.uniform()) else {
                        return depth as u64 + 1;
                    };
                    let (local, lobe) = dipole.sample_exit(rng.uniform2());
                    let wi = Frame::from_normal(ng).to_world(local);
                    phi = back * lobe;
                    after = "re-emission by the dipole";
                    o = geom.spawn(sp.origin(), sp.ng, wi);
                    d = wi;
                    diffuse_bounces += 1;
                    last_event_in_medium = false;
                    continue;
                }
                phi = match m {
                    Material::Glass { .. } => phi * w.tint(s.weight),
                    _ => phi * s_part / p_lobe,
                };
                if s.transmitted {
                    stack = beyond;
                }
                // Shading normals are not reciprocal: a photon leaving a smooth-shaded vertex
                // carries |ωo·n_s| |ωi·n_g| / (|ωo·n_g| |ωi·n_s|) (Veach's thesis §5.3), ωo
                // back along the arriving photon, ωi the scattered direction.
                phi *= shading_normal_adjoint(wo, s.wi, sp.ns, sp.ng);
                after = "specular vertex";
                o = geom.spawn(sp.origin(), sp.ng, s.wi);
                d = s.wi;
                specular_bounces += 1;
                // Mirrors and glass keep `last_event_in_medium`: light scattered by the
                // medium and then focused by glass (L M S+ D) reaches the camera's diffuse
                // points through the same direct lookup as L M D.
            }
        }
    }
    ctx.max_depth as u64
}

/// Veach's adjoint factor for importance transport at a vertex with shading normal `ns` and
/// geometric normal `ng`: |ωo·n_s| |ωi·n_g| / (|ωo·n_g| |ωi·n_s|); 1 on flat surfaces, and
/// 1 where a cosine vanishes (grazing directions, which carry no power).
#[inline]
pub fn shading_normal_adjoint(wo: Vec3, wi: Vec3, ns: Vec3, ng: Vec3) -> f32 {
    let den = wo.dot(ng).abs() * wi.dot(ns).abs();
    if den > 0.0 {
        wo.dot(ns).abs() * wi.dot(ng).abs() / den
    } else {
        1.0
    }
}
