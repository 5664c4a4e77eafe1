//! Photon emission as a function of the photon's index: the emission stage keeps, per
//! photon, only which attempt reached the target ([`PhotonRays`], 2 bytes a photon), and
//! the photon pass regenerates each ray from it where it traces it, so no pass holds the
//! rays of all its photons at once.
//!
//! Photon j of emitter i tries directions until one can reach the map's targets: its first
//! attempt is point j of the emitter's shifted R_4 sequence, retries are independent random
//! samples from the stream (seed, j, i). Regenerating attempt a replays those draws.

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::geometry::bvh::Sphere;
use crate::lights::emitter::{EmittedRay, Emitter, LightSet};
use crate::lights::projection::{ProjectionMaps, photon_targets};
use crate::lights::projection_map::EmitterProjection;
use crate::media::nested::MediumStack;
use crate::photon::store::{PhotonPass, PhotonRays};
use crate::util::rng::{Domain, Rng, kronecker};
use serde::Serialize;

/// One emitted photon, as the photon pass traces it.
#[derive(Clone, Copy, Debug)]
pub struct EmittedPhoton {
    /// Origin, m.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Power Φ, W per channel.
    pub power: Spectrum,
    /// The volumes it starts in.
    pub start: MediumStack,
    /// It left a volume light, which no shadow ray samples: its first diffuse hit belongs
    /// to the caustic map.
    pub from_volume_light: bool,
}

/// What emitting (or regenerating) the photons of one map reads.
pub struct Emission<'a> {
    geom: &'a SceneGeometry,
    lights: &'a LightSet,
    maps: &'a [EmitterProjection],
    aim: Option<&'a Sphere>,
    seed: u64,
    caustic: bool,
}

impl<'a> Emission<'a> {
    /// The emission of map `M`'s photons with `seed`.
    pub fn new<M: PhotonPass>(
        geom: &'a SceneGeometry,
        lights: &'a LightSet,
        projection: &'a ProjectionMaps,
        seed: u64,
    ) -> Self {
        let maps = if M::CAUSTIC_PATHS_ONLY {
            &projection.caustic
        } else {
            &projection.global
        };
        let (_, aim) = photon_targets(geom, M::CAUSTIC_PATHS_ONLY, projection.unbounded_medium);
        Emission {
            geom,
            lights,
            maps,
            aim,
            seed,
            caustic: M::CAUSTIC_PATHS_ONLY,
        }
    }

    /// The emitters' projection maps for this map.
    pub fn maps(&self) -> &[EmitterProjection] {
        self.maps
    }

    /// The random point of attempt `a` (0-based) of sample `j` of emitter `li`: point j of
    /// the shifted sequence first, then independent draws from `retry` (created at the
    /// first retry; attempts must be asked for in order).
    fn attempt_u(&self, li: usize, j: u64, a: u64, shift: &[f64; 4], retry: &mut Option<Rng>) -> [f32; 4] {
        if a == 0 {
            return std::array::from_fn(|d| kronecker(j, d, shift[d]));
        }
        let rng = retry.get_or_insert_with(|| {
            Rng::new(
                self.seed,
                Domain::EmissionRetry,
                (li as u64) << 40 | j << 1 | self.caustic as u64,
            )
        });
        std::array::from_fn(|_| rng.uniform())
    }

    /// Attempts of sample `j` of emitter `li` in order, until `accept` takes one or
    /// `max_attempts` were made: the accepted ray and the attempts made.
    pub fn first_accepted(
        &self,
        li: usize,
        j: u64,
        shift: &[f64; 4],
        max_attempts: u64,
        mut accept: impl FnMut(&EmittedRay) -> bool,
    ) -> (Option<EmittedRay>, u64) {
        let mut retry = None;
        for a in 0..max_attempts {
            let u = self.attempt_u(li, j, a, shift, &mut retry);
            let ray = self.lights.emitters[li].sample_emission(self.geom, self.aim, u, &self.maps[li]);
            if accept(&ray) {
                return (Some(ray), a + 1);
            }
        }
        (None, max_attempts)
    }

    /// Photon `i` of `rays`, regenerated from its accepted attempt; `None` when no attempt
    /// reached the target (the photon is not traced).
    pub fn photon<M: PhotonPass>(&self, rays: &PhotonRays<M>, i: usize) -> Option<EmittedPhoton> {
        let a = rays.attempt[i] as u64;
        if a == 0 {
            return None;
        }
        let run = &rays.runs[rays.runs.partition_point(|r| r.first as usize <= i) - 1];
        let (li, j) = (run.light as usize, run.sample + (i - run.first as usize) as u64);
        let mut retry = None;
        for b in 0..a - 1 {
            self.attempt_u(li, j, b, &run.shift, &mut retry);
        }
        let u = self.attempt_u(li, j, a - 1, &run.shift, &mut retry);
        let emitter = &self.lights.emitters[li];
        let ray = emitter.sample_emission(self.geom, self.aim, u, &self.maps[li]);
        Some(EmittedPhoton {
            origin: ray.origin,
            dir: ray.dir,
            power: run.power * ray.weight,
            start: ray.start.unwrap_or(run.start),
            from_volume_light: matches!(emitter, Emitter::Volume(_)),
        })
    }

    /// The volumes a light's photons start in: those around a punctual light's position,
    /// or just in front of an area light's first triangle (directional light: none, it is
    /// at infinity; a volume light's photons find theirs one by one).
    pub fn light_volumes(&self, li: usize) -> MediumStack {
        use crate::lights::light::Light;
        let geom = self.geom;
        let at = match &self.lights.emitters[li] {
            Emitter::Punctual(Light::Point { position, .. } | Light::Spot { position, .. }) => *position,
            Emitter::Punctual(Light::Directional { .. }) | Emitter::Volume(_) | Emitter::Environment(_) => {
                return MediumStack::OUTSIDE;
            }
            Emitter::Area(a) => {
                let Some(&t) = a.tris.first() else {
                    return MediumStack::OUTSIDE;
                };
                let [v0, v1, v2] = geom.verts[t as usize];
                let c = (v0 + v1 + v2) / 3.0;
                geom.spawn(
                    crate::geometry::bvh::Origin::exact(c),
                    geom.ng[t as usize],
                    geom.ng[t as usize],
                )
            }
        };
        geom.volumes_at(at)
    }
}

/// Every traced photon of map `M` in `world`'s [`PhotonRays<M>`], in photon order (for
/// tests and benchmarks: the photon pass regenerates them one at a time).
pub fn emitted_photons<M: PhotonPass>(world: &bevy_ecs::world::World) -> Vec<EmittedPhoton> {
    let rays = world.resource::<PhotonRays<M>>();
    let emission = Emission::new::<M>(
        world.resource::<SceneGeometry>(),
        world.resource::<LightSet>(),
        world.resource::<ProjectionMaps>(),
        world.resource::<crate::util::rng::Seed>().0,
    );
    (0..rays.len()).filter_map(|i| emission.photon(rays, i)).collect()
}

/// How emission aims photons at a map's targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Aiming {
    /// Only into the cells of the projection maps that can reach a target
    /// ([`crate::lights::projection`]), retrying the misses within them.
    ProjectionMaps,
    /// Anywhere the light emits, retrying every miss (up to 4096 tries a photon).
    Rejection,
}

/// How many photons each map's pass emits and how they are aimed. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct EmissionParams {
    /// Photons emitted for the global map (all lights together). Default 200 000.
    pub global_photons: u32,
    /// Photons emitted towards specular objects for the caustic map. Default 500 000.
    pub caustic_photons: u32,
    /// How photons are aimed. Default projection maps.
    pub aim: Aiming,
}
