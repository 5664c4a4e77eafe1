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

/// Moves a ray origin `p` off the surface with unit geometric normal `ng`, to the side `ng`
/// points to. The error of a computed hit point is a few ulps of the largest coordinate
/// involved, the point's or the triangle's (pbrt-v4 bounds it by γ₇ · max|p| ≈ 4e-7 max|p|),
/// so the offset is 8e-6 (max|p| + `scale`) with `scale` the scene's radius: a 20x margin,
/// and scale invariant, so a millimetre and a kilometre scene behave alike.
/// Flip `ng` for the other side.
#[inline]
pub fn offset_ray_origin(p: Vec3, ng: Vec3, scale: f32) -> Vec3 {
    const RELATIVE: f32 = 8e-6;
    p + ng * (RELATIVE * (p.abs().max_element() + scale))
}

/// Origin for a ray leaving a surface point `p` in direction `w`: offset to the side of the
/// geometric normal `ng` that `w` points into (`scale`: the scene's radius).
#[inline]
pub fn spawn_origin(p: Vec3, ng: Vec3, w: Vec3, scale: f32) -> Vec3 {
    if ng.dot(w) >= 0.0 {
        offset_ray_origin(p, ng, scale)
    } else {
        offset_ray_origin(p, -ng, scale)
    }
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
/// ([`crate::report::RenderStats::non_finite_samples`]), never clamped into the image.
#[inline]
pub fn is_valid_sample(c: Spectrum) -> bool {
    c.is_finite() && c.min_element() >= 0.0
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
    fn offset_moves_to_the_normal_side_at_any_scale() {
        for scale in [1e-4f32, 1.0, 1e4] {
            let p = Vec3::new(0.3, 0.5, 0.7) * scale;
            let scale = 0.5 * scale;
            let q = offset_ray_origin(p, Vec3::Y, scale);
            assert!(q.y > p.y, "scale {scale}");
            assert!((q - p).length() < 1e-4 * p.length());
        }
    }
}
