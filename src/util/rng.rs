//! Deterministic random numbers: every sample is a function of (seed, domain, index), never
//! of thread scheduling, so renders repeat bit for bit with any thread count.

/// SplitMix64 finaliser: a bijective 64-bit hash used to derive stream seeds.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Named random-number domains, so that two uses of the same index never share a stream.
#[derive(Clone, Copy, Debug)]
#[repr(u64)]
pub enum Domain {
    /// Global-map photon paths.
    GlobalPhotons = 1,
    /// Caustic-map photon paths.
    CausticPhotons = 2,
    /// Camera samples and everything traced from them.
    Pixel = 3,
    /// Cranley-Patterson shifts of the quasi-random emission sequence.
    EmissionShift = 4,
    /// Camera samples of the path-tracing oracle (`--method path`).
    PathPixel = 5,
    /// Emission retries after a direction missed the map's target.
    EmissionRetry = 6,
    /// Shadow rays at a visible point (keyed by `VisiblePoints::key`).
    DirectLight = 7,
    /// Final-gather rays at a visible point.
    FinalGather = 8,
    /// Ray-marching points along a camera segment through the medium.
    MarchMedia = 9,
    /// A volume emitter's photon origins, seeded by the emission sample's uniforms.
    VolumeEmission = 10,
    /// Irradiance sample points on translucent surfaces ([`crate::render::subsurface`]).
    Subsurface = 11,
}

/// PCG32 (O'Neill 2014): 64-bit state, 32-bit output, one stream per (seed, domain, index).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    /// The stream for item `index` of `domain` under the render `seed`.
    #[inline]
    pub fn new(seed: u64, domain: Domain, index: u64) -> Self {
        let s = mix64(seed ^ mix64(domain as u64));
        let mut rng = Self {
            state: 0,
            inc: (mix64(s ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03)) << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(mix64(s.wrapping_add(index)));
        rng.next_u32();
        rng
    }

    /// Next 32 uniformly distributed bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniforms in [0, 1).
    #[inline]
    pub fn uniform2(&mut self) -> glam::Vec2 {
        glam::Vec2::new(self.uniform(), self.uniform())
    }
}

/// The R_d low-discrepancy sequence (Roberts 2018, generalised golden ratio) in up to four
/// dimensions, with a Cranley-Patterson shift: point `index`, coordinate `dim`. Used for
/// emission, where stratification lowers the photon maps' noise for free.
#[inline]
pub fn kronecker(index: u64, dim: usize, shift: f64) -> f32 {
    // 1 / phi_4^(d+1) where phi_4 = 1.1673039782614187 is the root of x^5 = x + 1.
    const ALPHA: [f64; 4] = [
        0.856_674_412_432_209_4,
        0.733_891_000_169_478_4,
        0.628_707_197_109_031_6,
        0.538_598_384_345_264_3,
    ];
    let x = shift + (index as f64) * ALPHA[dim];
    let f = (x - x.floor()) as f32;
    f.min(1.0 - f32::EPSILON / 2.0)
}

/// The seed every random number of a render derives from (`--seed`; each progressive pass
/// has its own). A resource: every stage that draws random numbers reads it.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Seed(pub u64);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u32> = (0..4)
            .map(|_| 0)
            .scan(Rng::new(7, Domain::Pixel, 3), |r, _| Some(r.next_u32()))
            .collect();
        let b: Vec<u32> = (0..4)
            .map(|_| 0)
            .scan(Rng::new(7, Domain::Pixel, 3), |r, _| Some(r.next_u32()))
            .collect();
        let c: Vec<u32> = (0..4)
            .map(|_| 0)
            .scan(Rng::new(7, Domain::Pixel, 4), |r, _| Some(r.next_u32()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn uniform_mean_is_one_half() {
        let mut r = Rng::new(1, Domain::GlobalPhotons, 0);
        let n = 100_000;
        let mean: f64 = (0..n).map(|_| r.uniform() as f64).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        let k: f64 = (0..n).map(|i| kronecker(i, 2, 0.3) as f64).sum::<f64>() / n as f64;
        assert!((k - 0.5).abs() < 0.001, "{k}");
    }
}
