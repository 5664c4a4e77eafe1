//! Helpers shared by the integration tests: build a world, run the schedule, read results.
#![allow(dead_code)]

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use glam::DVec3;
use photonmap::Spectrum;
use photonmap::pipeline::driver::{prepare_world, run};
use photonmap::pipeline::schedule::render_schedule;
use photonmap::pipeline::settings::{Method, RenderSettings};
use photonmap::render::aov::Aovs;
use photonmap::render::film::{Film, OutputPaths};
use photonmap::scene::components::{Camera, TriangleMesh};
use photonmap::util::report::Progress;
use photonmap::util::report::RenderStats;

/// Runs the default schedule on `world` with `settings` and `threads`, no files written.
pub fn render_threads(world: &mut World, settings: RenderSettings, threads: Option<usize>) -> Film {
    let mut schedule = render_schedule(&settings);
    let progress = Progress::default();
    prepare_world(world, settings, OutputPaths::default(), progress);
    run(world, &mut schedule, threads).expect("render");
    let film = world.resource::<Film>().clone();
    assert_eq!(film.non_finite_pixels(), 0, "NaN or Inf in a test image");
    assert_eq!(
        world.resource::<RenderStats>().non_finite_samples,
        0,
        "camera samples dropped for a NaN, Inf or negative value"
    );
    let photons = &world.resource::<RenderStats>().non_finite_photons;
    assert!(
        photons.iter().all(|(_, n)| *n == 0),
        "photons ended for a NaN, Inf or negative power: {photons:?}"
    );
    film
}

/// Sets the size of every camera in `world`.
pub fn set_resolution(world: &mut World, width: u32, height: u32) {
    let mut q = world.query::<&mut Camera>();
    for mut c in q.iter_mut(world) {
        c.width = width;
        c.height = height;
    }
}

/// `../shared/refs` beside the repository, if present. A fresh clone has no such folder and
/// the reference tests skip with a message; under CI (the `CI` variable set) a missing
/// folder fails the test instead, so a broken checkout cannot pass by skipping.
pub fn shared_refs() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/refs");
    if p.join("scenes").is_dir() {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!(
            "CI is set but {} is missing: the reference tests cannot run",
            p.display()
        );
    } else {
        eprintln!("skipped: ../shared/refs is absent (a fresh clone); CI has it");
        None
    }
}

/// Runs `world` through the path-tracing oracle with `spp` samples a pixel: the film and
/// its layers, the variance of each pixel's mean among them.
pub fn path_trace(world: &mut World, spp: u32, seed: u64) -> (Film, Aovs) {
    let settings = RenderSettings {
        method: Method::Path,
        spp,
        seed,
        ..RenderSettings::default()
    };
    let film = render(world, settings);
    (film, world.resource::<Aovs>().clone())
}

/// Means of `b` x `b` pixel blocks of a film, row-major, in f64 per channel.
pub fn block_means(pixels: &[Spectrum], width: u32, height: u32, b: u32) -> Vec<DVec3> {
    let (bw, bh) = (width / b, height / b);
    let mut out = vec![DVec3::ZERO; (bw * bh) as usize];
    for y in 0..bh * b {
        for x in 0..bw * b {
            out[((y / b) * bw + x / b) as usize] += pixels[(y * width + x) as usize].as_dvec3();
        }
    }
    out.iter_mut().for_each(|m| *m /= (b * b) as f64);
    out
}

/// Variance of each block mean of independent pixels: the pixels' variances summed over
/// the block, over the block's pixel count squared.
pub fn block_variances(var: &Aovs, b: u32) -> Vec<DVec3> {
    block_means(&var.variance, var.width, var.height, b)
        .into_iter()
        .map(|v| v / (b * b) as f64)
        .collect()
}

/// The mean of independent samples `v` and its standard error (sample variance over n − 1,
/// then over n, square-rooted).
pub fn mean_and_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Rec.709 luminance of an f64 colour.
pub fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// [`render_threads`] on all cores.
pub fn render(world: &mut World, settings: RenderSettings) -> Film {
    render_threads(world, settings, None)
}

/// Despawns every mirror and glass mesh (the default box then has diffuse surfaces only).
pub fn remove_specular(world: &mut World) {
    let specular: Vec<Entity> = world
        .query::<(Entity, &photonmap::scene::components::Material)>()
        .iter(world)
        .filter(|(_, m)| m.is_specular())
        .map(|(e, _)| e)
        .collect();
    for e in specular {
        world.despawn(e);
    }
}

/// A horizontal square of half-size `s` (m) at height `y`, front facing +Y (`up`) or −Y.
pub fn square(s: f32, y: f32, up: bool) -> TriangleMesh {
    let mut q = photonmap::scenes::quad([
        glam::Vec3::new(-s, y, s),
        glam::Vec3::new(s, y, s),
        glam::Vec3::new(s, y, -s),
        glam::Vec3::new(-s, y, -s),
    ]);
    if !up {
        q.indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    q
}

/// The scene `build` makes, rendered at 32 x 32 by the photon mapper (`settings`) and the
/// oracle (`spp`), compared block by block (8 x 8 pixels): the difference in the image's
/// mean and in every block within 3σ of both renders' noise (their per-pixel variance
/// layers) plus the one bias predicted, the k-nearest estimate's k/(k − 1) on the
/// indirect layer (`estimate::boundary_photon`): pm ≈ oracle + indirect / (k − 1). In
/// luminance ([`agrees_per_channel`] checks each channel too).
pub fn agrees(name: &str, build: impl Fn() -> World, settings: RenderSettings, spp: u32) {
    agrees_in(name, build, settings, spp, false, &[]);
}

/// [`agrees`] on the images less the layers `less` (a bias the caller bounds itself);
/// returns the luminance of every [`photonmap::render::aov::PathClass`] layer's mean, photon
/// mapping then the oracle.
pub fn agrees_less(
    name: &str,
    build: impl Fn() -> World,
    settings: RenderSettings,
    spp: u32,
    less: &[photonmap::render::aov::PathClass],
) -> ([f64; 5], [f64; 5]) {
    agrees_in(name, build, settings, spp, false, less)
}

/// [`agrees`], and the image's mean in each of R, G and B too (colour errors, such as a
/// spectral path's reflectance applied in RGB, keep luminance nearly unchanged). Blocks
/// stay in luminance: a dim channel's block (blue on the red wall) carries the
/// single-wavelength paths' heavy-tailed noise, which the variance layers underestimate.
pub fn agrees_per_channel(name: &str, build: impl Fn() -> World, settings: RenderSettings, spp: u32) {
    agrees_in(name, build, settings, spp, true, &[]);
}

/// The volume layer's luminance, photon mapping over the oracle (the layer means
/// [`agrees_less`] returns), within `tol` of 1 (a bias the caller states).
pub fn volume_layer_within(pm: &[f64; 5], pt: &[f64; 5], tol: f64) {
    let v = photonmap::render::aov::PathClass::Volume as usize;
    let ratio = pm[v] / pt[v];
    eprintln!("volume layer: photon mapping / oracle = {ratio:.4}");
    assert!(
        (ratio - 1.0).abs() < tol,
        "the volume layer is {ratio} times the oracle's"
    );
}

/// A scalar compared between two colours (luminance, or one channel).
type Measure = fn(DVec3) -> f64;

fn agrees_in(
    name: &str,
    build: impl Fn() -> World,
    settings: RenderSettings,
    spp: u32,
    per_channel: bool,
    less: &[photonmap::render::aov::PathClass],
) -> ([f64; 5], [f64; 5]) {
    use photonmap::render::aov::{Aovs, PathClass};
    // Each layer's mean luminance, and the image less the layers in `less`.
    let layers = |aovs: &Aovs| PathClass::ALL.map(|c| luminance(aovs.class(c).mean().as_dvec3()));
    let without = |pixels: &[Spectrum], aovs: &Aovs| -> Vec<Spectrum> {
        let mut out = pixels.to_vec();
        for c in less {
            for (p, l) in out.iter_mut().zip(&aovs.class(*c).pixels) {
                *p -= *l;
            }
        }
        out
    };
    let (size, b) = (32, 8);
    let k = settings.k_global as f64;
    let build = || {
        let mut world = build();
        set_resolution(&mut world, size, size);
        world
    };
    let mut world = build();
    let photon = render(&mut world, settings).pixels.clone();
    let pv = block_variances(world.resource::<Aovs>(), b);
    let pm_layers = layers(world.resource::<Aovs>());
    let photon = without(&photon, world.resource::<Aovs>());
    let mut world = build();
    let (mut oracle, aovs) = path_trace(&mut world, spp, 11);
    oracle.pixels = without(&oracle.pixels, &aovs);
    let indirect = aovs.class(PathClass::Indirect).pixels;
    let pm = block_means(&photon, size, size, b);
    let om = block_means(&oracle.pixels, size, size, b);
    let oi = block_means(&indirect, size, size, b);
    let ov = block_variances(&aovs, b);
    let mut failures = Vec::new();
    let blocks = pm.len() as f64;
    let total = |v: &[glam::DVec3]| v.iter().copied().sum::<glam::DVec3>() / blocks;
    let (p_all, o_all, i_all) = (total(&pm), total(&om), total(&oi));
    let var_all = (total(&ov) + total(&pv)) / blocks;
    let whole = std::iter::once((p_all, o_all, i_all, var_all, "image".to_string()));
    let parts = (0..pm.len()).map(|i| (pm[i], om[i], oi[i], ov[i] + pv[i], format!("block {i}")));
    // The measures compared: luminance (of the variances too: an upper bound on the
    // luminance's variance), then optionally each channel.
    let mut measures: Vec<(&str, Measure)> = vec![("", luminance)];
    if per_channel {
        measures.extend([
            (" R", (|c: DVec3| c.x) as Measure),
            (" G", |c| c.y),
            (" B", |c| c.z),
        ]);
    }
    for (p, o, ind, var, what) in whole.chain(parts) {
        let measures = if what == "image" {
            &measures[..]
        } else {
            &measures[..1]
        };
        for (channel, f) in measures {
            let want = f(o) + f(ind) / (k - 1.0);
            let got = f(p);
            let sigma = f(var).sqrt();
            let line = format!(
                "{name} {what}{channel}: photon mapping {got:.4}, oracle + predicted bias {want:.4} ({:+.1}%, {:+.1}σ)",
                100.0 * (got / want - 1.0),
                (got - want) / sigma.max(1e-12)
            );
            eprintln!("{line}");
            if (got - want).abs() > 3.0 * sigma {
                failures.push(line);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    (pm_layers, layers(&aovs))
}

/// A world holding a grey (albedo 0.5) box from −1 to 1 m, lit by a square lamp of
/// half-width `half` m and radiance `radiance` facing down just under its ceiling.
pub fn grey_room_with_lamp(half: f32, radiance: f32) -> World {
    use photonmap::scene::components::{Emissive, Material, SurfaceBundle};
    let mut world = World::new();
    let grey = Material::Diffuse {
        albedo: Spectrum::splat(0.5),
    };
    world.spawn(SurfaceBundle::new(
        "room",
        photonmap::scenes::cuboid(glam::Vec3::splat(-1.0), glam::Vec3::splat(1.0), true),
        grey,
    ));
    world.spawn((
        SurfaceBundle::new("light", square(half, 0.99, false), grey),
        Emissive {
            radiance: Spectrum::splat(radiance),
            two_sided: false,
        },
    ));
    world
}
