//! Progressive photon mapping: passes merge bit for bit whatever the split, and the error
//! of the average at points of a closed-form scene falls at the rate the radius schedule
//! predicts, and the passes' camera samples are stratified together.

mod common;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::pipeline::driver::prepare_world;
use photonmap::pipeline::driver::render_passes;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::progressive::schedule::{Progressive, pass_radius};
use photonmap::progressive::sums::PassSums;
use photonmap::render::camera_path::ShowMap;
use photonmap::render::film::OutputPaths;
use photonmap::scene::components::{Camera, Material, SurfaceBundle};
use photonmap::scene::effects::{EffectName, EffectOverrides};
use photonmap::util::report::Progress;

/// Renders passes `range` of a progressive render of `build()`'s scene.
fn passes(build: &dyn Fn() -> World, settings: &RenderSettings, range: std::ops::Range<u32>) -> PassSums {
    let mut world = build();
    prepare_world(
        &mut world,
        settings.clone(),
        OutputPaths::default(),
        Progress::default(),
    );
    let sums = render_passes(&mut world, range.clone(), Some(2)).expect("progressive render");
    let stats = world.resource::<photonmap::util::report::RenderStats>();
    assert_eq!(stats.non_finite_samples, 0);
    // The report sums the passes' photons by map (the pilot's not among them): one entry a
    // map, at least the photons asked for in every pass (less the lights' rounding).
    for (name, _) in &stats.emitted {
        assert_eq!(stats.emitted.iter().filter(|e| e.0 == *name).count(), 1, "{name}");
    }
    let global = stats.emitted.iter().find(|e| e.0 == "global").map_or(0, |e| e.1);
    assert!(
        global as f64 >= 0.99 * range.len() as f64 * settings.global_photons as f64,
        "{global}"
    );
    sums
}

fn progressive(passes: u32) -> Option<Progressive> {
    Some(Progressive {
        passes,
        ..Progressive::default()
    })
}

#[test]
fn passes_merge_bit_for_bit_whatever_the_split() {
    let build = || {
        let mut world = World::new();
        photonmap::scenes::cornell_box(&mut world);
        common::set_resolution(&mut world, 12, 12);
        world
    };
    let settings = RenderSettings {
        global_photons: 5_000,
        caustic_photons: 10_000,
        spp: 1,
        gather_rays: 2,
        progressive: progressive(5),
        ..RenderSettings::default()
    };
    let all = passes(&build, &settings, 0..5);
    let mut merged = passes(&build, &settings, 3..5);
    merged.merge(&passes(&build, &settings, 0..1)).unwrap();
    merged.merge(&passes(&build, &settings, 1..3)).unwrap();
    assert_eq!(merged.passes, 5);
    assert!(merged == all, "passes 3..5 + 0..1 + 1..3 differ from 0..5");
    assert!(all.film().pixels.iter().any(|p| p.max_element() > 0.0));
    // The layers are summed too: their classes add up to the beauty (each rounded once to
    // 2⁻²⁴ a pass), and the variance across passes is there.
    let layers = all.aovs().expect("layers by default");
    for (i, b) in all.film().pixels.iter().enumerate() {
        let classes: photonmap::Spectrum = layers.light.iter().map(|l| l[i]).sum();
        assert!(
            (classes - *b).abs().max_element() <= 1e-5 * (1.0 + b.max_element()),
            "{classes} vs {b}"
        );
    }
    assert!(layers.variance.iter().any(|v| v.max_element() > 0.0));
    assert!(
        layers.samples.iter().all(|n| *n == 5),
        "one sample a pixel in each of 5 passes"
    );

    // Through part files, as `photonmap merge` reads them; and the refusals.
    use photonmap::progressive::part::{PartHeader, merge_parts, write_part};
    let dir = std::env::temp_dir().join(format!("photonmap-parts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, s: &RenderSettings, r: std::ops::Range<u32>| {
        let path = dir.join(name);
        let sums = passes(&build, s, r.clone());
        let header = PartHeader::new(None, s, r, &sums).unwrap();
        write_part(&path, &header, &sums).unwrap();
        path
    };
    let (a, b) = (write("a.sums", &settings, 2..5), write("b.sums", &settings, 0..2));
    let (header, from_files) = merge_parts(&[a.clone(), b.clone()]).expect("merge");
    assert_eq!(header.passes, [0, 5]);
    assert!(from_files == all, "merged part files differ from one run");
    let err = |r: photonmap::util::error::Result<_>| r.err().map(|e| e.to_string()).unwrap_or_default();
    let missing = err(merge_parts(std::slice::from_ref(&a)));
    assert!(missing.contains("passes 0..2 are missing"), "{missing}");
    let overlap = write("c.sums", &settings, 1..3);
    let e = err(merge_parts(&[b.clone(), overlap.clone(), a.clone()]));
    assert!(e.contains("c.sums") && e.contains("overlap"), "{e}");
    let other = RenderSettings {
        seed: 9,
        ..settings.clone()
    };
    let foreign = write("d.sums", &other, 0..2);
    let e = err(merge_parts(&[a.clone(), foreign]));
    assert!(e.contains("d.sums") && e.contains("another settings"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

const H: f32 = 1.0;
const I: f32 = 2.0;
const ALBEDO: f32 = 0.5;

/// A plane under a point light, seen from above; the global map forced on, so the
/// `--show global` view shows ρ/π times its irradiance estimate, whose exact value is
/// ρ/π · I h / d³.
fn plane_under_light() -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "plane",
        common::square(2.0, 0.0, true),
        Material::Diffuse {
            albedo: Spectrum::splat(ALBEDO),
        },
    ));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, H, 0.0),
        intensity: Spectrum::splat(I),
    });
    world.spawn(camera());
    world.insert_resource(EffectOverrides {
        force: vec![EffectName::IndirectDiffuse],
        disable: vec![],
    });
    world
}

fn camera() -> Camera {
    Camera::look_at(Vec3::new(0.2, 3.0, 0.1), Vec3::new(0.2, 0.0, 0.1), 0.8, 32, 32)
}

/// Whether the MSE test scores pixel `i`: every 4th pixel each way, 64 pixels spread over
/// the view, each with a sixteenth of the footprint an 8 x 8 image's pixel would have.
/// The passes' film positions are stratified together ([`photonmap::util::sampler`]), so a wide
/// footprint's variance would fall faster than any photon estimate's error.
fn scored(i: usize) -> bool {
    let w = camera().width as usize;
    (i % w) % 4 == 2 && (i / w) % 4 == 2
}

/// The exact pixel values: ρ/π E averaged over each pixel (16 x 16 points).
fn exact_pixels() -> Vec<f64> {
    let cam = camera();
    let light = Vec3::new(0.0, H, 0.0);
    let mut out = Vec::new();
    for y in 0..cam.height {
        for x in 0..cam.width {
            let mut sum = 0.0f64;
            for j in 0..16 {
                for i in 0..16 {
                    let (o, d) = cam.ray(
                        x as f32 + (i as f32 + 0.5) / 16.0,
                        y as f32 + (j as f32 + 0.5) / 16.0,
                    );
                    let p = o + d * (-o.y / d.y);
                    let dist = (light - p).length() as f64;
                    sum += ALBEDO as f64 / std::f64::consts::PI * I as f64 * H as f64 / dist.powi(3);
                }
            }
            out.push(sum / 256.0);
        }
    }
    out
}

/// MSE of the progressive average at N = 1, 2, 4, …, 256 passes over `SEEDS` seeds, at
/// the [`scored`] pixels of the plane under the point light (exact values known).
///
/// * **2N against N.** Where variance dominates, MSE ∝ Σᵢ 1/r²ᵢ / N²; where bias does (the
///   irradiance's curvature over the kernel), MSE ∝ (Σᵢ r²ᵢ / N)²; any mixture's ratio
///   MSE(2N)/MSE(N) lies between the two predicted from the schedule itself, and both tend
///   to 2^(−2/3) = 0.630 for α = 2/3 (a radius that does not shrink gives 1 bias-bound, ½
///   variance-bound).
/// * **The rate.** The least-squares slope of log MSE against log N over 1..256 lies
///   between the slopes of the two extremes' predicted curves over the same N (−0.73
///   variance-bound, −0.50 bias-bound: the asymptotic −2/3 is reached only slowly), with
///   three jackknife standard errors either side (measured: −0.591 ± 0.011).
///
/// Tolerances are three jackknife standard errors over the seeds.
#[test]
fn error_falls_as_the_radius_schedule_predicts() {
    const SEEDS: u64 = 16;
    const DOUBLINGS: usize = 8;
    let exact = exact_pixels();
    let ns: Vec<u32> = (0..=DOUBLINGS).map(|j| 1 << j).collect();
    // Squared error per seed, per N, summed over pixels.
    let mut se = vec![vec![0.0f64; ns.len()]; SEEDS as usize];
    for seed in 0..SEEDS {
        let settings = RenderSettings {
            global_photons: 2_000,
            caustic_photons: 0,
            // The pilot's k: a first radius where the irradiance's curvature over the
            // kernel is still its Taylor term, the regime the prediction is for.
            k_global: 20,
            spp: 1,
            gather_rays: 0,
            seed: 1000 + seed,
            show: Some(ShowMap::Global),
            progressive: progressive(ns[DOUBLINGS]),
            aov: photonmap::render::aov::AovMode::None,
            ..RenderSettings::default()
        };
        let mut sums = passes(&plane_under_light, &settings, 0..1);
        for k in 0..ns.len() {
            se[seed as usize][k] = sums
                .film()
                .pixels
                .iter()
                .zip(&exact)
                .enumerate()
                .filter(|(i, _)| scored(*i))
                .map(|(_, (p, e))| (p.x as f64 - e).powi(2))
                .sum();
            if k + 1 < ns.len() {
                sums.merge(&passes(&plane_under_light, &settings, ns[k]..ns[k + 1]))
                    .unwrap();
            }
        }
    }
    // The two extremes' predicted MSE curves, from the schedule itself (up to a constant).
    let alpha = Progressive::default().alpha;
    let r2 = |i: u32| (pass_radius(1.0, alpha, 2, i) as f64).powi(2);
    let var = |n: u32| (0..n).map(|i| 1.0 / r2(i)).sum::<f64>() / (n as f64).powi(2);
    let bias2 = |n: u32| ((0..n).map(r2).sum::<f64>() / n as f64).powi(2);
    let m = SEEDS as f64;
    // A statistic of the seeds' squared errors, with its jackknife standard error.
    // A statistic reads the MSE at each N (by index) of the seeds it is given.
    type Statistic<'a> = &'a dyn Fn(&dyn Fn(usize) -> f64) -> f64;
    let jackknife = |stat: Statistic| {
        let over = |skip: Option<usize>| {
            let mse = |k: usize| {
                se.iter()
                    .enumerate()
                    .filter(|(s, _)| Some(*s) != skip)
                    .map(|(_, e)| e[k])
                    .sum::<f64>()
            };
            stat(&mse)
        };
        let all = over(None);
        let loo: Vec<f64> = (0..SEEDS as usize).map(|s| over(Some(s))).collect();
        let mean = loo.iter().sum::<f64>() / m;
        let se = ((m - 1.0) / m * loo.iter().map(|r| (r - mean).powi(2)).sum::<f64>()).sqrt();
        (all, se)
    };
    for k in 0..DOUBLINGS {
        let (ratio, jse) = jackknife(&|mse| mse(k + 1) / mse(k));
        let (a, b) = (var(ns[k + 1]) / var(ns[k]), bias2(ns[k + 1]) / bias2(ns[k]));
        let (lo, hi) = (a.min(b), a.max(b));
        eprintln!(
            "MSE({}) / MSE({}) = {ratio:.3} ± {jse:.3}; predicted {lo:.3} (variance) .. {hi:.3} (bias)",
            ns[k + 1],
            ns[k]
        );
        assert!(
            ratio >= lo - 3.0 * jse && ratio <= hi + 3.0 * jse,
            "MSE({}) / MSE({}) = {ratio:.3} ± {jse:.3} outside the predicted {lo:.3}..{hi:.3}",
            ns[k + 1],
            ns[k]
        );
    }
    // Least-squares slope of log y against log N.
    let slope_of = |y: &dyn Fn(usize) -> f64| {
        let xs: Vec<f64> = ns.iter().map(|n| (*n as f64).ln()).collect();
        let ys: Vec<f64> = (0..ns.len()).map(|k| y(k).ln()).collect();
        let (mx, my) = (
            xs.iter().sum::<f64>() / xs.len() as f64,
            ys.iter().sum::<f64>() / ys.len() as f64,
        );
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        sxy / sxx
    };
    let (slope, jse) = jackknife(&|mse| slope_of(&|k| mse(k)));
    let (sv, sb) = (slope_of(&|k| var(ns[k])), slope_of(&|k| bias2(ns[k])));
    let (lo, hi) = (sv.min(sb), sv.max(sb));
    eprintln!("slope of log MSE over N = 1..256: {slope:.3} ± {jse:.3}; predicted {lo:.3} .. {hi:.3}");
    assert!(
        slope >= lo - 3.0 * jse && slope <= hi + 3.0 * jse,
        "slope {slope:.3} ± {jse:.3} outside the predicted {lo:.3}..{hi:.3}"
    );
    assert!(
        slope + 3.0 * jse < -0.5,
        "the error must fall: slope {slope:.3} ± {jse:.3} (a fixed radius, bias-bound, gives 0)"
    );
}

/// A diffuse plane under a square lamp (half-width A m at height 1 m, radiance 1), seen
/// at the point under the lamp's centre by a one-pixel camera of 0.01 rad: direct light
/// only (the one estimate there, so the pixel's exact value is known).
fn plane_under_lamp() -> World {
    let mut world = World::new();
    let grey = Material::Diffuse {
        albedo: Spectrum::splat(ALBEDO),
    };
    world.spawn(SurfaceBundle::new("plane", common::square(2.0, 0.0, true), grey));
    world.spawn((
        SurfaceBundle::new("lamp", common::square(LAMP_HALF, 1.0, false), grey),
        photonmap::scene::components::Emissive {
            radiance: Spectrum::ONE,
            two_sided: false,
        },
    ));
    world.spawn(Camera::look_at(Vec3::new(0.0, 0.5, 0.01), Vec3::ZERO, 0.01, 1, 1));
    world.insert_resource(EffectOverrides {
        force: vec![],
        disable: vec![EffectName::IndirectDiffuse],
    });
    world
}

/// The lamp's half-width in [`plane_under_lamp`], m.
const LAMP_HALF: f32 = 0.5;

/// Passes stratify together ([`photonmap::util::sampler`]): the mean of N passes of one shadow
/// ray each is far closer to the exact direct light than N independent shadow rays would
/// be (σ/√N, σ measured from the single passes themselves), and unbiased.
///
/// Exact: each quarter of the lamp is a rectangle with a corner over the point, of form
/// factor (1/2π) · 2 s atan s for s = A/√(1 + A²), A = a/h; so E = π L · 4 of them
/// = 4 L s atan s, and the pixel reads ρ/π E.
#[test]
fn passes_stratify_their_shadow_rays() {
    const SEEDS: u64 = 8;
    const N: u32 = 64;
    let a = LAMP_HALF as f64 / 1.0;
    let s = a / (1.0 + a * a).sqrt();
    let exact = ALBEDO as f64 / std::f64::consts::PI * 4.0 * s * s.atan();
    let (mut errors, mut singles) = (Vec::new(), Vec::new());
    for seed in 0..SEEDS {
        let settings = RenderSettings {
            global_photons: 0,
            caustic_photons: 0,
            spp: 1,
            shadow_rays: 1,
            seed: 77 + seed,
            progressive: progressive(N),
            aov: photonmap::render::aov::AovMode::None,
            ..RenderSettings::default()
        };
        let mean = passes(&plane_under_lamp, &settings, 0..N).film().pixels[0].x as f64;
        errors.push(mean - exact);
        for i in 0..N {
            singles.push(passes(&plane_under_lamp, &settings, i..i + 1).film().pixels[0].x as f64);
        }
    }
    let m = singles.len() as f64;
    let mu = singles.iter().sum::<f64>() / m;
    let sigma = (singles.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    // The single passes are the same estimator as independent sampling: unbiased within
    // 3 of their standard errors.
    assert!(
        (mu - exact).abs() <= 3.0 * sigma / m.sqrt(),
        "single passes {mu} vs {exact}"
    );
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / SEEDS as f64).sqrt();
    let independent = sigma / (N as f64).sqrt();
    eprintln!(
        "exact {exact}: sigma {sigma:.3e}, rms of {N}-pass means {rms:.3e}, independent {independent:.3e}"
    );
    assert!(sigma > 0.01 * exact, "the lamp's shadow rays vary: {sigma}");
    // Owen-scrambled (0,2)-points: error O(N⁻¹ log N) on a smooth integrand, against
    // N^(−1/2) for independent points: at N = 64 a factor of about 8; asked for 4.
    assert!(
        rms <= independent / 4.0,
        "rms {rms} not 4x below independent {independent}"
    );
}

/// The share of a disk of radius r that lies within distance `h` ≥ 0 of a chord's near
/// side: 1 − (segment beyond the chord at distance h)/(π r²).
fn disk_inside(h_over_r: f64) -> f64 {
    let d = h_over_r.min(1.0);
    1.0 - (d.acos() - d * (1.0 - d * d).sqrt()) / std::f64::consts::PI
}

#[test]
fn a_fixed_radius_disk_counts_only_the_surface_it_covers() {
    // The floor of a closed box 1 m on a side, its walls meeting it at x, z = ±0.5, a cube
    // 0.2 m on a side standing on it at x ∈ [0.2, 0.4], and a diffuse ball of radius 0.25 m:
    // the covered share of a disk of radius 5 cm at distance h from a wall or from the
    // cube's foot is the closed form's (each a mean over 64 turns of the 16-probe pattern,
    // whose own error is about 0.001 there), and on top of the ball (5 disk radii: the
    // surface stays within the disk estimate's slab) the disk is covered.
    let mut world = World::new();
    let grey = || Material::Diffuse {
        albedo: Spectrum::splat(0.5),
    };
    world.spawn(SurfaceBundle::new(
        "box",
        photonmap::scenes::cuboid(Vec3::splat(-0.5), Vec3::splat(0.5), true),
        grey(),
    ));
    world.spawn(SurfaceBundle::new(
        "cube",
        photonmap::scenes::cuboid(Vec3::new(0.2, -0.5, -0.1), Vec3::new(0.4, -0.3, 0.1), false),
        grey(),
    ));
    world.spawn(SurfaceBundle::new(
        "ball",
        photonmap::scenes::icosphere(Vec3::new(-0.2, -0.2, 0.2), 0.25, 4, false),
        grey(),
    ));
    world.spawn(Light::Point {
        position: Vec3::new(0.0, 0.4, 0.0),
        intensity: Spectrum::ONE,
    });
    world.spawn(camera());
    let settings = RenderSettings::default();
    prepare_world(
        &mut world,
        settings.clone(),
        OutputPaths::default(),
        Progress::default(),
    );
    photonmap::pipeline::schedule::schedule_sets(
        &settings,
        photonmap::pipeline::sets::RenderSet::BuildScene,
        photonmap::pipeline::sets::RenderSet::BuildScene,
    )
    .run(&mut world);
    let geom = world.resource::<photonmap::geometry::bvh::SceneGeometry>();
    let r = 0.05;
    let mean = |x: Vec3| {
        (0..64)
            .map(|t| photonmap::photon::coverage::disk_coverage(geom, x, Vec3::Y, r, t as f32 / 64.0) as f64)
            .sum::<f64>()
            / 64.0
    };
    let floor = |x: f32, z: f32| Vec3::new(x, -0.5, z);
    for h in [0.0f32, 0.25, 0.5, 0.75] {
        let want = disk_inside(h as f64);
        let wall = mean(floor(-0.5 + h * r, -0.3));
        // (A point on the cube's face itself would probe from inside it: 0.02 r off.)
        let cube = mean(floor(0.2 - (h + 0.02) * r, 0.0));
        let cube_want = disk_inside(h as f64 + 0.02);
        println!(
            "h = {h} r: covered {wall:.4} by a wall (closed form {want:.4}), {cube:.4} by the cube's foot ({cube_want:.4})"
        );
        assert!(
            (wall - want).abs() < 0.005,
            "a wall, h = {h} r: {wall} against {want}"
        );
        assert!(
            (cube - cube_want).abs() < 0.005,
            "the cube, h = {h} r: {cube} against {cube_want}"
        );
    }
    assert_eq!(mean(floor(0.0, -0.3)), 1.0, "a disk inside the floor is covered");
    let top = geom
        .intersect(Vec3::new(-0.2, 0.4, 0.2), Vec3::NEG_Y, 1.0)
        .expect("the ball");
    let top = Vec3::new(-0.2, 0.4 - top.t, 0.2);
    let ball = mean(top);
    assert!(ball > 0.99, "the top of the ball: {ball}");
}
