//! Progressive photon mapping, the probabilistic form (Knaus & Zwicker 2011): pass i has
//! photon maps and camera samples of its own, drawn from (seed, i), and every photon
//! estimate is a kernel of a radius that depends only on the pass index. Averaging the
//! passes' images lowers the variance, and shrinking the radius as
//!
//! * r²ᵢ₊₁ = r²ᵢ (i + α) / (i + 1) for surface estimates (a disk: area ∝ r²), α = 2/3, and
//! * r³ᵢ₊₁ = r³ᵢ (i + α) / (i + 1) for the volume estimate (a ball: volume ∝ r³), α = 4/7
//!   (the MSE-optimal choice in 3-D),
//!
//! lowers the bias, so the error of the average keeps falling: as N^(−2/3) for surfaces
//! after N passes (MSE ∝ variance ∝ 1/(N r²_N) plus bias² ∝ r⁴_N).
//!
//! Pass sums are accumulated in fixed point ([`PassSums`]): integer addition is exactly
//! associative, so passes rendered in any order, on any machines, sum to the same bits.

use bevy_ecs::prelude::Resource;

use crate::Spectrum;

/// The radius of pass `i` (0-based) of a schedule that starts at `r1` (m) and shrinks by
/// the rule on r^`dim` (`dim` 2 for surfaces, 3 for the volume) with parameter `alpha`
/// in (0, 1): r^dim_i = r^dim_1 Π_{j=1}^{i} (j + α) / (j + 1).
pub fn pass_radius(r1: f32, alpha: f64, dim: i32, i: u32) -> f32 {
    let mut scale = 1.0f64;
    for j in 1..=i {
        scale *= (j as f64 + alpha) / (j as f64 + 1.0);
    }
    (r1 as f64 * scale.powf(1.0 / dim as f64)) as f32
}

/// Fixed-point units a unit of radiance is stored in (2⁻²⁴: 6e-8 W/(m² sr) a step).
const SCALE: f64 = (1u64 << 24) as f64;

/// Sums of pass images in fixed point: one i64 per channel and pixel, each pass's value
/// rounded once to a multiple of 2⁻²⁴ (radiance up to 5e11 a pixel, summed over passes,
/// stays in range). Adding passes, or other sums, is exact and order-free.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSums {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Passes summed.
    pub passes: u32,
    /// RGB sums per pixel, row-major, in units of 2⁻²⁴.
    pub sums: Vec<[i64; 3]>,
}

impl PassSums {
    /// Empty sums for a `width` x `height` image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            passes: 0,
            sums: vec![[0; 3]; (width * height) as usize],
        }
    }

    /// Adds one pass's image (`pixels`, row-major radiance).
    pub fn add_pass(&mut self, pixels: &[Spectrum]) {
        assert_eq!(pixels.len(), self.sums.len(), "pass image of another size");
        for (s, p) in self.sums.iter_mut().zip(pixels) {
            for (c, v) in s.iter_mut().zip(p.to_array()) {
                *c += (v as f64 * SCALE).round() as i64;
            }
        }
        self.passes += 1;
    }

    /// Adds another set of sums of the same image size.
    pub fn merge(&mut self, other: &PassSums) {
        assert_eq!(
            (self.width, self.height),
            (other.width, other.height),
            "sums of another size"
        );
        for (s, o) in self.sums.iter_mut().zip(&other.sums) {
            for (c, v) in s.iter_mut().zip(o) {
                *c += v;
            }
        }
        self.passes += other.passes;
    }

    /// The mean image over the passes summed.
    pub fn mean(&self) -> Vec<Spectrum> {
        let n = self.passes.max(1) as f64 * SCALE;
        self.sums
            .iter()
            .map(|s| {
                Spectrum::new(
                    (s[0] as f64 / n) as f32,
                    (s[1] as f64 / n) as f32,
                    (s[2] as f64 / n) as f32,
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_schedule_matches_its_closed_form() {
        // r²ᵢ / r²₁ = Π (j + α)/(j + 1) = Γ(i + 1 + α) / (Γ(1 + α) Γ(i + 2)) ~ i^(α − 1).
        let r1 = 0.1f32;
        assert_eq!(pass_radius(r1, 2.0 / 3.0, 2, 0), r1);
        let r2 = pass_radius(r1, 2.0 / 3.0, 2, 1);
        assert!((r2 * r2 / (r1 * r1) - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-6);
        // Volume: on r³.
        let r2v = pass_radius(r1, 4.0 / 7.0, 3, 1);
        assert!((r2v.powi(3) / r1.powi(3) - (1.0 + 4.0 / 7.0) / 2.0).abs() < 1e-6);
        // Asymptotically r²_N ∝ N^(α − 1): the ratio between N and 4N is 4^(α − 1).
        let (a, b) = (
            pass_radius(r1, 2.0 / 3.0, 2, 999),
            pass_radius(r1, 2.0 / 3.0, 2, 3999),
        );
        let ratio = (b * b / (a * a)) as f64;
        assert!((ratio / 4f64.powf(2.0 / 3.0 - 1.0) - 1.0).abs() < 1e-3, "{ratio}");
    }

    #[test]
    fn pass_sums_merge_exactly_in_any_order() {
        let pass = |i: u32| -> Vec<Spectrum> {
            (0..6)
                .map(|p| Spectrum::splat(((i * 7 + p) as f32 * 0.123_456_7).sin().abs() * 10.0 + 1e-7))
                .collect()
        };
        let mut all = PassSums::new(3, 2);
        for i in 0..8 {
            all.add_pass(&pass(i));
        }
        // Parts 0..3, 3..5, 5..8, merged in reverse.
        let part = |r: std::ops::Range<u32>| {
            let mut s = PassSums::new(3, 2);
            for i in r {
                s.add_pass(&pass(i));
            }
            s
        };
        let mut merged = part(5..8);
        merged.merge(&part(3..5));
        merged.merge(&part(0..3));
        assert_eq!(merged, all);
        let mean = all.mean();
        let direct: f64 = (0..8).map(|i| pass(i)[4].x as f64).sum::<f64>() / 8.0;
        assert!((mean[4].x as f64 - direct).abs() < 1e-6);
    }
}
