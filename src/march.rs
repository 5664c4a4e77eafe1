//! Ray marching a camera segment through a medium, the scene's or a volume's (path classes
//! L M and L … M along the segment): stratified points, at each single scattering by shadow rays to every emitter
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
    /// The volume map, if built.
    pub volume: Option<&'a PhotonMap<Volume>>,
    /// Points per segment.
    pub steps: u32,
    /// Which photons the volume estimate counts.
    pub search: Search,
    /// Shadow rays for single scattering (off for the volume-map view).
    pub single_scattering: bool,
}

impl March<'_> {
    /// Radiance scattered towards `o` along the segment from `o` in unit direction `d`
    /// of length `length` (m) through `medium`, W/(m² sr): Σ T(t) S(t) Δt over stratified
    /// points up to the reach, where the transmittance of the clearest channel that
    /// scatters at all falls below 1e-3 (a channel with σ_t = 0 has σ_s = 0: no glow).
    /// `outside`: the segment is outside every volume, where shadow rays can reach the
    /// lights (inside a volume its boundary blocks them: all its light is in the map).
    #[allow(clippy::too_many_arguments)]
    pub fn in_scattered(
        &self,
        o: Vec3,
        d: Vec3,
        length: f32,
        (m, outside): (&Medium, bool),
        rng: &mut Rng,
        scratch: &mut KnnScratch,
    ) -> Spectrum {
        let sigma_min = m
            .sigma_t()
            .to_array()
            .into_iter()
            .filter(|s| *s > 0.0)
            .fold(f32::INFINITY, f32::min);
        let steps = self.steps.max(1);
        let t_max = length.min(6.9 / sigma_min);
        let dt = t_max / steps as f32;
        let mut l = Spectrum::ZERO;
        let single = self.single_scattering && outside;
        for i in 0..steps {
            let t = (i as f32 + rng.uniform()) * dt;
            let x = o + d * t;
            let mut source = Spectrum::ZERO;
            // ---- Single scattering: shadow rays through the medium ----
            for emitter in self.lights.emitters.iter().filter(|_| single) {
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
