//! `cognac`: the seed's glass of cognac. A lathed glass of about 12 000 triangles holding a
//! coloured liquid whose bottom and side lie half a millimetre inside the glass (the glass
//! has the higher priority: [`crate::media::nested`]), on a table lit by a small square lamp: the
//! amber caustic on the table.

use std::f32::consts::PI;

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::{lathe, quad, surface};
use crate::Spectrum;
use crate::media::nested::Interior;
use crate::scene::components::{Camera, Emissive, Material};
use crate::scene::loader::SceneDefaults;

/// The seed's settings: 200 000 photons, 40 in each estimate.
pub const DEFAULTS: SceneDefaults = SceneDefaults {
    photons: Some(200_000),
    caustic_photons: Some(200_000),
    k: Some(40),
    k_caustic: Some(40),
    max_radius: None,
};

/// Turns of the lathe.
const SEGMENTS: usize = 80;
/// Glass: wall thickness, base thickness, height, m.
const WALL: f32 = 0.0025;
const BASE: f32 = 0.012;
const HEIGHT: f32 = 0.1;
/// Fillet radii outside (foot) and inside (bottom of the bowl), m.
const FOOT: f32 = 0.003;
const BOWL: f32 = 0.004;
/// The glass stands 0.5 mm into the table (a foot on the table's plane would make
/// coincident faces): the table's contact patch is inside the glass.
const SINK: Vec3 = Vec3::new(0.0, -0.0005, 0.0);
/// Liquid: level, and how far it reaches into the glass, m.
const LEVEL: f32 = 0.05;
const OVERLAP: f32 = 0.0005;

/// Outer radius of the glass at height y, m: a bulging tumbler.
fn outer(y: f32) -> f32 {
    0.036 + 0.008 * (PI * y / 0.12).sin()
}

/// Points of a polyline from `a` to `b` (excluding `a`), `n` steps along `f(t)`, t in (0, 1].
fn run(n: usize, f: impl Fn(f32) -> (f32, f32)) -> impl Iterator<Item = (f32, f32)> {
    (1..=n).map(move |i| f(i as f32 / n as f32))
}

/// An arc around `c` of radius `r` from angle `a0` to `a1` (rad), `n` steps, excluding its start.
fn arc(c: (f32, f32), r: f32, a0: f32, a1: f32, n: usize) -> impl Iterator<Item = (f32, f32)> {
    run(n, move |t| {
        let a = a0 + (a1 - a0) * t;
        (c.0 + r * a.cos(), c.1 + r * a.sin())
    })
}

/// The glass's profile (r, y), counter-clockwise: foot, outer wall, rim, inner wall, bowl.
fn glass_profile() -> Vec<(f32, f32)> {
    let foot_r = outer(FOOT);
    let bowl_y = BASE + BOWL;
    let inner = |y: f32| outer(y) - WALL;
    let mut p = vec![(0.0, 0.0)];
    p.extend(run(4, |t| ((foot_r - FOOT) * t, 0.0)));
    p.extend(arc((foot_r - FOOT, FOOT), FOOT, -PI / 2.0, 0.0, 6));
    p.extend(run(26, |t| {
        let y = FOOT + (HEIGHT - FOOT) * t;
        (outer(y), y)
    }));
    p.extend(arc((outer(HEIGHT) - WALL / 2.0, HEIGHT), WALL / 2.0, 0.0, PI, 8));
    p.extend(run(24, |t| {
        let y = HEIGHT + (bowl_y - HEIGHT) * t;
        (inner(y), y)
    }));
    p.extend(arc((inner(bowl_y) - BOWL, bowl_y), BOWL, 0.0, -PI / 2.0, 6));
    p.extend(run(4, |t| ((inner(bowl_y) - BOWL) * (1.0 - t), BASE)));
    p
}

/// The liquid's profile: the bowl's bottom and inner wall pushed [`OVERLAP`] into the
/// glass, up to the level, and the flat free surface.
fn liquid_profile() -> Vec<(f32, f32)> {
    let bowl_y = BASE + BOWL;
    let wall = |y: f32| outer(y) - WALL + OVERLAP;
    let c = (outer(bowl_y) - WALL - BOWL, bowl_y);
    let mut p = vec![(0.0, BASE - OVERLAP)];
    p.extend(run(4, |t| (c.0 * t, BASE - OVERLAP)));
    p.extend(arc(c, BOWL + OVERLAP, -PI / 2.0, 0.0, 6));
    p.extend(run(12, |t| {
        let y = bowl_y + (LEVEL - bowl_y) * t;
        (wall(y), y)
    }));
    p.extend(run(6, |t| (wall(LEVEL) * (1.0 - t), LEVEL)));
    p
}

/// Spawns the table, a backdrop, the lamp, the glass and the cognac, and a 256 x 256
/// camera looking down at them.
pub fn cognac(world: &mut World) {
    let diffuse = |r: f32, g: f32, b: f32| Material::Diffuse {
        albedo: Spectrum::new(r, g, b),
    };
    world.spawn(surface(
        "table",
        quad([
            Vec3::new(-0.6, 0.0, 0.6),
            Vec3::new(0.6, 0.0, 0.6),
            Vec3::new(0.6, 0.0, -0.6),
            Vec3::new(-0.6, 0.0, -0.6),
        ]),
        diffuse(0.62, 0.56, 0.48),
    ));
    world.spawn(surface(
        "backdrop",
        quad([
            Vec3::new(-0.6, 0.0, -0.3),
            Vec3::new(0.6, 0.0, -0.3),
            Vec3::new(0.6, 0.6, -0.3),
            Vec3::new(-0.6, 0.6, -0.3),
        ]),
        diffuse(0.45, 0.45, 0.5),
    ));
    // The lamp: 80 x 80 mm, up and to the left, facing the glass.
    let centre = Vec3::new(-0.22, 0.26, -0.08);
    let n = (Vec3::new(0.0, 0.05, 0.0) - centre).normalize();
    let (u, v) = (n.cross(Vec3::Y).normalize() * 0.04, Vec3::ZERO);
    let v = v + n.cross(u).normalize() * 0.04;
    world.spawn((
        surface(
            "lamp",
            quad([centre - u - v, centre + u - v, centre + u + v, centre - u + v]),
            diffuse(0.8, 0.8, 0.8),
        ),
        Emissive {
            radiance: Spectrum::new(120.0, 105.0, 85.0),
            two_sided: false,
        },
    ));
    world.spawn((
        surface(
            "glass",
            lathe(&glass_profile(), SEGMENTS, SINK),
            Material::Glass {
                ior: 1.5,
                absorption: Spectrum::ZERO,
            },
        ),
        Interior {
            priority: 1,
            ..Default::default()
        },
    ));
    world.spawn(surface(
        "cognac",
        lathe(&liquid_profile(), SEGMENTS, SINK),
        Material::Glass {
            ior: 1.36,
            absorption: Spectrum::new(4.0, 16.0, 45.0),
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.02, 0.17, 0.34),
        Vec3::new(0.04, 0.035, 0.0),
        0.62,
        256,
        256,
    ));
}
