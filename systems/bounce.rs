//! Stage `Bounce`: the photon pass of map `M`, its photons traced with roulette rule `R`
//! by the tracer ([`crate::photon::tracing`]) in fixed chunks, in parallel.
//!
//! Reads: [`PhotonRays<M>`], [`SceneGeometry`], [`LightSet`], [`ProjectionMaps`], `Medium`,
//! [`Effects`], [`Seed`], [`EmissionParams`], [`TracingParams`], [`SpectralParams`],
//! [`TranslucencyPlan`]. Writes: [`StoredPhotons<M>`], the pass's [`VolumeScatter<M>`] in a
//! scene with media, and (the global pass, under the translucency effect)
//! [`SubsurfaceDeposits`]. Cost: ~3 ray segments per global photon path.

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::lights::projection::ProjectionMaps;
use crate::media::medium::Medium;
use crate::photon::deposits::SubsurfaceDeposits;
use crate::photon::emission::{Emission, EmissionParams};
use crate::photon::roulette::InteractionRule;
use crate::photon::store::{PhotonPass, PhotonRays, StoredPhotons, Volume, VolumeScatter};
use crate::photon::tracing::{PassParams, PathContext, PathLog, PhotonFault, TracingParams};
use crate::scene::effects::Effects;
use crate::scene::translucency::TranslucencyPlan;
use crate::util::report::{InvalidValue, Progress, RenderStats};
use crate::util::rng::{Seed, mix64};
use crate::util::spectral::SpectralParams;

/// Photons per work item; fixed, so the result does not depend on the thread count.
const CHUNK: usize = 4096;

/// Chunks traced between two checks of the volume store against
/// [`TracingParams::max_volume_photons`]. When the store is over budget, each photon in it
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
    // Per chunk: segments traced, invalid photons, the first invalid one, glossy bounces.
    type Chunk = (u64, u64, Option<(usize, PhotonFault)>, u64);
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
                    let (mut segments, mut invalid, mut first, mut glossy) = (0, 0, None, 0);
                    let range = c * CHUNK..((c + 1) * CHUNK).min(rays.len());
                    for i in range.clone() {
                        let mut log = PathLog::default();
                        let stores = (&mut out, &mut vol, &mut deposits);
                        segments += ctx.trace::<M, R>(&rays, i, stores, &mut |_, _| {}, &mut log);
                        glossy += log.glossy_bounces;
                        if let Some(f) = log.fault {
                            invalid += 1;
                            first = first.or(Some((i, f)));
                        }
                    }
                    for l in 0..level {
                        vol = thin_half(vol, seed.0, c as u64, l);
                    }
                    bar.inc(range.len() as u64);
                    (out, (segments, invalid, first, glossy), vol, deposits)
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
    stats.glossy.photon_bounces += chunks.iter().map(|c| c.3).sum::<u64>();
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
    stats.capped_photon_paths.push((
        M::NAME.to_string(),
        ctx.capped.load(std::sync::atomic::Ordering::Relaxed),
    ));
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
