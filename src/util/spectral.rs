//! Spectral transport, only where a scene needs it (dispersive glass): wavelengths and
//! their sampling, the CIE 1931 observer and illuminant D65, the film's conversion of a
//! wavelength to linear Rec.709, and the upsampling of RGB quantities to spectra.
//!
//! Paths are RGB (every channel transported at once) until they cross a dispersive
//! interface, where they take one wavelength λ (nm) and go on carrying a scalar at λ
//! ([`Wavelength`]); with [`SpectralParams::everywhere`] every photon and camera
//! path takes one at its start. A single wavelength is turned into film RGB only where its
//! value is added to an estimate or a pixel ([`film_rgb`]): single wavelengths map to
//! negative Rec.709 channels, which no stored RGB encoding keeps.
//!
//! **Film.** c(λ) = W⁻¹ M x̄(λ): the CIE 1931 2° observer (5 nm tables, linearly
//! interpolated) through the XYZ → linear Rec.709 matrix M (D65 white), W the per-channel
//! normalisation that makes the D65 spectrum D(λ) (scaled to ∫ D ȳ dλ = 1) exactly white:
//! ∫ D(λ) c(λ) dλ = (1, 1, 1) (W differs from 1 by 1.5e-4, the tables' rounding).
//!
//! **Upsampling** (RGB → spectrum), one linear map for every quantity: three bands
//! b(λ) = (b_r, b_g, b_b), meeting at 490 and 590 nm with logistic edges 5 nm wide, sum to
//! 1, and the spectrum of a triple x is s(λ) = b(λ)ᵀ A⁻¹ x, with A = ∫ D c bᵀ dλ the bands'
//! round trip through the film under D65 (off-diagonal entries below 0.03). So the film
//! RGB of the emission D(λ) s(λ) is x exactly, for any x; grey stays flat (s = a for
//! x = (a, a, a)); and every reflectance in [0, 1]³ has a spectrum in [0, 1] (the corrected
//! bands are non-negative, 0.003 at least). Emission and photon power upsample to D s,
//! reflectances and coefficients (1/m) to s. Spectra of products are not products of RGB,
//! but nearly, since the bands are nearly boxes. Why not Jakob & Hanika 2019's smooth
//! sigmoid spectra: they need a fitted coefficient table or a per-colour optimisation, do
//! not cover textures for free, and are exact on the film for reflectances only.

use std::sync::OnceLock;

use glam::{Mat3, Vec3};

use crate::Spectrum;

/// Shortest wavelength sampled, nm.
pub const LAMBDA_MIN: f32 = 360.0;
/// Longest wavelength sampled, nm.
pub const LAMBDA_MAX: f32 = 830.0;
/// Entries of the 5 nm tables, 360 to 830 nm.
const TABLE_LEN: usize = 95;
/// Table step, nm.
const TABLE_STEP: f32 = 5.0;
/// Where the blue and green bands of the upsampling meet, nm.
const BLUE_GREEN: f32 = 490.0;
/// Where the green and red bands meet, nm.
const GREEN_RED: f32 = 590.0;
/// Width of the bands' logistic edges, nm.
const EDGE: f32 = 5.0;

/// CIE XYZ to linear Rec.709 (sRGB primaries, D65 white).
const XYZ_TO_REC709: Mat3 = Mat3::from_cols_array(&[
    3.240_454_2,
    -0.969_266,
    0.055_643_4,
    -1.537_138_5,
    1.876_010_8,
    -0.204_025_9,
    -0.498_531_4,
    0.041_556,
    1.057_225_2,
]);

/// Index of refraction at wavelength `lambda` (nm) of a glass with index `n_d` (at the
/// helium d line, 587.56 nm) and Abbe number `abbe` (V_d), as `KHR_materials_dispersion`
/// specifies: n(λ) = max(n_d + (n_d − 1)/V_d · (523 655/λ² − 1.5168), 1).
#[inline]
pub fn dispersive_ior(n_d: f32, abbe: f32, lambda: f32) -> f32 {
    (n_d + (n_d - 1.0) / abbe * (523_655.0 / (lambda * lambda) - 1.5168)).max(1.0)
}

/// A wavelength in [`LAMBDA_MIN`, `LAMBDA_MAX`] for uniform `u`, importance-sampled by the
/// eye's sensitivity (pbrt-v4's `SampleVisibleWavelengths`: density ∝ 1/cosh²(0.0072
/// (λ − 538)), [`visible_pdf`]).
#[inline]
pub fn sample_visible(u: f32) -> f32 {
    let l = 538.0 - 138.888_89 * (0.856_910_6 - 1.827_502 * u).atanh();
    l.clamp(LAMBDA_MIN, LAMBDA_MAX)
}

/// Density of [`sample_visible`], 1/nm.
#[inline]
pub fn visible_pdf(lambda: f32) -> f32 {
    if !(LAMBDA_MIN..=LAMBDA_MAX).contains(&lambda) {
        return 0.0;
    }
    let c = (0.0072 * (lambda - 538.0)).cosh();
    0.003_939_804 / (c * c)
}

/// The uniform number that picks the wavelength of item `index` of a sequence (photons of
/// a pass, samples of a pixel): the van der Corput sequence (base 2) shifted by `shift`
/// modulo 1, so every aligned block of 2^m consecutive items stratifies the spectrum
/// (and, unlike a golden-ratio sequence, it shares no structure with the emission's R_d
/// directions over the same index).
#[inline]
pub fn wavelength_u(shift: f32, index: u64) -> f32 {
    let v = (index as u32).reverse_bits() as f64 / 4_294_967_296.0 + shift as f64;
    ((v - v.floor()) as f32).min(1.0 - f32::EPSILON / 2.0)
}

/// The shift of [`wavelength_u`]'s sequence for the render `seed` and a named `stream`
/// (photon pass, camera samples), uniform in [0, 1).
#[inline]
pub fn sequence_shift(seed: u64, stream: crate::util::rng::Domain) -> f32 {
    let h = crate::util::rng::mix64(seed ^ crate::util::rng::mix64(stream as u64 ^ 0x4c41_4d42_4441));
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// A 5 nm table at `lambda` (linear interpolation; zero outside 360-830 nm).
#[inline]
fn lookup(table: &[f32; TABLE_LEN], lambda: f32) -> f32 {
    let x = (lambda - LAMBDA_MIN) / TABLE_STEP;
    if !(0.0..=(TABLE_LEN - 1) as f32).contains(&x) {
        return 0.0;
    }
    let i = (x as usize).min(TABLE_LEN - 2);
    let t = x - i as f32;
    table[i] * (1.0 - t) + table[i + 1] * t
}

/// The CIE 1931 2° colour-matching functions (x̄, ȳ, z̄) at `lambda`.
#[inline]
pub fn xyz_bar(lambda: f32) -> Vec3 {
    Vec3::new(
        lookup(&CIE_X, lambda),
        lookup(&CIE_Y, lambda),
        lookup(&CIE_Z, lambda),
    )
}

/// What the film integrates: the constants of the conversions, computed once.
struct Tables {
    /// 1 / ∫ D65 ȳ dλ (table units).
    d_scale: f32,
    /// W⁻¹ per channel.
    white: Vec3,
    /// A⁻¹, the inverse of the bands' round-trip matrix.
    round_trip_inv: Mat3,
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        // Midpoint sums over 0.25 nm steps of the interpolated tables (what a sampled
        // estimate's expectation integrates), in f64.
        const STEP: f64 = 0.25;
        let n = ((LAMBDA_MAX - LAMBDA_MIN) as f64 / STEP) as usize;
        let at = |k: usize| LAMBDA_MIN + ((k as f64 + 0.5) * STEP) as f32;
        let dy: f64 = (0..n)
            .map(|k| (lookup(&D65, at(k)) * xyz_bar(at(k)).y) as f64 * STEP)
            .sum();
        let d_scale = (1.0 / dy) as f32;
        let mut w = [0f64; 3];
        for k in 0..n {
            let c = XYZ_TO_REC709 * xyz_bar(at(k)) * (lookup(&D65, at(k)) * d_scale);
            for (a, v) in w.iter_mut().zip(c.to_array()) {
                *a += v as f64 * STEP;
            }
        }
        let white = Vec3::new((1.0 / w[0]) as f32, (1.0 / w[1]) as f32, (1.0 / w[2]) as f32);
        let mut a = [[0f64; 3]; 3];
        for k in 0..n {
            let l = at(k);
            let c = white * (XYZ_TO_REC709 * xyz_bar(l)) * (lookup(&D65, l) * d_scale);
            let b = bands(l);
            for (row, cr) in a.iter_mut().zip(c.to_array()) {
                for (e, bc) in row.iter_mut().zip(b.to_array()) {
                    *e += (cr * bc) as f64 * STEP;
                }
            }
        }
        let m = Mat3::from_cols(
            Vec3::new(a[0][0] as f32, a[1][0] as f32, a[2][0] as f32),
            Vec3::new(a[0][1] as f32, a[1][1] as f32, a[2][1] as f32),
            Vec3::new(a[0][2] as f32, a[1][2] as f32, a[2][2] as f32),
        );
        Tables {
            d_scale,
            white,
            round_trip_inv: m.inverse(),
        }
    })
}

/// The three upsampling bands (b_r, b_g, b_b) at `lambda`; they sum to 1.
#[inline]
fn bands(lambda: f32) -> Vec3 {
    let s = |edge: f32| 1.0 / (1.0 + (-(lambda - edge) / EDGE).exp());
    let (bg, gr) = (s(BLUE_GREEN), s(GREEN_RED));
    Vec3::new(gr, bg - gr, 1.0 - bg)
}

/// The RGB one unit of spectral radiance (or power) at `lambda` adds to the film,
/// c(λ) = W⁻¹ M x̄(λ) per nm: its channels may be negative.
#[inline]
pub fn film_rgb(lambda: f32) -> Spectrum {
    tables().white * (XYZ_TO_REC709 * xyz_bar(lambda))
}

/// D65 at `lambda`, scaled so that ∫ D ȳ dλ = 1 (1/nm).
#[inline]
pub fn illuminant(lambda: f32) -> f32 {
    lookup(&D65, lambda) * tables().d_scale
}

/// The upsampled spectrum of a reflectance, transmittance or coefficient `x` at `lambda`,
/// s(λ) = b(λ)ᵀ A⁻¹ x (in [0, 1] for `x` in [0, 1]³; `a` for grey `x` = (a, a, a)).
#[inline]
pub fn reflectance(lambda: f32, x: Spectrum) -> f32 {
    bands(lambda).dot(tables().round_trip_inv * x)
}

/// The upsampled spectral density of an emitted radiance or power `x` at `lambda`, per nm:
/// D(λ) s(λ), whose film RGB is `x`.
#[inline]
pub fn emission(lambda: f32, x: Spectrum) -> f32 {
    illuminant(lambda) * reflectance(lambda, x)
}

/// How a path that takes one wavelength picks it.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub enum WavelengthSampling {
    /// Continuously by the eye's sensitivity ([`sample_visible`]).
    #[default]
    Visible,
    /// Always this wavelength, nm (a monochromatic render, `--wavelength`), weighted as if
    /// drawn uniformly from 360-830 nm: the line is as bright as a flat spectrum would be
    /// spread over the whole range.
    Fixed(f32),
}

impl WavelengthSampling {
    /// The wavelength for uniform `u`, and its density (1/nm).
    #[inline]
    pub fn sample(self, u: f32) -> (f32, f32) {
        match self {
            WavelengthSampling::Visible => {
                let l = sample_visible(u);
                (l, visible_pdf(l))
            }
            WavelengthSampling::Fixed(l) => (l, 1.0 / (LAMBDA_MAX - LAMBDA_MIN)),
        }
    }
}

/// What a path carries: every RGB channel, or one wavelength.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Wavelength {
    /// Linear Rec.709 RGB, each channel transported independently.
    #[default]
    Rgb,
    /// One wavelength, nm: the path's `Spectrum` quantities hold one scalar in every
    /// channel.
    Nm(f32),
}

impl Wavelength {
    /// The wavelength, if the path has one.
    #[inline]
    pub fn nm(self) -> Option<f32> {
        match self {
            Wavelength::Rgb => None,
            Wavelength::Nm(l) => Some(l),
        }
    }

    /// A reflectance, transmittance or coefficient `x` as this path sees it: `x` itself,
    /// or its upsampled value at the path's wavelength in every channel.
    #[inline]
    pub fn tint(self, x: Spectrum) -> Spectrum {
        match self {
            Wavelength::Rgb => x,
            Wavelength::Nm(l) => Spectrum::splat(reflectance(l, x)),
        }
    }

    /// A photon of RGB power `phi` (W, non-negative) turned into one of the wavelength
    /// `sampling` picks for uniform `u`: the wavelength and the power it carries,
    /// D s(λ) / p(λ) (W; non-negative since the corrected bands are), so its expected film
    /// RGB is `phi` (for [`WavelengthSampling::Visible`]).
    #[inline]
    pub fn split_power(phi: Spectrum, u: f32, sampling: WavelengthSampling) -> (Self, Spectrum) {
        let (l, pdf) = sampling.sample(u);
        let p = emission(l, phi).max(0.0) / pdf;
        (Wavelength::Nm(l), Spectrum::splat(p))
    }

    /// A camera path of RGB throughput `beta` turned into one of the wavelength `sampling`
    /// picks for `u`: the wavelength and its throughput s(λ) / p(λ), to be weighed by
    /// [`Self::weigh`].
    #[inline]
    pub fn split_throughput(beta: Spectrum, u: f32, sampling: WavelengthSampling) -> (Self, Spectrum) {
        let (l, pdf) = sampling.sample(u);
        let t = reflectance(l, beta).max(0.0) / pdf;
        (Wavelength::Nm(l), Spectrum::splat(t))
    }

    /// The film RGB of RGB radiance `l` found by a path of throughput `beta`: `beta · l`,
    /// or at one wavelength c(λ) β D(λ) s_l(λ) (the radiance upsampled at λ).
    #[inline]
    pub fn weigh(self, beta: Spectrum, l: Spectrum) -> Spectrum {
        match self {
            Wavelength::Rgb => beta * l,
            Wavelength::Nm(w) => film_rgb(w) * (beta.x * emission(w, l)),
        }
    }
}

/// CIE standard illuminant D65, relative spectral power (100 at 560 nm), 360 to 830 nm in 5 nm steps (CIE 015; the value at 780 nm held to 830 nm).
#[rustfmt::skip]
const D65: [f32; TABLE_LEN] = [
    46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015,
    82.7549, 87.1204, 91.486, 92.4589, 93.4318, 90.057, 86.6823, 95.7736,
    104.865, 110.936, 117.008, 117.41, 117.812, 116.336, 114.861, 115.392,
    115.923, 112.367, 108.811, 109.082, 109.354, 108.578, 107.802, 106.296,
    104.79, 106.239, 107.689, 106.047, 104.405, 104.225, 104.046, 102.023,
    100.0, 98.1671, 96.3342, 96.0611, 95.788, 92.2368, 88.6856, 89.3459,
    90.0062, 89.8026, 89.5991, 88.6489, 87.6987, 85.4936, 83.2886, 83.4939,
    83.6992, 81.863, 80.0268, 80.1207, 80.2146, 81.2462, 82.2778, 80.281,
    78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.979, 74.349, 67.9765,
    61.604, 65.7448, 69.8856, 72.4863, 75.087, 69.3398, 63.5927, 55.0054,
    46.4182, 56.6118, 66.8054, 65.0941, 63.3828, 63.3828, 63.3828, 63.3828,
    63.3828, 63.3828, 63.3828, 63.3828, 63.3828, 63.3828, 63.3828,
];

/// CIE 1931 2° colour-matching function x̄, 360 to 830 nm in 5 nm steps.
#[rustfmt::skip]
const CIE_X: [f32; TABLE_LEN] = [
    0.0001299, 0.0002321, 0.0004149, 0.0007416, 0.001368, 0.002236, 0.004243, 0.00765,
    0.01431, 0.02319, 0.04351, 0.07763, 0.13438, 0.21477, 0.2839, 0.3285,
    0.34828, 0.34806, 0.3362, 0.3187, 0.2908, 0.2511, 0.19536, 0.1421,
    0.09564, 0.05795, 0.03201, 0.0147, 0.0049, 0.0024, 0.0093, 0.0291,
    0.06327, 0.1096, 0.1655, 0.22575, 0.2904, 0.3597, 0.43345, 0.51205,
    0.5945, 0.6784, 0.7621, 0.8425, 0.9163, 0.9786, 1.0263, 1.0567,
    1.0622, 1.0456, 1.0026, 0.9384, 0.85445, 0.7514, 0.6424, 0.5419,
    0.4479, 0.3608, 0.2835, 0.2187, 0.1649, 0.1212, 0.0874, 0.0636,
    0.04677, 0.0329, 0.0227, 0.01584, 0.0113592, 0.00811092, 0.00579035, 0.00410946,
    0.00289933, 0.00204919, 0.00143997, 0.000999949, 0.000690079, 0.000476021, 0.000332301, 0.000234826,
    0.000166151, 0.000117413, 8.30753e-05, 5.87065e-05, 4.15099e-05, 2.93533e-05, 2.06738e-05, 1.45598e-05,
    1.0254e-05, 7.22146e-06, 5.08587e-06, 3.58165e-06, 2.52252e-06, 1.77651e-06, 1.25114e-06,
];

/// CIE 1931 2° colour-matching function ȳ, 360 to 830 nm in 5 nm steps.
#[rustfmt::skip]
const CIE_Y: [f32; TABLE_LEN] = [
    3.917e-06, 6.965e-06, 1.239e-05, 2.202e-05, 3.9e-05, 6.4e-05, 0.00012, 0.000217,
    0.000396, 0.00064, 0.00121, 0.00218, 0.004, 0.0073, 0.0116, 0.01684,
    0.023, 0.0298, 0.038, 0.048, 0.06, 0.0739, 0.09098, 0.1126,
    0.13902, 0.1693, 0.20802, 0.2586, 0.323, 0.4073, 0.503, 0.6082,
    0.71, 0.7932, 0.862, 0.91485, 0.954, 0.9803, 0.99495, 1.0,
    0.995, 0.9786, 0.952, 0.9154, 0.87, 0.8163, 0.757, 0.6949,
    0.631, 0.5668, 0.503, 0.4412, 0.381, 0.321, 0.265, 0.217,
    0.175, 0.1382, 0.107, 0.0816, 0.061, 0.04458, 0.032, 0.0232,
    0.017, 0.01192, 0.00821, 0.005723, 0.004102, 0.002929, 0.002091, 0.001484,
    0.001047, 0.00074, 0.00052, 0.0003611, 0.0002492, 0.0001719, 0.00012, 8.48e-05,
    6e-05, 4.24e-05, 3e-05, 2.12e-05, 1.499e-05, 1.06e-05, 7.4657e-06, 5.2578e-06,
    3.7029e-06, 2.6078e-06, 1.8366e-06, 1.2934e-06, 9.1093e-07, 6.4153e-07, 4.5181e-07,
];

/// CIE 1931 2° colour-matching function z̄, 360 to 830 nm in 5 nm steps.
#[rustfmt::skip]
const CIE_Z: [f32; TABLE_LEN] = [
    0.0006061, 0.001086, 0.001946, 0.003486, 0.00645, 0.01055, 0.02005, 0.03621,
    0.06785, 0.1102, 0.2074, 0.3713, 0.6456, 1.03905, 1.3856, 1.62296,
    1.74706, 1.7826, 1.77211, 1.7441, 1.6692, 1.5281, 1.28764, 1.0419,
    0.81295, 0.6162, 0.46518, 0.3533, 0.272, 0.2123, 0.1582, 0.1117,
    0.07825, 0.05725, 0.04216, 0.02984, 0.0203, 0.0134, 0.00875, 0.00575,
    0.0039, 0.00275, 0.0021, 0.0018, 0.00165, 0.0014, 0.0011, 0.001,
    0.0008, 0.0006, 0.00034, 0.00024, 0.00019, 0.0001, 5e-05, 3e-05,
    2e-05, 1e-05, 2.11758e-22, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
];

/// Which paths carry one wavelength and how they pick it: read by the photon pass, camera
/// paths, final gathering and the oracle. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct SpectralParams {
    /// Every photon and camera path carries one wavelength from its start
    /// (`--spectral-everywhere`), not only past dispersive interfaces: for comparing
    /// spectral with RGB transport. Default off.
    pub everywhere: bool,
    /// How paths that take one wavelength pick it. Default by the eye's sensitivity.
    pub wavelengths: WavelengthSampling,
}

impl SpectralParams {
    /// Refuses a fixed wavelength outside 360-830 nm.
    pub fn validate(&self) -> crate::util::error::Result<()> {
        if let WavelengthSampling::Fixed(l) = self.wavelengths
            && !(LAMBDA_MIN..=LAMBDA_MAX).contains(&l)
        {
            return Err(crate::util::error::Error::Settings(
                "the wavelength must be within 360-830 nm".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f(λ) dλ over 360-830 nm by 2^16 stratified samples of [`sample_visible`].
    fn integrate(f: impl Fn(f32) -> Vec3) -> Vec3 {
        let n = 1u64 << 16;
        let sum: glam::DVec3 = (0..n)
            .map(|i| {
                let l = sample_visible(wavelength_u(0.25, i));
                (f(l) / visible_pdf(l)).as_dvec3()
            })
            .sum();
        (sum / n as f64).as_vec3()
    }

    #[test]
    fn index_at_the_d_line_is_n_d_and_f_minus_c_is_n_d_minus_1_over_v_d() {
        let (n_d, v) = (1.5168, 64.17);
        assert!((dispersive_ior(n_d, v, 587.56) - n_d).abs() < 1e-5);
        let fc = dispersive_ior(n_d, v, 486.13) - dispersive_ior(n_d, v, 656.27);
        assert!((fc / ((n_d - 1.0) / v) - 1.0).abs() < 1e-3, "{fc}");
        assert!(dispersive_ior(n_d, v, 400.0) > dispersive_ior(n_d, v, 700.0));
        // Never below 1, even for an absurd dispersion.
        assert_eq!(dispersive_ior(1.01, 0.01, 830.0), 1.0);
    }

    #[test]
    fn the_wavelength_density_integrates_to_one_and_matches_its_sampler() {
        let n = 47_000;
        let integral: f64 = (0..n)
            .map(|k| visible_pdf(LAMBDA_MIN + (k as f32 + 0.5) * 0.01) as f64 * 0.01)
            .sum();
        assert!((integral - 1.0).abs() < 2e-3, "{integral}");
        // The fraction of samples below 500 nm against the density's integral there.
        let below = (0..1u64 << 16)
            .filter(|&i| sample_visible(wavelength_u(0.0, i)) < 500.0)
            .count() as f64
            / (1u64 << 16) as f64;
        let expected: f64 = (0..14_000)
            .map(|k| visible_pdf(LAMBDA_MIN + (k as f32 + 0.5) * 0.01) as f64 * 0.01)
            .sum();
        assert!((below - expected).abs() < 1e-3, "{below} vs {expected}");
    }

    #[test]
    fn any_emitted_rgb_returns_from_its_spectrum_to_the_film_unchanged() {
        for x in [
            Spectrum::ONE,
            Spectrum::new(1.0, 0.0, 0.0),
            Spectrum::new(0.0, 1.0, 0.0),
            Spectrum::new(0.0, 0.0, 1.0),
            Spectrum::new(0.9, 0.5, 0.1),
        ] {
            let back = integrate(|l| film_rgb(l) * emission(l, x));
            assert!((back - x).abs().max_element() < 2e-3, "{x} -> {back}");
        }
        // D65 itself is the white of the film.
        let white = integrate(|l| film_rgb(l) * illuminant(l));
        assert!((white - Spectrum::ONE).abs().max_element() < 2e-3, "{white}");
    }

    #[test]
    fn grey_stays_flat_and_reflectances_stay_in_zero_one() {
        for l in [360.0, 450.0, 489.0, 491.0, 550.0, 590.0, 700.0, 830.0] {
            assert!((reflectance(l, Spectrum::splat(0.37)) - 0.37).abs() < 1e-5);
            for c in 0..8 {
                let x = Spectrum::new((c & 1) as f32, ((c >> 1) & 1) as f32, ((c >> 2) & 1) as f32);
                let r = reflectance(l, x);
                assert!((-1e-5..=1.0 + 1e-5).contains(&r), "{x} at {l} nm: {r}");
            }
        }
        // The bands are nearly boxes: red reflects red light, not blue.
        assert!(reflectance(650.0, Spectrum::X) > 0.9 && reflectance(450.0, Spectrum::X) < 0.05);
    }

    #[test]
    fn a_path_turned_to_one_wavelength_keeps_its_expected_film_rgb() {
        // A white photon of power (2, 2, 2) split over wavelengths lands on a red
        // reflector: the expected reflected film RGB is the reflector's RGB times 2, exactly
        // (∫ c D s_ρ dλ = ρ); the bound is the quadrature error of 2^16 stratified samples.
        let (phi, rho) = (Spectrum::splat(2.0), Spectrum::new(0.8, 0.2, 0.1));
        let n = 1u64 << 16;
        let mut sum = glam::DVec3::ZERO;
        for i in 0..n {
            let (w, p) = Wavelength::split_power(phi, wavelength_u(0.5, i), WavelengthSampling::Visible);
            let l = w.nm().expect("one wavelength");
            sum += (film_rgb(l) * p.x * reflectance(l, rho)).as_dvec3();
        }
        let got = (sum / n as f64).as_vec3();
        assert!((got - phi * rho).abs().max_element() < 2e-3, "{got}");
        // A camera path of throughput 1 weighing an RGB radiance: unchanged on average.
        let radiance = Spectrum::new(0.3, 0.6, 0.9);
        let mut sum = glam::DVec3::ZERO;
        for i in 0..n {
            let (w, beta) = Wavelength::split_throughput(
                Spectrum::ONE,
                wavelength_u(0.5, i),
                WavelengthSampling::Visible,
            );
            sum += w.weigh(beta, radiance).as_dvec3();
        }
        let got = (sum / n as f64).as_vec3();
        assert!((got - radiance).abs().max_element() < 2e-3, "{got}");
        assert_eq!(
            Wavelength::Rgb.weigh(Spectrum::splat(2.0), radiance),
            radiance * 2.0
        );
    }
}
