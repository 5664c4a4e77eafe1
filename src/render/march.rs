//! Ray marching a camera segment through a medium, the scene's or a volume's (path classes
//! L M and L … M along the segment): single scattering by shadow rays to every emitter at
//! points drawn equi-angularly towards a point on it (Kulla & Fajardo 2012: the density
//! cancels the 1/r² of a light the segment passes close to, where uniform points give
//! unbounded variance), and multiple scattering (and volume caustics) from the volume map
//! at stratified points.

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::media::medium::{Medium, henyey_greenstein};
use crate::media::nested::MediumStack;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::Search;
use crate::photon::store::Volume;
use crate::photon::volume_estimate::{SegmentSide, in_scattered_radiance};
use crate::util::rng::Rng;
use crate::util::spectral::Wavelength;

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
    /// of length `length` (m) through `medium`, W/(m² sr): Σ T(t) S(t) Δt over `steps`
    /// points (equi-angular ones for each light's single scattering, stratified ones for
    /// the volume map) up to the reach, where the transmittance of the clearest channel that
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
        let sigma_max = m.sigma_t().max_element();
        let steps = self.steps.max(1);
        let t_max = length.min(6.9 / sigma_min);
        let dt = t_max / steps as f32;
        let mut l = Spectrum::ZERO;
        let single = self.single_scattering;
        // The volume estimate counts the segment's side of the faces it starts and ends on.
        let side = SegmentSide::of_segment(o, d, length, planes);
        for i in 0..steps {
            let t = (i as f32 + rng.uniform()) * dt;
            let x = o + d * t;
            let mut source = Spectrum::ZERO;
            // ---- Single scattering: shadow rays through the medium ----
            for emitter in self.lights.emitters.iter().filter(|_| single) {
                let u = rng.uniform2();
                // The step's point: equi-angular towards the light's point, stratum i of
                // its angle; uniform in the step (the scattering point's own) for a light
                // without a position. Weight: Δt = 1 / (steps · pdf).
                let (ts, weight) = match emitter.position_for(self.geom, u) {
                    Some(y) => equi_angular(o, d, y, t_max, (i as f32 + rng.uniform()) / steps as f32)
                        .map_or((t, dt), |(ts, pdf)| (ts, 1.0 / (steps as f32 * pdf))),
                    None => (t, dt),
                };
                let xs = o + d * ts;
                let Some(ls) = emitter.sample_li(self.geom, xs, u) else {
                    continue;
                };
                let tr = self
                    .geom
                    .transmittance((xs, ls.wi, ls.dist), stack, self.outside, w);
                if tr.max_element() > 0.0 {
                    let phase = henyey_greenstein(ls.wi.dot(d), m.g);
                    l += m.transmittance(ts) * m.sigma_s * phase * ls.li_over_pdf * tr * weight;
                }
            }
            // ---- Multiple scattering (and volume caustics): the volume map ----
            if let Some(map) = self.volume {
                let search = (self.search.k, self.search.max_r2);
                let radius_half = rng.uniform() < 0.5;
                let at = (x, d, m.g, sigma_max);
                source += in_scattered_radiance(map, at, search, (&side, radius_half), scratch);
            }
            l += m.transmittance(t) * source * dt;
        }
        l
    }
}

/// A distance along the ray `o + t d` (unit `d`) in [0, `t_max`] drawn with density
/// ∝ 1/|x(t) − y|² (equal angles seen from `y`) by the uniform `xi`, and that density (1/m).
/// `None` where `y` lies on the ray's line (no angle to spread) or the range is empty.
fn equi_angular(o: Vec3, d: Vec3, y: Vec3, t_max: f32, xi: f32) -> Option<(f32, f32)> {
    let delta = (y - o).dot(d);
    let h = (o + d * delta - y).length();
    if !(h > 1e-6 * (delta.abs() + t_max) && t_max > 0.0) {
        return None;
    }
    let (a, b) = ((-delta / h).atan(), ((t_max - delta) / h).atan());
    let theta = a + xi * (b - a);
    let t = (delta + h * theta.tan()).clamp(0.0, t_max);
    let r = t - delta;
    let pdf = h / ((b - a) * (h * h + r * r));
    (pdf > 0.0 && pdf.is_finite()).then_some((t, pdf))
}

/// The march through media along camera segments. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct MediaParams {
    /// Ray-marching points per camera-ray segment through a medium (stratified; the camera
    /// samples average them). Default 4.
    pub march_steps: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The equi-angular density integrates ∫ 1/(h² + (t−Δ)²) dt exactly: the mean of
    /// f/pdf is the integral, with no variance for f ∝ the density itself.
    #[test]
    fn equi_angular_is_exact_for_its_own_shape() {
        let (o, d, y, t_max) = (Vec3::ZERO, Vec3::X, Vec3::new(0.7, 0.05, 0.0), 2.0);
        let (h, delta) = (0.05f64, 0.7f64);
        let exact = (((t_max as f64 - delta) / h).atan() + (delta / h).atan()) / h;
        for i in 0..64 {
            let (t, pdf) = equi_angular(o, d, y, t_max, (i as f32 + 0.5) / 64.0).unwrap();
            let f = 1.0 / (h * h + (t as f64 - delta).powi(2));
            assert!(
                (f / pdf as f64 - exact).abs() <= 1e-3 * exact,
                "{t}: {} vs {exact}",
                f / pdf as f64
            );
        }
        assert!(equi_angular(o, d, Vec3::new(0.5, 0.0, 0.0), t_max, 0.5).is_none());
    }
}
