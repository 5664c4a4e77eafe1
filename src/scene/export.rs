//! Writes a world built in Rust as a glTF 2.0 file (`.gltf` JSON with its `.bin` beside
//! it) that [`crate::scene::loader`] reads back to the same scene: how the project's Rust scene
//! builders ship as files for Blender and other tools (`photonmap export --scene NAME`).
//!
//! The mapping is the loader's, inverted: Lambertian → metallic 0, roughness 1,
//! `KHR_materials_specular` factor 0; mirror → metallic 1, roughness 0; glass and rough
//! glass → `KHR_materials_transmission` 1 with `KHR_materials_ior`, and their volume as
//! `KHR_materials_volume` (attenuation distance 1/max σ_t) plus the interior's
//! `extras` (`scatter_albedo`, `anisotropy`, `priority`, `volume_emission`); emission → `emissiveFactor`
//! (normalised) × `KHR_materials_emissive_strength`; punctual lights → `KHR_lights_punctual`
//! (colour × intensity in candela or lux, W/sr or W/m² times [`LUMENS_PER_WATT`]); the
//! scene's medium and the proposed settings →
//! `scenes[0].extras`; the environment → `extras.render.environment` (a map as
//! `<stem>-sky.exr` beside the file). The seed's mixed surface and glossy metal-rough materials have no
//! glTF form here and are refused by name.

use std::path::Path;

use bevy_ecs::prelude::*;
use glam::{Mat4, Vec3};
use serde_json::{Value, json};

use crate::Spectrum;
use crate::lights::environment::{Environment, EnvironmentMap};
use crate::lights::light::{LUMENS_PER_WATT, Light};
use crate::media::medium::Medium;
use crate::media::nested::Interior;
use crate::scene::components::{Camera, Emissive, Label, Material, Projection, Transform, TriangleMesh};
use crate::scene::loader::SceneDefaults;
use crate::util::error::{Error, Result};

/// Writes `world`'s surfaces, camera, lights and medium to `path` (a `.gltf`) and its
/// geometry to the `.bin` beside it, with `defaults` as the settings the file proposes.
pub fn write_gltf(world: &mut World, path: &Path, defaults: &SceneDefaults) -> Result<()> {
    let err = |reason: String| Error::scene(path, reason);
    let bin_name = path
        .with_extension("bin")
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| Error::output(path, "no file name"))?
        .to_string();
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut materials, mut nodes) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut q = world.query::<(
        Entity,
        &TriangleMesh,
        Option<&Transform>,
        &Material,
        Option<&Emissive>,
        Option<&Interior>,
        Option<&Label>,
    )>();
    let mut surfaces: Vec<_> = q.iter(world).collect();
    surfaces.sort_by_key(|s| s.0.index());
    for (_, mesh, xf, material, emissive, interior, label) in surfaces {
        let name = label.map_or("", |l| l.0.as_str());
        let mut view = |bytes: &[u8], target: u32| {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            views.push(
                json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target}),
            );
            bin.extend_from_slice(bytes);
            views.len() - 1
        };
        let floats = |v: &[Vec3]| {
            v.iter()
                .flat_map(|p| p.to_array())
                .flat_map(f32::to_le_bytes)
                .collect::<Vec<u8>>()
        };
        let (lo, hi) = mesh
            .positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), p| {
                (a.min(*p), b.max(*p))
            });
        let pv = view(&floats(&mesh.positions), 34962);
        accessors.push(
            json!({"bufferView": pv, "componentType": 5126, "count": mesh.positions.len(),
            "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}),
        );
        let mut attributes = json!({"POSITION": accessors.len() - 1});
        if mesh.normals.len() == mesh.positions.len() {
            let nv = view(&floats(&mesh.normals), 34962);
            accessors.push(
                json!({"bufferView": nv, "componentType": 5126, "count": mesh.normals.len(), "type": "VEC3"}),
            );
            attributes["NORMAL"] = json!(accessors.len() - 1);
        }
        let indices: Vec<u8> = mesh
            .indices
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let iv = view(&indices, 34963);
        accessors.push(json!({"bufferView": iv, "componentType": 5125, "count": mesh.indices.len() * 3, "type": "SCALAR"}));
        materials.push(
            material_json(name, material, emissive, interior).map_err(|r| err(format!("{name}: {r}")))?,
        );
        meshes.push(json!({"name": name, "primitives": [{"attributes": attributes,
            "indices": accessors.len() - 1, "material": materials.len() - 1}]}));
        let mut node = json!({"name": name, "mesh": meshes.len() - 1});
        if let Some(Transform(m)) = xf.filter(|t| t.0 != Mat4::IDENTITY) {
            node["matrix"] = json!(m.to_cols_array());
        }
        nodes.push(node);
    }
    let mut cams = world.query::<&Camera>();
    let camera = *cams
        .iter(world)
        .next()
        .ok_or_else(|| err("the world has no camera".into()))?;
    nodes.push(json!({"name": "camera", "camera": 0, "matrix": camera.world_from_camera.to_cols_array()}));
    let mut punctual = Vec::new();
    let mut lq = world.query::<&Light>();
    for light in lq.iter(world) {
        let (kind, c, position, direction) = match *light {
            Light::Point { position, intensity } => {
                (json!({"type": "point"}), intensity, position, Vec3::NEG_Z)
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => (
                json!({"type": "spot", "spot": {"innerConeAngle": cos_inner.acos(), "outerConeAngle": cos_outer.acos()}}),
                intensity,
                position,
                direction,
            ),
            Light::Directional {
                direction,
                irradiance,
            } => (json!({"type": "directional"}), irradiance, Vec3::ZERO, direction),
        };
        let (colour, strength) = normalised(c);
        let mut l = kind;
        l["color"] = json!(colour.to_array());
        // Candela or lux, as the extension states: exact in f64, so the loader's division
        // gives back the f32 watts.
        l["intensity"] = json!(f64::from(strength) * LUMENS_PER_WATT);
        punctual.push(l);
        // The light looks down its local −Z.
        let rot = glam::Quat::from_rotation_arc(Vec3::NEG_Z, direction.normalize());
        nodes.push(json!({"name": format!("light {}", punctual.len() - 1),
            "extensions": {"KHR_lights_punctual": {"light": punctual.len() - 1}},
            "matrix": Mat4::from_rotation_translation(rot, position).to_cols_array()}));
    }
    let mut extras = json!({"render": {"width": camera.width, "height": camera.height}});
    for (key, v) in [
        ("photons", defaults.photons),
        ("caustic_photons", defaults.caustic_photons),
        ("k", defaults.k),
        ("k_caustic", defaults.k_caustic),
    ] {
        if let Some(v) = v {
            extras["render"][key] = json!(v);
        }
    }
    if let Some(r) = defaults.max_radius {
        extras["render"]["max_radius"] = json!(r);
    }
    if let Some(m) = world.get_resource::<Medium>() {
        extras["medium"] =
            json!({"sigma_a": m.sigma_a.to_array(), "sigma_s": m.sigma_s.to_array(), "g": m.g});
    }
    if let Some(env) = world.get_resource::<Environment>() {
        extras["render"]["environment"] = environment_json(&env.0, path)?;
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "photonmap export"},
        "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
            "KHR_materials_specular", "KHR_materials_emissive_strength", "KHR_lights_punctual"],
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>(), "extras": extras}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": bin_name, "byteLength": bin.len()}],
        "cameras": [camera_json(&camera)],
    });
    if !punctual.is_empty() {
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": punctual}});
    }
    let dispersive = doc["materials"].as_array().is_some_and(|ms| {
        ms.iter()
            .any(|m| !m["extensions"]["KHR_materials_dispersion"].is_null())
    });
    if dispersive && let Some(used) = doc["extensionsUsed"].as_array_mut() {
        used.push(json!("KHR_materials_dispersion"));
    }
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Error::output(path, e))?;
    std::fs::write(path, text + "\n").map_err(|e| Error::output(path, e))?;
    let bin_path = path.with_extension("bin");
    std::fs::write(&bin_path, &bin).map_err(|e| Error::output(&bin_path, e))?;
    Ok(())
}

/// The environment as `extras.render.environment`: one colour, or its map written as a
/// 32-bit OpenEXR (ZIP) beside `path`, `<stem>-sky.exr` (radiance as stored, strength 1).
fn environment_json(env: &EnvironmentMap, path: &Path) -> Result<Value> {
    let mut out = if env.width * env.height == 1 {
        json!({"color": env.texels[0].to_array()})
    } else {
        use exr::prelude::{Encoding, Image, SpecificChannels, WritableImage};
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
        let name = format!("{stem}-sky.exr");
        let file = path.with_file_name(&name);
        let (w, texels) = (env.width as usize, env.texels.clone());
        let channels = SpecificChannels::rgb(move |p: exr::math::Vec2<usize>| {
            let t = texels[p.y() * w + p.x()];
            (t.x, t.y, t.z)
        });
        Image::from_encoded_channels((w, env.height as usize), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_file(&file)
            .map_err(|e| Error::output(&file, e.to_string()))?;
        json!({"uri": name})
    };
    out["rotation"] = json!(env.rotation.to_degrees());
    if !env.visible {
        out["visible"] = json!(false);
    }
    Ok(out)
}

/// The glTF camera of `c`: its projection and the image's aspect ratio.
fn camera_json(c: &Camera) -> Value {
    let aspect = c.width as f32 / c.height as f32;
    match c.projection {
        Projection::Perspective { yfov } => json!({"type": "perspective",
            "perspective": {"yfov": yfov, "aspectRatio": aspect, "znear": 1e-3}}),
        Projection::Orthographic { ymag } => json!({"type": "orthographic",
            "orthographic": {"xmag": ymag * aspect, "ymag": ymag, "znear": 0.0, "zfar": 1e6}}),
    }
}

/// A colour as (colour with max 1, strength).
fn normalised(c: Spectrum) -> (Spectrum, f32) {
    let m = c.max_element();
    if m > 0.0 {
        (c / m, m)
    } else {
        (Spectrum::ZERO, 0.0)
    }
}

/// The glTF material of a surface, or why it has none.
fn material_json(
    name: &str,
    m: &Material,
    emissive: Option<&Emissive>,
    interior: Option<&Interior>,
) -> std::result::Result<Value, String> {
    let pbr = |base: Spectrum, metallic: f32, roughness: f32| json!({"baseColorFactor": [base.x, base.y, base.z, 1.0], "metallicFactor": metallic, "roughnessFactor": roughness});
    let mut out = json!({"name": name});
    let transmissive = |ior: f32, absorption: Spectrum, roughness: f32| {
        let interior = interior.copied().unwrap_or_default();
        let sigma_t = absorption + interior.scattering;
        let mut ext = json!({
            "KHR_materials_transmission": {"transmissionFactor": 1.0},
            "KHR_materials_ior": {"ior": ior},
        });
        if interior.dispersion > 0.0 {
            ext["KHR_materials_dispersion"] = json!({"dispersion": interior.dispersion});
        }
        // A solid: the volume extension marks it so, whatever its mesh.
        ext["KHR_materials_volume"] = json!({"thicknessFactor": 1.0});
        if sigma_t.max_element() > 0.0 {
            let d = 1.0 / sigma_t.max_element();
            ext["KHR_materials_volume"] = json!({"thicknessFactor": 1.0, "attenuationDistance": d,
                "attenuationColor": (-sigma_t * d).map(f32::exp).to_array()});
        }
        (pbr(Spectrum::ONE, 0.0, roughness), ext, interior, sigma_t)
    };
    let (pbr_json, ext, volume) = match *m {
        Material::Diffuse { albedo } => (
            pbr(albedo, 0.0, 1.0),
            json!({"KHR_materials_specular": {"specularFactor": 0.0}}),
            None,
        ),
        Material::Mirror { reflectance } => (pbr(reflectance, 1.0, 0.0), json!({}), None),
        Material::Glass { ior, absorption } => {
            let (p, e, i, s) = transmissive(ior, absorption, 0.0);
            (p, e, Some((i, s)))
        }
        Material::RoughGlass {
            ior,
            alpha,
            absorption,
        } => {
            let (p, e, i, s) = transmissive(ior, absorption, alpha.sqrt());
            (p, e, Some((i, s)))
        }
        Material::Transmission {
            ior,
            absorption,
            transmission,
            base,
            thin,
        } => {
            let (_, mut e, i, s) = transmissive(ior, absorption, 0.0);
            e["KHR_materials_transmission"] = json!({"transmissionFactor": transmission});
            if thin {
                // A sheet: thickness 0 is glTF's thin wall.
                e["KHR_materials_volume"] = json!({"thicknessFactor": 0.0});
            }
            (pbr(base, 0.0, 0.0), e, (!thin).then_some((i, s)))
        }
        other => return Err(format!("{other:?} has no glTF form in the exporter")),
    };
    out["pbrMetallicRoughness"] = pbr_json;
    out["extensions"] = ext;
    if let Some((interior, sigma_t)) = volume {
        let rho = Spectrum::select(
            sigma_t.cmpgt(Spectrum::ZERO),
            interior.scattering / sigma_t.max(Spectrum::splat(f32::MIN_POSITIVE)),
            Spectrum::ZERO,
        );
        let extras = Interior {
            dispersion: 0.0,
            ..interior
        };
        if extras != Interior::default() {
            out["extras"] = json!({"scatter_albedo": rho.to_array(), "anisotropy": interior.g, "priority": interior.priority});
            if interior.emission.max_element() > 0.0 {
                out["extras"]["volume_emission"] = json!(interior.emission.to_array());
            }
        }
    }
    if let Some(e) = emissive.filter(|e| e.radiance.max_element() > 0.0) {
        let (colour, strength) = normalised(e.radiance);
        out["emissiveFactor"] = json!(colour.to_array());
        out["extensions"]["KHR_materials_emissive_strength"] = json!({"emissiveStrength": strength});
        if e.two_sided {
            out["doubleSided"] = json!(true);
        }
    }
    Ok(out)
}
