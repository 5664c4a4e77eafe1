//! glTF 2.0 loader: spawns the same components as the Rust builders in `scenes/`, following
//! `../shared/refs/README.md`:
//!
//! * triangles only (mode 4); POSITION required, NORMAL used as the shading normal;
//! * node hierarchies: world = parent · local (matrix or T·R·S);
//! * materials: `KHR_materials_transmission` > 0 → glass with `KHR_materials_ior` (default
//!   1.5); metallic ≥ 0.5 → mirror with reflectance baseColor; else Lambertian with albedo
//!   baseColor; emission = emissiveFactor · `KHR_materials_emissive_strength`, front side;
//! * `KHR_lights_punctual`: intensity in W/sr (point, spot) or W/m² (directional), colour
//!   times intensity, position and -Z axis from the node's world transform;
//! * the first perspective camera; image size from `scenes[0].extras.render`.
//!
//! Everything is validated here (finite positions, indices in range, ior > 0), so the
//! stages can trust the scene.

use std::path::Path;

use bevy_ecs::prelude::*;
use glam::{Mat4, Vec3};
use serde::Deserialize;

use crate::Spectrum;
use crate::error::{Error, Result};
use crate::medium::Medium;
use crate::scene::{Camera, Emissive, Label, Light, Material, Transform, TriangleMesh};

/// What the loader found, for the report.
#[derive(Clone, Debug, Default)]
pub struct LoadedScene {
    /// Mesh primitives spawned.
    pub meshes: usize,
    /// Triangles spawned.
    pub triangles: usize,
    /// Punctual lights spawned.
    pub lights: usize,
}

#[derive(Deserialize, Default)]
struct SceneExtras {
    render: Option<RenderExtras>,
    medium: Option<MediumExtras>,
}

#[derive(Deserialize)]
struct MediumExtras {
    sigma_a: [f32; 3],
    sigma_s: [f32; 3],
    #[serde(default)]
    g: f32,
}

#[derive(Deserialize)]
struct RenderExtras {
    width: u32,
    height: u32,
}

/// Loads a `.gltf` or `.glb` file into `world`.
pub fn load_gltf(path: &Path, world: &mut World) -> Result<LoadedScene> {
    let err = |reason: String| Error::scene(path, reason);
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| err(e.to_string()))?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty());
    let buffers =
        gltf::import_buffers(&gltf.document, base, gltf.blob.clone()).map_err(|e| err(e.to_string()))?;
    let doc = &gltf.document;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| err("no scene".into()))?;
    let extras: SceneExtras = match scene.extras() {
        Some(raw) => serde_json::from_str(raw.get()).map_err(|e| err(format!("scene extras: {e}")))?,
        None => SceneExtras::default(),
    };
    let (width, height) = extras.render.map(|r| (r.width, r.height)).unwrap_or((256, 256));
    if let Some(m) = extras.medium {
        let medium = Medium {
            sigma_a: m.sigma_a.into(),
            sigma_s: m.sigma_s.into(),
            g: m.g,
        };
        medium.validate().map_err(|r| err(format!("scene extras: {r}")))?;
        world.insert_resource(medium);
    }
    if width == 0 || height == 0 || width > 1 << 15 || height > 1 << 15 {
        return Err(err(format!("image size {width}x{height} out of range")));
    }

    let mut out = LoadedScene::default();
    let mut camera = None;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 1_000_000 {
            return Err(err("node hierarchy too deep or cyclic".into()));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let m = parent * local;
        if !m.is_finite() {
            return Err(err(format!("node {}: non-finite transform", node.index())));
        }
        let name = node.name().unwrap_or("").to_string();
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let (tri_mesh, material, emission) = read_primitive(&prim, &buffers).map_err(|r| {
                    err(format!(
                        "mesh {} ({}): {r}",
                        mesh.index(),
                        mesh.name().unwrap_or("")
                    ))
                })?;
                out.meshes += 1;
                out.triangles += tri_mesh.indices.len();
                let mut e = world.spawn((tri_mesh, Transform(m), material, Label(name.clone())));
                if let Some(radiance) = emission {
                    e.insert(Emissive { radiance });
                }
            }
        }
        if let (Some(cam), None) = (node.camera(), camera.as_ref())
            && let gltf::camera::Projection::Perspective(p) = cam.projection()
        {
            let yfov = p.yfov();
            if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                return Err(err(format!("camera {}: yfov {yfov} out of range", cam.index())));
            }
            let (_, rot, pos) = m.to_scale_rotation_translation();
            camera = Some(Camera {
                world_from_camera: Mat4::from_rotation_translation(rot.normalize(), pos),
                yfov,
                width,
                height,
            });
        }
        if let Some(light) = node.light() {
            let c = Spectrum::from(light.color()) * light.intensity();
            if !c.is_finite() || c.min_element() < 0.0 {
                return Err(err(format!(
                    "light {}: colour x intensity must be finite and non-negative",
                    light.index()
                )));
            }
            let position = m.transform_point3(Vec3::ZERO);
            let axis = m.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
            let l = match light.kind() {
                gltf::khr_lights_punctual::Kind::Point => Light::Point {
                    position,
                    intensity: c,
                },
                gltf::khr_lights_punctual::Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => Light::Spot {
                    position,
                    direction: axis,
                    intensity: c,
                    cos_inner: inner_cone_angle.cos(),
                    cos_outer: outer_cone_angle.cos().min(inner_cone_angle.cos() - 1e-6),
                },
                gltf::khr_lights_punctual::Kind::Directional => Light::Directional {
                    direction: axis,
                    irradiance: c,
                },
            };
            world.spawn((l, Label(name.clone())));
            out.lights += 1;
        }
        stack.extend(node.children().map(|c| (c, m)));
    }
    let camera = camera.ok_or_else(|| err("no perspective camera in the scene".into()))?;
    if out.triangles == 0 {
        return Err(err("the scene has no triangles".into()));
    }
    world.spawn(camera);
    Ok(out)
}

/// Reads one primitive: mesh, material, emitted radiance.
fn read_primitive(
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(TriangleMesh, Material, Option<Spectrum>), String> {
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!(
            "primitive mode {:?} is not supported (triangles only)",
            prim.mode()
        ));
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("no POSITION attribute")?
        .map(Vec3::from)
        .collect();
    if let Some(bad) = positions.iter().position(|p| !p.is_finite()) {
        return Err(format!("vertex {bad} has a non-finite position"));
    }
    let normals: Vec<Vec3> = match reader.read_normals() {
        Some(n) => n.map(|v| Vec3::from(v).normalize_or_zero()).collect(),
        None => Vec::new(),
    };
    let normals = if normals.len() == positions.len() {
        normals
    } else {
        Vec::new()
    };
    let flat: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(format!("{} indices is not a multiple of 3", flat.len()));
    }
    if let Some(bad) = flat.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(format!("index {bad} out of range ({} vertices)", positions.len()));
    }
    let indices = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();

    let m = prim.material();
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let color = Spectrum::new(base[0], base[1], base[2]);
    if !color.is_finite() || color.min_element() < 0.0 {
        return Err("baseColorFactor must be finite and non-negative".into());
    }
    let color = color.min(Spectrum::ONE);
    let material = if m.transmission().is_some_and(|t| t.transmission_factor() > 0.0) {
        let ior = m.ior().unwrap_or(1.5);
        if !(ior.is_finite() && ior > 0.0) {
            return Err(format!("ior {ior} must be a positive number"));
        }
        // KHR_materials_volume: Beer-Lambert σ = -ln(attenuationColor) / attenuationDistance.
        let absorption = m.volume().map_or(Spectrum::ZERO, |v| {
            let c = Spectrum::from(v.attenuation_color()).clamp(Spectrum::splat(1e-6), Spectrum::ONE);
            let dist = v.attenuation_distance();
            if dist.is_finite() && dist > 0.0 {
                -c.map(f32::ln) / dist
            } else {
                Spectrum::ZERO
            }
        });
        Material::Glass { ior, absorption }
    } else if pbr.metallic_factor() >= 0.5 {
        Material::Mirror { reflectance: color }
    } else {
        Material::Diffuse { albedo: color }
    };
    let e = Spectrum::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    if !e.is_finite() || e.min_element() < 0.0 {
        return Err("emission must be finite and non-negative".into());
    }
    let emission = (e.max_element() > 0.0).then_some(e);
    Ok((
        TriangleMesh {
            positions,
            normals,
            indices,
        },
        material,
        emission,
    ))
}
