//! Watertight ray-triangle intersection (Woop, Benthin & Wald 2013, as in pbrt-v4 §6.5.3)
//! and the floating-point error bound of the hit point it yields (pbrt-v4 §6.8).
//!
//! The ray is sheared once so it runs along +z from the origin; each triangle is then
//! tested by the signs of three 2-D edge functions, which are exact for shared edges (a
//! ray through an edge or a vertex hits at least one of the triangles sharing it, so no ray
//! leaks through a mesh). Edge functions that round to 0 are recomputed in f64; the hit's
//! distance is accepted only when it is positive beyond its own error bound.

use glam::{Vec3, Vec3A};

/// γ_n = n ε / (1 − n ε), ε = 2⁻²⁴: the bound on the relative error of n f32 operations.
#[inline]
pub const fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

/// A ray prepared for watertight tests: its origin, the axis its direction is largest
/// along (z' after the permutation) and the shear that maps the direction to +z'.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    origin: Vec3A,
    kz: u8,
    sx: f32,
    sy: f32,
    sz: f32,
}

/// A hit of [`ShearedRay::intersect`]: distance (in the ray direction's units) and the
/// barycentrics of vertices 0, 1, 2.
#[derive(Clone, Copy, Debug)]
pub struct TriangleHit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Barycentrics, summing to 1.
    pub b: [f32; 3],
}

/// Component `K` of `v` (a constant index, so no lookup at run time).
#[inline(always)]
fn axis<const K: usize>(v: Vec3A) -> f32 {
    match K {
        0 => v.x,
        1 => v.y,
        _ => v.z,
    }
}

impl ShearedRay {
    /// Prepares the ray `origin + t dir` (any non-zero `dir`).
    #[inline]
    pub fn new(origin: Vec3A, dir: Vec3A) -> Self {
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        Self {
            origin,
            kz: kz as u8,
            sx: -dir[kx] / dir[kz],
            sy: -dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// Hit of the triangle `v` within (0, `tmax`), or `None`.
    #[inline(always)]
    pub fn intersect(&self, v: &[Vec3A; 3], tmax: f32) -> Option<TriangleHit> {
        // The same axis for every triangle of a ray: a branch the CPU predicts.
        match self.kz {
            0 => self.intersect_along::<1, 2, 0>(v, tmax),
            1 => self.intersect_along::<2, 0, 1>(v, tmax),
            _ => self.intersect_along::<0, 1, 2>(v, tmax),
        }
    }

    /// [`Self::intersect`] with the permutation (x', y', z') = (KX, KY, KZ).
    #[inline(always)]
    fn intersect_along<const KX: usize, const KY: usize, const KZ: usize>(
        &self,
        v: &[Vec3A; 3],
        tmax: f32,
    ) -> Option<TriangleHit> {
        // Vertices relative to the origin, permuted, sheared in x' and y'.
        let shear = |p: Vec3A| {
            let q = p - self.origin;
            let z = axis::<KZ>(q);
            Vec3::new(axis::<KX>(q) + self.sx * z, axis::<KY>(q) + self.sy * z, z)
        };
        let (p0, p1, p2) = (shear(v[0]), shear(v[1]), shear(v[2]));
        let mut e0 = difference_of_products(p1.x, p2.y, p1.y, p2.x);
        let mut e1 = difference_of_products(p2.x, p0.y, p2.y, p0.x);
        let mut e2 = difference_of_products(p0.x, p1.y, p0.y, p1.x);
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            let ef =
                |ax: f32, ay: f32, bx: f32, by: f32| (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32;
            e0 = ef(p1.x, p1.y, p2.x, p2.y);
            e1 = ef(p2.x, p2.y, p0.x, p0.y);
            e2 = ef(p0.x, p0.y, p1.x, p1.y);
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let (z0, z1, z2) = (p0.z * self.sz, p1.z * self.sz, p2.z * self.sz);
        let t_scaled = e0 * z0 + e1 * z1 + e2 * z2;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < tmax * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > tmax * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        // t must be positive beyond its error bound (pbrt-v4 §6.8.6).
        let max_zt = z0.abs().max(z1.abs()).max(z2.abs());
        let delta_z = gamma(3) * max_zt;
        let max_xt = p0.x.abs().max(p1.x.abs()).max(p2.x.abs());
        let max_yt = p0.y.abs().max(p1.y.abs()).max(p2.y.abs());
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            // Too close to tell in f32 (a ray leaving a point micrometres from a corner
            // towards the other face, or the origin's own triangle): decide in f64, where
            // the bound is 10⁹ times tighter, instead of losing the hit.
            return self.near_hit_f64::<KX, KY, KZ>(v);
        }
        Some(TriangleHit {
            t,
            b: [e0 * inv_det, e1 * inv_det, e2 * inv_det],
        })
    }

    /// The hit distance and barycentrics in f64, for a hit the f32 edge test accepted but
    /// whose distance lies within the f32 error bound; `None` unless t is positive beyond
    /// the f64 bound.
    #[cold]
    fn near_hit_f64<const KX: usize, const KY: usize, const KZ: usize>(
        &self,
        v: &[Vec3A; 3],
    ) -> Option<TriangleHit> {
        let o = self.origin.as_dvec3();
        let (sx, sy, sz) = (self.sx as f64, self.sy as f64, self.sz as f64);
        let shear = |p: Vec3A| {
            let q = (p.as_dvec3() - o).to_array();
            let z = q[KZ];
            [q[KX] + sx * z, q[KY] + sy * z, z * sz]
        };
        let (p0, p1, p2) = (shear(v[0]), shear(v[1]), shear(v[2]));
        let e0 = p1[0] * p2[1] - p1[1] * p2[0];
        let e1 = p2[0] * p0[1] - p2[1] * p0[0];
        let e2 = p0[0] * p1[1] - p0[1] * p1[0];
        let det = e0 + e1 + e2;
        let t = (e0 * p0[2] + e1 * p1[2] + e2 * p2[2]) / det;
        // The f32 bound's terms with f64's γ, and the error of the f32 shear constants
        // (the same ray for every triangle, so they move no edge).
        let g = |n: i32| (n as f64 * f64::EPSILON * 0.5) / (1.0 - n as f64 * f64::EPSILON * 0.5);
        let max = |i: usize| p0[i].abs().max(p1[i].abs()).max(p2[i].abs());
        let (mx, my, mz) = (max(0), max(1), max(2));
        let dx = g(5) * (mx + mz);
        let dy = g(5) * (my + mz);
        let de = 2.0 * (g(2) * mx * my + dy * mx + dx * my);
        let me = e0.abs().max(e1.abs()).max(e2.abs());
        let dt = 3.0 * (g(3) * me * mz + de * mz + g(3) * mz * me) / det.abs();
        (t.is_finite() && t > dt && det != 0.0).then(|| TriangleHit {
            t: t as f32,
            b: [(e0 / det) as f32, (e1 / det) as f32, (e2 / det) as f32],
        })
    }
}

/// a·b − c·d in f32 (a fused multiply-add would be more accurate, but without a target
/// FMA it is a library call; watertightness needs only that a shared edge's function is
/// computed the same way for both triangles, and a zero is redone in f64).
#[inline(always)]
fn difference_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
    a * b - c * d
}

/// The point b₀v₀ + b₁v₁ + b₂v₂ and a per-axis bound on its absolute rounding error,
/// γ₇ Σ|bᵢvᵢ| (pbrt-v4 §6.8.5): what a spawned ray's origin is offset by.
#[inline]
pub fn interpolate_with_error(v: &[Vec3; 3], b: [f32; 3]) -> (Vec3, Vec3) {
    let p = b[0] * v[0] + b[1] * v[1] + b[2] * v[2];
    let abs_sum = (b[0] * v[0]).abs() + (b[1] * v[1]).abs() + (b[2] * v[2]).abs();
    (p, gamma(7) * abs_sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rays at the shared diagonal of planar convex quads 100 m from the origin (2 m across,
    /// from random origins up to 5 m away, not grazing) hit one of the two triangles: no
    /// ray passes between. Möller-Trumbore, as obvhs implements it, lets some through on
    /// the same rays (the control: this test can fail).
    #[test]
    fn shared_edge_is_watertight_where_moller_trumbore_leaks() {
        use obvhs::ray::Ray;
        use obvhs::rt_triangle::RtTriangle;
        use obvhs::triangle::Triangle;
        let mut rng = crate::util::rng::Rng::new(1, crate::util::rng::Domain::Pixel, 0);
        let mut p = || Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
        // A uniform in [0, 1) from the same stream.
        let u = |p: &mut dyn FnMut() -> Vec3A| (p().x + 1.0) * 0.5;
        let (mut ours, mut mt, mut rays) = (0, 0, 0);
        for _ in 0..1000 {
            let centre = p().normalize() * 100.0;
            let e1 = p().normalize();
            let e2 = (p() - e1 * e1.dot(p())).normalize();
            let n = e1.cross(e2).normalize();
            let q = |x: f32, y: f32| centre + e1 * x + e2 * y;
            let (a, b, c, d) = (
                q(-1.0 - u(&mut p), -0.3 * u(&mut p)),
                q(0.2 * u(&mut p), -1.0 - u(&mut p)),
                q(1.0 + u(&mut p), 0.3 * u(&mut p)),
                q(-0.2 * u(&mut p), 1.0 + u(&mut p)),
            );
            let (t1, t2) = ([a, b, c], [a, c, d]);
            let (m1, m2) = (
                RtTriangle::from(&Triangle { v0: a, v1: b, v2: c }),
                RtTriangle::from(&Triangle { v0: a, v1: c, v2: d }),
            );
            for _ in 0..200 {
                let on_edge = a + (c - a) * (0.05 + 0.9 * u(&mut p));
                let origin = centre + p() * 5.0;
                let dir = (on_edge - origin).normalize();
                if dir.dot(n).abs() < 0.01 {
                    continue;
                }
                rays += 1;
                let ray = ShearedRay::new(origin, dir);
                if ray.intersect(&t1, f32::INFINITY).is_none() && ray.intersect(&t2, f32::INFINITY).is_none()
                {
                    ours += 1;
                }
                let r = Ray::new(origin, dir, 0.0, f32::INFINITY);
                if m1.intersect(&r) == f32::INFINITY && m2.intersect(&r) == f32::INFINITY {
                    mt += 1;
                }
            }
        }
        assert!(rays > 150_000, "{rays} rays");
        assert!(mt > 0, "the control: Möller-Trumbore should leak somewhere");
        assert_eq!(
            ours, 0,
            "{ours} of {rays} rays passed between (Möller-Trumbore: {mt})"
        );
    }
}
