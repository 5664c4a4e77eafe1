//! Arbitrary output variables (AOVs): per-pixel layers beside the beauty, written as named
//! channels of the one EXR part (`direct.R`, `normal.X`, …, the beauty as plain `R G B`,
//! so readers that want one image find it).
//!
//! * **Light by path class** ([`PathClass`]): the beauty split by the events after the
//!   first diffuse point x of the camera path (Heckbert's notation, from the camera side):
//!   `emission` E S* L, `direct` E S* D L, `caustic` E S* D S+ L, `indirect` E S* D S* D …,
//!   `volume` E S* M … and E S* D S* M … (a medium scattering on a camera segment, or as
//!   the next event after x). The five sum to the beauty; the photon mapper's terms and the
//!   oracle's paths fall into the same classes, so each can be checked against the other.
//! * **Albedo**: the diffuse reflectance at x times the camera path's weight through
//!   mirrors and glass (OIDN's convention for denoising guides), mean over samples.
//! * **Normal** (world, unit shading normal facing the camera) and **depth** (m along the
//!   camera ray) of the first surface the camera ray meets: means over the samples that
//!   hit one; 0 where none did in memory (as Mitsuba's depth), written to the EXR as
//!   [`crate::render::exr::MISS_DEPTH`] (Cycles' Z pass).
//! * **Variance** of the pixel's estimate, (W/(m² sr))² per channel: in one pass, the
//!   sample variance over the pixel's camera samples divided by their count (the camera's
//!   noise; the photon maps' noise, shared by all samples of a pass, is not in it); in a
//!   progressive render, the variance across the independent passes divided by their
//!   count, which holds all of it.
//! * **Samples**: camera samples that reached the pixel (those dropped for a non-finite
//!   value not counted), summed over passes.

use bevy_ecs::prelude::Resource;
use glam::{DVec3, Vec3};
use serde::Serialize;

use crate::Spectrum;
use crate::render::film::Film;

/// Which layers a render writes (`--aov`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum AovMode {
    /// The beauty and every layer of [`Aovs`].
    #[default]
    All,
    /// The beauty alone.
    None,
}

/// The class of a light path, by its first event after the camera path's first diffuse
/// point (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum PathClass {
    /// E S* L: emission seen directly or through mirrors and glass (S also rough glass and
    /// glossy-specular lobes: [`crate::materials::bsdf::Material::continues_camera_paths`]).
    Emission,
    /// E S* D L: direct light at the first diffuse point.
    Direct,
    /// E S* D S+ L: caustics at the first diffuse point (S also a glossy-specular lobe,
    /// [`crate::materials::bsdf::Material::glossy_specular`]).
    Caustic,
    /// E S* D S* D …: indirect diffuse light.
    Indirect,
    /// E S* M … or E S* D S* M …: light the medium scattered.
    Volume,
}

impl PathClass {
    /// Every class, in layer order.
    pub const ALL: [PathClass; 5] = [
        PathClass::Emission,
        PathClass::Direct,
        PathClass::Caustic,
        PathClass::Indirect,
        PathClass::Volume,
    ];

    /// The class's layer name.
    pub fn name(self) -> &'static str {
        match self {
            PathClass::Emission => "emission",
            PathClass::Direct => "direct",
            PathClass::Caustic => "caustic",
            PathClass::Indirect => "indirect",
            PathClass::Volume => "volume",
        }
    }
}

/// One camera sample's radiance by class, W/(m² sr), and its guide values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleValue {
    /// Radiance per [`PathClass`] (index = class).
    pub light: [Spectrum; 5],
    /// Diffuse reflectance at the first diffuse point times the path weight to it.
    pub albedo: Spectrum,
    /// The first surface the camera ray meets: distance (m) and shading normal.
    pub first_hit: Option<(f32, Vec3)>,
}

impl SampleValue {
    /// The sample's radiance, all classes.
    #[inline]
    pub fn total(&self) -> Spectrum {
        self.light.iter().copied().sum()
    }
}

/// Running sums over one pixel's samples.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSums {
    light: [Spectrum; 5],
    albedo: Spectrum,
    total: DVec3,
    total2: DVec3,
    depth: f64,
    normal: Vec3,
    hits: u32,
    samples: u32,
}

impl PixelSums {
    /// Adds a valid sample whose radiance is `total` (its classes summed).
    #[inline]
    pub fn add(&mut self, s: &SampleValue, total: Spectrum) {
        for (a, l) in self.light.iter_mut().zip(s.light) {
            *a += l;
        }
        self.albedo += s.albedo;
        let t = total.as_dvec3();
        self.total += t;
        self.total2 += t * t;
        if let Some((d, n)) = s.first_hit {
            self.depth += d as f64;
            self.normal += n;
            self.hits += 1;
        }
        self.samples += 1;
    }

    /// The pixel's layers for `spp` samples taken (dropped ones count as zero radiance).
    pub fn finish(&self, spp: u32) -> AovPixel {
        let n = spp.max(1) as f32;
        let nd = n as f64;
        let mean = self.total / nd;
        let variance = if spp > 1 {
            ((self.total2 / nd - mean * mean).max(DVec3::ZERO) / (nd - 1.0)).as_vec3()
        } else {
            Spectrum::ZERO
        };
        let h = self.hits.max(1);
        AovPixel {
            beauty: mean.as_vec3(),
            light: self.light.map(|l| l / n),
            albedo: self.albedo / n,
            normal: self.normal / h as f32,
            depth: (self.depth / h as f64) as f32,
            variance,
            samples: self.samples,
            hits: self.hits,
            coverage: self.hits as f32 / n,
        }
    }
}

/// One pixel of every layer.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AovPixel {
    /// The pixel's radiance: the mean of its samples' totals, W/(m² sr).
    pub beauty: Spectrum,
    /// Radiance per [`PathClass`], W/(m² sr).
    pub light: [Spectrum; 5],
    /// Albedo.
    pub albedo: Spectrum,
    /// Mean first-hit shading normal.
    pub normal: Vec3,
    /// Mean first-hit distance, m.
    pub depth: f32,
    /// Variance of the pixel's estimate.
    pub variance: Spectrum,
    /// Camera samples counted.
    pub samples: u32,
    /// Of them, those whose camera ray met a surface (what `normal` and `depth` average).
    pub hits: u32,
    /// The share of the pixel's `spp` samples whose camera ray met a surface: the film's
    /// alpha.
    pub coverage: f32,
}

/// Every layer beside the beauty, per pixel, row-major like [`Film::pixels`] (see the
/// module docs for what each holds).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct Aovs {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Radiance per [`PathClass`] (index = class), W/(m² sr).
    pub light: [Vec<Spectrum>; 5],
    /// Albedo (dimensionless).
    pub albedo: Vec<Spectrum>,
    /// First-hit shading normal (world space; a mean, so not unit at edges).
    pub normal: Vec<Vec3>,
    /// First-hit distance along the camera ray, m.
    pub depth: Vec<f32>,
    /// Variance of the pixel's estimate, (W/(m² sr))².
    pub variance: Vec<Spectrum>,
    /// Camera samples counted.
    pub samples: Vec<u32>,
    /// Of them, those whose camera ray met a surface: the weights `normal` and `depth` are
    /// averaged with across passes (not written to the file).
    pub hits: Vec<u32>,
    /// Layers of the AOV-only columns effects registered (name, radiance per pixel), in
    /// registration order; a single-pass render writes them (`name.R` …).
    pub extra: Vec<(String, Vec<Spectrum>)>,
}

impl Aovs {
    /// All-zero layers for a `width` x `height` image.
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            light: std::array::from_fn(|_| vec![Spectrum::ZERO; n]),
            albedo: vec![Spectrum::ZERO; n],
            normal: vec![Vec3::ZERO; n],
            depth: vec![0.0; n],
            variance: vec![Spectrum::ZERO; n],
            samples: vec![0; n],
            hits: vec![0; n],
            extra: Vec::new(),
        }
    }

    /// [`Self::new`] with an all-zero extra layer for each of `names`.
    pub fn with_layers(width: u32, height: u32, names: &[&str]) -> Self {
        let n = (width * height) as usize;
        Self {
            extra: names
                .iter()
                .map(|s| (s.to_string(), vec![Spectrum::ZERO; n]))
                .collect(),
            ..Self::new(width, height)
        }
    }

    /// Pixel `index`'s layers.
    pub fn set(&mut self, index: usize, px: &AovPixel) {
        for (layer, l) in self.light.iter_mut().zip(px.light) {
            layer[index] = l;
        }
        self.albedo[index] = px.albedo;
        self.normal[index] = px.normal;
        self.depth[index] = px.depth;
        self.variance[index] = px.variance;
        self.samples[index] = px.samples;
        self.hits[index] = px.hits;
    }

    /// Layer `class` as a film, for comparisons.
    pub fn class(&self, class: PathClass) -> Film {
        Film {
            pixels: self.light[class as usize].clone(),
            ..Film::new(self.width, self.height)
        }
    }
}

/// What the render writes beside the beauty. A resource.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct OutputParams {
    /// Layers written beside the beauty. Default all.
    pub aov: AovMode,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_sums_give_means_and_the_variance_of_the_mean() {
        let mut p = PixelSums::default();
        for v in [1.0f32, 3.0] {
            let s = SampleValue {
                light: [
                    Spectrum::ZERO,
                    Spectrum::splat(v),
                    Spectrum::ZERO,
                    Spectrum::ZERO,
                    Spectrum::ZERO,
                ],
                albedo: Spectrum::splat(0.5),
                first_hit: Some((2.0 * v, Vec3::Y)),
            };
            p.add(&s, s.total());
        }
        let px = p.finish(2);
        assert_eq!(px.light[PathClass::Direct as usize], Spectrum::splat(2.0));
        // Sample variance 2, over 2 samples: 1.
        assert_eq!(px.variance, Spectrum::splat(1.0));
        assert_eq!((px.depth, px.normal, px.samples, px.hits), (4.0, Vec3::Y, 2, 2));
    }
}
