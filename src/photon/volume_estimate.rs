//! The volume map's estimate (Jensen & Christensen 1998): radiance scattered towards the
//! camera at a point of a medium, from the k nearest volume photons in a ball, counting
//! only the camera segment's side of the surfaces it starts and ends on, over the share of
//! the ball on that side.

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::media::medium::henyey_greenstein;
use crate::photon::estimate::boundary_photon;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::store::Volume;

/// The volume map's estimate of the radiance scattered into direction `-d` at `x`, per
/// unit σ_s-free length: Σ p(ω_p · d) Φ_p / (f(r) (4/3) π r³), W/(m³ sr), over the k
/// nearest photons on `side`'s side of its planes, the boundary photon left out.
/// Henyey-Greenstein phase with asymmetry `g`. f(r) is the share of the ball of radius r
/// on that side ([`SegmentSide::share`]): near a face the photons and the volume they are
/// counted over are the same half-ball's, whether the far side is another medium, a
/// surface with the same medium behind it (a floor, a lamp) or nothing. (The stored powers
/// already carry the scattering albedo: no σ_s factor here.)
#[inline]
pub fn in_scattered_radiance(
    map: &PhotonMap<Volume>,
    (x, d, g): (Vec3, Vec3, f32),
    (k, max_r2): (usize, f32),
    side: &SegmentSide,
    scratch: &mut KnnScratch,
) -> Spectrum {
    let r2 = map.knn(x, k, max_r2, scratch, |j| side.keeps(map.position(j)));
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
    sum / (side.share(x, r) * (4.0 / 3.0 * PI * r2 * r))
}

/// The side of a camera segment's surfaces that the volume estimate counts: up to two
/// planes (through the segment's start and end, each with the surface's normal there),
/// each keeping the half-space the segment lies in.
#[derive(Clone, Copy, Debug)]
pub struct SegmentSide {
    /// A point of each plane and its unit normal towards the segment; a zero normal for
    /// no plane (a segment that starts at the camera or leaves the scene).
    planes: [(Vec3, Vec3); 2],
}

impl SegmentSide {
    /// The side of the segment from `o` along unit `d` of length `length` (m) of the
    /// planes with geometric normals `normals` (either orientation; zero for none) at its
    /// start and end.
    pub fn of_segment(o: Vec3, d: Vec3, length: f32, normals: [Vec3; 2]) -> Self {
        // Towards the segment: along d at its start, against d at its end.
        let towards = |n: Vec3, s: f32| if n.dot(d) * s >= 0.0 { n } else { -n };
        let end = if length.is_finite() { o + d * length } else { o };
        Self {
            planes: [(o, towards(normals[0], 1.0)), (end, towards(normals[1], -1.0))],
        }
    }

    /// Whether point `p` lies on the segment's side of both planes.
    #[inline]
    pub fn keeps(&self, p: Vec3) -> bool {
        self.planes.iter().all(|(q, n)| (p - *q).dot(*n) >= 0.0)
    }

    /// Share of the ball of radius `r` about `x` on the segment's side: the ball less its
    /// caps past each plane (their overlap, where both cut it deep, is not added back: at
    /// most three quarters are taken away).
    #[inline]
    pub fn share(&self, x: Vec3, r: f32) -> f32 {
        let cut = |(q, n): &(Vec3, Vec3)| {
            if *n == Vec3::ZERO {
                0.0
            } else {
                1.0 - ball_share_within((x - *q).dot(*n).max(0.0), r)
            }
        };
        (1.0 - cut(&self.planes[0]) - cut(&self.planes[1])).max(0.25)
    }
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
