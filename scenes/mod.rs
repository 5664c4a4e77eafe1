//! The project's own scenes, as Rust bundle builders that spawn the same components as the
//! glTF loader.
//!
//! * [`cornell_box`]: the measured Cornell box of `../shared/refs` with a chrome sphere and
//!   a glass sphere (the embedded default scene, same geometry as `cornell-spheres.gltf`).
//! * [`icosphere`]: a subdivided icosahedron with radial normals, for spheres.
//! * [`water::water`]: the box holding water under a displaced surface (nested media).
//! * [`cognac::cognac`]: a lathed glass holding a coloured liquid (nested dielectrics).
//! * [`prism::prism`]: a flint-glass prism fanning a narrow beam into a rainbow
//!   (dispersion, spectral transport).
//! * [`fog_sphere::fog_sphere`]: a glass sphere in a box of fog under the sun (a bounded
//!   medium behind a null interface, volume caustics).
//! * [`marble::marble`]: a marble chess queen lit from behind (translucency by the dipole).
//! * [`sky_glass::sky_glass`]: glass and chrome on a table under a generated sky with a
//!   sun (the environment as the only light).
//! * [`quad`], [`cuboid`] and [`lathe`]: flat quads, closed boxes, surfaces of revolution.

use bevy_ecs::prelude::*;
use glam::{Mat4, Quat, Vec3};

use crate::Spectrum;
use crate::scene::components::{Camera, Emissive, Material, Projection, SurfaceBundle, TriangleMesh};
use crate::scene::loader::SceneDefaults;

pub mod cognac;
pub mod fog_sphere;
pub mod marble;
pub mod prism;
pub mod sky_glass;
pub mod water;

/// A flat quad (two triangles) with corners in counter-clockwise order seen from the front.
pub fn quad(corners: [Vec3; 4]) -> TriangleMesh {
    TriangleMesh {
        positions: corners.to_vec(),
        normals: Vec::new(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
    }
}

/// An icosphere of `radius` around `center`, subdivided `levels` times (20 · 4^levels
/// triangles), counter-clockwise seen from outside, radial shading normals (outward, or
/// inward with the winding flipped when `inward`).
pub fn icosphere(center: Vec3, radius: f32, levels: u32, inward: bool) -> TriangleMesh {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut cache = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, v: &mut Vec<Vec3>| -> u32 {
            *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push((v[a as usize] + v[b as usize]).normalize());
                v.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    let sign = if inward { -1.0 } else { 1.0 };
    if inward {
        f.iter_mut().for_each(|t| t.swap(1, 2));
    }
    TriangleMesh {
        positions: v.iter().map(|n| center + *n * radius).collect(),
        normals: v.iter().map(|n| *n * sign).collect(),
        indices: f,
    }
}

/// A surface of revolution about the +y axis through `center`: the `profile` points (r, y)
/// (m, r ≥ 0), listed counter-clockwise in the (r, y) half-plane so that the surface's
/// outside is on the right of the walk, turned `segments` times; a point on the axis
/// (r = 0) is one vertex. Shading normals from the profile's central differences; every
/// triangle is wound to face its vertices' normals.
pub fn lathe(profile: &[(f32, f32)], segments: usize, center: Vec3) -> TriangleMesh {
    let (mut positions, mut normals) = (Vec::new(), Vec::new());
    let mut rings: Vec<Vec<u32>> = Vec::with_capacity(profile.len());
    for (k, &(r, y)) in profile.iter().enumerate() {
        let prev = profile[k.saturating_sub(1)];
        let next = profile[(k + 1).min(profile.len() - 1)];
        let t = glam::Vec2::new(next.0 - prev.0, next.1 - prev.1);
        let n2 = glam::Vec2::new(t.y, -t.x).normalize_or(glam::Vec2::Y);
        let count = if r <= 0.0 { 1 } else { segments };
        let mut ring = Vec::with_capacity(count);
        for j in 0..count {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let (s, c) = phi.sin_cos();
            ring.push(positions.len() as u32);
            positions.push(center + Vec3::new(r * c, y, r * s));
            normals.push(if r <= 0.0 {
                Vec3::new(0.0, n2.y.signum(), 0.0)
            } else {
                Vec3::new(n2.x * c, n2.y, n2.x * s).normalize()
            });
        }
        rings.push(ring);
    }
    let mut indices = Vec::new();
    let mut tri = |t: [u32; 3]| {
        let p = t.map(|i| positions[i as usize]);
        let n: Vec3 = t.iter().map(|&i| normals[i as usize]).sum();
        let ng = (p[1] - p[0]).cross(p[2] - p[0]);
        indices.push(if ng.dot(n) >= 0.0 { t } else { [t[0], t[2], t[1]] });
    };
    for w in rings.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for j in 0..segments {
            let j1 = (j + 1) % segments;
            match (a.len(), b.len()) {
                (1, 1) => {}
                (1, _) => tri([a[0], b[j], b[j1]]),
                (_, 1) => tri([a[j], a[j1], b[0]]),
                _ => {
                    tri([a[j], a[j1], b[j1]]);
                    tri([a[j], b[j1], b[j]]);
                }
            }
        }
    }
    TriangleMesh {
        positions,
        normals,
        indices,
    }
}

/// A closed axis-aligned box from `min` to `max` (m), flat, 12 triangles, every face's
/// front outwards (a solid: glass, water) or inwards (`inward`: a room, a furnace).
pub fn cuboid(min: Vec3, max: Vec3, inward: bool) -> TriangleMesh {
    let v: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        })
        .collect();
    // Outward, counter-clockwise seen from outside: -z, +z, -y, +y, -x, +x.
    let mut indices = vec![
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
    ];
    if inward {
        indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    TriangleMesh {
        positions: v,
        normals: Vec::new(),
        indices,
    }
}

/// One of the project's scenes, for `photonmap render --scene NAME` and `photonmap scenes`.
#[derive(Clone, Copy, Debug)]
pub struct SceneEntry {
    /// The name `--scene` takes.
    pub name: &'static str,
    /// What the scene shows.
    pub about: &'static str,
    /// Its glTF file under `scenes/` (`None`: the embedded Rust builder,
    /// [`cornell_box`]).
    pub file: Option<&'static str>,
    /// The Rust builder the file is exported from (`photonmap export --scene NAME`), if
    /// the scene has one.
    pub build: Option<fn(&mut World)>,
    /// The settings the scene proposes (written into its file's `extras.render`).
    pub defaults: SceneDefaults,
}

impl SceneEntry {
    /// The scene's glTF file in this source tree (`None` for the embedded scene).
    pub fn path(&self) -> Option<std::path::PathBuf> {
        self.file.map(|f| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenes")
                .join(f)
        })
    }
}

/// The project's scenes.
pub fn registry() -> &'static [SceneEntry] {
    &[
        SceneEntry {
            name: "cornell-box",
            about: "the Cornell box with a chrome and a glass sphere (the default scene)",
            file: None,
            build: Some(cornell_box),
            defaults: SceneDefaults::NONE,
        },
        SceneEntry {
            name: "cornell-glossy",
            about: "rough gold, frosted glass, a glossy checker floor and a cut-out leaf",
            file: Some("cornell-glossy.gltf"),
            build: None,
            defaults: SceneDefaults::NONE,
        },
        SceneEntry {
            name: "water",
            about: "the Cornell box holding water under a wavy surface of 20 000 triangles",
            file: Some("water.gltf"),
            build: Some(water::water),
            defaults: water::DEFAULTS,
        },
        SceneEntry {
            name: "cognac",
            about: "a lathed glass of cognac on a table, its amber caustic",
            file: Some("cognac.gltf"),
            build: Some(cognac::cognac),
            defaults: cognac::DEFAULTS,
        },
        SceneEntry {
            name: "prism",
            about: "a flint-glass prism fanning a spot light's narrow beam into a rainbow on a screen",
            file: Some("prism.gltf"),
            build: Some(prism::prism),
            defaults: prism::DEFAULTS,
        },
        SceneEntry {
            name: "fog-sphere",
            about: "a glass sphere in a box of fog under the sun: light shafts, the sphere's shadow and volume caustic",
            file: Some("fog-sphere.gltf"),
            build: Some(fog_sphere::fog_sphere),
            defaults: fog_sphere::DEFAULTS,
        },
        SceneEntry {
            name: "marble",
            about: "a marble chess queen lit from behind: light diffusing through its collar and stem (the dipole)",
            file: Some("marble.gltf"),
            build: Some(marble::marble),
            defaults: marble::DEFAULTS,
        },
        SceneEntry {
            name: "sky-glass",
            about: "a glass and a chrome sphere on a table under a generated sky: the sun's caustic, the sky in the chrome",
            file: Some("sky-glass.gltf"),
            build: Some(sky_glass::sky_glass),
            defaults: sky_glass::DEFAULTS,
        },
    ]
}

/// The scene named `name`.
pub fn find(name: &str) -> Option<&'static SceneEntry> {
    registry().iter().find(|e| e.name == name)
}

fn surface(label: &str, mesh: TriangleMesh, material: Material) -> SurfaceBundle {
    SurfaceBundle::new(label, mesh, material)
}

/// Spawns the Cornell box with a chrome and a glass sphere (radius 0.1 m) and the small
/// 80 x 80 mm light, the geometry and units of `../shared/refs/scenes/cornell-spheres.gltf`,
/// and a 256 x 256 camera at (0.278, 0.273, -0.8) looking along +Z.
pub fn cornell_box(world: &mut World) {
    cornell_room(world);
    world.spawn(surface(
        "mirror_sphere",
        icosphere(Vec3::new(0.395, 0.101, 0.37), 0.1, 4, false),
        Material::Mirror {
            reflectance: Spectrum::splat(0.95),
        },
    ));
    world.spawn(surface(
        "glass_sphere",
        icosphere(Vec3::new(0.175, 0.101, 0.185), 0.1, 4, false),
        Material::Glass {
            ior: 1.5,
            absorption: Spectrum::ZERO,
        },
    ));
    world.spawn(cornell_camera());
}

/// The Cornell box's 256 x 256 camera at (0.278, 0.273, -0.8) looking along +Z.
pub fn cornell_camera() -> Camera {
    Camera {
        world_from_camera: Mat4::from_rotation_translation(
            Quat::from_xyzw(0.0, 1.0, 0.0, 0.0),
            Vec3::new(0.278, 0.273, -0.8),
        ),
        projection: Projection::Perspective { yfov: 0.686_047_9 },
        width: 256,
        height: 256,
    }
}

/// Spawns the measured Cornell box's floor, ceiling, three walls and 80 x 80 mm light
/// (mm in the comments, m in the scene; open towards −Z).
pub fn cornell_room(world: &mut World) {
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * 0.001;
    let white = Material::Diffuse {
        albedo: Spectrum::new(0.885809, 0.698859, 0.666422),
    };
    let red = Material::Diffuse {
        albedo: Spectrum::new(0.570068, 0.0430135, 0.0443706),
    };
    let green = Material::Diffuse {
        albedo: Spectrum::new(0.105421, 0.37798, 0.076425),
    };
    // Measured Cornell box corners (mm), wound so that the front faces the room.
    world.spawn(surface(
        "floor",
        quad([
            v(552.8, 0.0, 0.0),
            v(0.0, 0.0, 0.0),
            v(0.0, 0.0, 559.2),
            v(549.6, 0.0, 559.2),
        ]),
        white,
    ));
    world.spawn(surface(
        "ceiling",
        quad([
            v(556.0, 548.8, 0.0),
            v(556.0, 548.8, 559.2),
            v(0.0, 548.8, 559.2),
            v(0.0, 548.8, 0.0),
        ]),
        white,
    ));
    world.spawn(surface(
        "back_wall",
        quad([
            v(549.6, 0.0, 559.2),
            v(0.0, 0.0, 559.2),
            v(0.0, 548.8, 559.2),
            v(556.0, 548.8, 559.2),
        ]),
        white,
    ));
    world.spawn(surface(
        "red_wall",
        quad([
            v(552.8, 0.0, 0.0),
            v(549.6, 0.0, 559.2),
            v(556.0, 548.8, 559.2),
            v(556.0, 548.8, 0.0),
        ]),
        red,
    ));
    world.spawn(surface(
        "green_wall",
        quad([
            v(0.0, 0.0, 559.2),
            v(0.0, 0.0, 0.0),
            v(0.0, 548.8, 0.0),
            v(0.0, 548.8, 559.2),
        ]),
        green,
    ));
    // Light: 80 x 80 mm centred under the ceiling, emitting downwards.
    world.spawn((
        surface(
            "light",
            quad([
                v(318.0, 548.3, 239.5),
                v(318.0, 548.3, 319.5),
                v(238.0, 548.3, 319.5),
                v(238.0, 548.3, 239.5),
            ]),
            Material::Diffuse {
                albedo: Spectrum::splat(0.78),
            },
        ),
        Emissive {
            radiance: Spectrum::new(39.216, 29.832, 14.404),
            two_sided: false,
        },
    ));
}
