//! Camera-sample points stratified over a whole render: each pixel owns Owen-scrambled
//! Sobol sequences (Burley 2020, the `sobol_burley` crate), one per use (film position,
//! shadow rays of each light, final-gather directions), and camera sample n of the pixel
//! takes the next points of each. Progressive pass i draws samples i·spp to (i+1)·spp − 1
//! of the same sequences ([`SampleSequence`]), so the directions of all passes together
//! are stratified, not only those of one pass: the error of the gathered and direct light
//! falls faster than 1/N in the passes while every point stays uniformly distributed (each
//! pass's estimate keeps its expectation, and a pass is still a function of (seed, i)).

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::util::rng::{Domain, Rng, mix64};

/// Points one scramble seed serves (`sobol_burley`'s sequence length); past it a sequence
/// goes on under the next seed (stratified within each run of 2¹⁶ points).
const SEQUENCE_LENGTH: u64 = 1 << 16;

/// Which stretch of every pixel's sample sequences the render draws: camera samples
/// `first` to `first + spp − 1`, sequences scrambled by `seed`. A single render draws
/// `0..spp` under its own seed; progressive pass i draws from `i · spp` under the render's.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleSequence {
    /// Scrambles every pixel's sequences.
    pub seed: u64,
    /// Index of the render's first camera sample within each pixel's sequence.
    pub first: u32,
}

impl SampleSequence {
    /// The sample points of the visible point with key `key`
    /// ([`crate::render::visible::VisiblePoints::key`]: `(pixel · spp + s) · 2¹⁶ + k`) for `domain`.
    pub fn points(&self, domain: Domain, key: u64, spp: u32) -> PixelPoints {
        let spp = spp.max(1) as u64;
        let (sample, k) = (key >> 16, key & 0xffff);
        let (pixel, s) = (sample / spp, sample % spp);
        PixelPoints {
            seed: mix64(self.seed ^ mix64(domain as u64) ^ mix64(pixel << 16 | k)),
            n: self.first as u64 + s,
        }
    }
}

/// Where a shading estimate takes its 2-D sample points: point `j` of the `count` that a
/// camera sample uses of stream `stream` (one stream per light, say).
pub trait PointSource {
    /// A point uniformly distributed on [0, 1)².
    fn point(&mut self, stream: u32, j: u32, count: u32) -> Vec2;
}

impl PointSource for Rng {
    /// Independent uniform points (tests and stages outside camera samples).
    fn point(&mut self, _stream: u32, _j: u32, _count: u32) -> Vec2 {
        self.uniform2()
    }
}

/// One camera sample's points in its pixel's sequences: stream `stream`'s point j of
/// `count` is point `n · count + j` of that stream's Owen-scrambled Sobol sequence.
#[derive(Clone, Copy, Debug)]
pub struct PixelPoints {
    /// The pixel's, point's and domain's scramble.
    seed: u64,
    /// The camera sample's index in its pixel over the whole render.
    n: u64,
}

impl PointSource for PixelPoints {
    #[inline]
    fn point(&mut self, stream: u32, j: u32, count: u32) -> Vec2 {
        let index = self.n * count.max(1) as u64 + j as u64;
        let run = index / SEQUENCE_LENGTH;
        let seed = mix64(self.seed ^ mix64((stream as u64) << 32 | run)) as u32;
        let i = (index % SEQUENCE_LENGTH) as u32;
        Vec2::new(sobol_burley::sample(i, 0, seed), sobol_burley::sample(i, 1, seed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over 4 passes of 4 samples, each pixel's 16 points put one in each cell of a
    /// 4 × 4 grid (a (0,2)-sequence), and every point is uniform on average.
    #[test]
    fn passes_stratify_against_each_other() {
        let spp = 4;
        for pixel in 0..64u64 {
            let mut cells = [0u32; 16];
            for pass in 0..4 {
                let seq = SampleSequence {
                    seed: 9,
                    first: pass * spp,
                };
                for s in 0..spp as u64 {
                    let key = (pixel * spp as u64 + s) << 16;
                    let u = seq.points(Domain::FinalGather, key, spp).point(0, 0, 1);
                    cells[(u.x * 4.0) as usize + 4 * (u.y * 4.0) as usize] += 1;
                }
            }
            assert!(cells.iter().all(|&c| c == 1), "pixel {pixel}: {cells:?}");
        }
        let n = 20_000u32;
        let mean: f64 = (0..n)
            .map(|i| {
                let seq = SampleSequence { seed: 3, first: 0 };
                seq.points(Domain::DirectLight, (i as u64) << 16, 1)
                    .point(1, 0, 1)
                    .x as f64
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
    }
}
