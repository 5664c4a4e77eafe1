//! Effect gating: a scene gets only the photon maps and stages its light transport calls
//! for, the report says why, and the user's overrides win.

mod common;
#[path = "common/gltf.rs"]
mod gltf_writer;

use bevy_ecs::prelude::*;
use photonmap::photon::kdtree::PhotonMap;
use photonmap::photon::store::{Caustic, Global, PhotonRays, StoredPhotons, Volume};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::Material;
use photonmap::scene::effects::{EffectName, EffectOverrides, Effects};
use photonmap::scene::loader::load_gltf;
use photonmap::util::report::RenderStats;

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
    world.spawn(photonmap::scene::components::SurfaceBundle {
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
        label: photonmap::scene::components::Label("plane".into()),
    });
    world.spawn(photonmap::lights::light::Light::Point {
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
    use photonmap::render::camera_path::ShowMap;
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

/// The render stage's systems: each reports its own time, and a system whose effect is off
/// does not run (no entry in the report).
#[test]
fn render_stage_systems_report_their_time_and_skip_what_is_off() {
    // The render stage's entries: those of the tile schedule's sets, sorted by name.
    let names = |world: &World| -> Vec<String> {
        use bevy_ecs::schedule::SystemSet;
        use photonmap::pipeline::sets::TileSet;
        let tile_sets = [TileSet::TraceCameraPaths, TileSet::Shade, TileSet::Composite].map(|s| s.intern());
        let times = world.resource::<photonmap::util::report::StageTimes>();
        let mut names: Vec<String> = times
            .stages
            .iter()
            .zip(&times.keys)
            .filter(|(_, k)| tile_sets.contains(&k.set))
            .map(|((n, _), _)| n.clone())
            .collect();
        names.sort();
        names
    };
    let mut spheres = World::new();
    photonmap::scenes::cornell_box(&mut spheres);
    common::set_resolution(&mut spheres, 16, 16);
    common::render(&mut spheres, quick());
    assert_eq!(
        names(&spheres),
        [
            "caustic_radiance<Filter>",
            "composite",
            "direct_light",
            "final_gather",
            "trace_camera_paths",
        ],
        "no medium: no march"
    );
    let times = spheres.resource::<photonmap::util::report::StageTimes>();
    for stage in ["direct_light", "caustic_radiance<Filter>", "final_gather"] {
        let t = times.named(stage).expect("ran");
        assert!(t > 0.0, "{stage} took no time");
    }

    let mut diffuse = diffuse_box();
    common::render(&mut diffuse, quick());
    assert!(
        !names(&diffuse).iter().any(|n| n.starts_with("caustic_radiance")),
        "no caustic map, yet the caustic estimate ran: {:?}",
        names(&diffuse)
    );
}

/// `--force-effect media` on a scene without a medium: the march has nothing to do and
/// the render is the same as without the override (it once required the medium).
#[test]
fn forcing_media_without_a_medium_changes_nothing() {
    let render = |force: Vec<EffectName>| {
        let mut world = World::new();
        photonmap::scenes::cornell_box(&mut world);
        common::set_resolution(&mut world, 8, 8);
        world.insert_resource(EffectOverrides {
            force,
            disable: vec![],
        });
        common::render(&mut world, quick())
    };
    let forced = render(vec![EffectName::Media]);
    let plain = render(vec![]);
    assert!(plain.mean().max_element() > 0.0);
    assert_eq!(forced.pixels, plain.pixels);
}

/// Loads the glTF JSON `v` (written to a temporary folder named after `name`) into a new
/// world.
fn load_json(v: &serde_json::Value, name: &str) -> World {
    let dir = std::env::temp_dir().join(format!("photonmap-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec(v).unwrap()).unwrap();
    let mut world = World::new();
    load_gltf(&path, &mut world).expect("loads");
    std::fs::remove_dir_all(&dir).ok();
    world
}

/// Smooth glTF metallic between 0 and 1 is the seed's mixed surface (diffuse (1 − m)
/// baseColor, mirror m baseColor), and its mirror part turns the caustic map on.
#[test]
fn partly_metallic_gltf_is_a_mixed_surface_with_caustics() {
    let mut v = gltf_writer::scene(None);
    v["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = serde_json::json!(0.3);
    v["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"] = serde_json::json!(0.0);
    let mut world = load_json(&v, "mixed");
    let materials: Vec<Material> = world.query::<&Material>().iter(&world).copied().collect();
    let want = Material::Mixed {
        diffuse: photonmap::Spectrum::splat(0.5 * 0.7),
        specular: photonmap::Spectrum::splat(0.5 * 0.3),
    };
    assert!(
        materials.iter().any(|m| match (m, &want) {
            (
                Material::Mixed { diffuse, specular },
                Material::Mixed {
                    diffuse: d,
                    specular: s,
                },
            ) => (*diffuse - *d).abs().max_element() < 1e-6 && (*specular - *s).abs().max_element() < 1e-6,
            _ => false,
        }),
        "{materials:?}"
    );
    common::render(&mut world, quick());
    assert!(world.resource::<Effects>().caustics.on);
}

/// Rough glTF materials load as glossy ones: the metallic-roughness BRDF with α =
/// roughness², `KHR_materials_specular` and `KHR_materials_ior` folded into the dielectric
/// layer's F0 = min(((η − 1)/(η + 1))² · specularColor, 1) · specular and F90 = specular;
/// rough transmission as rough glass; metallic 0 with specularFactor 0 stays Lambertian.
#[test]
fn rough_gltf_materials_load_as_glossy() {
    let load = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = gltf_writer::scene(None);
        edit(&mut v["materials"][0]);
        let mut world = load_json(&v, "rough");
        let materials: Vec<Material> = world.query::<&Material>().iter(&world).copied().collect();
        materials
    };
    let plastic = load(&|m| {
        m["pbrMetallicRoughness"]["metallicFactor"] = serde_json::json!(0.25);
        m["pbrMetallicRoughness"]["roughnessFactor"] = serde_json::json!(0.5);
        m["extensions"] = serde_json::json!({
            "KHR_materials_specular": {"specularFactor": 0.5, "specularColorFactor": [1.0, 0.5, 0.25]},
            "KHR_materials_ior": {"ior": 2.0}
        });
    });
    let f0 = (1.0f32 / 3.0).powi(2) * 0.5;
    assert!(
        plastic.iter().any(|m| matches!(m, Material::Rough(b)
            if (b.alpha - 0.25).abs() < 1e-6 && b.metallic == 0.25 && b.f90 == 0.5
                && (b.f0 - photonmap::Spectrum::new(f0, 0.5 * f0, 0.25 * f0)).abs().max_element() < 1e-6)),
        "{plastic:?}"
    );
    let frosted = load(&|m| {
        m["pbrMetallicRoughness"]["roughnessFactor"] = serde_json::json!(0.3);
        m["extensions"] = serde_json::json!({"KHR_materials_transmission": {"transmissionFactor": 1.0}});
    });
    assert!(
        frosted
            .iter()
            .any(|m| matches!(m, Material::RoughGlass { ior, alpha, .. }
            if *ior == 1.5 && (alpha - 0.09).abs() < 1e-6)),
        "{frosted:?}"
    );
    let matte = load(&|m| {
        m["pbrMetallicRoughness"]["metallicFactor"] = serde_json::json!(0.0);
        m["extensions"] = serde_json::json!({"KHR_materials_specular": {"specularFactor": 0.0}});
    });
    assert!(matte.iter().all(|m| !m.is_glossy()), "{matte:?}");
}

/// What a file asks for that is not rendered is noted, not dropped silently: an occlusion
/// texture, alpha blending, a nearly smooth metal rendered smooth, an extension used but
/// not implemented, and the smooth dielectric specular layer glTF has by default; the
/// shared scenes (specularFactor 0, smooth metal and glass, no textures) have no note.
#[test]
fn unrendered_gltf_features_are_noted() {
    use photonmap::scene::loader::SceneNotes;
    let mut v = gltf_writer::scene(None);
    v["extensionsUsed"] = serde_json::json!(["KHR_materials_clearcoat"]);
    v["textures"] = serde_json::json!([{"source": 0}]);
    v["images"] = serde_json::json!([{"uri": "albedo.png"}]);
    let m = &mut v["materials"][0];
    m["occlusionTexture"] = serde_json::json!({"index": 0});
    m["alphaMode"] = serde_json::json!("BLEND");
    m["pbrMetallicRoughness"]["metallicFactor"] = serde_json::json!(0.5);
    m["pbrMetallicRoughness"]["roughnessFactor"] = serde_json::json!(0.01);
    let world = load_json(&v, "notes");
    let notes = world.resource::<SceneNotes>().0.join("\n");
    for want in [
        "KHR_materials_clearcoat",
        "occlusionTexture",
        "alphaMode BLEND",
        "roughnessFactor 0.01",
        "specular layer",
    ] {
        assert!(notes.contains(want), "no note of {want} in:\n{notes}");
    }
    let Some(refs) = common::shared_refs() else {
        return;
    };
    for name in ["cornell-diffuse", "cornell-spheres", "cornell-fog"] {
        let mut world = World::new();
        load_gltf(&refs.join(format!("scenes/{name}.gltf")), &mut world).unwrap();
        assert_eq!(world.resource::<SceneNotes>().0, Vec::<String>::new(), "{name}");
    }
}

/// The medium's light on visible points is read from the global map's `MEDIUM_LAST`
/// photons: in an absorbing medium no photon scatters, so none is flagged and the search
/// is skipped at every visible point (the counters say so), while a scattering fog runs it
/// at every one.
#[test]
fn an_estimate_whose_class_has_no_photon_is_skipped_and_counted() {
    let searches = |sigma_s: f32| {
        let mut world = diffuse_box();
        world.insert_resource(photonmap::media::medium::Medium {
            sigma_a: photonmap::Spectrum::splat(0.2),
            sigma_s: photonmap::Spectrum::splat(sigma_s),
            g: 0.0,
        });
        common::render(&mut world, quick());
        assert!(world.resource::<Effects>().media.on);
        let stats = world.resource::<photonmap::util::report::RenderStats>();
        // One camera tile: the world still holds all its visible points.
        let points = world
            .resource::<photonmap::render::visible::VisiblePoints>()
            .len();
        assert!(points > 200);
        let (_, run, skipped) = stats
            .searches
            .iter()
            .find(|s| s.0 == "medium_last_irradiance")
            .cloned()
            .expect("counted");
        (run, skipped, points)
    };
    let (run, skipped, points) = searches(0.0);
    assert_eq!(
        (run, skipped),
        (0, points as u64),
        "absorbing only: every search skipped"
    );
    let (run, skipped, points) = searches(0.3);
    assert_eq!(
        (run, skipped),
        (points as u64, 0),
        "a scattering fog: every search run"
    );
}
