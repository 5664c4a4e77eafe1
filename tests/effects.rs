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

/// The render stage's parts: every part is reported, they add up to the stage, and a part
/// whose effect is off costs nothing.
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
    let sum: f64 = times.gather_parts.iter().map(|(_, t)| t).sum();
    let stage = times.get("render_image").expect("render stage");
    assert!(
        (sum / stage - 1.0).abs() < 1e-6,
        "parts {sum} s vs stage {stage} s"
    );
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
