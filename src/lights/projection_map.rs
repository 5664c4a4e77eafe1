//! The grids a projection map is made of (Jensen's projection maps): which cells of an
//! emitter's sampling domain can reach a photon target, and the remapping of uniforms
//! onto the marked cells that emission samples through. Built in [`crate::lights::projection`].

use glam::Vec2;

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
}
