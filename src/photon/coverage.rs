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

/// The least coverage divided by: a disk the surface covers less than a quarter of (a
/// narrow ledge, a rail) keeps its estimate at four times at most, since the pattern's
/// steps of 1/`PROBES` make the division noisy there (and E[1/c] > 1/E[c]).
pub const MIN_COVERAGE: f32 = 0.25;

/// The golden angle, radians: successive probes' turn.
const GOLDEN_ANGLE: f32 = 2.399_963_2;

/// The share of the disk of radius `r` about surface point `x` (unit normal `n`, the
/// side the photons arrived on) where the disk estimate would find photons: a surface
/// facing along ±`n` within its slab (`DISK_THICKNESS` · r of the tangent plane, as
/// `estimate::in_slab` counts) and open to `x`'s side. Each probe q of the pattern is
/// tested by two rays: across, from `x` + h n to q + h n (h the slab's half-thickness:
/// a wall or a box standing on the surface blocks it, and what lies beyond, unlit, holds
/// no photons), then down, from q + h n along −n through the slab (its first hit must
/// face ±n: a surface curving out of the slab, or a hole, leaves q uncovered). `turn` ∈
/// [0, 1) rotates the pattern (one value per disk decorrelates neighbouring disks). At
/// least [`MIN_COVERAGE`]. Not modelled: a thin partition whose far side is lit (its
/// photons count, its probes do not), photons kept with their incident direction on a
/// textured or glossy neighbour (they count in the slab's strip along the corner).
pub fn disk_coverage(geom: &SceneGeometry, x: Vec3, n: Vec3, r: f32, turn: f32) -> f32 {
    let h = DISK_THICKNESS * r;
    let (t1, t2) = n.any_orthonormal_pair();
    let above = x + n * h;
    let mut covered = 0u32;
    for m in 0..PROBES {
        let rho = r * ((m as f32 + 0.5) / PROBES as f32).sqrt();
        let phi = m as f32 * GOLDEN_ANGLE + std::f32::consts::TAU * turn;
        let across = (t1 * phi.cos() + t2 * phi.sin()) * rho;
        if !geom.unoccluded(above, across / rho, rho) {
            continue;
        }
        let hit = geom
            .intersect(above + across, -n, 2.0 * h)
            .is_some_and(|hit| geom.ng[hit.prim as usize].dot(n).abs() > NORMAL_AGREEMENT);
        covered += hit as u32;
    }
    (covered as f32 / PROBES as f32).max(MIN_COVERAGE)
}
