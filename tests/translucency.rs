//! Translucency: scattering volumes behind glass, photon-traced inside against the oracle
//! at two optical thicknesses, and the dipole diffusion estimate ([`photonmap::render::subsurface`])
//! against its closed form and against photon tracing on a slab where both apply.

mod common;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use photonmap::Spectrum;
use photonmap::lights::light::Light;
use photonmap::media::dipole::Dipole;
use photonmap::media::medium::Medium;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::render::subsurface::Subsurface;
use photonmap::scene::components::{Camera, Interior, Material, SurfaceBundle};
use photonmap::scene::effects::Effects;
use photonmap::scene::translucency::TranslucencyMode;
use photonmap::scenes::cuboid;

const N: f32 = 1.5;
/// Half the thick slab's width, m.
const HALF: f32 = 0.35;
/// Sun irradiance on the slab, W/m².
const SUN: f32 = 3.0;

/// The thick slab's medium: σ_a 1, σ_s 99 /m (α 0.99, diffusion length 5.8 cm).
fn thick_medium() -> Medium {
    Medium {
        sigma_a: Spectrum::splat(1.0),
        sigma_s: Spectrum::splat(99.0),
        g: 0.0,
    }
}

/// A slab 0.7 m wide and 0.4 m thick (7 diffusion lengths: a half-space for the dipole)
/// of `medium` under glass of index 1.5, lit straight down by a sun, seen straight down
/// from 2 m over its centre (a 0.1 m patch: 5 diffusion lengths from the edges).
fn thick_slab(medium: Medium) -> World {
    let mut world = World::new();
    world.spawn((
        SurfaceBundle::new(
            "slab",
            cuboid(Vec3::new(-HALF, -0.4, -HALF), Vec3::new(HALF, 0.0, HALF), false),
            Material::Glass {
                ior: N,
                absorption: medium.sigma_a,
            },
        ),
        Interior {
            scattering: medium.sigma_s,
            g: medium.g,
            ..Default::default()
        },
    ));
    world.spawn(Light::Directional {
        direction: Vec3::NEG_Y,
        irradiance: Spectrum::splat(SUN),
    });
    world.spawn(Camera::look_at(Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 0.05, 8, 8));
    world
}

fn mean(pixels: &[Spectrum]) -> DVec3 {
    pixels.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / pixels.len() as f64
}

/// The dipole's radiance straight up from a half-space lit straight down by irradiance E:
/// E F_t(0) R_d F_t(0)/(c π).
fn dipole_closed_form(medium: &Medium) -> f64 {
    let d = Dipole::new(medium, N);
    (SUN * d.transmittance(1.0) * d.total().x * d.exit_lobe(1.0)) as f64
}

/// A plate 0.8 × 0.08 × 0.8 m of glass (index 1.5) holding a medium of extinction
/// `sigma_t` (1/m; albedo 0.9 in red, 0.8 in blue, g 0.3) over a grey floor in a grey box
/// lit by a ceiling lamp, seen from above at an angle.
fn plate_in_a_box(sigma_t: f32) -> World {
    let mut world = common::grey_room_with_lamp(0.3, 8.0);
    let albedo = Spectrum::new(0.9, 0.85, 0.8);
    world.spawn((
        SurfaceBundle::new(
            "plate",
            cuboid(Vec3::new(-0.4, -0.5, -0.4), Vec3::new(0.4, -0.42, 0.4), false),
            Material::Glass {
                ior: N,
                absorption: (Spectrum::ONE - albedo) * sigma_t,
            },
        ),
        Interior {
            scattering: albedo * sigma_t,
            g: 0.3,
            ..Default::default()
        },
    ));
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.4, 0.9),
        Vec3::new(0.0, -0.6, 0.0),
        1.1,
        32,
        32,
    ));
    world
}

/// [`plate_in_a_box`] by photon tracing inside against the oracle.
fn plate_agrees(name: &str, sigma_t: f32) {
    let build = || plate_in_a_box(sigma_t);
    let mut world = build();
    let settings = RenderSettings {
        global_photons: 400_000,
        caustic_photons: 200_000,
        spp: 16,
        ..RenderSettings::default()
    };
    common::render(&mut world, settings.clone());
    let effects = world.resource::<Effects>();
    assert!(!effects.translucency.on, "{:?}", effects.translucency);
    common::agrees(name, build, settings, 1024);
}

#[test]
fn a_thin_translucent_plate_agrees_with_the_oracle() {
    // Optical thickness 1 across the plate: most light crosses it once or not at all.
    plate_agrees("plate, τ = 1", 12.5);
}

#[test]
fn a_thick_translucent_plate_agrees_with_the_oracle() {
    // Optical thickness 8: light diffuses through tens of collisions.
    plate_agrees("plate, τ = 8", 100.0);
}

#[test]
fn the_dipole_on_a_uniformly_lit_half_space_gives_its_closed_form() {
    // The irradiance samples' sum against ∫ R_d E dA = R_d E for uniform E: the softened
    // sum's quadrature error (under 1% in a study of jittered grids) and the 0.1% tail.
    let medium = thick_medium();
    let mut world = thick_slab(medium);
    let settings = RenderSettings {
        global_photons: 20_000,
        caustic_photons: 1000,
        spp: 4,
        ..RenderSettings::default()
    };
    let film = common::render(&mut world, settings);
    let effects = world.resource::<Effects>();
    assert!(effects.translucency.on, "{:?}", effects.translucency);
    let got = mean(&film.pixels);
    let want = dipole_closed_form(&medium);
    println!("dipole render {got}, closed form {want}");
    assert!(
        (got / want - DVec3::ONE).abs().max_element() < 0.02,
        "{got} against the closed form {want}"
    );
    let clouds = &world.resource::<Subsurface>().clouds;
    assert_eq!(clouds.len(), 1);
}

#[test]
fn the_dipole_is_within_five_percent_of_photon_tracing_on_a_thick_slab() {
    // Both apply: α' 0.99, 7 diffusion lengths deep, 5 to the edges from the patch seen.
    // Photon tracing reads the light from the volume map; its k-nearest estimate in the
    // steep fluence under the surface is low at low density (measured on this slab, wider:
    // 4% low at 200 000 photons, 1.1% at 1 000 000 against a random walk's 0.558), so it
    // gets a dense map. The dipole is 1.2% above that random walk at normal incidence
    // (the study in `photonmap::media::dipole`).
    let medium = thick_medium();
    let render = |translucency| {
        let mut world = thick_slab(medium);
        let settings = RenderSettings {
            global_photons: 400_000,
            caustic_photons: 0,
            max_volume_photons: 10_000_000,
            spp: 16,
            translucency,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        let on = world.resource::<Effects>().translucency.on;
        assert_eq!(on, translucency == TranslucencyMode::Auto);
        mean(&film.pixels)
    };
    let photons = render(TranslucencyMode::Photons);
    let dipole = render(TranslucencyMode::Auto);
    println!(
        "photon tracing {photons}, dipole {dipole}, its closed form {}",
        dipole_closed_form(&medium)
    );
    assert!(
        (dipole / photons - DVec3::ONE).abs().max_element() < 0.05,
        "dipole {dipole} against photon tracing {photons}"
    );
}

/// A block 0.3 m on a side of a thick medium (σ_s 200, σ_a 2 /m: α' 0.99, diffusion
/// length 2.9 cm; its chord spans 40 reduced mean free paths) under glass, lit by a narrow
/// spot on its top, in a black room whose only other reflector is a grey ceiling panel:
/// the camera sees the panel, lit by nothing but what leaves the block.
fn block_under_a_panel() -> World {
    let mut world = World::new();
    world.spawn(SurfaceBundle::new(
        "room",
        cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true),
        Material::Diffuse {
            albedo: Spectrum::ZERO,
        },
    ));
    world.spawn(SurfaceBundle::new(
        "panel",
        common::square(0.9, 0.95, false),
        Material::Diffuse {
            albedo: Spectrum::splat(0.8),
        },
    ));
    let medium = Medium {
        sigma_a: Spectrum::new(2.0, 2.5, 3.0),
        sigma_s: Spectrum::splat(200.0),
        g: 0.0,
    };
    world.spawn((
        SurfaceBundle::new(
            "block",
            cuboid(Vec3::new(-0.15, -1.0, -0.15), Vec3::new(0.15, -0.7, 0.15), false),
            Material::Glass {
                ior: N,
                absorption: medium.sigma_a,
            },
        ),
        Interior {
            scattering: medium.sigma_s,
            ..Default::default()
        },
    ));
    world.spawn(Light::Spot {
        position: Vec3::new(0.0, 0.9, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Spectrum::splat(40.0),
        cos_inner: 3f32.to_radians().cos(),
        cos_outer: 4f32.to_radians().cos(),
    });
    world.spawn(Camera::look_at(
        Vec3::new(0.0, -0.2, 0.8),
        Vec3::new(0.0, 0.95, 0.0),
        0.6,
        16,
        16,
    ));
    world
}

#[test]
fn a_diffusion_volume_lights_the_room_as_photon_tracing_does() {
    // The panel's light came out of the block (and off its surface, by the caustic map in
    // both renders): under the dipole, the gather rays that hit the block read its
    // exitance; under photon tracing, the photons that walked out of it. Equal within 5%
    // (the dipole's error at α' 0.99 is about 1%; the gather rays' noise on the 1% of them
    // that hit the block about 2%).
    let render = |translucency| {
        let mut world = block_under_a_panel();
        let settings = RenderSettings {
            global_photons: 400_000,
            caustic_photons: 100_000,
            gather_rays: 64,
            spp: 16,
            translucency,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        assert_eq!(
            world.resource::<Effects>().translucency.on,
            translucency == TranslucencyMode::Auto
        );
        mean(&film.pixels)
    };
    let photons = render(TranslucencyMode::Photons);
    let dipole = render(TranslucencyMode::Auto);
    println!("panel: photon tracing {photons}, dipole {dipole}");
    assert!(
        (dipole / photons - DVec3::ONE).abs().max_element() < 0.05,
        "dipole {dipole} against photon tracing {photons}"
    );
}

/// Emission of the glowing layer over the slab, W/(m³ sr), and its thickness, m.
const GLOW: f32 = 20.0;
const LAYER: f32 = 0.02;

/// [`thick_slab`] lit only by a glowing layer 4 × 4 m, [`LAYER`] thick, 2 mm over it (index 1,
/// clear: emission ε only): no shadow ray samples a volume, so all of the slab's light
/// arrives as photons, the deposits.
fn slab_under_a_glowing_layer() -> World {
    let mut world = thick_slab(thick_medium());
    let suns: Vec<Entity> = world
        .query_filtered::<Entity, With<Light>>()
        .iter(&world)
        .collect();
    for e in suns {
        world.despawn(e);
    }
    world.spawn((
        SurfaceBundle::new(
            "glow",
            cuboid(
                Vec3::new(-2.0, 0.002, -2.0),
                Vec3::new(2.0, 0.002 + LAYER, 2.0),
                false,
            ),
            Material::Glass {
                ior: 1.0,
                absorption: Spectrum::ZERO,
            },
        ),
        Interior {
            emission: Spectrum::splat(GLOW),
            ..Default::default()
        },
    ));
    world
}

/// What the camera over [`slab_under_a_glowing_layer`] sees straight down: the layer's glow
/// ε t, its reflection in the slab F(0) ε t, and the dipole's E_t F_t R_d/(c π) with
/// E_t = ∫ ε (t/μ) F_t(μ) μ dω = 2π ε t ∫₀¹ F_t(μ) dμ (the layer's sides cut only rays
/// under 0.6° of grazing, which F_t all but stops).
fn glowing_layer_closed_form() -> f64 {
    let d = Dipole::new(&thick_medium(), N);
    let n = 100_000;
    let int_ft: f64 = (0..n)
        .map(|i| d.transmittance((i as f32 + 0.5) / n as f32) as f64)
        .sum::<f64>()
        / n as f64;
    let et = 2.0 * std::f64::consts::PI * (GLOW * LAYER) as f64 * int_ft;
    let glow = (GLOW * LAYER) as f64;
    glow * (2.0 - d.transmittance(1.0) as f64) + et * (d.total().x * d.exit_lobe(1.0)) as f64
}

#[test]
fn the_deposits_carry_the_light_photons_bring_into_the_dipole() {
    // The image's mean against the closed form, in RGB and with every path of one
    // wavelength (the deposits then convert each photon to RGB as the photon maps do).
    // Bounds from the spread over seeds 1-3 (the deposits' noise under the dipole's
    // footprint): RGB −0.8% ± 1.8%, spectral luminance −1.2% ± 2.4%; without the
    // deposits the dipole's half of the image would be missing.
    let want = glowing_layer_closed_form();
    for (spectral, tol) in [(false, 0.06), (true, 0.08)] {
        let mut world = slab_under_a_glowing_layer();
        let settings = RenderSettings {
            global_photons: 1_000_000,
            caustic_photons: 0,
            spp: if spectral { 64 } else { 4 },
            spectral_everywhere: spectral,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        assert!(world.resource::<Effects>().translucency.on);
        let got = common::luminance(mean(&film.pixels));
        println!("spectral {spectral}: {got} against the closed form {want}");
        assert!(
            (got / want - 1.0).abs() < tol,
            "spectral {spectral}: {got} against the closed form {want}"
        );
    }
}

#[test]
fn turning_the_translucency_effect_off_traces_the_volume_with_photons() {
    // `--disable-effect translucency` on a volume the dipole would take renders it as
    // `--translucency photons` does: the same image, bit for bit (the media effect turns
    // on for it, no photon deposits, no camera path reads a cloud).
    let render = |translucency, disable: bool| {
        let mut world = block_under_a_panel();
        if disable {
            world.insert_resource(photonmap::scene::effects::EffectOverrides {
                force: Vec::new(),
                disable: vec![photonmap::scene::effects::EffectName::Translucency],
            });
        }
        let settings = RenderSettings {
            global_photons: 20_000,
            caustic_photons: 5_000,
            gather_rays: 4,
            spp: 1,
            translucency,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        let effects = world.resource::<Effects>();
        assert!(!effects.translucency.on && effects.media.on, "{effects:?}");
        film.pixels.clone()
    };
    assert!(render(TranslucencyMode::Auto, true) == render(TranslucencyMode::Photons, false));
}

#[test]
fn the_dipole_leaves_out_volumes_it_cannot_model() {
    // The block of `block_under_a_panel` is the dipole's; it is not with a light inside
    // (that light starts inside it), behind an index-matched boundary (crossed like a false
    // hit), or glowing.
    let dipole_of = |change: &dyn Fn(&mut World)| {
        let mut world = block_under_a_panel();
        change(&mut world);
        let settings = RenderSettings {
            global_photons: 2_000,
            caustic_photons: 1_000,
            gather_rays: 1,
            spp: 1,
            ..RenderSettings::default()
        };
        common::render(&mut world, settings);
        let plan = world.resource::<photonmap::scene::translucency::TranslucencyPlan>();
        plan.diffusion(0).is_some()
    };
    assert!(dipole_of(&|_| {}));
    assert!(!dipole_of(&|w: &mut World| {
        w.spawn(Light::Point {
            position: Vec3::new(0.0, -0.85, 0.0),
            intensity: Spectrum::splat(1.0),
        });
    }));
    let set_block = |f: fn(&mut Material, &mut Interior)| {
        move |w: &mut World| {
            let mut q = w.query::<(&photonmap::scene::components::Label, &mut Material, &mut Interior)>();
            for (label, mut m, mut i) in q.iter_mut(w) {
                if label.0 == "block" {
                    f(&mut m, &mut i);
                }
            }
        }
    };
    assert!(!dipole_of(&set_block(|m, _| {
        if let Material::Glass { ior, .. } = m {
            *ior = 1.0;
        }
    })));
    assert!(!dipole_of(&set_block(|_, i| i.emission = Spectrum::splat(0.1))));
}

/// A slab `depth` deep (σ_s 99, σ_a 1 /m: a reduced mean free path of 1 cm; α 0.99,
/// diffusion length 5.8 cm) and 2 m wide under a boundary of index `ior`, lit by a sun
/// straight down (3 W/m²) or by a diffuse ceiling (L_e = 1, 2.4 m square, 0.3 m over it),
/// seen from above at an angle over a 0.5 m patch (13 diffusion lengths from the edges).
fn wide_slab(depth: f32, ior: f32, sun: bool) -> World {
    let mut world = World::new();
    world.spawn((
        SurfaceBundle::new(
            "slab",
            cuboid(Vec3::new(-1.0, -depth, -1.0), Vec3::new(1.0, 0.0, 1.0), false),
            Material::Glass {
                ior,
                absorption: Spectrum::splat(1.0),
            },
        ),
        Interior {
            scattering: Spectrum::splat(99.0),
            ..Default::default()
        },
    ));
    if sun {
        world.spawn(Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Spectrum::splat(SUN),
        });
    } else {
        world.spawn((
            SurfaceBundle::new(
                "ceiling",
                common::square(1.2, 0.3, false),
                Material::Diffuse {
                    albedo: Spectrum::ZERO,
                },
            ),
            photonmap::scene::components::Emissive {
                radiance: Spectrum::ONE,
                two_sided: false,
            },
        ));
    }
    world.spawn(Camera::look_at(
        Vec3::new(0.0, 0.25, -0.094),
        Vec3::ZERO,
        1.2,
        8,
        8,
    ));
    world
}

/// The mean of `render(seed)` over seeds 1..=`seeds` and its standard error.
fn seed_mean(seeds: u64, render: impl Fn(u64) -> f64) -> (f64, f64) {
    common::mean_and_se(&(1..=seeds).map(render).collect::<Vec<_>>())
}

/// The oracle's mean luminance of `world()` over 16 seeds of 4096 samples, and its
/// standard error.
fn oracle_mean(world: impl Fn() -> World) -> (f64, f64) {
    seed_mean(16, |seed| {
        common::luminance(mean(&common::path_trace(&mut world(), 4096, 100 + seed).0.pixels))
    })
}

/// Photon tracing of a [`wide_slab`] 20 mean free paths deep (0.2 m), index-matched (ior 1:
/// photons trace its inside; the dipole is for volumes behind a refracting face), at
/// 400 000 photons and default settings (16 seeds) against the unbounded oracle: within
/// 2% plus 3σ of their noise, which must itself be under 2% of the mean. The k-nearest
/// volume estimate read +5.0% (sun, 11σ) and +4.0% (ceiling, 6.6σ) here: one path's
/// collisions, a mean free path apart, were the k nearest (now the radius comes from the
/// other half of the paths), and the cut ball under the surface read the steep fluence at
/// its centroid (now linear weights).
fn deep_slab_agrees(sun: bool) {
    let (pm, pm_se) = seed_mean(16, |seed| {
        let settings = RenderSettings {
            global_photons: 400_000,
            seed,
            ..RenderSettings::default()
        };
        common::luminance(mean(
            &common::render(&mut wide_slab(0.2, 1.0, sun), settings).pixels,
        ))
    });
    let (pt, pt_se) = oracle_mean(|| wide_slab(0.2, 1.0, sun));
    let sigma = (pm_se * pm_se + pt_se * pt_se).sqrt();
    let what = if sun {
        "under a sun"
    } else {
        "under a diffuse ceiling"
    };
    eprintln!(
        "deep slab {what}: photon tracing {pm:.4} ± {pm_se:.4}, oracle {pt:.4} ± {pt_se:.4}: {:+.2}% ({:.1}σ)",
        100.0 * (pm / pt - 1.0),
        (pm - pt).abs() / sigma
    );
    assert!(
        3.0 * sigma < 0.02 * pt,
        "3σ = {:.2}% of the mean: add samples",
        300.0 * sigma / pt
    );
    assert!(
        (pm - pt).abs() < 0.02 * pt + 3.0 * sigma,
        "deep slab {what}: photon tracing {pm} against the oracle {pt}"
    );
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (30 s in release): cargo test --release --features full-tests"
)]
fn a_deep_slab_under_a_sun_agrees_with_the_oracle() {
    deep_slab_agrees(true);
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (30 s in release): cargo test --release --features full-tests"
)]
fn a_deep_slab_under_a_diffuse_ceiling_agrees_with_the_oracle() {
    deep_slab_agrees(false);
}

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (30 s in release): cargo test --release --features full-tests"
)]
fn the_dipole_agrees_with_the_oracle_from_its_thickness_boundary_on() {
    // A slab whose mean chord 4V/S = 2d/(1 + d) just passes the default dipole thickness
    // (at 20: 20.6 reduced mean free paths, 11.5 deep, 2 diffusion lengths), behind glass of index
    // 1.5 under the diffuse ceiling (the oracle cannot see a sun through smooth glass).
    // Measured (docs/accuracy.md#the-dipoles-regime): at α' 0.99 a slab loses less than 1%
    // of the half-space's light through its far face from about 9.5 reduced mean free paths
    // deep, and the dipole is 0.8% below a half-space's oracle; at a chord of 4 reduced mean
    // free paths it is 30% high. Bound: 3% (the prediction −0.6% ± 0.9%, the half-space error
    // and the slab's 0.2% thinness, with room for the dipole's larger error below α' 0.99)
    // plus 3σ of the seeds' noise (the dipole's renders vary 2% a seed: its points' 16
    // shadow rays under a large near lamp).
    let threshold = RenderSettings::default().dipole_thickness;
    // 2d/(1 + d) · σ_t' = 1.03 × the threshold, σ_t' = 100 /m.
    let chord = 1.03 * threshold / 100.0;
    let depth = chord / (2.0 - chord);
    let (dipole, dipole_se) = seed_mean(16, |seed| {
        let mut world = wide_slab(depth, N, false);
        let settings = RenderSettings {
            global_photons: 100_000,
            caustic_photons: 10_000,
            seed,
            ..RenderSettings::default()
        };
        let film = common::render(&mut world, settings);
        let translucency = &world.resource::<Effects>().translucency;
        assert!(translucency.on, "{translucency:?}");
        common::luminance(mean(&film.pixels))
    });
    let (pt, pt_se) = oracle_mean(|| wide_slab(depth, N, false));
    let sigma = (dipole_se * dipole_se + pt_se * pt_se).sqrt();
    eprintln!(
        "dipole at its boundary ({threshold} reduced mean free paths): {dipole:.4} ± {dipole_se:.4}, oracle {pt:.4} ± {pt_se:.4}: {:+.2}% ({:.1}σ)",
        100.0 * (dipole / pt - 1.0),
        (dipole - pt).abs() / sigma
    );
    // Student's t at 99.73% (what 3σ covers) for the 15 degrees of freedom of 16 seeds.
    let t = 3.6;
    assert!(
        t * sigma < 0.03 * pt,
        "{t}σ = {:.2}% of the mean: add seeds",
        100.0 * t * sigma / pt
    );
    assert!(
        (dipole - pt).abs() < 0.03 * pt + t * sigma,
        "the dipole {dipole} against the oracle {pt}"
    );
}
