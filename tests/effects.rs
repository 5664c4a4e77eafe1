//! Effect gating: a scene gets only the photon maps and stages its light transport calls
//! for, the report says why, and the user's overrides win.

mod common;

use bevy_ecs::prelude::*;
use photonmap::effects::{EffectName, EffectOverrides, Effects};
use photonmap::kdtree::PhotonMap;
use photonmap::loader::load_gltf;
use photonmap::photon::{Caustic, Global, PhotonRays, StoredPhotons, Volume};
use photonmap::report::RenderStats;
use photonmap::scene::Material;
use photonmap::settings::RenderSettings;

fn quick() -> RenderSettings {
    RenderSettings {
        global_photons: 5000,
        caustic_photons: 5000,
        spp: 1,
        gather_rays: 1,
        ..RenderSettings::default()
    }
}

/// The default Cornell box without its two spheres: diffuse surfaces only.
fn diffuse_box() -> World {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::remove_specular(&mut world);
    common::set_resolution(&mut world, 16, 16);
    world
}

#[test]
fn diffuse_only_scene_traces_no_caustic_photons_and_allocates_no_caustic_map() {
    let mut world = diffuse_box();
    common::render(&mut world, quick());
    let effects = world.resource::<Effects>();
    assert!(!effects.caustics.on && effects.caustics.reason == "no specular material");
    assert!(effects.indirect_diffuse.on);
    assert!(world.get_resource::<PhotonRays<Caustic>>().is_none());
    assert!(world.get_resource::<StoredPhotons<Caustic>>().is_none());
    assert!(world.get_resource::<PhotonMap<Caustic>>().is_none());
    assert!(world.get_resource::<PhotonMap<Volume>>().is_none());
    let stats = world.resource::<RenderStats>();
    assert!(
        stats.emitted.iter().all(|(m, _)| m != "caustic"),
        "{:?}",
        stats.emitted
    );
    assert!(
        stats
            .effects
            .contains(&("caustics".to_string(), "off: no specular material".to_string()))
    );
}

#[test]
fn a_lone_plane_has_no_indirect_diffuse_and_traces_no_global_photons() {
    let mut world = World::new();
    world.spawn(photonmap::scene::SurfaceBundle {
        mesh: photonmap::scenes::quad([
            glam::Vec3::new(-1.0, 0.0, 1.0),
            glam::Vec3::new(1.0, 0.0, 1.0),
            glam::Vec3::new(1.0, 0.0, -1.0),
            glam::Vec3::new(-1.0, 0.0, -1.0),
        ]),
        transform: Default::default(),
        material: Material::Diffuse {
            albedo: photonmap::Spectrum::splat(0.5),
        },
        label: photonmap::scene::Label("plane".into()),
    });
    world.spawn(photonmap::scene::Light::Point {
        position: glam::Vec3::Y,
        intensity: photonmap::Spectrum::ONE,
    });
    common::render(&mut world, quick());
    let e = world.resource::<Effects>();
    assert!(!e.indirect_diffuse.on && e.indirect_diffuse.reason == "no diffuse surface sees another");
    assert!(world.get_resource::<PhotonMap<Global>>().is_none());
}

#[test]
fn disabling_an_effect_removes_its_map() {
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 16, 16);
    world.insert_resource(EffectOverrides {
        force: vec![],
        disable: vec![EffectName::Caustics],
    });
    common::render(&mut world, quick());
    assert!(world.get_resource::<PhotonMap<Caustic>>().is_none());
    assert!(world.get_resource::<PhotonMap<Global>>().is_some());
    assert_eq!(
        world.resource::<Effects>().caustics.reason,
        "disabled by --disable-effect"
    );
}

#[test]
fn effects_of_the_shared_scenes() {
    let Some(refs) = common::shared_refs() else { return };
    // (scene, caustics, media)
    for (name, caustics, media) in [
        ("cornell-diffuse", false, false),
        ("cornell-spheres", true, false),
        ("cornell-fog", true, true),
    ] {
        let mut world = World::new();
        load_gltf(&refs.join(format!("scenes/{name}.gltf")), &mut world).unwrap();
        common::set_resolution(&mut world, 4, 4);
        common::render(&mut world, quick());
        let e = world.resource::<Effects>();
        assert_eq!(
            (e.caustics.on, e.media.on, e.indirect_diffuse.on),
            (caustics, media, true),
            "{name}: {e:?}"
        );
        assert_eq!(
            world.get_resource::<PhotonMap<Caustic>>().is_some(),
            caustics,
            "{name}"
        );
        assert_eq!(
            world.get_resource::<PhotonMap<Volume>>().is_some(),
            media,
            "{name}"
        );
    }
}

#[test]
fn show_modes_render_one_map_directly() {
    use photonmap::settings::ShowMap;
    // Diffuse only: the caustic view is black except for the light seen directly.
    let mut world = diffuse_box();
    let film = common::render(
        &mut world,
        RenderSettings {
            show: Some(ShowMap::Caustic),
            ..quick()
        },
    );
    assert!(
        film.pixels
            .iter()
            .all(|p| p.max_element() == 0.0 || p.max_element() > 1.0),
        "caustic view of a diffuse box"
    );
    // With the glass sphere the caustic view lights the floor, and the global view shows
    // every wall (no direct light term, so it differs from the full render).
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 16, 16);
    let caustic = common::render(
        &mut world,
        RenderSettings {
            show: Some(ShowMap::Caustic),
            ..quick()
        },
    );
    assert!(
        caustic.pixels[12 * 16..]
            .iter()
            .any(|p| p.max_element() > 0.0 && p.max_element() < 1.0)
    );
    let mut world = World::new();
    photonmap::scenes::cornell_box(&mut world);
    common::set_resolution(&mut world, 16, 16);
    let global = common::render(
        &mut world,
        RenderSettings {
            show: Some(ShowMap::Global),
            ..quick()
        },
    );
    assert!(global.pixels.iter().filter(|p| p.max_element() > 0.0).count() > 200);
}

/// The render stage's parts: every part is reported, and a part whose effect is off costs
/// nothing.
#[test]
fn render_stage_is_split_into_timed_parts() {
    let part = |world: &World, name: &str| {
        let times = world.resource::<photonmap::report::StageTimes>();
        times
            .gather_parts
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no part {name} in {:?}", times.gather_parts))
            .1
    };
    let mut spheres = World::new();
    photonmap::scenes::cornell_box(&mut spheres);
    common::set_resolution(&mut spheres, 16, 16);
    common::render(&mut spheres, quick());
    let times = spheres.resource::<photonmap::report::StageTimes>();
    let names: Vec<&str> = times.gather_parts.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "camera_and_specular",
            "direct",
            "caustic",
            "final_gather",
            "volume",
            "filter"
        ]
    );
    // (The parts add up to the stage by construction: `PartTotals::apportion` scales them
    // to its wall time. What can be checked is whether a part's share is right, below.)
    for name in [
        "camera_and_specular",
        "direct",
        "caustic",
        "final_gather",
        "filter",
    ] {
        assert!(part(&spheres, name) > 0.0, "{name} took no time");
    }
    assert_eq!(part(&spheres, "volume"), 0.0, "no medium, yet volume time");

    let mut diffuse = diffuse_box();
    common::render(&mut diffuse, quick());
    assert_eq!(part(&diffuse, "caustic"), 0.0, "no caustic map, yet caustic time");
    assert_eq!(part(&diffuse, "filter"), 0.0);
}

/// Two parts against an independent measurement: what a part's work adds to the render
/// stage's wall time when it is switched off (same scene, seed and samples; one thread, so
/// the parts' CPU time is the stage's wall time). Gathering and shadow rays are both heavy
/// here, so charging one's time to the other fails. Medians of 9 alternating runs (the
/// other tests of this file share the cores for the first second or so).
#[test]
#[ignore = "wall-clock timing: reliable on a quiet machine only; run `cargo test --test effects -- --ignored`"]
fn final_gather_and_direct_parts_match_the_time_their_work_adds() {
    let run = |gather_rays: u32, shadow_rays: u32| {
        let mut world = diffuse_box();
        common::set_resolution(&mut world, 64, 64);
        common::render_threads(
            &mut world,
            RenderSettings {
                spp: 4,
                gather_rays,
                shadow_rays,
                ..quick()
            },
            Some(1),
        );
        let times = world.resource::<photonmap::report::StageTimes>();
        let part = |name: &str| {
            times
                .gather_parts
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("no part {name}"))
                .1
        };
        [
            times
                .get(photonmap::report::Stage::RenderImage)
                .expect("render stage"),
            part("final_gather"),
            part("direct"),
        ]
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (g, s) = (8, 32);
    let (mut full, mut no_gather, mut one_shadow) = (vec![], vec![], vec![]);
    for _ in 0..9 {
        full.push(run(g, s));
        no_gather.push(run(0, s));
        one_shadow.push(run(g, 1));
    }
    assert!(
        no_gather.iter().all(|r| r[1] == 0.0),
        "no gather rays, yet final-gather time"
    );
    let col = |runs: &[[f64; 3]], i: usize| runs.iter().map(|r| r[i]).collect::<Vec<f64>>();
    // Standard error of a median of n runs, from their median absolute deviation (robust
    // to the odd run a busy machine slows down): σ ≈ 1.4826 MAD, σ_median ≈ 1.253 σ / √n.
    let se_median = |v: Vec<f64>| {
        let m = median(v.clone());
        let mad = median(v.iter().map(|x| (x - m).abs()).collect());
        1.4826 * mad * 1.253 / (v.len() as f64).sqrt()
    };
    // A difference of two medians: 3 standard errors in quadrature, plus 2% of the full
    // stage for what switching one part off does to the others (caches, the clock's reads).
    let bound = |off: &[[f64; 3]]| {
        3.0 * (se_median(col(&full, 0)).powi(2) + se_median(col(off, 0)).powi(2)).sqrt()
            + 0.02 * median(col(&full, 0))
    };
    let added = median(col(&full, 0)) - median(col(&no_gather, 0));
    let part = median(col(&full, 1));
    eprintln!(
        "final gather: switching it off saves {added:.4} s, its part says {part:.4} s (bound {:.4})",
        bound(&no_gather)
    );
    assert!(
        (added - part).abs() < bound(&no_gather),
        "final gather: {added} s saved vs {part} s reported"
    );
    let added = median(col(&full, 0)) - median(col(&one_shadow, 0));
    let part = median(col(&full, 2)) - median(col(&one_shadow, 2));
    eprintln!(
        "direct: {s} -> 1 shadow rays saves {added:.4} s, its part says {part:.4} s (bound {:.4})",
        bound(&one_shadow)
    );
    assert!(
        (added - part).abs() < bound(&one_shadow),
        "direct: {added} s saved vs {part} s reported"
    );
}
