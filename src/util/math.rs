//! Small geometric helpers: orthonormal frames, robust ray offsets, colour reductions.

use glam::Vec3;

use crate::Spectrum;

/// An orthonormal frame `(s, t, n)`; local coordinates have `n` as +Z.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent.
    pub t: Vec3,
    /// Normal (local +Z).
    pub n: Vec3,
}

impl Frame {
    /// Builds a frame around a unit normal (Duff et al. 2017, branchless and continuous
    /// except at one pole).
    #[inline]
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }

    /// Local (n = +Z) to world.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }

    /// World to local (n = +Z).
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
}

/// Origin for a ray leaving a surface point `p` along `w`, where `err` bounds the absolute
/// rounding error of `p` per axis (m, from [`crate::geometry::triangle::interpolate_with_error`]):
/// moved along the unit geometric normal `ng`, to the side `w` points into, by the error
/// projected on the normal, |ng|·err, then rounded away from `p` (pbrt-v4 §6.8.6). The
/// true surface lies within the error box around `p`, so the ray cannot hit it again, and
/// the offset is as small as the arithmetic allows, wherever the point is.
#[inline]
pub fn offset_ray_origin(p: Vec3, err: Vec3, ng: Vec3, w: Vec3) -> Vec3 {
    let d = ng.abs().dot(err);
    let off = if w.dot(ng) >= 0.0 { ng * d } else { -ng * d };
    let po = p + off;
    let away = |c: f32, o: f32| {
        if o > 0.0 {
            c.next_up()
        } else if o < 0.0 {
            c.next_down()
        } else {
            c
        }
    };
    Vec3::new(away(po.x, off.x), away(po.y, off.y), away(po.z, off.z))
}

/// Largest channel of a colour.
#[inline]
pub fn max_channel(c: Spectrum) -> f32 {
    c.max_element()
}

/// Rec.709 luminance of a linear colour.
#[inline]
pub fn luminance(c: Spectrum) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Beer-Lambert transmittance exp(−σ d) per channel over `d` metres. A channel with σ = 0
/// transmits fully over any distance, d = ∞ included; the others transmit 0 there.
#[inline]
pub fn beer_lambert(sigma: Spectrum, d: f32) -> Spectrum {
    Spectrum::from_array(
        sigma
            .to_array()
            .map(|s| if s > 0.0 { (-s * d).exp() } else { 1.0 }),
    )
}

/// A camera sample the film can take: every channel finite and non-negative (RGB
/// transport makes no negative radiance). Samples that fail are dropped and counted
/// ([`crate::util::report::RenderStats::non_finite_samples`]), never clamped into the image.
#[inline]
pub fn is_valid_sample(c: Spectrum) -> bool {
    c.is_finite() && c.min_element() >= 0.0
}

/// [`is_valid_sample`] for a render with spectral transport (`spectral`), where a camera
/// sample may have negative channels: a single wavelength's film RGB lies outside the
/// Rec.709 gamut ([`crate::util::spectral::film_rgb`]); only finiteness is required then.
#[inline]
pub fn is_valid_film_sample(c: Spectrum, spectral: bool) -> bool {
    if spectral {
        c.is_finite()
    } else {
        is_valid_sample(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.3, -0.5, 0.8).normalize()] {
            let f = Frame::from_normal(n);
            assert!(f.s.dot(f.t).abs() < 1e-6 && f.s.dot(f.n).abs() < 1e-6);
            assert!((f.s.length() - 1.0).abs() < 1e-6 && (f.t.length() - 1.0).abs() < 1e-6);
            let v = Vec3::new(0.2, 0.4, 0.9);
            assert!((f.to_local(f.to_world(v)) - v).length() < 1e-6);
        }
    }

    #[test]
    fn offset_moves_to_the_side_of_w_at_any_scale() {
        for scale in [1e-4f32, 1.0, 1e4] {
            let p = Vec3::new(0.3, 0.5, 0.7) * scale;
            let err = crate::geometry::triangle::gamma(7) * p.abs();
            let up = offset_ray_origin(p, err, Vec3::Y, Vec3::new(0.1, 1.0, 0.0));
            let down = offset_ray_origin(p, err, Vec3::Y, Vec3::new(0.1, -1.0, 0.0));
            assert!(up.y > p.y + err.y && down.y < p.y - err.y, "scale {scale}");
            assert!((up - p).length() < 1e-5 * p.length());
            assert_eq!((up.x, up.z, down.x, down.z), (p.x, p.z, p.x, p.z));
        }
    }
}
