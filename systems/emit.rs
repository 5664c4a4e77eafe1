//! Stage `Emit`: photons leave the lights.
//!
//! Reads: [`SceneGeometry`], [`LightSet`], [`ProjectionMaps`], [`EmissionParams`], [`Seed`], `Medium`.
//! Writes: [`PhotonRays<M>`] (which attempt of each photon reached the target: the photon
//! pass regenerates the rays, [`crate::photon::emission`]).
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

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::lights::projection::{ProjectionMaps, photon_targets};
use crate::photon::emission::Emission;
use crate::photon::emission::EmissionParams;
use crate::photon::store::EmitterRun;
use crate::photon::store::{PhotonPass, PhotonRays};
use crate::util::report::RenderStats;
use crate::util::rng::Seed;
use crate::util::rng::{Domain, Rng};

/// Emission attempts per photon before giving up on a target nothing points at (fits the
/// 16-bit attempt column).
const MAX_ATTEMPTS: u64 = 4096;
const _: () = assert!(MAX_ATTEMPTS <= u16::MAX as u64);

/// Emits the photons of map `M` into [`PhotonRays<M>`].
pub fn emit_photons<M: PhotonPass>(
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    projection: Res<ProjectionMaps>,
    emission_params: Res<EmissionParams>,
    seed: Res<Seed>,
    medium: Option<Res<crate::media::medium::Medium>>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let budget = if M::CAUSTIC_PATHS_ONLY {
        emission_params.caustic_photons
    } else {
        emission_params.global_photons
    } as u64;
    let emission = Emission::new::<M>(&geom, &lights, &projection, seed.0);
    let maps = emission.maps();
    let weights: Vec<f64> = lights
        .power
        .iter()
        .zip(maps)
        .map(|(p, m)| p.element_sum().max(0.0) as f64 * m.coverage)
        .collect();
    let total: f64 = weights.iter().sum();
    let (targets, _) = photon_targets(&geom, M::CAUSTIC_PATHS_ONLY, projection.unbounded_medium);
    let mut rays = PhotonRays::<M>::default();
    if total > 0.0 && (!geom.is_empty() || medium.is_some()) && targets.as_ref().is_none_or(|t| !t.is_empty())
    {
        for li in 0..lights.emitters.len() {
            let n = ((budget as f64) * weights[li] / total).round() as u64;
            if n == 0 {
                continue;
            }
            let mut shift_rng = Rng::new(
                seed.0,
                Domain::EmissionShift,
                (li as u64) << 1 | M::CAUSTIC_PATHS_ONLY as u64,
            );
            let shift: [f64; 4] = std::array::from_fn(|_| shift_rng.uniform() as f64);
            // Retries are independent, so the accepted directions are distributed like the
            // emission restricted to the target (a fixed shift of the sequence, point
            // j + a n, moves every miss by the same vector and piles the retries up where
            // that vector lands: +77% caustic power at 200k).
            let first = rays.attempt.len() as u32;
            rays.attempt.par_extend((0..n).into_par_iter().map(|j| {
                let (ray, attempts) = emission.first_accepted(li, j, &shift, MAX_ATTEMPTS, |ray| {
                    ray.weight.max_element() > 0.0
                        && targets
                            .as_ref()
                            .is_none_or(|t| t.iter().any(|s| s.hit_by(ray.origin, ray.dir)))
                });
                if ray.is_some() { attempts as u16 } else { 0 }
            }));
            let attempts: u64 = rays.attempt[first as usize..]
                .par_iter()
                .map(|&a| if a == 0 { MAX_ATTEMPTS } else { a as u64 })
                .sum();
            rays.runs.push(EmitterRun {
                light: li as u32,
                first,
                sample: 0,
                power: lights.power[li] * (maps[li].coverage / attempts as f64) as f32,
                shift,
                // A light inside volumes (a lamp under water) starts its photons in them;
                // a glowing volume's photons start in the volumes around each origin.
                start: emission.light_volumes(li),
            });
            rays.emitted += attempts;
        }
    }
    stats.emitted.push((M::NAME.to_string(), rays.emitted));
    commands.insert_resource(rays);
}
