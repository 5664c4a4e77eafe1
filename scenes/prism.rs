//! `prism`: the seed's caustic through a prism. A 60° prism of dense flint glass (F2:
//! n_d 1.620, Abbe number 36.37, `KHR_materials_dispersion` 20 / V_d) stands on a table; a
//! spot light's narrow beam (0.3° half-angle) meets its left face at the angle of minimum
//! deviation for n_d and leaves through the right face fanned out by wavelength, onto a
//! white screen 1 m away: a rainbow, red deviated least. A dim ceiling panel lights the
//! rest. Paths take one wavelength where they meet the prism ([`crate::util::spectral`]).

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{quad, surface};
use crate::Spectrum;
use crate::lights::light::Light;
use crate::media::nested::Interior;
use crate::scene::components::{Camera, Emissive, Material, TriangleMesh};
use crate::scene::loader::SceneDefaults;

/// 500 000 caustic photons, 80 in the caustic estimate, within 2% of the scene's radius
/// (3 cm: the table is large, and a caustic estimate reaching 15 cm from the rainbow
/// would blur a halo around it and search its dense photons from afar).
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(200_000),
    caustic_photons: Some(500_000),
    k: Some(50),
    k_caustic: Some(80),
    max_radius: Some(0.02),
};

/// The glass's index at the helium d line (587.56 nm).
pub const N_D: f32 = 1.62;
/// The glass's Abbe number V_d.
pub const ABBE: f32 = 36.37;
/// Apex angle, rad.
pub const APEX: f32 = std::f32::consts::FRAC_PI_3;
/// Side of the prism's triangle and its height, m.
pub const SIDE: f32 = 0.08;
const HEIGHT: f32 = 0.08;
/// The prism stands this far into the table (no coincident faces).
const SINK: f32 = 0.0005;
/// Height of the beam's axis above the table, m.
pub const BEAM_HEIGHT: f32 = 0.04;
/// Distance from the light to the left face's centre, and from the right face's centre
/// to the screen along the beam deviated by n_d, m.
pub const LIGHT_DISTANCE: f32 = 0.5;
/// See [`LIGHT_DISTANCE`].
pub const SCREEN_DISTANCE: f32 = 1.0;
/// Half-angle of the beam, rad.
const BEAM: f32 = 0.3 * std::f32::consts::PI / 180.0;

/// The prism's corners in the table's plane (x, z): apex (towards +z, the camera's side),
/// then the base's left and right corners; its centroid at the origin.
pub fn corners() -> [(f32, f32); 3] {
    let r = SIDE / 3f32.sqrt();
    [(0.0, r), (-SIDE / 2.0, -r / 2.0), (SIDE / 2.0, -r / 2.0)]
}

/// The beam's direction before the prism: symmetric passage (minimum deviation) for n_d,
/// inside parallel to the base (+x), so it arrives rotated by half the minimum deviation.
pub fn beam_direction() -> Vec3 {
    let half = minimum_deviation(N_D) / 2.0;
    Vec3::new(half.cos(), 0.0, half.sin())
}

/// Minimum deviation of the prism for index `n`: 2 asin(n sin(A/2)) − A, rad.
pub fn minimum_deviation(n: f32) -> f32 {
    2.0 * (n * (APEX / 2.0).sin()).asin() - APEX
}

/// Centre of the left (entry) and right (exit) faces at the beam's height.
pub fn face_centres() -> (Vec3, Vec3) {
    let [a, l, r] = corners();
    let mid = |p: (f32, f32), q: (f32, f32)| Vec3::new((p.0 + q.0) / 2.0, BEAM_HEIGHT, (p.1 + q.1) / 2.0);
    (mid(l, a), mid(a, r))
}

/// The screen: a point on it and its unit normal (facing the prism).
pub fn screen() -> (Vec3, Vec3) {
    let half = minimum_deviation(N_D) / 2.0;
    let out = Vec3::new(half.cos(), 0.0, -half.sin());
    (face_centres().1 + out * SCREEN_DISTANCE, -out)
}

/// The closed prism: two triangular caps and three rectangular faces, outward,
/// counter-clockwise seen from outside, flat.
pub fn prism_mesh() -> TriangleMesh {
    let (y0, y1) = (-SINK, HEIGHT);
    let c = corners();
    let mut positions = Vec::new();
    for &(x, z) in &c {
        positions.push(Vec3::new(x, y0, z));
    }
    for &(x, z) in &c {
        positions.push(Vec3::new(x, y1, z));
    }
    // Corners 0 (apex), 1 (left), 2 (right) go clockwise seen from above (+y).
    let indices = vec![
        [0, 1, 2], // bottom, seen from below: counter-clockwise
        [3, 5, 4], // top
        [1, 0, 3], // left face (apex-left)
        [1, 3, 4],
        [0, 2, 5], // right face (apex-right)
        [0, 5, 3],
        [2, 1, 4], // base
        [2, 4, 5],
    ];
    TriangleMesh {
        positions,
        normals: Vec::new(),
        indices,
    }
}

/// Spawns the prism scene.
pub fn prism(world: &mut World) {
    let white = |r: f32| Material::Diffuse {
        albedo: Spectrum::splat(r),
    };
    world.spawn(surface(
        "table",
        quad([
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.6, 0.0, 1.0),
            Vec3::new(1.6, 0.0, -1.2),
            Vec3::new(-1.0, 0.0, -1.2),
        ]),
        white(0.5),
    ));
    // The screen: 0.6 m wide, 0.4 m tall, standing on the table.
    let (centre, n) = screen();
    let across = Vec3::Y.cross(n).normalize() * 0.3;
    let base = Vec3::new(centre.x, 0.0, centre.z);
    world.spawn(surface(
        "screen",
        quad([
            base - across,
            base + across,
            base + across + Vec3::Y * 0.4,
            base - across + Vec3::Y * 0.4,
        ]),
        white(0.8),
    ));
    world.spawn((
        surface(
            "prism",
            prism_mesh(),
            Material::Glass {
                ior: N_D,
                absorption: Spectrum::ZERO,
            },
        ),
        Interior {
            dispersion: 20.0 / ABBE,
            ..Default::default()
        },
    ));
    let d = beam_direction();
    world.spawn(Light::Spot {
        position: face_centres().0 - d * LIGHT_DISTANCE,
        direction: d,
        intensity: Spectrum::splat(12.0),
        cos_inner: (0.7 * BEAM).cos(),
        cos_outer: BEAM.cos(),
    });
    // A dim panel over the table, facing down.
    let (h, s) = (1.2, 0.25);
    world.spawn((
        surface(
            "ceiling lamp",
            quad([
                Vec3::new(0.3 - s, h, -0.1 + s),
                Vec3::new(0.3 - s, h, -0.1 - s),
                Vec3::new(0.3 + s, h, -0.1 - s),
                Vec3::new(0.3 + s, h, -0.1 + s),
            ]),
            white(0.8),
        ),
        Emissive {
            radiance: Spectrum::splat(3.0),
            two_sided: false,
        },
    ));
    // The camera: in front of the screen, a little to the right of the beam and above it.
    let target = Vec3::new(centre.x, BEAM_HEIGHT + 0.03, centre.z);
    world.spawn(Camera::look_at(
        target + n * 0.55 + across * 0.5 + Vec3::Y * 0.18,
        target,
        0.45,
        256,
        256,
    ));
}
