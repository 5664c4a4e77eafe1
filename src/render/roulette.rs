//! Russian roulette for paths from the camera, so neither the oracle's paths nor the photon
//! mapper's specular camera chains need a depth cap to end: a path that keeps all its
//! throughput (total internal reflection in lossless glass) survives each vertex with
//! probability at most 0.95 and ends almost surely.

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

/// Specular bounces after which a camera chain of the photon mapper (mirrors and glass, up
/// to its visible points) meets Russian roulette: late, so the chains of ordinary scenes
/// (a few bounces) keep their full weight and their random numbers.
pub const CHAIN_RR_DEPTH: u32 = 16;

/// Survival probability of a camera chain's bounce past [`CHAIN_RR_DEPTH`]: fixed, not
/// from the weight, since a chain's weight inside glass holds the radiance scaling
/// (η_i/η_t)² that leaving undoes.
pub const CHAIN_SURVIVAL: f32 = 0.95;

/// Russian roulette on a camera chain at specular bounce `depth`: past
/// [`CHAIN_RR_DEPTH`] it survives with [`CHAIN_SURVIVAL`] and divides `weight` by it. False
/// when the chain ends.
#[inline]
pub fn chain_roulette(weight: &mut Spectrum, depth: u32, rng: &mut Rng) -> bool {
    if depth < CHAIN_RR_DEPTH {
        return true;
    }
    if rng.uniform() >= CHAIN_SURVIVAL {
        return false;
    }
    *weight /= CHAIN_SURVIVAL;
    true
}
