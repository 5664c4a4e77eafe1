//! Stage `Emit`: photons leave the lights.
//!
//! Reads: [`SceneGeometry`], [`LightSet`], [`ProjectionMaps`], [`RenderSettings`], `Medium`.
//! Writes: [`PhotonRays<M>`].
//! Cost: O(n) samples; no rays are traced here.
//!
//! Photons leave each light only into the cells of its projection map
//! ([`ProjectionMaps`]) that can reach the map's targets: the meshes' bounding spheres for
//! the global map (every direction with an unbounded medium), the bounding spheres of the
//! specular objects for the caustic map. The photon budget of a map is split among the
//! emitters by power (sum of channels) times coverage, so a light aimed away from the scene
//! takes none. Each photon of emitter i carries c_i Φ_i / n_i, with c_i its coverage and
//! n_i every emission sample taken in the marked cells, including directions skipped
//! because they still miss the target. The first four dimensions of emission come from a
//! shifted R_4 low-discrepancy sequence (photon j's first attempt is point j), which
//! stratifies the photons over the light; retries after a miss are independent random
//! samples.

use std::time::Instant;

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::geometry::SceneGeometry;
use crate::lights::{Emitter, LightSet};
use crate::nested::MediumStack;
use crate::photon::{PhotonPass, PhotonRays};
use crate::projection::{ProjectionMaps, photon_targets};
use crate::report::{RenderStats, Stage, StageTimes};
use crate::rng::{Domain, Rng, kronecker};
use crate::settings::RenderSettings;

/// Emission attempts per photon before giving up on a target nothing points at.
const MAX_ATTEMPTS: u64 = 4096;

/// Emits the photons of map `M` into [`PhotonRays<M>`].
pub fn emit_photons<M: PhotonPass>(
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    projection: Res<ProjectionMaps>,
    settings: Res<RenderSettings>,
    medium: Option<Res<crate::medium::Medium>>,
    mut stats: ResMut<RenderStats>,
    mut times: ResMut<StageTimes>,
    mut commands: Commands,
) {
    let start = Instant::now();
    let budget = if M::CAUSTIC_PATHS_ONLY {
        settings.caustic_photons
    } else {
        settings.global_photons
    } as u64;
    let maps = if M::CAUSTIC_PATHS_ONLY {
        &projection.caustic
    } else {
        &projection.global
    };
    let weights: Vec<f64> = lights
        .power
        .iter()
        .zip(maps)
        .map(|(p, m)| p.element_sum().max(0.0) as f64 * m.coverage)
        .collect();
    let total: f64 = weights.iter().sum();
    let (targets, aim) = photon_targets(&geom, M::CAUSTIC_PATHS_ONLY, projection.unbounded_medium);
    let mut rays = PhotonRays::<M>::default();
    if total > 0.0 && (!geom.is_empty() || medium.is_some()) && targets.as_ref().is_none_or(|t| !t.is_empty())
    {
        for (li, emitter) in lights.emitters.iter().enumerate() {
            let n = ((budget as f64) * weights[li] / total).round() as u64;
            if n == 0 {
                continue;
            }
            let mut shift_rng = Rng::new(
                settings.seed,
                Domain::EmissionShift,
                (li as u64) << 1 | M::CAUSTIC_PATHS_ONLY as u64,
            );
            let shift: [f64; 4] = std::array::from_fn(|_| shift_rng.uniform() as f64);
            let samples: Vec<(Option<crate::lights::EmittedRay>, u64)> = (0..n)
                .into_par_iter()
                .map(|j| {
                    let mut retry = None;
                    for a in 0..MAX_ATTEMPTS {
                        // The first attempt is point j of the sequence; retries are
                        // independent, so the accepted directions are distributed like the
                        // emission restricted to the target (a fixed shift of the sequence,
                        // point j + a n, moves every miss by the same vector and piles the
                        // retries up where that vector lands: +77% caustic power at 200k).
                        let u = if a == 0 {
                            std::array::from_fn(|d| kronecker(j, d, shift[d]))
                        } else {
                            let rng = retry.get_or_insert_with(|| {
                                Rng::new(
                                    settings.seed,
                                    Domain::EmissionRetry,
                                    (li as u64) << 40 | j << 1 | M::CAUSTIC_PATHS_ONLY as u64,
                                )
                            });
                            std::array::from_fn(|_| rng.uniform())
                        };
                        let ray = emitter.sample_emission(&geom, aim, u, &maps[li]);
                        let reaches = targets
                            .as_ref()
                            .is_none_or(|t| t.iter().any(|s| s.hit_by(ray.origin, ray.dir)));
                        if ray.weight.max_element() > 0.0 && reaches {
                            return (Some(ray), a + 1);
                        }
                    }
                    (None, MAX_ATTEMPTS)
                })
                .collect();
            let attempts: u64 = samples.par_iter().map(|s| s.1).sum();
            let per_photon = lights.power[li] * (maps[li].coverage / attempts as f64) as f32;
            let kept: Vec<_> = samples.into_par_iter().filter_map(|s| s.0).collect();
            // A light inside volumes (a lamp under water) starts its photons in them; a
            // glowing volume's photons start in the volumes around each origin.
            let first = rays.origin.len() as u32;
            let mut start_at = |i: u32, inside: MediumStack| {
                if rays.starts.last().map_or(!inside.is_empty(), |s| s.1 != inside) {
                    rays.starts.push((i, inside));
                }
            };
            if let Emitter::Volume(_) = emitter {
                for (k, r) in kept.iter().enumerate() {
                    start_at(first + k as u32, r.start.unwrap_or(MediumStack::OUTSIDE));
                }
                rays.from_volume_lights.push(first..first + kept.len() as u32);
            } else {
                start_at(first, light_volumes(&geom, emitter));
            }
            rays.origin.par_extend(kept.par_iter().map(|r| r.origin));
            rays.dir.par_extend(kept.par_iter().map(|r| r.dir));
            rays.power
                .par_extend(kept.par_iter().map(|r| per_photon * r.weight));
            rays.emitted += attempts;
        }
    }
    stats.emitted.push((M::NAME.to_string(), rays.emitted));
    commands.insert_resource(rays);
    times.record(Stage::EmitPhotons(M::NAME), start.elapsed());
}

/// The volumes a light's photons start in: those around a punctual light's position, or
/// just in front of an area light's first triangle (directional light: none, it is at
/// infinity; a volume light's photons find theirs one by one).
fn light_volumes(geom: &SceneGeometry, emitter: &Emitter) -> MediumStack {
    use crate::scene::Light;
    let at = match emitter {
        Emitter::Punctual(Light::Point { position, .. } | Light::Spot { position, .. }) => *position,
        Emitter::Punctual(Light::Directional { .. }) | Emitter::Volume(_) => return MediumStack::OUTSIDE,
        Emitter::Area(a) => {
            let Some(&t) = a.tris.first() else {
                return MediumStack::OUTSIDE;
            };
            let [v0, v1, v2] = geom.verts[t as usize];
            let c = (v0 + v1 + v2) / 3.0;
            geom.spawn(
                crate::geometry::Origin::exact(c),
                geom.ng[t as usize],
                geom.ng[t as usize],
            )
        }
    };
    geom.volumes_at(at)
}
