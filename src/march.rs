//! Ray marching a camera segment through a medium, the scene's or a volume's (path classes
//! L M and L … M along the segment): stratified points, at each single scattering by shadow rays to every emitter
//! and multiple scattering (and volume caustics) from the volume map.

use glam::Vec3;

use crate::Spectrum;
use crate::estimate::{Search, ball_share_within, in_scattered_radiance};
use crate::geometry::SceneGeometry;
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::lights::LightSet;
use crate::medium::{Medium, henyey_greenstein};
use crate::nested::MediumStack;
use crate::photon::Volume;
use crate::rng::Rng;
use crate::spectral::Wavelength;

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
    /// The scene's medium outside every volume (what shadow rays cross there).
    pub outside: Option<&'a Medium>,
}

impl March<'_> {
    /// Radiance scattered towards `o` along the segment from `o` in unit direction `d`
    /// of length `length` (m) through `medium`, W/(m² sr): Σ T(t) S(t) Δt over stratified
    /// points up to the reach, where the transmittance of the clearest channel that
    /// scatters at all falls below 1e-3 (a channel with σ_t = 0 has σ_s = 0: no glow).
    /// `stack` and `w`: the volumes the segment lies in and what its path carries, where its
    /// shadow rays start ([`SceneGeometry::transmittance`]: they cross null interfaces; a
    /// refracting boundary blocks them, and the light past it is in the map).
    #[allow(clippy::too_many_arguments)]
    pub fn in_scattered(
        &self,
        o: Vec3,
        d: Vec3,
        length: f32,
        (m, stack, w, planes): (&Medium, &MediumStack, Wavelength, [Vec3; 2]),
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
        let single = self.single_scattering;
        for i in 0..steps {
            let t = (i as f32 + rng.uniform()) * dt;
            let x = o + d * t;
            let mut source = Spectrum::ZERO;
            // ---- Single scattering: shadow rays through the medium ----
            for emitter in self.lights.emitters.iter().filter(|_| single) {
                let Some(ls) = emitter.sample_li(self.geom, x, rng.uniform2()) else {
                    continue;
                };
                let tr = self
                    .geom
                    .transmittance((x, ls.wi, ls.dist), stack, self.outside, w);
                if tr.max_element() > 0.0 {
                    let phase = henyey_greenstein(ls.wi.dot(d), m.g);
                    source += m.sigma_s * phase * ls.li_over_pdf * tr;
                }
            }
            // ---- Multiple scattering (and volume caustics): the volume map ----
            if let Some(map) = self.volume {
                // The volume estimate's ball counts only the medium's side of the planes
                // the segment starts and ends on (their parts past each other's are not
                // subtracted twice: at most three quarters of the ball is taken away).
                let (h0, h1) = (t * d.dot(planes[0]).abs(), (length - t) * d.dot(planes[1]).abs());
                let inside = |r: f32| {
                    let cut = |h: f32, n: Vec3| {
                        if n == Vec3::ZERO {
                            0.0
                        } else {
                            1.0 - ball_share_within(h, r)
                        }
                    };
                    (1.0 - cut(h0, planes[0]) - cut(h1, planes[1])).max(0.25)
                };
                let search = (self.search.k, self.search.max_r2);
                source += in_scattered_radiance(map, x, d, m.g, search, inside, scratch);
            }
            l += m.transmittance(t) * source * dt;
        }
        l
    }
}
