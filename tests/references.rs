//! Photon mapping on the shared reference scenes at reduced settings (64x64, compared with
//! the 256x256 references box-filtered down by 4, which is exact for box-filtered pixels).
//!
//! The bound on the image's mean luminance is derived, not measured: the 3σ (99.73%)
//! interval of the difference, from the spread of our [`SEEDS`] renders (with Student's t
//! for their few degrees of freedom: two seeds, one degree, made "3σ" a coin toss) and of
//! the reference's seed images, plus the bias the estimators may have, computed for this very image from its parts. The
//! k-nearest surface estimates that final gathering reads would overestimate by up to 4%
//! for independently placed photons (k/(k−1) = +2% at k = 50, and the irradiance
//! precomputed at a photon's own position counts that photon: another +2%; see
//! `estimate::boundary_photon` for why they stay), applied to the share of the image that
//! final gathering brings (the image minus a render without gather rays). Skipped with a
//! message when ../shared is absent outside CI.

mod common;

use bevy_ecs::prelude::*;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::film::Film;
use photonmap::scene::loader::load_gltf;

/// Largest overestimate of the global-map estimates final gathering reads (module docs).
const GATHER_BIAS: f64 = 0.04;

/// Seeds each scene is rendered with.
const SEEDS: u64 = 6;

/// Student's t quantile for `SEEDS - 1` = 5 degrees of freedom at two-sided 99.73% (what
/// 3σ covers for a normal variable).
const T_3SIGMA: f64 = 5.507;

fn reduced() -> RenderSettings {
    RenderSettings {
        global_photons: 100_000,
        caustic_photons: 200_000,
        spp: 16,
        gather_rays: 4,
        ..RenderSettings::default()
    }
}

fn matches_reference(name: &str, settings: RenderSettings) {
    let Some(refs) = common::shared_refs() else {
        return;
    };
    let render = |settings: RenderSettings| {
        let mut world = World::new();
        load_gltf(&refs.join(format!("scenes/{name}.gltf")), &mut world).expect("load");
        common::set_resolution(&mut world, 64, 64);
        common::render(&mut world, settings)
    };
    let lum = |f: &Film| common::luminance(f.mean().as_dvec3());
    let films: Vec<Film> = (1..=SEEDS)
        .map(|seed| {
            render(RenderSettings {
                seed,
                ..settings.clone()
            })
        })
        .collect();
    let lums: Vec<f64> = films.iter().map(lum).collect();
    let (ours, our_se) = common::mean_and_se(&lums);
    let a = &films[0];
    // ---- The reference and its noise ----
    let reference = Film::read_exr(&refs.join(format!("{name}.exr")))
        .expect("reference")
        .downsample(4);
    let seeds: Vec<f64> = (1..=8)
        .map(|s| refs.join(format!("seeds/{name}.seed{s}.exr")))
        .filter(|p| p.exists())
        .map(|p| lum(&Film::read_exr(&p).expect("seed")))
        .collect();
    assert!(
        seeds.len() >= 2,
        "{name}: the reference's seed images are missing"
    );
    let (_, ref_se) = common::mean_and_se(&seeds);
    let theirs = lum(&reference);
    // ---- The predicted bias, from this image's parts ----
    let no_gather = render(RenderSettings {
        gather_rays: 0,
        seed: 1,
        ..settings.clone()
    });
    let gathered = ((lum(a) - lum(&no_gather)) / lum(a)).max(0.0);
    let predicted = GATHER_BIAS * gathered;
    let (relmse, rmse) = a.error_against(&reference).expect("same size");
    let ratio = ours / theirs;
    let sigma = (our_se * our_se + ref_se * ref_se).sqrt() / theirs;
    eprintln!(
        "{name}: luminance ratio {ratio:.4} ± {sigma:.4} (1σ, {SEEDS} seeds); predicted bias {:+.2}% \
         ({:.0}% of the light from final gathering); relMSE {relmse:.5}, RMSE {rmse:.5}",
        100.0 * predicted,
        100.0 * gathered,
    );
    assert!(
        (ratio - 1.0).abs() <= T_3SIGMA * sigma + predicted,
        "{name}: mean luminance off by {:+.2}%, beyond the 3σ interval ({:.2}%) + the predicted bias ({:.2}%)",
        (ratio - 1.0) * 100.0,
        100.0 * T_3SIGMA * sigma,
        100.0 * predicted
    );
}

#[test]
fn cornell_diffuse_matches_reference() {
    matches_reference("cornell-diffuse", reduced());
}

#[test]
fn cornell_fog_matches_reference() {
    matches_reference(
        "cornell-fog",
        RenderSettings {
            march_steps: 2,
            ..reduced()
        },
    );
}

#[test]
fn cornell_spheres_matches_reference() {
    matches_reference("cornell-spheres", reduced());
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (3 min in release): cargo test --release --features full-tests"
)]
fn cornell_fog_under_a_time_budget_of_60_s() {
    // `photonmap render cornell-fog.gltf --time-budget 60` (progressive passes, their
    // fixed-radius estimates) against the oracle, 6 seeds of 2048 samples at 64 x 64 (means
    // do not depend on the resolution). The light the scene transports (the image less its
    // emission layer) within 0.5% of the image plus 3σ of the oracle's noise (the render's
    // own, ~0.05%, is in the 0.5%); the emission layer (the lamp seen through the fog, which
    // the oracle's free-flight sampling makes its noisiest part: 0.24% of the image a seed)
    // within 3σ. The reference is held to the same bound widened by the oracle's own
    // distance from it: the oracle is 0.4% darker than the reference on this scene, and a
    // closed form agrees with the oracle, so the reference is the one off
    // (docs/accuracy.md#the-oracle-against-the-references).
    let Some(refs) = common::shared_refs() else {
        return;
    };
    let scene = refs.join("scenes/cornell-fog.gltf");
    let dir = std::env::temp_dir().join(format!("photonmap-fog-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("fog.exr");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "--time-budget",
            "60",
            "--aov",
            "all",
            "--quiet",
            "-o",
        ])
        .arg(&out)
        .status()
        .expect("photonmap runs");
    assert!(status.success(), "photonmap render failed: {status}");
    let (_, _, channels) = photonmap::render::exr::read_channels(&out).expect("our render");
    std::fs::remove_dir_all(&dir).ok();
    let channel_mean = |name: &str| {
        let v = &channels
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no channel {name}"))
            .1;
        v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
    };
    let layer = |prefix: &str| {
        common::luminance(glam::DVec3::new(
            channel_mean(&format!("{prefix}R")),
            channel_mean(&format!("{prefix}G")),
            channel_mean(&format!("{prefix}B")),
        ))
    };
    let (ours, our_emission) = (layer(""), layer("emission."));
    let lum = |f: &Film| common::luminance(f.mean().as_dvec3());
    let theirs = lum(&Film::read_exr(&refs.join("cornell-fog.exr")).expect("reference"));
    let oracle: Vec<(f64, f64)> = (1..=SEEDS)
        .map(|seed| {
            let mut world = World::new();
            load_gltf(&scene, &mut world).expect("load");
            common::set_resolution(&mut world, 64, 64);
            let (film, aovs) = common::path_trace(&mut world, 2048, seed);
            let emission =
                aovs.light[0].iter().map(|p| p.as_dvec3()).sum::<glam::DVec3>() / aovs.light[0].len() as f64;
            (lum(&film), common::luminance(emission))
        })
        .collect();
    let mean_se = |f: fn(&(f64, f64)) -> f64| common::mean_and_se(&oracle.iter().map(f).collect::<Vec<_>>());
    let (truth, truth_se) = mean_se(|o| o.0);
    let (moved, moved_se) = mean_se(|o| o.0 - o.1);
    let (emitted, emitted_se) = mean_se(|o| o.1);
    let pct = |x: f64| 100.0 * x / truth;
    eprintln!(
        "cornell-fog at --time-budget 60: image {:+.2}% against the oracle (± {:.2}%), transported {:+.2}% of the image (± {:.2}%), emission {:+.2}% (± {:.2}%); against the reference {:+.2}% (the oracle {:+.2}%)",
        pct(ours - truth),
        pct(truth_se),
        pct(ours - our_emission - moved),
        pct(moved_se),
        pct(our_emission - emitted),
        pct(emitted_se),
        100.0 * (ours / theirs - 1.0),
        100.0 * (truth / theirs - 1.0)
    );
    assert!(
        T_3SIGMA * moved_se < 0.003 * truth,
        "the oracle's transported light is too noisy: add seeds"
    );
    assert!(
        (ours - our_emission - moved).abs() <= 0.005 * truth + T_3SIGMA * moved_se,
        "the transported light {:+.2}% of the image against the oracle",
        pct(ours - our_emission - moved)
    );
    assert!(
        (our_emission - emitted).abs() <= T_3SIGMA * emitted_se,
        "the emission layer {:+.2}% of the image against the oracle",
        pct(our_emission - emitted)
    );
    let bound = 0.005 + T_3SIGMA * truth_se / truth;
    assert!(
        (ours / theirs - 1.0).abs() <= bound + (truth / theirs - 1.0).abs(),
        "{:+.2}% against the reference",
        100.0 * (ours / theirs - 1.0)
    );
}
