//! Emissive meshes as lights: triangles picked by emitted power (textured emitters by
//! their texels' radiance), points on them, and the densities next-event estimation and
//! the oracle's MIS need.

use std::f32::consts::PI;

use glam::Vec2;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::util::sampling::{Distribution1D, uniform_triangle};

/// An emissive mesh: its triangles (BVH order) and a distribution over them by emitted
/// power (by area for a uniform emitter). A two-sided emitter lists each triangle twice,
/// once a side: the back sides are entries `n..2n`, which emit along −ng.
#[derive(Clone, Debug)]
pub struct AreaLight {
    /// Triangle indices (BVH order), one entry a side.
    pub tris: Vec<u32>,
    /// Entries from this one on emit from their triangle's back side (`tris.len()` for a
    /// one-sided emitter).
    pub back_from: usize,
    /// Distribution over `tris` by area, or by area × mean radiance (its channels' sum)
    /// for a textured emitter: what points are sampled by.
    pub by_power: Distribution1D,
    /// Total emitting area, m² (each side of a two-sided emitter counted).
    pub area: f32,
    /// Emitted radiance L_e, W/(m² sr): the emitter's, or its emissive factor, which an
    /// emissive texture multiplies.
    pub radiance: Spectrum,
    /// A textured emitter's mean radiance over each of `tris` (W/(m² sr), by quadrature of
    /// its texture); empty for a uniform emitter.
    pub mean: Vec<Spectrum>,
    /// A textured emitter's ∫ L_e dA = Σ mean_k A_k, W/sr (zero for a uniform one).
    pub integral: Spectrum,
    /// A textured emitter's distribution over each triangle's [`EMISSION_CELLS`]²
    /// equal-area cells (the unit square mapped onto the triangle by
    /// [`uniform_triangle`]), by the radiance at each cell's centre: points are sampled in
    /// proportion to the texels' power.
    pub cells: Vec<Distribution1D>,
    /// A textured emitter's sampling weight per unit area of each triangle (what
    /// `by_power` is over, divided by the triangle's area).
    pub per_area: Vec<f32>,
}

/// `tris` once (front sides) or twice (front, then back sides), and where the back sides
/// start.
fn sides(tris: Vec<u32>, two_sided: bool) -> (Vec<u32>, usize) {
    let n = tris.len();
    if two_sided {
        (tris.iter().chain(&tris).copied().collect(), n)
    } else {
        (tris, n)
    }
}

/// Cells per axis of a textured emitter's triangle (see [`AreaLight::cells`]).
pub const EMISSION_CELLS: usize = 16;

impl AreaLight {
    /// A uniform emitter of radiance `radiance` over triangles `tris` (BVH order), from
    /// their front sides or from both (`two_sided`); `None` if they have no area.
    pub fn uniform(
        geom: &SceneGeometry,
        tris: Vec<u32>,
        radiance: Spectrum,
        two_sided: bool,
    ) -> Option<Self> {
        let (tris, back_from) = sides(tris, two_sided);
        let areas: Vec<f32> = tris.iter().map(|&t| geom.area[t as usize]).collect();
        let by_power = Distribution1D::new(&areas);
        (by_power.total() > 0.0).then(|| Self {
            tris,
            back_from,
            area: by_power.total(),
            by_power,
            radiance,
            mean: Vec::new(),
            integral: Spectrum::ZERO,
            cells: Vec::new(),
            per_area: Vec::new(),
        })
    }

    /// An emitter whose radiance `geom` evaluates per point (an emissive texture times
    /// `radiance`): each triangle's cells by the radiance at their centres, the triangles by
    /// area × mean radiance, each mixed with a tenth of uniform (a defensive mixture: a
    /// cell whose centre misses a bright texel, or a triangle whose centres all do, keeps a
    /// positive density); `None` if it emits nothing.
    pub fn textured(
        geom: &SceneGeometry,
        tris: Vec<u32>,
        radiance: Spectrum,
        two_sided: bool,
    ) -> Option<Self> {
        let (tris, back_from) = sides(tris, two_sided);
        let n = EMISSION_CELLS;
        let (mut cells, mut mean, mut sums) = (Vec::new(), Vec::new(), Vec::new());
        let (mut area, mut integral, mut flux) = (0.0, Spectrum::ZERO, 0.0);
        for &t in &tris {
            let values: Vec<Spectrum> = (0..n * n)
                .map(|c| {
                    let u = Vec2::new(
                        ((c % n) as f32 + 0.5) / n as f32,
                        ((c / n) as f32 + 0.5) / n as f32,
                    );
                    let b = uniform_triangle(u);
                    geom.emission_at(t as usize, [1.0 - b.x - b.y, b.x, b.y])
                        .unwrap_or(Spectrum::ZERO)
                })
                .collect();
            let m = values.iter().copied().sum::<Spectrum>() / (n * n) as f32;
            let s = m.element_sum();
            let floor = if s > 0.0 { 0.1 * s } else { 1.0 };
            let w: Vec<f32> = values.iter().map(|v| v.element_sum() + floor).collect();
            let a = geom.area[t as usize];
            cells.push(Distribution1D::new(&w));
            sums.push(s);
            mean.push(m);
            area += a;
            integral += m * a;
            flux += s * a;
        }
        if flux <= 0.0 {
            return None;
        }
        let floor = 0.1 * flux / area;
        let per_area: Vec<f32> = sums.iter().map(|s| s + floor).collect();
        let weights: Vec<f32> = tris
            .iter()
            .zip(&per_area)
            .map(|(&t, w)| geom.area[t as usize] * w)
            .collect();
        Some(Self {
            tris,
            back_from,
            by_power: Distribution1D::new(&weights),
            area,
            radiance,
            mean,
            integral,
            cells,
            per_area,
        })
    }

    /// The unit normal entry `k` emits about: its triangle's geometric normal, reversed for
    /// a back side.
    #[inline]
    pub fn normal(&self, geom: &SceneGeometry, k: usize) -> glam::Vec3 {
        let ng = geom.ng[self.tris[k] as usize];
        if k >= self.back_from { -ng } else { ng }
    }

    /// Where `u` lands: a triangle by power with `u.x` (its index `k` among the emitter's and
    /// in the scene), then a point in it ([`Self::sample_point`]: barycentrics and density).
    #[inline]
    pub fn pick(&self, u: Vec2) -> (usize, usize, [f32; 3], f32) {
        let (k, _, ux) = self.by_power.sample_remap(u.x);
        let (b, density) = self.sample_point(k, Vec2::new(ux, u.y));
        (k, self.tris[k] as usize, b, density)
    }

    /// A point of triangle `k` for `u` in [0, 1)²: its barycentrics and its area density
    /// relative to uniform (1 for a uniform emitter; a textured one picks a cell by its
    /// power with `u.y`, then a uniform point in it with `u.x` and what is left of `u.y`).
    #[inline]
    pub fn sample_point(&self, k: usize, u: Vec2) -> ([f32; 3], f32) {
        let (sq, density) = match self.cells.get(k) {
            None => (u, 1.0),
            Some(d) => {
                let n = EMISSION_CELLS;
                let (c, p, uy) = d.sample_remap(u.y);
                let cell = Vec2::new((c % n) as f32, (c / n) as f32);
                ((cell + Vec2::new(u.x, uy)) / n as f32, p * (n * n) as f32)
            }
        };
        let b = uniform_triangle(sq);
        ([1.0 - b.x - b.y, b.x, b.y], density)
    }

    /// The area density of [`Self::sample_point`] at barycentrics `b` of triangle `k`,
    /// relative to uniform.
    #[inline]
    fn density(&self, k: usize, b: [f32; 3]) -> f32 {
        let Some(d) = self.cells.get(k) else {
            return 1.0;
        };
        let sq = crate::util::sampling::uniform_triangle_inverse(Vec2::new(b[1], b[2]));
        let n = EMISSION_CELLS;
        let cell = |v: f32| ((v * n as f32) as usize).min(n - 1);
        d.pmf(cell(sq.y) * n + cell(sq.x)) * (n * n) as f32
    }

    /// Solid-angle pdf (sr⁻¹) with which [`crate::lights::emitter::Emitter::sample_li`] picks the point at
    /// barycentrics `b` of triangle `k` (of `tris`) of this light, at squared distance `d2`
    /// (m²), whose normal makes cosine `cos_y` with the direction back to the shading
    /// point: the area density (1/A, or p_k · cell density / A_k for a textured emitter)
    /// turned into solid angle.
    #[inline]
    pub fn pdf_li(&self, geom: &SceneGeometry, k: usize, b: [f32; 3], d2: f32, cos_y: f32) -> f32 {
        // A two-sided emitter's point is reached from either side (by the entry of that
        // side, whose weight is the front's).
        let cos_y = if self.back_from < self.tris.len() {
            cos_y.abs()
        } else {
            cos_y
        };
        if cos_y <= 0.0 {
            0.0
        } else if self.mean.is_empty() {
            d2 / (cos_y * self.area)
        } else {
            self.by_power.pmf(k) * self.density(k, b) * d2 / (cos_y * geom.area[self.tris[k] as usize])
        }
    }

    /// Emitted radiance at barycentrics `b` of triangle `k`, W/(m² sr).
    #[inline]
    pub fn radiance_at(&self, geom: &SceneGeometry, k: usize, b: [f32; 3]) -> Spectrum {
        if self.mean.is_empty() {
            self.radiance
        } else {
            geom.emission_at(self.tris[k] as usize, b)
                .unwrap_or(Spectrum::ZERO)
        }
    }

    /// Emitted power Φ per channel, W: π ∫ L_e dA.
    pub fn power(&self) -> Spectrum {
        if self.mean.is_empty() {
            self.radiance * PI * self.area
        } else {
            self.integral * PI
        }
    }
}
