//! The film's coverage (the EXR's `A`): the share of each pixel's camera samples that meet a
//! surface, against the closed form of a square seen face-on, for photon mapping, the
//! oracle and a progressive render; written as the EXR's `A` and read back by the exr crate
//! and (where its module is installed) by Python's OpenEXR.

mod common;

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::environment::{Environment, EnvironmentMap};
use photonmap::pipeline::settings::{Method, RenderSettings};
use photonmap::progressive::schedule::Progressive;
use photonmap::render::aov::Aovs;
use photonmap::render::exr::{ExrHeader, MISS_DEPTH, read_channels, write_exr_with};
use photonmap::render::film::Film;
use photonmap::scene::components::{Camera, Material, SurfaceBundle};

/// Image side, pixels.
const SIDE: u32 = 48;
/// Samples a pixel: an 8 x 8 stratified grid.
const SPP: u32 = 64;
/// Half the square's side, m, and the camera's distance from it, m, and vertical field.
const HALF: f32 = 0.5;
const DISTANCE: f32 = 3.0;
const YFOV: f32 = 0.5;

/// A diffuse square 1 m across under a uniform sky, seen face-on from 3 m (its normal
/// tilted 0.003 rad off the view axis: `look_at` needs an up vector off it).
fn square_under_sky() -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "square",
        common::square(HALF, 0.0, true),
        Material::Diffuse {
            albedo: Spectrum::splat(0.5),
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.0, DISTANCE, 0.0),
        Vec3::new(0.0, 0.0, 0.01),
        YFOV,
        SIDE,
        SIDE,
    ));
    world.insert_resource(Environment(EnvironmentMap::uniform(Spectrum::splat(1.0))));
    world
}

/// The square's share of the image: (half side / half the frame's height at its distance)².
fn closed_form() -> f64 {
    let frame = DISTANCE as f64 * (YFOV as f64 / 2.0).tan();
    (HALF as f64 / frame).powi(2)
}

/// The most the mean coverage may differ from the closed form: a straight edge through a
/// pixel's 8 x 8 strata moves its share by at most one column of strata (1/8); about
/// 4 · 2 · HALF / frame · SIDE pixels lie on the edges.
fn bound() -> f64 {
    let frame = DISTANCE as f64 * (YFOV as f64 / 2.0).tan();
    let edge_pixels = 4.0 * (HALF as f64 / frame) * SIDE as f64 + 4.0;
    edge_pixels * (1.0 / 8.0) / (SIDE * SIDE) as f64
}

/// Checks a film's coverage: in [0, 1], 0 exactly where the depth layer says no sample hit,
/// 1 well inside the square, and its mean within [`bound`] of the closed form.
fn check(name: &str, film: &Film, aovs: &Aovs) {
    assert!(
        film.alpha.iter().all(|a| (0.0..=1.0).contains(a)),
        "{name}: alpha out of [0, 1]"
    );
    for (i, (&a, &h)) in film.alpha.iter().zip(&aovs.hits).enumerate() {
        assert_eq!(a == 0.0, h == 0, "{name}: pixel {i}: alpha {a} with {h} hits");
    }
    let centre = ((SIDE / 2) * SIDE + SIDE / 2) as usize;
    assert_eq!(film.alpha[centre], 1.0, "{name}: the square's centre");
    assert_eq!(film.alpha[0], 0.0, "{name}: the corner sees the sky");
    let mean = film.alpha.iter().map(|&a| a as f64).sum::<f64>() / film.alpha.len() as f64;
    let (expected, bound) = (closed_form(), bound());
    eprintln!("{name}: mean coverage {mean:.5}, closed form {expected:.5} (bound {bound:.5})");
    assert!(
        (mean - expected).abs() <= bound,
        "{name}: {mean} against {expected} ± {bound}"
    );
}

#[test]
fn coverage_is_the_share_of_the_frame_a_square_covers() {
    let fast = RenderSettings {
        spp: SPP,
        global_photons: 2_000,
        caustic_photons: 0,
        gather_rays: 1,
        ..RenderSettings::default()
    };
    for method in [Method::Photon, Method::Path] {
        let mut world = square_under_sky();
        let film = common::render(
            &mut world,
            RenderSettings {
                method,
                ..fast.clone()
            },
        );
        check(&format!("{method:?}"), &film, world.resource::<Aovs>());
    }
    // A progressive render's coverage is the mean of its passes' (8 spp each: 8 passes
    // make the same 64 samples a pixel).
    let mut world = square_under_sky();
    let film = common::render(
        &mut world,
        RenderSettings {
            spp: SPP / 8,
            progressive: Some(Progressive {
                passes: 8,
                ..Progressive::default()
            }),
            ..fast
        },
    );
    check("progressive", &film, world.resource::<Aovs>());
}

#[test]
fn the_exr_carries_the_coverage_as_its_alpha() {
    let mut world = square_under_sky();
    let (film, aovs) = common::path_trace(&mut world, 16, RenderSettings::default().seed);
    let dir = std::env::temp_dir().join(format!("photonmap-alpha-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("square.exr");
    let header = ExrHeader {
        text: vec![("scene".into(), "square".into())],
        seconds: vec![("renderSeconds".into(), 1.5)],
        crop: None,
    };
    write_exr_with(&path, &film, Some(&aovs), &header).unwrap();
    let (w, h, channels) = read_channels(&path).unwrap();
    assert_eq!((w, h), (SIDE, SIDE));
    let channel = |name: &str| &channels.iter().find(|(n, _)| n == name).unwrap().1;
    assert_eq!(channel("A"), &film.alpha);
    let depth = channel("depth.Z");
    assert!(
        film.alpha
            .iter()
            .zip(depth)
            .all(|(&a, &d)| (a == 0.0) == (d == MISS_DEPTH))
    );
    assert_eq!(Film::read_exr(&path).unwrap().alpha, film.alpha);

    // Python's OpenEXR, the compositor's side: the header and the alpha as written.
    let script = "import sys\ntry:\n    import OpenEXR\nexcept ImportError:\n    print('skip'); sys.exit(0)\n\
         f = OpenEXR.File(sys.argv[1])\nh = f.header()\n\
         assert h['photonmap/scene'] == 'square', h\n\
         assert abs(h['photonmap/renderSeconds'] - 1.5) < 1e-6, h\n\
         ch = f.channels()\n\
         a = ch['RGBA'].pixels[..., 3] if 'RGBA' in ch else ch['A'].pixels\n\
         print('%d %.6f' % (a.size, a.mean()))\n";
    // The path as an argument, not in the code: no quoting to get wrong.
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if text == "skip" {
                eprintln!("SKIP the Python read-back: python3 has no OpenEXR module (pip install OpenEXR)");
            } else {
                let mean = film.alpha.iter().map(|&a| a as f64).sum::<f64>() / film.alpha.len() as f64;
                let words: Vec<&str> = text.split_whitespace().collect();
                assert_eq!(words[0], (SIDE * SIDE).to_string(), "{text}");
                let theirs: f64 = words[1].parse().unwrap();
                assert!(
                    (theirs - mean).abs() < 1e-5,
                    "Python's OpenEXR reads alpha {theirs}, we wrote {mean}"
                );
                eprintln!("Python's OpenEXR: header and alpha as written (mean {theirs})");
            }
        }
        Ok(o) => panic!(
            "Python's OpenEXR failed on our EXR: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => eprintln!("SKIP the Python read-back: no python3 ({e})"),
    }
    std::fs::remove_dir_all(&dir).ok();
}
