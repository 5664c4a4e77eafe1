//! `water`: the seed's Cornell box holding water, its top a displaced surface of 20 000
//! triangles, its sides and bottom a few mm into the walls and under the floor (immersed).

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{cornell_camera, cornell_room, surface};
use crate::Spectrum;
use crate::scene::components::{Material, TriangleMesh};
use crate::scene::loader::SceneDefaults;

/// The seed's settings: 500 000 photons in both maps, 100 in each estimate.
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(500_000),
    caustic_photons: Some(500_000),
    k: Some(100),
    k_caustic: Some(100),
    max_radius: None,
};

/// Quads along each side of the surface grid (2 · GRID² = 20 000 triangles).
pub const GRID: usize = 100;

/// Mean water level, m.
const LEVEL: f32 = 0.16;

/// The water's extent, m: 4 mm into the side and back walls and under the floor; its
/// front face at the box's open front.
const MIN: Vec3 = Vec3::new(-0.004, -0.004, 0.0);
const MAX: Vec3 = Vec3::new(0.5600, LEVEL, 0.5632);

/// Waves: (amplitude m, wave vector rad/m (x, z), phase).
const WAVES: [(f32, f32, f32, f32); 4] = [
    (0.0020, 41.0, 17.0, 0.3),
    (0.0015, -23.0, 52.0, 1.9),
    (0.0010, 77.0, -38.0, 4.1),
    (0.0006, 12.0, 95.0, 2.6),
];

/// The surface's height at (x, z), m, and its gradient (∂h/∂x, ∂h/∂z).
fn height(x: f32, z: f32) -> (f32, f32, f32) {
    WAVES
        .iter()
        .fold((LEVEL, 0.0, 0.0), |(h, dx, dz), &(a, kx, kz, phase)| {
            let arg = kx * x + kz * z + phase;
            (
                h + a * arg.sin(),
                dx + a * kx * arg.cos(),
                dz + a * kz * arg.cos(),
            )
        })
}

/// The displaced top: a GRID x GRID grid with the waves' analytic normals, facing up.
fn top() -> TriangleMesh {
    let n = GRID + 1;
    let (mut positions, mut normals) = (Vec::with_capacity(n * n), Vec::with_capacity(n * n));
    for j in 0..n {
        for i in 0..n {
            let x = MIN.x + (MAX.x - MIN.x) * i as f32 / GRID as f32;
            let z = MIN.z + (MAX.z - MIN.z) * j as f32 / GRID as f32;
            let (h, dx, dz) = height(x, z);
            positions.push(Vec3::new(x, h, z));
            normals.push(Vec3::new(-dx, 1.0, -dz).normalize());
        }
    }
    let mut indices = Vec::with_capacity(2 * GRID * GRID);
    let at = |i: usize, j: usize| (j * n + i) as u32;
    for j in 0..GRID {
        for i in 0..GRID {
            // Counter-clockwise seen from above (+y): (i, j) -> (i, j+1) -> (i+1, j+1).
            indices.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            indices.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    TriangleMesh {
        positions,
        normals,
        indices,
    }
}

/// The flat bottom and four sides, each side's top edge following the waves, facing out.
fn sides() -> TriangleMesh {
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        let k = positions.len() as u32;
        positions.extend([a, b, c, d]);
        // Corners listed counter-clockwise seen from inside: wound the other way.
        indices.push([k, k + 2, k + 1]);
        indices.push([k, k + 3, k + 2]);
    };
    let top = |x: f32, z: f32| Vec3::new(x, height(x, z).0, z);
    let bottom = |x: f32, z: f32| Vec3::new(x, MIN.y, z);
    let lerp = |a: f32, b: f32, i: usize| a + (b - a) * i as f32 / GRID as f32;
    for i in 0..GRID {
        let (x0, x1) = (lerp(MIN.x, MAX.x, i), lerp(MIN.x, MAX.x, i + 1));
        let (z0, z1) = (lerp(MIN.z, MAX.z, i), lerp(MIN.z, MAX.z, i + 1));
        // Front (−z) and back (+z), left (−x) and right (+x).
        quad(
            bottom(x0, MIN.z),
            bottom(x1, MIN.z),
            top(x1, MIN.z),
            top(x0, MIN.z),
        );
        quad(
            bottom(x1, MAX.z),
            bottom(x0, MAX.z),
            top(x0, MAX.z),
            top(x1, MAX.z),
        );
        quad(
            bottom(MIN.x, z1),
            bottom(MIN.x, z0),
            top(MIN.x, z0),
            top(MIN.x, z1),
        );
        quad(
            bottom(MAX.x, z0),
            bottom(MAX.x, z1),
            top(MAX.x, z1),
            top(MAX.x, z0),
        );
    }
    // The bottom: a fan from its centre to every side's bottom vertex (no T-junctions).
    let centre = positions.len() as u32;
    positions.push(bottom((MIN.x + MAX.x) / 2.0, (MIN.z + MAX.z) / 2.0));
    let ring: Vec<Vec3> = (0..GRID)
        .map(|i| bottom(lerp(MIN.x, MAX.x, i), MIN.z))
        .chain((0..GRID).map(|i| bottom(MAX.x, lerp(MIN.z, MAX.z, i))))
        .chain((0..GRID).map(|i| bottom(lerp(MIN.x, MAX.x, GRID - i), MAX.z)))
        .chain((0..GRID).map(|i| bottom(MIN.x, lerp(MIN.z, MAX.z, GRID - i))))
        .collect();
    let first = positions.len() as u32;
    positions.extend(&ring);
    let m = ring.len() as u32;
    for k in 0..m {
        // The ring runs counter-clockwise seen from above: wound to face down.
        indices.push([centre, first + k, first + (k + 1) % m]);
    }
    TriangleMesh {
        positions,
        normals: Vec::new(),
        indices,
    }
}

/// Water: ior 1.33, absorbing red most (σ_a 1/m), one volume of its two meshes.
pub fn water_material() -> Material {
    Material::Glass {
        ior: 1.33,
        absorption: Spectrum::new(1.5, 0.25, 0.12),
    }
}

/// Spawns the Cornell box (no spheres) holding the water, and the box's camera.
pub fn water(world: &mut World) {
    cornell_room(world);
    world.spawn(surface("water_surface", top(), water_material()));
    world.spawn(surface("water_sides", sides(), water_material()));
    world.spawn(cornell_camera());
}
