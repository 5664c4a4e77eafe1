//! Ray marching a camera segment through the medium (path classes L M and L … M along the
//! segment): stratified points, at each single scattering by shadow rays to every emitter
//! and multiple scattering (and volume caustics) from the volume map.

use glam::Vec3;

use crate::Spectrum;
use crate::estimate::{Search, in_scattered_radiance};
use crate::geometry::SceneGeometry;
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::lights::LightSet;
use crate::medium::{Medium, henyey_greenstein};
use crate::photon::Volume;
use crate::rng::Rng;

/// What the march reads.
pub struct March<'a> {
    /// Triangles and BVH (shadow rays).
    pub geom: &'a SceneGeometry,
    /// Emitters.
    pub lights: &'a LightSet,
    /// The medium.
    pub medium: &'a Medium,
    /// The volume map, if built.
    pub volume: Option<&'a PhotonMap<Volume>>,
    /// Points per segment.
    pub steps: u32,
    /// Which photons the volume estimate counts.
    pub search: Search,
    /// Shadow rays for single scattering (off for the volume-map view).
    pub single_scattering: bool,
    /// Farthest a segment is marched, m: where the transmittance of the clearest channel
    /// that scatters at all falls below 1e-3 (a channel with σ_t = 0 has σ_s = 0: no glow).
    pub reach: f32,
}

impl<'a> March<'a> {
    /// A march through `medium` with everything else as given; computes the reach.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        geom: &'a SceneGeometry,
        lights: &'a LightSet,
        medium: &'a Medium,
        volume: Option<&'a PhotonMap<Volume>>,
        steps: u32,
        search: Search,
        single_scattering: bool,
    ) -> Self {
        let sigma_min = medium
            .sigma_t()
            .to_array()
            .into_iter()
            .filter(|s| *s > 0.0)
            .fold(f32::INFINITY, f32::min);
        Self {
            geom,
            lights,
            medium,
            volume,
            steps: steps.max(1),
            search,
            single_scattering,
            reach: 6.9 / sigma_min,
        }
    }

    /// Radiance scattered towards `o` along the segment from `o` in unit direction `d`
    /// of length `length` (m), W/(m² sr): Σ T(t) S(t) Δt over stratified points.
    pub fn in_scattered(
        &self,
        o: Vec3,
        d: Vec3,
        length: f32,
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let m = self.medium;
        let t_max = length.min(self.reach);
        let dt = t_max / self.steps as f32;
        let mut l = Spectrum::ZERO;
        for i in 0..self.steps {
            let t = (i as f32 + rng.uniform()) * dt;
            let x = o + d * t;
            let mut source = Spectrum::ZERO;
            // ---- Single scattering: shadow rays through the medium ----
            for emitter in self.lights.emitters.iter().filter(|_| self.single_scattering) {
                let Some(ls) = emitter.sample_li(self.geom, x, rng.uniform2()) else {
                    continue;
                };
                if self.geom.unoccluded(x, ls.wi, ls.dist) {
                    let phase = henyey_greenstein(ls.wi.dot(d), m.g);
                    source += m.sigma_s * phase * ls.li_over_pdf * m.transmittance(ls.dist);
                }
            }
            // ---- Multiple scattering (and volume caustics): the volume map ----
            if let Some(map) = self.volume {
                source += in_scattered_radiance(map, x, d, m.g, self.search.k, self.search.max_r2, scratch);
            }
            l += m.transmittance(t) * source * dt;
        }
        l
    }
}
