//! The volume map's estimate (Jensen & Christensen 1998): radiance scattered towards the
//! camera at a point of a medium, from the k nearest volume photons in a ball (in a dense
//! medium, [`CLUSTER_RADIUS`], a ball whose radius one half of the photon paths sets and
//! the other half's photons fill), counting only the camera segment's side of the surfaces
//! it starts and ends on, with weights that read a density changing across such a face.

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::media::medium::henyey_greenstein;
use crate::photon::estimate::boundary_photon;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::Search;
use crate::photon::store::{Volume, flags};

/// Largest search radius in mean free paths (σ_t · the maximum radius) from which the
/// volume estimate takes its radius from one half of the photon paths and counts the
/// other's ([`in_scattered_radiance`]): below it a path rarely has two collisions in one
/// ball (the albedo-0.95 fog's k nearest of all read 0.08% high at k = 50, σ_t r ≈ 0.1),
/// and one search costs half as much (split everywhere, cornell-fog's march took 53%
/// longer). Decided on the medium and the maximum radius, not on the photons found, so
/// the choice does not depend on the photons it counts.
pub const CLUSTER_RADIUS: f32 = 0.25;

/// The volume map's estimate of the radiance scattered into direction `-d` at `x`, per
/// unit σ_s-free length: Σ w(p) p(ω_p · d) Φ_p, W/(m³ sr), over the photons on `side`'s
/// side of its planes within a radius r, w the ball's kernel ([`SegmentSide::kernel`]:
/// 1 / V away from faces). Henyey-Greenstein phase with asymmetry `g`; `sigma_t` the
/// medium's largest extinction, 1/m.
///
/// r is the distance of the k-th nearest photon, which is left out (for photons placed
/// independently the k − 1 inside give the density exactly: [`boundary_photon`]). In a
/// medium dense enough that the maximum radius spans [`CLUSTER_RADIUS`] mean free paths,
/// one path's collisions (a mean free path apart) are often the k nearest and read high
/// (+0.6% of the +6.3% a slab 20 mean free paths deep at albedo 0.99 showed; +11.7% at
/// k = 12); there the radius comes from one half of the photon paths
/// ([`flags::volume::HALF`], the half `radius_half` names: its k/2 nearest) and the other
/// half's photons within it count, twice their power: a radius the counted photons did
/// not choose, so any correlation within a path leaves them unbiased. A search of every
/// photon within a fixed radius (`k` = [`crate::photon::search::Search::ALL`], the
/// progressive passes) counts all of them with flat weights over the cut ball
/// ([`SegmentSide::share`]), since linear weights, negative deep in a cut ball, would need
/// a clamp that biases the sparse balls of late passes.
///
/// Near a face the photons and the volume they are counted over are the same cut ball's,
/// whether the far side is another medium, a surface with the same medium behind it (a
/// floor, a lamp) or nothing. (The stored powers already carry the scattering albedo: no
/// σ_s factor here.)
#[inline]
pub fn in_scattered_radiance(
    map: &PhotonMap<Volume>,
    (x, d, g, sigma_t): (Vec3, Vec3, f32, f32),
    (k, max_r2): (usize, f32),
    (side, radius_half): (&SegmentSide, bool),
    scratch: &mut KnnScratch,
) -> Spectrum {
    // Planes farther than the largest radius cut no ball here: no photon to test.
    let side = &side.within(x, max_r2.sqrt());
    let planes = side.has_planes();
    let seen = |j: u32| !planes || side.keeps(map.position(j));
    let (r2, counted, skip) = if k == Search::ALL {
        map.knn(x, k, max_r2, scratch, seen);
        (max_r2, 1.0, None)
    } else if sigma_t * max_r2.sqrt() < CLUSTER_RADIUS {
        let r2 = map.knn(x, k, max_r2, scratch, seen);
        (r2, 1.0, boundary_photon(scratch, r2))
    } else {
        // The radius: the k/2 nearest of the radius half (each half holds half the
        // photons, so the radius is that of the k nearest of all).
        let in_half = |j: u32| (map.photon_flags(j) & flags::volume::HALF != 0) == radius_half;
        let r2 = map.knn(x, k.div_ceil(2), max_r2, scratch, |j| in_half(j) && seen(j));
        map.knn(x, Search::ALL, r2, scratch, |j| !in_half(j) && seen(j));
        (r2, 2.0, None)
    };
    if scratch.is_empty() || r2 <= 0.0 {
        return Spectrum::ZERO;
    }
    let kernel = if k == Search::ALL {
        side.flat_kernel(x, r2.sqrt())
    } else {
        side.kernel(x, r2.sqrt())
    };
    let sum: Spectrum = scratch
        .found()
        .filter(|(j, _)| Some(*j) != skip)
        .map(|(j, _)| {
            let w = if kernel.is_flat() {
                kernel.a
            } else {
                kernel.weight(map.position(j) - x)
            };
            map.power(j) * (w * henyey_greenstein(map.dir(j).dot(d), g))
        })
        .sum();
    // Linear weights go negative deep in a cut ball: a ball of few photons (short of k
    // within the maximum radius) can sum below zero.
    (sum * counted).max(Spectrum::ZERO)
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

    /// The planes that pass within `r` of `x` (the others cut no ball of radius `r` there).
    #[inline]
    pub fn within(&self, x: Vec3, r: f32) -> Self {
        let near = |(q, n): (Vec3, Vec3)| {
            if n != Vec3::ZERO && (x - q).dot(n) < r {
                (q, n)
            } else {
                (q, Vec3::ZERO)
            }
        };
        Self {
            planes: [near(self.planes[0]), near(self.planes[1])],
        }
    }

    /// Whether any plane bounds the side.
    #[inline]
    pub fn has_planes(&self) -> bool {
        self.planes.iter().any(|(_, n)| *n != Vec3::ZERO)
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

    /// The estimate's kernel in the ball of radius `r` about `x`: a photon at `p` counts
    /// [`BallKernel::weight`], per m³. Away from the planes 1 / V; where one plane cuts the
    /// ball, a + b s with s the photon's height over `x` along the plane's normal, so that
    /// a density that changes linearly across the face is read without bias (a box over
    /// the cut ball reads it at the cut ball's centroid, up to 3r/8 inside: +5.7% in a slab
    /// 20 mean free paths deep at albedo 0.99, where the fluence climbs steeply under the
    /// surface); where both planes cut it, [`Self::flat_kernel`].
    #[inline]
    pub fn kernel(&self, x: Vec3, r: f32) -> BallKernel {
        let mut cuts = self
            .planes
            .iter()
            .filter(|(_, n)| *n != Vec3::ZERO)
            .map(|(q, n)| ((x - *q).dot(*n).max(0.0), *n))
            .filter(|(h, _)| *h < r);
        match (cuts.next(), cuts.next()) {
            (Some((h, n)), None) => {
                // In f64: m1² underflows f32 at radii of micrometres.
                let [m0, m1, m2] = cut_ball_moments(h, r);
                let a = 1.0 / (m0 - m1 * m1 / m2);
                BallKernel {
                    n,
                    a: a as f32,
                    b: (-a * m1 / m2) as f32,
                }
            }
            _ => self.flat_kernel(x, r),
        }
    }

    /// Flat weights 1 / (share · V) over the ball of radius `r` about `x` less its caps
    /// past the planes ([`Self::share`]; 1 / V away from them).
    #[inline]
    pub fn flat_kernel(&self, x: Vec3, r: f32) -> BallKernel {
        BallKernel {
            n: Vec3::ZERO,
            a: 1.0 / (self.share(x, r) * (4.0 / 3.0 * PI * r * r * r)),
            b: 0.0,
        }
    }
}

/// The volume estimate's weights in one ball: a + b ((p − x) · n) per m³ for a photon at
/// `p` of a ball about `x` ([`SegmentSide::kernel`]).
#[derive(Clone, Copy, Debug)]
pub struct BallKernel {
    n: Vec3,
    a: f32,
    b: f32,
}

impl BallKernel {
    /// Whether every photon weighs the same ([`Self::weight`] is `a` everywhere).
    #[inline]
    pub fn is_flat(&self) -> bool {
        self.b == 0.0
    }

    /// The weight (1/m³) of a photon at offset `v` = p − x from the ball's centre.
    #[inline]
    pub fn weight(&self, v: Vec3) -> f32 {
        self.a + self.b * v.dot(self.n)
    }
}

/// Moments ∫ sᵏ dV (k = 0, 1, 2) of a ball of radius `r` less its cap below s = −h
/// (0 ≤ h < r), s the height over the centre: the ball's 4πr³/3, 0, 4πr⁵/15 less the cap's
/// ∫ sᵏ π (r² − s²) ds over [−r, −h].
fn cut_ball_moments(h: f32, r: f32) -> [f64; 3] {
    let (h, r) = (h as f64, r as f64);
    let pi = std::f64::consts::PI;
    let p = |e: i32| r.powi(e) - h.powi(e);
    let cap0 = pi * (r * r * p(1) - p(3) / 3.0);
    let cap1 = -pi * (r * r * p(2) / 2.0 - p(4) / 4.0);
    let cap2 = pi * (r * r * p(3) / 3.0 - p(5) / 5.0);
    [
        4.0 / 3.0 * pi * r.powi(3) - cap0,
        -cap1,
        4.0 / 15.0 * pi * r.powi(5) - cap2,
    ]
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
