//! The compact encodings photons are kept in: powers as Ward's shared-exponent RGBE (a
//! single-wavelength photon's wavelength and power in the same four bytes), dithered per
//! photon so the mean is exact, and directions octahedral in two bytes.

use glam::{Vec2, Vec3};

use crate::Spectrum;

/// Ward's shared-exponent RGBE: four bytes for a non-negative colour, at most 1/128 of
/// the largest channel off. Each channel's mantissa is rounded up with probability equal
/// to its fractional part (the dither `u` in [0, 1), one uniform number a photon), so the
/// decoded value is exact *in expectation*: photons of equal power (every photon of a
/// light) no longer share one rounding error, which a progressive render would never
/// average away (it was up to 0.4% of every estimate).
#[inline]
pub fn encode_rgbe(c: Spectrum, u: f32) -> u32 {
    let m = c.max_element();
    if !m.is_finite() || m <= 1e-32 {
        return 0;
    }
    let mut e = m.log2().floor() as i32 + 1;
    let mut scale = (-e as f32).exp2() * 256.0;
    // Room to round the largest channel up: its mantissa must stay below 255.
    if m * scale >= 255.0 {
        e += 1;
        scale *= 0.5;
    }
    let q = |x: f32| ((x.max(0.0) * scale + u) as u32).min(255);
    q(c.x) | (q(c.y) << 8) | (q(c.z) << 16) | (((e + 128) as u32 & 0xff) << 24)
}

/// Inverse of [`encode_rgbe`].
#[inline]
pub fn decode_rgbe(v: u32) -> Spectrum {
    let e = (v >> 24) as i32;
    if e == 0 {
        return Spectrum::ZERO;
    }
    let f = ((e - 128 - 8) as f32).exp2();
    Spectrum::new(
        (v & 0xff) as f32 * f,
        ((v >> 8) & 0xff) as f32 * f,
        ((v >> 16) & 0xff) as f32 * f,
    )
}

/// A single-wavelength photon in the four bytes of an RGBE power: its wavelength in the
/// low 16 bits (360-830 nm in steps of 0.0072 nm) and its power with an 8-bit mantissa
/// and exponent above (rounded up with probability of its fraction `u`, as
/// [`encode_rgbe`], so exact in expectation).
#[inline]
pub fn encode_spectral(lambda: f32, power: f32, u: f32) -> u32 {
    use crate::util::spectral::{LAMBDA_MAX, LAMBDA_MIN};
    let t = ((lambda - LAMBDA_MIN) / (LAMBDA_MAX - LAMBDA_MIN)).clamp(0.0, 1.0);
    let l = (t * u16::MAX as f32).round() as u32;
    let e = encode_rgbe(Spectrum::new(power, 0.0, 0.0), u);
    l | ((e & 0xff) << 16) | (e & 0xff00_0000)
}

/// Inverse of [`encode_spectral`]: (wavelength nm, power W).
#[inline]
pub fn decode_spectral(v: u32) -> (f32, f32) {
    use crate::util::spectral::{LAMBDA_MAX, LAMBDA_MIN};
    let lambda = LAMBDA_MIN + (v & 0xffff) as f32 / u16::MAX as f32 * (LAMBDA_MAX - LAMBDA_MIN);
    let power = decode_rgbe(((v >> 16) & 0xff) | (v & 0xff00_0000)).x;
    (lambda, power)
}

/// The dither [`encode_rgbe`] uses for photon `i`: a uniform number in [0, 1) from a hash
/// of the index.
#[inline]
pub fn rgbe_dither(i: u32) -> f32 {
    (crate::util::rng::mix64(i as u64 ^ 0x5247_4245) >> 40) as f32 / (1u64 << 24) as f32
}

/// Octahedral encoding of a unit vector in two bytes (Cigolle et al. 2014).
#[inline]
pub fn encode_octahedral(d: Vec3) -> u16 {
    let l1 = d.x.abs() + d.y.abs() + d.z.abs();
    let mut p = Vec2::new(d.x, d.y) / l1.max(1e-30);
    if d.z < 0.0 {
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * Vec2::new(p.x.signum(), p.y.signum());
    }
    let q = |x: f32| (((x.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u16).min(255);
    q(p.x) | (q(p.y) << 8)
}

/// Inverse of [`encode_octahedral`].
#[inline]
pub fn decode_octahedral(v: u16) -> Vec3 {
    let x = (v & 0xff) as f32 / 255.0 * 2.0 - 1.0;
    let y = (v >> 8) as f32 / 255.0 * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    let t = (-z).max(0.0);
    let xx = x + if x >= 0.0 { -t } else { t };
    let yy = y + if y >= 0.0 { -t } else { t };
    Vec3::new(xx, yy, z).normalize_or(Vec3::Z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgbe_round_trip_within_one_percent_of_the_largest_channel() {
        for c in [
            Spectrum::new(1.0, 0.5, 0.25),
            Spectrum::new(3e-7, 1e-7, 0.0),
            Spectrum::splat(123.0),
        ] {
            for u in [0.0, 0.5, 0.999] {
                let d = decode_rgbe(encode_rgbe(c, u));
                assert!(
                    (d - c).abs().max_element() <= 0.01 * c.max_element(),
                    "{c} -> {d}"
                );
            }
        }
        assert_eq!(decode_rgbe(encode_rgbe(Spectrum::ZERO, 0.5)), Spectrum::ZERO);
        assert_eq!(
            decode_rgbe(encode_rgbe(Spectrum::splat(f32::NAN), 0.5)),
            Spectrum::ZERO
        );
    }

    #[test]
    fn dithered_rgbe_is_exact_on_average() {
        // One power for all photons (as a light gives): the mean of the decoded powers over
        // many dithers converges to it, where one rounding would be off by up to 0.4%.
        let c = Spectrum::new(0.123_456_7, 0.061_7, 0.0);
        let n = 1 << 16;
        let mean = (0..n)
            .map(|i| decode_rgbe(encode_rgbe(c, rgbe_dither(i))))
            .sum::<Spectrum>()
            / n as f32;
        let rel = ((mean - c) / c.max(Spectrum::splat(1e-30))).abs();
        assert!(rel.x < 2e-4 && rel.y < 4e-4, "{mean} vs {c}");
        let fixed = decode_rgbe(encode_rgbe(c, 0.0));
        assert!(
            (fixed.x / c.x - 1.0).abs() > 1e-3,
            "one rounding would be visible: {fixed}"
        );
    }

    #[test]
    fn spectral_photons_keep_their_wavelength_and_power() {
        for (l, p) in [(360.0, 1e-6), (486.13, 0.25), (656.27, 3.0), (830.0, 1e3)] {
            let (dl, dp) = decode_spectral(encode_spectral(l, p, 0.5));
            assert!((dl - l).abs() < 0.01, "{l} -> {dl}");
            assert!((dp / p - 1.0).abs() < 0.01, "{p} -> {dp}");
        }
        // Exact in expectation, as RGBE.
        let n = 1 << 14;
        let mean: f64 = (0..n)
            .map(|i| decode_spectral(encode_spectral(550.0, 0.123_456, rgbe_dither(i))).1 as f64)
            .sum::<f64>()
            / n as f64;
        assert!((mean / 0.123_456 - 1.0).abs() < 3e-4, "{mean}");
    }

    #[test]
    fn octahedral_round_trip_within_a_degree() {
        for d in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.7, -0.2).normalize(),
            Vec3::new(-0.5, 0.5, 0.7).normalize(),
        ] {
            let e = decode_octahedral(encode_octahedral(d));
            assert!(
                e.dot(d) > 0.9998f32.min((1.0f32).to_radians().cos()),
                "{d} -> {e}"
            );
        }
    }
}
