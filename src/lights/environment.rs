//! The environment: radiance arriving from infinitely far away along every direction, an
//! equirectangular map (linear Rec.709, W/(m² sr)) or one colour.
//!
//! Orientation: Blender's world Environment Texture with its default mapping, after its
//! glTF exporter's Y-up conversion, so a Blender user's HDRI lands where it did in
//! Blender: a direction (x, y, z) in glTF's frame reads the texel at
//! u = 0.5 + atan2(z, x)/(2π), v = 0.5 − asin(y)/π (v from the top row), after turning the
//! direction by −`rotation` about +Y.
//!
//! Sampling (pbrt-v3's `InfiniteAreaLight`; one colour is sampled uniformly over the
//! sphere): a piecewise-constant 2-D distribution over
//! the map's texels by luminance × sin θ (θ from +Y), so a direction's solid-angle density
//! is p(u, v) / (2π² sin θ). Each texel's weight is the largest luminance of it and its
//! eight neighbours: a bilinear lookup reaches half a texel into the neighbours, so the
//! density is positive wherever the radiance is.

use std::f32::consts::PI;
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::util::sampling::Distribution1D;

/// The scene's environment (a resource): what rays that leave the scene see, and a light.
#[derive(bevy_ecs::prelude::Resource, Clone, Debug)]
pub struct Environment(pub EnvironmentMap);

/// An equirectangular environment map with its sampling distribution.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    /// Width, texels (u, the azimuth).
    pub width: u32,
    /// Height, texels (v, from the zenith at the top row to the nadir).
    pub height: u32,
    /// Radiance per texel, W/(m² sr), row-major from the top-left (strength applied).
    pub texels: Arc<Vec<Spectrum>>,
    /// Turn about +Y, radians, counter-clockwise seen from above (minus the Z rotation of
    /// Blender's default Point-type Mapping node; `scripts/blender_export.py` converts).
    pub rotation: f32,
    /// Nearest-texel lookups instead of bilinear (for tests that need the radiance and the
    /// density to agree texel by texel).
    pub nearest: bool,
    /// Rays from the camera that leave the scene see it (else black; mirrors and glass
    /// still show it).
    pub visible: bool,
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
    /// ∫ L dω, computed once (every photon of the sky is weighted by it).
    integral: Spectrum,
}

/// A sampled direction towards the environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentSample {
    /// Unit direction towards the environment (the light arrives along −`wi`).
    pub wi: Vec3,
    /// Radiance arriving from `wi`, W/(m² sr).
    pub radiance: Spectrum,
    /// Solid-angle density of `wi`, 1/sr.
    pub pdf: f32,
}

impl EnvironmentMap {
    /// A map of `width` x `height` `texels` (row-major from the top-left) times
    /// `strength`, turned by `rotation` radians about +Y.
    pub fn new(width: u32, height: u32, texels: Vec<Spectrum>, strength: f32, rotation: f32) -> Self {
        assert_eq!(texels.len(), (width * height) as usize, "texel count");
        let texels: Vec<Spectrum> = texels.into_iter().map(|t| t * strength).collect();
        let (w, h) = (width as usize, height as usize);
        let lum = |x: usize, y: usize| luminance(texels[y * w + x]);
        let rows: Vec<Distribution1D> = (0..h)
            .map(|y| {
                let sin = (PI * (y as f32 + 0.5) / h as f32).sin();
                let weights: Vec<f32> = (0..w)
                    .map(|x| {
                        let mut m = 0.0f32;
                        for dy in -1i32..=1 {
                            let yy = (y as i32 + dy).clamp(0, h as i32 - 1) as usize;
                            for dx in -1i32..=1 {
                                let xx = (x as i32 + dx).rem_euclid(w as i32) as usize;
                                m = m.max(lum(xx, yy));
                            }
                        }
                        m * sin
                    })
                    .collect();
                Distribution1D::new(&weights)
            })
            .collect();
        let marginal = Distribution1D::new(&rows.iter().map(|r| r.total()).collect::<Vec<_>>());
        let integral = (0..h)
            .map(|y| {
                // Solid angle of a texel of row y: 2π/w · (cos θ₀ − cos θ₁).
                let (t0, t1) = (PI * y as f32 / h as f32, PI * (y + 1) as f32 / h as f32);
                let omega = 2.0 * PI / w as f32 * (t0.cos() - t1.cos());
                texels[y * w..(y + 1) * w].iter().copied().sum::<Spectrum>() * omega
            })
            .sum();
        Self {
            width,
            height,
            texels: Arc::new(texels),
            rotation,
            nearest: false,
            visible: true,
            rows,
            marginal,
            integral,
        }
    }

    /// A uniform environment of radiance `colour`.
    pub fn uniform(colour: Spectrum) -> Self {
        Self::new(1, 1, vec![colour], 1.0, 0.0)
    }

    /// The map coordinates (u, v) in [0, 1)² of unit direction `d`.
    #[inline]
    pub fn uv(&self, d: Vec3) -> Vec2 {
        let d = glam::Quat::from_rotation_y(-self.rotation) * d;
        let u = 0.5 + d.z.atan2(d.x) / (2.0 * PI);
        let v = 0.5 - d.y.clamp(-1.0, 1.0).asin() / PI;
        Vec2::new(u.rem_euclid(1.0), v.clamp(0.0, 1.0))
    }

    /// The unit direction of map coordinates (u, v).
    #[inline]
    pub fn direction(&self, uv: Vec2) -> Vec3 {
        let phi = (uv.x - 0.5) * 2.0 * PI;
        let lat = (0.5 - uv.y) * PI;
        let d = Vec3::new(lat.cos() * phi.cos(), lat.sin(), lat.cos() * phi.sin());
        glam::Quat::from_rotation_y(self.rotation) * d
    }

    /// Radiance arriving from unit direction `d`, W/(m² sr).
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Spectrum {
        let uv = self.uv(d);
        let (w, h) = (self.width as usize, self.height as usize);
        let texel = |x: i64, y: i64| {
            let x = x.rem_euclid(w as i64) as usize;
            let y = y.clamp(0, h as i64 - 1) as usize;
            self.texels[y * w + x]
        };
        let (fx, fy) = (uv.x * w as f32, uv.y * h as f32);
        if self.nearest {
            return texel(fx as i64, fy as i64);
        }
        let (x0, y0) = ((fx - 0.5).floor(), (fy - 0.5).floor());
        let (tx, ty) = (fx - 0.5 - x0, fy - 0.5 - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = texel(x0, y0) * (1.0 - tx) + texel(x0 + 1, y0) * tx;
        let bottom = texel(x0, y0 + 1) * (1.0 - tx) + texel(x0 + 1, y0 + 1) * tx;
        top * (1.0 - ty) + bottom * ty
    }

    /// A direction for `u` in [0, 1)², by the map's distribution; `None` for a black map
    /// or a sample on a pole.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<EnvironmentSample> {
        if self.marginal.total() <= 0.0 {
            return None;
        }
        if self.texels.len() == 1 {
            // One colour: uniform over the sphere.
            let wi = crate::util::sampling::uniform_sphere(u);
            return Some(EnvironmentSample {
                wi,
                radiance: self.texels[0],
                pdf: 1.0 / (4.0 * PI),
            });
        }
        let (y, py, uy) = self.marginal.sample_remap(u.y);
        let (x, px, ux) = self.rows[y].sample_remap(u.x);
        let uv = Vec2::new(
            (x as f32 + ux) / self.width as f32,
            (y as f32 + uy) / self.height as f32,
        );
        let sin = (PI * uv.y).sin();
        if sin <= 0.0 {
            return None;
        }
        let pdf = py * px * (self.width * self.height) as f32 / (2.0 * PI * PI * sin);
        let wi = self.direction(uv);
        Some(EnvironmentSample {
            wi,
            radiance: self.radiance(wi),
            pdf,
        })
    }

    /// Solid-angle density of [`Self::sample`] at unit direction `d`, 1/sr.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        if self.marginal.total() <= 0.0 {
            return 0.0;
        }
        if self.texels.len() == 1 {
            return 1.0 / (4.0 * PI);
        }
        let uv = self.uv(d);
        let sin = (PI * uv.y).sin();
        if sin <= 0.0 {
            return 0.0;
        }
        let y = ((uv.y * self.height as f32) as usize).min(self.height as usize - 1);
        let x = ((uv.x * self.width as f32) as usize).min(self.width as usize - 1);
        self.marginal.pmf(y) * self.rows[y].pmf(x) * (self.width * self.height) as f32 / (2.0 * PI * PI * sin)
    }

    /// Samples a shadow ray's direction from a surface point of shading normal `n`: with
    /// probability [`COMPANION_SHARE`] cosine-distributed about `n` (a Lambertian point's
    /// BSDF sampling), else from the map's distribution ([`Self::sample_mixed`]).
    pub fn sample_towards(&self, n: Vec3, u: Vec2) -> Option<EnvironmentSample> {
        let frame = crate::util::math::Frame::from_normal(n);
        self.sample_mixed(
            u,
            |v| Some(frame.to_world(crate::util::sampling::cosine_hemisphere(v))),
            |wi| wi.dot(n).max(0.0) / PI,
        )
    }

    /// Samples a direction by the one-sample mixture of the map's distribution and a
    /// companion strategy (`other` from two uniforms, at density `other_pdf`; the point's
    /// BSDF sampling), [`COMPANION_SHARE`] of the samples the companion's, at the mixture's
    /// density (MIS by the balance heuristic): the map's strategy finds a small sun, the
    /// companion the sky that lights its shadow or a glossy lobe's highlight.
    pub fn sample_mixed(
        &self,
        u: Vec2,
        other: impl FnOnce(Vec2) -> Option<Vec3>,
        other_pdf: impl Fn(Vec3) -> f32,
    ) -> Option<EnvironmentSample> {
        let wi = if u.x < COMPANION_SHARE {
            other(Vec2::new(u.x / COMPANION_SHARE, u.y))?
        } else {
            self.sample(Vec2::new((u.x - COMPANION_SHARE) / (1.0 - COMPANION_SHARE), u.y))?
                .wi
        };
        let pdf = COMPANION_SHARE * other_pdf(wi) + (1.0 - COMPANION_SHARE) * self.pdf(wi);
        (pdf > 0.0).then(|| EnvironmentSample {
            wi,
            radiance: self.radiance(wi),
            pdf,
        })
    }

    /// ∫ L dω over the sphere, W/m² per channel (the flux a unit disk facing every
    /// direction in turn receives: π R² times it is the power through the scene's disk).
    pub fn integral(&self) -> Spectrum {
        self.integral
    }
}

/// Share of [`EnvironmentMap::sample_mixed`]'s directions its companion strategy draws.
pub const COMPANION_SHARE: f32 = 0.5;

/// Rec.709 luminance.
#[inline]
fn luminance(c: Spectrum) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map black but for a few bright texels and a dim floor.
    fn spotty() -> EnvironmentMap {
        let (w, h) = (32u32, 16u32);
        let mut t = vec![Spectrum::splat(0.05); (w * h) as usize];
        t[(3 * w + 5) as usize] = Spectrum::new(40.0, 30.0, 20.0);
        t[(10 * w + 20) as usize] = Spectrum::splat(8.0);
        EnvironmentMap::new(w, h, t, 1.0, 0.7)
    }

    #[test]
    fn directions_and_map_coordinates_invert_and_follow_blenders_convention() {
        let m = EnvironmentMap::uniform(Spectrum::ONE);
        // +X reads the centre column, +Z a quarter turn right of it, +Y the top row.
        assert!((m.uv(Vec3::X) - Vec2::new(0.5, 0.5)).length() < 1e-6);
        assert!((m.uv(Vec3::Z) - Vec2::new(0.75, 0.5)).length() < 1e-6);
        assert!(m.uv(Vec3::Y).y < 1e-6);
        let r = spotty();
        for i in 0..100 {
            let uv = Vec2::new(
                (i as f32 * 0.618).fract(),
                0.05 + 0.9 * (i as f32 * 0.377).fract(),
            );
            let back = r.uv(r.direction(uv));
            let du = (back.x - uv.x).abs();
            assert!(
                du.min(1.0 - du) < 1e-4 && (back.y - uv.y).abs() < 1e-4,
                "{uv} -> {back}"
            );
        }
    }

    #[test]
    fn the_density_integrates_to_one_and_matches_the_samples() {
        let m = spotty();
        // ∫ pdf dω by quadrature over the sphere.
        let (nu, nv) = (512, 256);
        let mut total = 0.0f64;
        for j in 0..nv {
            for i in 0..nu {
                let uv = Vec2::new((i as f32 + 0.5) / nu as f32, (j as f32 + 0.5) / nv as f32);
                let sin = (PI * uv.y).sin() as f64;
                let domega = (2.0 * PI as f64 / nu as f64) * (PI as f64 / nv as f64) * sin;
                total += m.pdf(m.direction(uv)) as f64 * domega;
            }
        }
        assert!((total - 1.0).abs() < 2e-3, "∫ pdf dω = {total}");
        // χ² of 200 000 samples over the texels against the density's texel masses.
        let n = 200_000;
        let (w, h) = (m.width as usize, m.height as usize);
        let mut counts = vec![0u32; w * h];
        let mut rng = crate::util::rng::Rng::new(7, crate::util::rng::Domain::Pixel, 0);
        let mut disagree = 0;
        for _ in 0..n {
            let s = m.sample(rng.uniform2()).expect("a sample");
            // The density looked up from the direction is the sampled one, but where the
            // direction's f32 round trip lands it in the neighbouring texel.
            if (m.pdf(s.wi) / s.pdf - 1.0).abs() > 1e-3 {
                disagree += 1;
            }
            let uv = m.uv(s.wi);
            let x = ((uv.x * w as f32) as usize).min(w - 1);
            let y = ((uv.y * h as f32) as usize).min(h - 1);
            counts[y * w + x] += 1;
        }
        // A texel's expected count from the density: p(ω) dω = p(u, v) du dv is constant
        // over it, so its mass is the density at its centre times sin θ Δφ Δθ there.
        let (mut chi2, mut bins) = (0.0f64, 0);
        for y in 0..h {
            for x in 0..w {
                let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                let sin = (PI * uv.y).sin() as f64;
                let mass = m.pdf(m.direction(uv)) as f64
                    * sin
                    * (2.0 * PI as f64 / w as f64)
                    * (PI as f64 / h as f64);
                let expected = mass * n as f64;
                if expected >= 5.0 {
                    chi2 += (counts[y * w + x] as f64 - expected).powi(2) / expected;
                    bins += 1;
                }
            }
        }
        assert!(
            disagree * 1000 < n,
            "{disagree} samples' densities disagree with pdf()"
        );
        // χ² with `bins − 1` degrees of freedom: mean bins − 1, sd √(2 (bins − 1)); 5 sd.
        let dof = (bins - 1) as f64;
        assert!(
            chi2 < dof + 5.0 * (2.0 * dof).sqrt(),
            "χ² {chi2} over {bins} bins"
        );
    }

    #[test]
    fn a_uniform_sky_integrates_to_four_pi_l() {
        let m = EnvironmentMap::uniform(Spectrum::splat(2.0));
        assert!((m.integral().x - 8.0 * PI).abs() < 1e-4);
        let s = m.sample(Vec2::new(0.3, 0.6)).unwrap();
        assert!((s.pdf - 1.0 / (4.0 * PI)).abs() < 1e-6 && s.radiance == Spectrum::splat(2.0));
    }
}
