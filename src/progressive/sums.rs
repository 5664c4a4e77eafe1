//! Pass sums in fixed point: integer addition is exactly associative, so passes rendered in
//! any order, on any machines, sum to the same bits; their mean is the render.

use bevy_ecs::prelude::Resource;

use crate::Spectrum;
use crate::render::aov::{AovPixel, Aovs};
use crate::render::film::Film;
use crate::render::window::PixelWindow;
use crate::util::error::{Error, Result};

/// The error of a fixed-point sum that left the i64 range.
fn overflow() -> Error {
    Error::Other("pass sums overflow: a pixel's radiance summed over the passes exceeds 5e11".into())
}

/// Fixed-point units a unit of radiance is stored in (2⁻²⁴: 6e-8 W/(m² sr) a step).
const SCALE: f64 = (1u64 << 24) as f64;

/// Fixed-point units of a squared radiance in [`PassSums::squares`] (2⁻⁴⁸: the square of
/// a value rounded to 2⁻²⁴, so the variance reads one rounding of each pass's value).
const SQUARE_SCALE: f64 = (1u64 << 48) as f64;

/// Fixed-point channels a pixel has without layers: the beauty (RGB) and its coverage.
pub const PLAIN_CHANNELS: usize = 3 + 1;

/// Fixed-point channels a pixel has with layers: the beauty, the five path classes, albedo
/// and normal (RGB or XYZ each), depth, and the coverage (always last).
pub const LAYER_CHANNELS: usize = 3 + 15 + 3 + 3 + 1 + 1;

/// Sums of pass images in fixed point: one i64 per channel and pixel, each pass's value
/// rounded once to a multiple of 2⁻²⁴ (radiance up to 5e11 a pixel, summed over passes,
/// stays in range). Adding passes, or other sums, is exact and order-free. With layers
/// ([`crate::render::aov`]) it also sums every layer that is a mean, the beauty's squares (for the
/// variance across passes) and the camera samples.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSums {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Passes summed.
    pub passes: u32,
    /// Fixed-point channels per pixel: [`PLAIN_CHANNELS`] or, with layers,
    /// [`LAYER_CHANNELS`].
    pub channels: usize,
    /// Per pixel, `channels` sums in units of 2⁻²⁴, row-major: the beauty's RGB, then with
    /// layers each path class's RGB, the albedo's RGB, and the normal's XYZ and the depth
    /// each times the pass's hit count; last the coverage ([`Film::alpha`]).
    pub sums: Vec<i64>,
    /// With layers: per pixel, the squares of the beauty's fixed-point values summed over
    /// passes, RGB, in units of 2⁻⁴⁸ (i128: a pass's radiance up to 1e11 stays in range).
    pub squares: Vec<[i128; 3]>,
    /// With layers: per pixel, the camera samples counted.
    pub samples: Vec<u64>,
    /// With layers: per pixel, the samples whose camera ray met a surface (the normal and
    /// depth channels sum their values times this count a pass).
    pub hits: Vec<u64>,
}

impl PassSums {
    /// Empty sums for a `width` x `height` image, with the layers' sums if `layers`.
    pub fn new(width: u32, height: u32, layers: bool) -> Self {
        let n = (width * height) as usize;
        let channels = if layers { LAYER_CHANNELS } else { PLAIN_CHANNELS };
        Self {
            width,
            height,
            passes: 0,
            channels,
            sums: vec![0; n * channels],
            squares: if layers { vec![[0; 3]; n] } else { Vec::new() },
            samples: if layers { vec![0; n] } else { Vec::new() },
            hits: if layers { vec![0; n] } else { Vec::new() },
        }
    }

    /// Whether the layers are summed.
    pub fn has_layers(&self) -> bool {
        self.channels == LAYER_CHANNELS
    }

    /// Adds one pass's image (its radiance and coverage) and, when these sums hold layers,
    /// its `aovs`; refused if a sum would leave its integer range (a pixel's radiance
    /// summed over the passes beyond 5e11).
    pub fn add_pass(&mut self, film: &Film, aovs: Option<&Aovs>) -> Result<()> {
        let n = (self.width * self.height) as usize;
        let pixels = &film.pixels;
        assert_eq!(pixels.len(), n, "pass image of another size");
        let aovs = match (self.has_layers(), aovs) {
            (true, Some(a)) => Some(a),
            (false, _) => None,
            (true, None) => return Err(Error::Other("a pass without the layers its sums hold".into())),
        };
        let mut values = Vec::with_capacity(self.channels);
        for i in 0..n {
            values.clear();
            values.extend(pixels[i].to_array());
            if let Some(a) = aovs {
                for layer in &a.light {
                    values.extend(layer[i].to_array());
                }
                values.extend(a.albedo[i].to_array());
                // Normal and depth are means over the pass's hits: summed weighted by them.
                let h = a.hits[i] as f32;
                values.extend((a.normal[i] * h).to_array());
                values.push(a.depth[i] * h);
                for (q, v) in self.squares[i].iter_mut().zip(pixels[i].to_array()) {
                    let v = (v as f64 * SCALE).round() as i128;
                    *q = q.checked_add(v * v).ok_or_else(overflow)?;
                }
                self.samples[i] += a.samples[i] as u64;
                self.hits[i] += a.hits[i] as u64;
            }
            values.push(film.alpha[i]);
            for (c, v) in self.sums[i * self.channels..].iter_mut().zip(&values) {
                *c = c
                    .checked_add((*v as f64 * SCALE).round() as i64)
                    .ok_or_else(overflow)?;
            }
        }
        self.passes += 1;
        Ok(())
    }

    /// Adds another set of sums of the same image size and layout (refused on overflow, as
    /// [`PassSums::add_pass`]).
    pub fn merge(&mut self, other: &PassSums) -> Result<()> {
        assert_eq!(
            (self.width, self.height, self.channels),
            (other.width, other.height, other.channels),
            "sums of another size or layout"
        );
        for (c, v) in self.sums.iter_mut().zip(&other.sums) {
            *c = c.checked_add(*v).ok_or_else(overflow)?;
        }
        for (q, o) in self.squares.iter_mut().zip(&other.squares) {
            for (c, v) in q.iter_mut().zip(o) {
                *c = c.checked_add(*v).ok_or_else(overflow)?;
            }
        }
        for (c, v) in self.samples.iter_mut().zip(&other.samples) {
            *c += v;
        }
        for (c, v) in self.hits.iter_mut().zip(&other.hits) {
            *c += v;
        }
        self.passes += other.passes;
        Ok(())
    }

    /// Copies `other`, the sums of `window` of this image (the same layout and passes), into
    /// that window's pixels.
    pub fn place(&mut self, other: &PassSums, window: PixelWindow) {
        assert_eq!(
            (other.width, other.height, other.channels),
            (window.width(), window.height(), self.channels),
            "sums of another size or layout than their window"
        );
        let ch = self.channels;
        for local in 0..window.len() as usize {
            let i = window.frame_index(local as u32, self.width) as usize;
            self.sums[i * ch..(i + 1) * ch].copy_from_slice(&other.sums[local * ch..(local + 1) * ch]);
            if self.has_layers() {
                self.squares[i] = other.squares[local];
                self.samples[i] = other.samples[local];
                self.hits[i] = other.hits[local];
            }
        }
        self.passes = other.passes;
    }

    /// Channel `c` of pixel `i`, the mean over the passes.
    fn mean_of(&self, i: usize, c: usize) -> f32 {
        (self.sums[i * self.channels + c] as f64 / (self.passes.max(1) as f64 * SCALE)) as f32
    }

    /// Channels `c..c + 3` of pixel `i`, means over the passes.
    fn mean3(&self, i: usize, c: usize) -> Spectrum {
        Spectrum::new(self.mean_of(i, c), self.mean_of(i, c + 1), self.mean_of(i, c + 2))
    }

    /// The mean image over the passes summed: radiance and coverage.
    pub fn film(&self) -> Film {
        let n = (self.width * self.height) as usize;
        Film {
            pixels: (0..n).map(|i| self.mean3(i, 0)).collect(),
            alpha: (0..n).map(|i| self.mean_of(i, self.channels - 1)).collect(),
            ..Film::new(self.width, self.height)
        }
    }

    /// The layers of the mean image, if summed: each a mean over the passes, but the
    /// variance (across passes, of their mean: needs two passes, zero before) and the
    /// samples (summed).
    pub fn aovs(&self) -> Option<Aovs> {
        if !self.has_layers() {
            return None;
        }
        let mut out = Aovs::new(self.width, self.height);
        let n = self.passes as f64;
        for i in 0..(self.width * self.height) as usize {
            let mut light = [Spectrum::ZERO; 5];
            for (k, l) in light.iter_mut().enumerate() {
                *l = self.mean3(i, 3 + 3 * k);
            }
            let variance = if self.passes > 1 {
                let v: [f32; 3] = std::array::from_fn(|c| {
                    let sum = self.sums[i * self.channels + c] as f64 / SCALE;
                    let sq = self.squares[i][c] as f64 / SQUARE_SCALE;
                    ((sq - sum * sum / n).max(0.0) / (n * (n - 1.0))) as f32
                });
                Spectrum::from_array(v)
            } else {
                Spectrum::ZERO
            };
            // Normal and depth: their hit-weighted sums over all the passes' hits.
            let per_hit = n as f32 / self.hits[i].max(1) as f32;
            out.set(
                i,
                &AovPixel {
                    beauty: self.mean3(i, 0),
                    light,
                    albedo: self.mean3(i, 18),
                    normal: self.mean3(i, 21) * per_hit,
                    depth: self.mean_of(i, 24) * per_hit,
                    variance,
                    samples: self.samples[i].min(u32::MAX as u64) as u32,
                    hits: self.hits[i].min(u32::MAX as u64) as u32,
                    coverage: self.mean_of(i, self.channels - 1),
                },
            );
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_sums_merge_exactly_in_any_order() {
        let pass = |i: u32| -> Film {
            Film {
                pixels: (0..6)
                    .map(|p| Spectrum::splat(((i * 7 + p) as f32 * 0.123_456_7).sin().abs() * 10.0 + 1e-7))
                    .collect(),
                alpha: (0..6).map(|p| ((i + p) % 3) as f32 / 2.0).collect(),
                ..Film::new(3, 2)
            }
        };
        let mut all = PassSums::new(3, 2, false);
        for i in 0..8 {
            all.add_pass(&pass(i), None).unwrap();
        }
        // Parts 0..3, 3..5, 5..8, merged in reverse.
        let part = |r: std::ops::Range<u32>| {
            let mut s = PassSums::new(3, 2, false);
            for i in r {
                s.add_pass(&pass(i), None).unwrap();
            }
            s
        };
        let mut merged = part(5..8);
        merged.merge(&part(3..5)).unwrap();
        merged.merge(&part(0..3)).unwrap();
        assert_eq!(merged, all);
        let mean = all.film();
        let direct: f64 = (0..8).map(|i| pass(i).pixels[4].x as f64).sum::<f64>() / 8.0;
        assert!((mean.pixels[4].x as f64 - direct).abs() < 1e-6);
        let alpha: f32 = (0..8).map(|i| pass(i).alpha[4]).sum::<f32>() / 8.0;
        assert_eq!(mean.alpha[4], alpha);
    }
}
