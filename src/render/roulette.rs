//! Russian roulette for paths from the camera (the oracle's paths and the photon mapper's
//! specular camera chains): one rule, so neither needs a depth cap to end. A path that
//! keeps all its throughput (total internal reflection in lossless glass) survives each
//! vertex with probability 0.95 and ends almost surely.

use crate::Spectrum;
use crate::util::rng::Rng;

/// Vertices after which Russian roulette may end a path (pbrt-v4 and the shared
/// references start it after a few bounces so short paths keep their full weight).
pub const RR_DEPTH: u32 = 5;

/// Russian roulette after vertex `depth`: survives with probability min(max β η², 0.95)
/// (β without the radiance scaling of refractions) and divides β by it. False when the
/// path ends.
#[inline]
pub fn roulette(beta: &mut Spectrum, eta_scale: f32, depth: u32, rng: &mut Rng) -> bool {
    if depth + 1 < RR_DEPTH {
        return true;
    }
    let q = (beta.max_element() * eta_scale).min(0.95);
    if q.is_nan() || q <= 0.0 || rng.uniform() >= q {
        return false;
    }
    *beta /= q;
    true
}
