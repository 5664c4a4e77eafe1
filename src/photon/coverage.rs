//! The share of a fixed-radius disk estimate's disk that its surface covers.
//!
//! A disk of radius r in the tangent plane at a point h < r from the edge of its surface
//! (a wall meeting the floor, a table's rim) reaches past the edge, where no photon of
//! that surface lies: the photons found over π r² read low there by the share of the disk
//! beyond the edge (on a wall of side L, about 4 · 0.21 r/L of its mean). The k-nearest
//! estimates of a single pass carry that bias along with others it offsets (see
//! `estimate::boundary_photon`); a progressive pass's fixed radius shrinks so slowly
//! (r ∝ i^((α−1)/2), i^(−1/6) at α = 2/3) that the edge term would dominate what is left:
//! measured on cornell-diffuse at 8 passes, the indirect layer −1.1% against a single
//! k-nearest pass, proportional to r (−0.40% of the image at the pilot's radius, −0.19% at
//! half of it, the precomputed irradiance off). The radiance photons of a progressive
//! pass therefore divide by the disk's covered area, found by probes.

use glam::Vec3;

use crate::geometry::bvh::SceneGeometry;
use crate::photon::estimate::{DISK_THICKNESS, NORMAL_AGREEMENT};

/// Probes a disk's coverage is measured with (a sunflower pattern: equal areas).
pub const PROBES: u32 = 16;

/// The golden angle, radians: successive probes' turn.
const GOLDEN_ANGLE: f32 = 2.399_963_2;

/// The share of the disk of radius `r` about surface point `x` (unit normal `n`, the
/// side the photons arrived on) where a surface facing along ±`n` lies within the disk
/// estimate's slab (`DISK_THICKNESS` · r of the tangent plane) and is seen from `x`'s
/// side: the area whose photons the disk estimate would count, over π r². Each probe q is
/// tested by one ray from `x` + h n (h the slab's half-thickness) towards q, run on to the
/// slab's far face: its first hit must face along ±n and lie in the slab (a wall across
/// the way, a hole or a surface curving out of the slab leave q uncovered). `turn` ∈
/// [0, 1) rotates the pattern (one value per disk decorrelates neighbouring disks). At
/// least 1/`PROBES` (the disk's centre is on the surface).
pub fn disk_coverage(geom: &SceneGeometry, x: Vec3, n: Vec3, r: f32, turn: f32) -> f32 {
    let h = DISK_THICKNESS * r;
    let (t1, t2) = n.any_orthonormal_pair();
    let above = x + n * h;
    let mut covered = 0u32;
    for m in 0..PROBES {
        let rho = r * ((m as f32 + 0.5) / PROBES as f32).sqrt();
        let phi = m as f32 * GOLDEN_ANGLE + std::f32::consts::TAU * turn;
        let q = x + (t1 * phi.cos() + t2 * phi.sin()) * rho;
        let to = q - above;
        let len = to.length();
        let d = to / len;
        let hit = geom.intersect(above, d, 2.0 * len).is_some_and(|hit| {
            let y = above + d * hit.t;
            geom.ng[hit.prim as usize].dot(n).abs() > NORMAL_AGREEMENT && (y - x).dot(n).abs() <= h
        });
        covered += hit as u32;
    }
    covered.max(1) as f32 / PROBES as f32
}
