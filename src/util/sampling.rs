//! Warping uniform samples in [0,1)^2 to directions and points, each with its pdf.
//! Directions are in a local frame with the normal as +Z (see [`crate::util::math::Frame`]).

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

/// Concentric map of the unit square to the unit disk (Shirley and Chiu 1997).
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, std::f32::consts::FRAC_PI_4 * (o.y / o.x))
    } else {
        (
            o.y,
            std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (o.x / o.y),
        )
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction on the +Z hemisphere; pdf = cos θ / π.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Uniform point on the unit disk by the polar map r = √u₀, φ = 2π u₁ (cells of u map to
/// annular sectors, which the projection maps bound; the concentric map distorts less).
#[inline]
pub fn polar_disk(u: Vec2) -> Vec2 {
    let r = u.x.max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec2::new(r * phi.cos(), r * phi.sin())
}

/// Cosine-weighted direction about +Z by the polar map (sin θ = √u₀, φ = 2π u₁);
/// pdf = cos θ / π.
#[inline]
pub fn cosine_hemisphere_polar(u: Vec2) -> Vec3 {
    let d = polar_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Uniform direction on the unit sphere; pdf = 1 / (4π).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform direction in the cone of half-angle acos(`cos_max`) around +Z;
/// pdf = 1 / (2π (1 - cos_max)).
#[inline]
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Solid angle of a cone of half-angle acos(`cos_max`), in sr.
#[inline]
pub fn cone_solid_angle(cos_max: f32) -> f32 {
    2.0 * PI * (1.0 - cos_max)
}

/// Uniform barycentrics (b1, b2) on a triangle, P = (1-b1-b2) v0 + b1 v1 + b2 v2.
#[inline]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    // Heitz 2019 low-distortion square-to-triangle map.
    if u.y > u.x {
        let b0 = u.x / 2.0;
        let b1 = u.y - b0;
        Vec2::new(b1, 1.0 - b0 - b1)
    } else {
        let b1 = u.y / 2.0;
        let b0 = u.x - b1;
        Vec2::new(b1, 1.0 - b0 - b1)
    }
}

/// The inverse of [`uniform_triangle`]: the point of the unit square it maps to the
/// barycentrics (b1, b2).
#[inline]
pub fn uniform_triangle_inverse(b: Vec2) -> Vec2 {
    // Upper branch (u.y > u.x): b1 = u.y − u.x/2, b2 = 1 − u.y; lower: b1 = u.y/2, b2 = 1 − u.x.
    let upper = Vec2::new(2.0 * (1.0 - b.y - b.x), 1.0 - b.y);
    if upper.y > upper.x {
        upper
    } else {
        Vec2::new(1.0 - b.y, 2.0 * b.x)
    }
}

/// A piecewise-constant discrete distribution over `n` items, sampled by binary search.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    /// Normalised cumulative weights, `cdf[n-1] = 1`.
    cdf: Vec<f32>,
    /// Sum of the unnormalised weights.
    total: f32,
}

impl Distribution1D {
    /// Builds the distribution from non-negative weights (non-finite weights count as 0).
    pub fn new(weights: &[f32]) -> Self {
        let mut acc = 0.0f64;
        let mut cdf: Vec<f32> = weights
            .iter()
            .map(|&w| {
                acc += if w.is_finite() && w > 0.0 { w as f64 } else { 0.0 };
                acc as f32
            })
            .collect();
        let total = acc as f32;
        if total > 0.0 {
            cdf.iter_mut().for_each(|c| *c /= total);
        }
        Self { cdf, total }
    }

    /// Sum of the weights.
    pub fn total(&self) -> f32 {
        self.total
    }

    /// Index for a uniform `u` in [0, 1), and its probability.
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let i = self.cdf.partition_point(|&c| c <= u).min(self.cdf.len() - 1);
        (i, self.pmf(i))
    }

    /// Like [`Self::sample`], and also `u` remapped to [0, 1) inside the chosen item's bin,
    /// so one uniform can pick an item and then a point on it.
    #[inline]
    pub fn sample_remap(&self, u: f32) -> (usize, f32, f32) {
        let (i, p) = self.sample(u);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let ur = if p > 0.0 {
            ((u - lo) / p).clamp(0.0, 1.0 - f32::EPSILON)
        } else {
            0.5
        };
        (i, p, ur)
    }

    /// Probability of item `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        self.cdf[i] - lo
    }
}

/// Power heuristic (β = 2, Veach 1997) weight of a strategy with density `a` against one
/// with density `b` (each times its sample count); 1 when `a` is a delta (infinite).
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    if a.is_infinite() {
        return 1.0;
    }
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_to_triangle_map_inverts() {
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new((i as f32 + 0.37) / 64.0, (j as f32 + 0.61) / 64.0);
                let back = uniform_triangle_inverse(uniform_triangle(u));
                assert!((back - u).abs().max_element() < 1e-5, "{u} -> {back}");
            }
        }
    }

    #[test]
    fn cosine_hemisphere_has_mean_cos_two_thirds() {
        // E[cos θ] under pdf cos θ / π is 2/3.
        let n = 256;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let w = cosine_hemisphere(u);
                assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
                sum += w.z;
            }
        }
        assert!((sum / (n * n) as f32 - 2.0 / 3.0).abs() < 5e-4);
    }

    #[test]
    fn distribution_samples_by_weight() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert_eq!(d.sample(0.1).0, 0);
        assert_eq!(d.sample(0.3).0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-6 && d.pmf(1) == 0.0);
    }

    #[test]
    fn triangle_samples_stay_inside() {
        for i in 0..100 {
            let b = uniform_triangle(Vec2::new(i as f32 / 100.0, ((i * 37) % 100) as f32 / 100.0));
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
