//! View transforms: how a linear image (W/(m² sr), linear Rec.709) becomes the 8-bit sRGB
//! preview (PNG). The EXR is never touched by them. An exposure in stops scales the radiance
//! first (as Blender's Exposure does), then the view maps it to the display:
//!
//! * `standard`: clamp to [0, 1] and the sRGB curve (Blender's Standard; highlights clip).
//! * `neutral`: Khronos PBR Neutral, the published formula (glTF viewers' tone mapper):
//!   colours below 0.76 pass unchanged but for a small toe offset, brighter ones roll off
//!   towards white.
//! * `agx`: AgX as Blender 4.5 applies it ([`crate::render::agx`]), Blender's default view.

use crate::Spectrum;

/// The curve of a view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ViewTransform {
    /// Clamp and the sRGB curve.
    #[default]
    Standard,
    /// Khronos PBR Neutral, then the sRGB curve.
    Neutral,
    /// AgX (Blender 4.5's default view).
    Agx,
}

/// A view: the curve and the exposure before it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct View {
    /// The curve.
    pub transform: ViewTransform,
    /// Exposure, stops: the radiance is multiplied by 2^exposure before the curve.
    pub exposure: f32,
}

/// sRGB transfer curve of a linear value clamped to [0, 1], as an 8-bit code.
#[inline]
pub fn srgb8(x: f32) -> u8 {
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let s = if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// Khronos PBR Neutral of a linear colour (linear in, linear out; the display curve follows).
pub fn pbr_neutral(c: Spectrum) -> Spectrum {
    const START_COMPRESSION: f32 = 0.8 - 0.04;
    const DESATURATION: f32 = 0.15;
    let x = c.min_element();
    let offset = if x < 0.08 { x - 6.25 * x * x } else { 0.04 };
    let c = c - offset;
    let peak = c.max_element();
    if peak < START_COMPRESSION {
        return c;
    }
    let d = 1.0 - START_COMPRESSION;
    let new_peak = 1.0 - d * d / (peak + d - START_COMPRESSION);
    let c = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    c.lerp(Spectrum::splat(new_peak), g)
}

impl View {
    /// The display colour of a linear radiance, before the sRGB curve (in [0, 1] once
    /// clamped): what [`View::encode`] quantises.
    pub fn display(&self, linear: Spectrum) -> Spectrum {
        let c = if linear.is_finite() {
            linear
        } else {
            Spectrum::ZERO
        } * self.exposure.exp2();
        match self.transform {
            ViewTransform::Standard => c,
            ViewTransform::Neutral => pbr_neutral(c),
            ViewTransform::Agx => crate::render::agx::agx(c),
        }
    }

    /// The 8-bit sRGB code of a linear radiance.
    pub fn encode(&self, linear: Spectrum) -> [u8; 3] {
        let c = self.display(linear);
        [srgb8(c.x), srgb8(c.y), srgb8(c.z)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pbr_neutral_at_the_published_formulas_known_points() {
        // Below the compression start the colour only loses its offset: 0.04 for a minimum
        // of 0.08 or more, x − 6.25 x² below (the toe's two branches meet at 0.08).
        let c = pbr_neutral(Spectrum::new(0.5, 0.3, 0.1));
        assert!((c - Spectrum::new(0.46, 0.26, 0.06)).abs().max_element() < 1e-6);
        let c = pbr_neutral(Spectrum::splat(0.02));
        assert!((c.x - 0.0025).abs() < 1e-7, "{c}");
        assert_eq!(pbr_neutral(Spectrum::ZERO), Spectrum::ZERO);
        // Grey 1: peak 0.96, new peak 1 − 0.24²/0.44 = 0.869 09, grey stays grey.
        let c = pbr_neutral(Spectrum::ONE);
        assert!(
            (c - Spectrum::splat(1.0 - 0.0576 / 0.44)).abs().max_element() < 1e-6,
            "{c}"
        );
        // Highlights approach white without reaching it; saturated ones desaturate: red 10
        // keeps its peak at 1 − 0.0576 / 9.48 and its other channels rise to g · peak.
        let c = pbr_neutral(Spectrum::new(10.0, 0.0, 0.0));
        let peak = 1.0 - 0.0576 / (10.0 + 0.24 - 0.76);
        let g = 1.0 - 1.0 / (0.15 * (10.0 - peak) + 1.0);
        assert!(
            (c - Spectrum::new(peak, g * peak, g * peak)).abs().max_element() < 1e-5,
            "{c}"
        );
    }

    #[test]
    fn exposure_doubles_the_radiance_per_stop() {
        let one = View {
            transform: ViewTransform::Standard,
            exposure: 1.0,
        };
        let c = Spectrum::new(0.1, 0.2, 0.3);
        assert_eq!(one.encode(c), View::default().encode(c * 2.0));
        assert_eq!(View::default().encode(Spectrum::splat(f32::NAN)), [0, 0, 0]);
    }
}
