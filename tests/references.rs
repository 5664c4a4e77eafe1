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
    let n = SEEDS as f64;
    let ours = lums.iter().sum::<f64>() / n;
    let our_se = (lums.iter().map(|l| (l - ours).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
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
    let k = seeds.len() as f64;
    let seed_mean = seeds.iter().sum::<f64>() / k;
    let ref_se = (seeds.iter().map(|s| (s - seed_mean).powi(2)).sum::<f64>() / (k - 1.0) / k).sqrt();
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
