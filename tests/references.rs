//! Renders of the shared reference scenes at reduced settings (64x64, compared with the
//! 256x256 references box-filtered down by 4, which is exact for box-filtered pixels).
//! Bounds are set from measurements with margin (measured at these settings, seed 1:
//! cornell-diffuse 0.0053, cornell-spheres 0.0040, cornell-fog 0.0030; mean luminance
//! within 1.6%). Skipped with a message
//! when ../shared is absent.

mod common;

use bevy_ecs::prelude::*;
use photonmap::film::Film;
use photonmap::loader::load_gltf;
use photonmap::settings::RenderSettings;

fn render_reference_scene(name: &str, settings: RenderSettings) -> Option<(f64, f64)> {
    let refs = common::shared_refs()?;
    let mut world = World::new();
    load_gltf(&refs.join(format!("scenes/{name}.gltf")), &mut world).expect("load");
    common::set_resolution(&mut world, 64, 64);
    let film = common::render(&mut world, settings);
    let reference = Film::read_exr(&refs.join(format!("{name}.exr")))
        .expect("reference")
        .downsample(4);
    let (relmse, rmse) = film.error_against(&reference).expect("same size");
    let lum = |f: &Film| photonmap::math::luminance(f.mean()) as f64;
    let ratio = lum(&film) / lum(&reference);
    eprintln!("{name}: relMSE {relmse:.5} RMSE {rmse:.5} luminance ratio {ratio:.4} at 64x64");
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "{name}: mean luminance off by {:.1}%",
        (ratio - 1.0) * 100.0
    );
    Some((relmse, rmse))
}

fn reduced() -> RenderSettings {
    RenderSettings {
        global_photons: 100_000,
        caustic_photons: 200_000,
        spp: 16,
        gather_rays: 4,
        ..RenderSettings::default()
    }
}

#[test]
fn cornell_diffuse_matches_reference() {
    if let Some((relmse, _)) = render_reference_scene("cornell-diffuse", reduced()) {
        assert!(relmse < 0.008, "cornell-diffuse relMSE {relmse}");
    }
}

#[test]
fn cornell_fog_matches_reference() {
    let settings = RenderSettings {
        march_steps: 2,
        ..reduced()
    };
    if let Some((relmse, _)) = render_reference_scene("cornell-fog", settings) {
        assert!(relmse < 0.005, "cornell-fog relMSE {relmse}");
    }
}

#[test]
fn cornell_spheres_matches_reference() {
    if let Some((relmse, _)) = render_reference_scene("cornell-spheres", reduced()) {
        assert!(relmse < 0.006, "cornell-spheres relMSE {relmse}");
    }
}
