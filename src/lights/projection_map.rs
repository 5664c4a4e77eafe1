//! The grids a projection map is made of (Jensen's projection maps): which cells of an
//! emitter's sampling domain can reach a photon target, and the remapping of uniforms
//! onto the marked cells that emission samples through. Built in [`crate::lights::projection`].

use glam::{Vec2, Vec3};

use crate::geometry::bvh::Sphere;
use crate::util::sampling::Distribution1D;

/// Cells per side of every grid.
pub const SIDE: u32 = 32;

/// The marked cells of one grid (row-major index `y · SIDE + x`, ascending).
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionMap {
    /// Marked cells.
    pub marked: Vec<u32>,
}

impl ProjectionMap {
    /// Every cell marked.
    pub fn full() -> Self {
        Self {
            marked: (0..SIDE * SIDE).collect(),
        }
    }

    /// Marks the cells (x, y) for which `reaches(x, y)` holds.
    pub fn build(reaches: impl Fn(u32, u32) -> bool) -> Self {
        Self {
            marked: (0..SIDE * SIDE).filter(|c| reaches(c % SIDE, c / SIDE)).collect(),
        }
    }

    /// Share of the cells that are marked, in [0, 1].
    pub fn coverage(&self) -> f64 {
        self.marked.len() as f64 / (SIDE * SIDE) as f64
    }

    /// A point uniform over the marked cells from `u` uniform in [0, 1)²: the first
    /// coordinate picks the cell and the position across it, the second the position down
    /// it, so a low-discrepancy `u` stays stratified. Needs a marked cell.
    #[inline]
    pub fn remap(&self, u: Vec2) -> Vec2 {
        let n = self.marked.len();
        let s = u.x * n as f32;
        let k = (s as usize).min(n - 1);
        let fx = (s - k as f32).clamp(0.0, 1.0 - f32::EPSILON);
        let c = self.marked[k];
        let side = SIDE as f32;
        Vec2::new(((c % SIDE) as f32 + fx) / side, ((c / SIDE) as f32 + u.y) / side)
    }
}

/// One emitter's maps for one photon map.
#[derive(Clone, Debug)]
pub struct EmitterProjection {
    /// One map for a punctual light; one per triangle of an area light (in the order of
    /// `AreaLight::tris`).
    pub maps: Vec<ProjectionMap>,
    /// Area lights: the triangles by area × coverage (× mean radiance for a textured
    /// emitter): what emission picks them by.
    pub by_weight: Distribution1D,
    /// Share of the emitter's power emitted into marked cells, in [0, 1].
    pub coverage: f64,
    /// The environment's aim: the disk points of its photons lie in these footprints
    /// (`None`: anywhere on the scene's disk).
    pub footprints: Option<Footprints>,
}

/// Where the environment's photons are aimed, exactly (the environment's projection map):
/// a photon along ω can reach a target only through the target's *footprint*, the disk its
/// bounding sphere casts on the emission disk facing ω. A photon picks a footprint by area,
/// then a point uniform in it; where k footprints overlap, its density is k times one
/// footprint's, which its weight divides out ([`Footprints::overlap`]). Built in
/// [`crate::lights::projection`].
#[derive(Clone, Debug)]
pub struct Footprints {
    /// The targets' bounding spheres.
    pub spheres: Vec<Sphere>,
    /// The spheres by footprint area (r²).
    pub by_area: Distribution1D,
}

impl Footprints {
    /// Footprints of `spheres` (those of positive radius); `None` when there are none or
    /// they add up to at least the disk of `bounds` (aiming would gain nothing).
    pub fn new(spheres: &[Sphere], bounds: &Sphere) -> Option<Self> {
        let spheres: Vec<Sphere> = spheres.iter().copied().filter(|s| s.radius > 0.0).collect();
        let by_area = Distribution1D::new(&spheres.iter().map(|s| s.radius * s.radius).collect::<Vec<_>>());
        (!spheres.is_empty() && by_area.total() < bounds.radius * bounds.radius)
            .then_some(Self { spheres, by_area })
    }

    /// Share of the disk of `bounds` the footprints cover, overlaps counted as often as
    /// they overlap: Σ r² / R².
    pub fn coverage(&self, bounds: &Sphere) -> f64 {
        self.by_area.total() as f64 / (bounds.radius as f64 * bounds.radius as f64)
    }

    /// A point of a footprint along unit `dir` from `u` uniform in [0, 1)²: its offset from
    /// the centre of `bounds` across the beam, m.
    #[inline]
    pub fn sample(&self, bounds: &Sphere, dir: Vec3, u: Vec2) -> Vec3 {
        let (i, _, u0) = self.by_area.sample_remap(u.x);
        let s = &self.spheres[i];
        let frame = crate::util::math::Frame::from_normal(dir);
        let d = crate::util::sampling::polar_disk(Vec2::new(u0, u.y)) * s.radius;
        let c = s.center - bounds.center;
        c - dir * c.dot(dir) + frame.s * d.x + frame.t * d.y
    }

    /// How many footprints along `dir` hold the point at `offset` across the beam (at
    /// least 1 for a point [`Self::sample`] returned, up to rounding).
    #[inline]
    pub fn overlap(&self, bounds: &Sphere, dir: Vec3, offset: Vec3) -> u32 {
        let n = self
            .spheres
            .iter()
            .filter(|s| {
                let c = s.center - bounds.center;
                (c - dir * c.dot(dir) - offset).length_squared() <= s.radius * s.radius * (1.0 + 1e-4)
            })
            .count() as u32;
        n.max(1)
    }
}
