//! The volume map's estimate (Jensen & Christensen 1998): radiance scattered towards the
//! camera at a point of a medium, from the k nearest volume photons in a ball, with the
//! share of the ball that lies in the medium where a face cuts it.

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::media::medium::henyey_greenstein;
use crate::photon::estimate::boundary_photon;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::store::Volume;

/// The volume map's estimate of the radiance scattered into direction `-d` at `x`, per
/// unit σ_s-free length: Σ p(ω_p · d) Φ_p / (f(r) (4/3) π r³), W/(m³ sr), over the k
/// nearest photons, the boundary photon left out. Henyey-Greenstein phase with asymmetry
/// `g`. `inside(r)` is the share f of the ball of radius r that lies in the medium (1 away
/// from its faces; a ball cut by a face holds photons on one side only, and dividing by
/// the whole ball's volume would leave the estimate low there). (The stored powers already
/// carry the scattering albedo: no σ_s factor here.)
#[inline]
pub fn in_scattered_radiance(
    map: &PhotonMap<Volume>,
    x: Vec3,
    d: Vec3,
    g: f32,
    (k, max_r2): (usize, f32),
    inside: impl Fn(f32) -> f32,
    scratch: &mut KnnScratch,
) -> Spectrum {
    let r2 = map.knn(x, k, max_r2, scratch, |_| true);
    if scratch.is_empty() || r2 <= 0.0 {
        return Spectrum::ZERO;
    }
    let skip = boundary_photon(scratch, r2);
    let sum: Spectrum = scratch
        .found()
        .filter(|(j, _)| Some(*j) != skip)
        .map(|(j, _)| map.power(j) * henyey_greenstein(map.dir(j).dot(d), g))
        .sum();
    let r = r2.sqrt();
    sum / (inside(r) * (4.0 / 3.0 * PI * r2 * r))
}

/// Share of a ball of radius `r` on the near side of a plane `h` from its centre (h ≥ 0):
/// 1 − (1 − h/r)² (2 + h/r) / 4 where the plane cuts it, else 1.
#[inline]
pub fn ball_share_within(h: f32, r: f32) -> f32 {
    if h >= r || r <= 0.0 {
        return 1.0;
    }
    let x = h / r;
    1.0 - (1.0 - x) * (1.0 - x) * (2.0 + x) / 4.0
}
