//! Radiance estimates from a photon map: the k nearest photons within a maximum radius,
//! on the side of the surface normal, divided by the disk area π r², optionally weighted by
//! a filter (with the normalisation that keeps a constant density unbiased).

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::photon::MapKind;

/// Weighting of photons by their distance d to the query point, for search radius r.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Filter {
    /// Every photon weighs 1 (box); normalisation 1.
    None,
    /// Jensen's cone filter with k = 1: w = 1 - d / r, normalisation 1 - 2/3 = 1/3.
    Cone,
}

impl Filter {
    /// Weight of a photon at squared distance `d2` in a search of squared radius `r2`.
    #[inline]
    pub fn weight(self, d2: f32, r2: f32) -> f32 {
        match self {
            Filter::None => 1.0,
            Filter::Cone => (1.0 - (d2 / r2).sqrt()).max(0.0),
        }
    }

    /// ∫ w over the unit disk divided by π: the factor the disk area is multiplied by.
    #[inline]
    pub fn normalisation(self) -> f32 {
        match self {
            Filter::None => 1.0,
            Filter::Cone => 1.0 / 3.0,
        }
    }
}

/// Irradiance E (W/m²) at `p` from photons arriving on the side of unit normal `n`:
/// Σ w_p Φ_p / (norm · π r²), r the distance of the k-th photon (or `max_r2` where fewer
/// than k photons are near). For a Lambertian surface the outgoing radiance is ρ/π · E.
#[inline]
pub fn irradiance<M: MapKind>(
    map: &PhotonMap<M>,
    p: Vec3,
    n: Vec3,
    k: usize,
    max_r2: f32,
    filter: Filter,
    scratch: &mut KnnScratch,
) -> Spectrum {
    let r2 = map.knn(p, k, max_r2, scratch, |i| map.wi(i).dot(n) > 0.0);
    if scratch.is_empty() || r2.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Spectrum::ZERO;
    }
    let mut sum = Spectrum::ZERO;
    for (i, d2) in scratch.found() {
        sum += map.power(i) * filter.weight(d2, r2);
    }
    sum / (filter.normalisation() * PI * r2)
}
