//! glTF 2.0 loader: spawns the same components as the Rust builders in `scenes/`, following
//! `../shared/refs/README.md`:
//!
//! * triangles only (mode 4); POSITION required, NORMAL used as the shading normal;
//! * node hierarchies: world = parent · local (matrix or T·R·S), composed in f64 and then
//!   moved to **render space**, the world translated so the camera sits at the origin
//!   (pbrt-v4's camera-world frame): a scene 15 km from the world origin keeps the f32
//!   precision of one at the origin, because only render-space coordinates reach f32;
//! * materials: glass, mirror or Lambertian, and emission (`materials`);
//! * `KHR_lights_punctual`: intensity in candela (point, spot) or lux (directional), as the
//!   extension states, divided by [`crate::lights::light::LUMENS_PER_WATT`] into W/sr and
//!   W/m² (or read as W/sr and W/m² under [`LightUnits::Radiometric`], the caller's or the
//!   file's `extras.render.light_units`); colour times intensity, position and −Z axis from
//!   the node's world transform; `range` is noted, not honoured;
//! * a perspective or orthographic camera: the first in the scene's node order, or the one
//!   [`LoadOptions::camera`] names; the image size by [`options::image_size`].
//!
//! Three steps: `checks` refuses what the gltf crate must not see (unknown required
//! extensions, accessor indices out of range, which gltf-json 1.4.1 would index
//! unchecked) and bounds every accessor; parsing reads nodes, meshes, the camera and
//! lights into plain bundles; `materials` translates glTF materials. Meshes and materials
//! are checked by `crate::scene::validate`'s rules, naming the file, and nothing is spawned
//! unless the whole file is valid (`validate_scene` checks the spawned entities again, as
//! it does any scene). Loading has no side effect beyond the world it fills.

use std::path::Path;

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, Mat4, Vec3};
use serde::Deserialize;

mod checks;
pub mod environment;
pub mod files;
mod materials;
pub mod options;

pub use checks::SUPPORTED_EXTENSIONS;
pub use options::{CameraChoice, ImageSize, LightUnits, LoadOptions};

use crate::Spectrum;
use crate::lights::light::{LUMENS_PER_WATT, Light};
use crate::materials::texture::{Image, SurfaceTextures, Textures};
use crate::media::medium::Medium;
use crate::scene::components::{
    Camera, Emissive, Interior, Label, Projection, RenderOrigin, SurfaceBundle, Transform, TriangleMesh,
    VertexAttributes,
};
use crate::scene::validate;
use crate::util::error::{Error, Result};

/// What the loader found and chose, for the report (a resource of the loaded world).
#[derive(Resource, Clone, Debug, Default, serde::Serialize)]
pub struct LoadedScene {
    /// What the file asks for that is not rendered (see [`SceneNotes`]).
    pub notes: Vec<String>,
    /// Mesh primitives spawned.
    pub meshes: usize,
    /// Triangles spawned.
    pub triangles: usize,
    /// Punctual lights spawned.
    pub lights: usize,
    /// Units the punctual lights were read in.
    pub light_units: LightUnits,
    /// Where they came from: "--light-units", "extras.render.light_units" or "default".
    pub light_units_from: &'static str,
    /// Every camera of the scene, in node order, the chosen one marked.
    pub cameras: Vec<options::CameraEntry>,
    /// The image the chosen camera makes.
    pub frame: options::Frame,
    /// How the file was read where glTF leaves it to the reader (transmission without
    /// `KHR_materials_volume`: a solid or a thin-walled sheet), one line each.
    pub decisions: Vec<String>,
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
    width: Option<u32>,
    height: Option<u32>,
    light_units: Option<LightUnits>,
    environment: Option<environment::EnvironmentExtras>,
    #[serde(flatten)]
    defaults: SceneDefaults,
}

/// Settings a scene file proposes for itself (`scenes[0].extras.render`: `photons`,
/// `caustic_photons`, `k`, `k_caustic`, `max_radius`); the command line's flags win.
#[derive(Deserialize, Default, Clone, Copy, Debug, PartialEq)]
pub struct SceneDefaults {
    /// Global photons.
    pub photons: Option<u32>,
    /// Caustic photons.
    pub caustic_photons: Option<u32>,
    /// Photons per global estimate.
    pub k: Option<u32>,
    /// Photons per caustic estimate.
    pub k_caustic: Option<u32>,
    /// Largest estimate radius, a fraction of the scene's bounding sphere radius.
    pub max_radius: Option<f32>,
}

impl SceneDefaults {
    /// Nothing proposed.
    pub const NONE: SceneDefaults = SceneDefaults {
        photons: None,
        caustic_photons: None,
        k: None,
        k_caustic: None,
        max_radius: None,
    };
}

/// The settings the scene file at `path` proposes (none if it cannot be read: the loader
/// reports that file's problems when it loads it).
pub fn scene_defaults(path: &Path) -> SceneDefaults {
    (|| {
        let json = checks::json_of(&std::fs::read(path).ok()?)?;
        let scene = json.get("scene").and_then(|s| s.as_u64()).unwrap_or(0) as usize;
        let render = json["scenes"].get(scene)?["extras"].get("render")?.clone();
        serde_json::from_value::<RenderExtras>(render)
            .ok()
            .map(|r| r.defaults)
    })()
    .unwrap_or_default()
}

/// The JSON of a `.gltf` file's bytes, or of a `.glb` file's JSON chunk (`None` if it is
/// neither).
pub fn json_chunk(bytes: &[u8]) -> Option<serde_json::Value> {
    checks::json_of(bytes)
}

/// Loads a `.gltf` or `.glb` file into `world` as it states itself
/// ([`LoadOptions::default`]).
pub fn load_gltf(path: &Path, world: &mut World) -> Result<LoadedScene> {
    load_gltf_with(path, world, &LoadOptions::default())
}

/// Loads a `.gltf` or `.glb` file into `world` with `options`: nothing is spawned unless
/// the whole file is valid.
pub fn load_gltf_with(path: &Path, world: &mut World, options: &LoadOptions) -> Result<LoadedScene> {
    let (info, scene) = parse(path, options)?;
    for (surface, emissive, textured, interior) in scene.surfaces {
        let mut e = world.spawn(surface);
        if let Some(i) = interior {
            e.insert(i);
        }
        if let Some(em) = emissive {
            e.insert(em);
        }
        if let Some((t, attributes)) = textured {
            e.insert((t, attributes));
        }
    }
    world.insert_resource(scene.textures);
    for light in scene.lights {
        world.spawn(light);
    }
    world.spawn(scene.camera);
    if let Some(m) = scene.medium {
        world.insert_resource(m);
    }
    if let Some(e) = scene.environment {
        world.insert_resource(e);
    }
    world.insert_resource(scene.origin);
    world.insert_resource(SceneNotes(info.notes.clone()));
    world.insert_resource(info.clone());
    Ok(info)
}

/// What the loaded file asks for that photonmap does not render yet (occlusion and
/// emissive textures, unmodelled extensions, animations, …), one note each: printed by
/// `photonmap render` and listed in its report.
#[derive(bevy_ecs::prelude::Resource, Clone, Debug, Default, PartialEq)]
pub struct SceneNotes(pub Vec<String>);

/// What a file describes, before anything is spawned.
/// A parsed surface: its bundle, its emission, and its textures with the vertex
/// attributes they read.
type ParsedSurface = (
    SurfaceBundle,
    Option<Emissive>,
    Option<(SurfaceTextures, VertexAttributes)>,
    Option<Interior>,
);

struct Parsed {
    surfaces: Vec<ParsedSurface>,
    textures: Textures,
    lights: Vec<(Light, Label)>,
    camera: Camera,
    medium: Option<Medium>,
    environment: Option<crate::lights::environment::Environment>,
    origin: RenderOrigin,
}

/// The loader proper: the file's scene, validated, nothing spawned.
fn parse(path: &Path, options: &LoadOptions) -> Result<(LoadedScene, Parsed)> {
    let err = |reason: String| Error::scene(path, reason);
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => err(
            "no such file (`photonmap scenes` lists the built-in scenes, `--scene NAME` renders one)".into(),
        ),
        _ => err(e.to_string()),
    })?;
    let bytes = checks::required_extensions(bytes).map_err(err)?;
    checks::indices(&bytes).map_err(err)?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| err(e.to_string()))?;
    // A bare file name's folder is the working directory.
    let base = Some(
        path.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    );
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
    let (file_size, file_units) = match &extras.render {
        Some(r) => match (r.width, r.height) {
            (Some(w), Some(h)) => (Some((w, h)), r.light_units),
            (None, None) => (None, r.light_units),
            _ => return Err(err("scene extras: render needs both width and height".into())),
        },
        None => (None, None),
    };
    // The environment: the caller's, else the file's (its uri relative to the file).
    let file_environment = extras.render.as_ref().and_then(|r| r.environment.as_ref());
    let environment = match (&options.environment, file_environment) {
        (Some(spec), _) => Some(environment::read_environment(spec).map_err(err)?),
        (None, Some(e)) => {
            let spec = e.spec(base).map_err(|r| err(format!("scene extras: {r}")))?;
            Some(environment::read_environment(&spec).map_err(err)?)
        }
        (None, None) => None,
    };
    let medium = extras.medium.map(|m| Medium {
        sigma_a: m.sigma_a.into(),
        sigma_s: m.sigma_s.into(),
        g: m.g,
    });
    if let Some(m) = &medium {
        m.validate().map_err(|r| err(format!("scene extras: {r}")))?;
    }

    // World transforms in f64, in the order the nodes are visited.
    let mut nodes: Vec<(gltf::Node, DMat4)> = Vec::new();
    let mut stack: Vec<(gltf::Node, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        if nodes.len() >= 1_000_000 {
            return Err(err("node hierarchy too deep or cyclic".into()));
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        let m = parent * local;
        if !m.is_finite() {
            return Err(err(format!("node {}: non-finite transform", node.index())));
        }
        stack.extend(node.children().map(|c| (c, m)));
        nodes.push((node, m));
    }
    // The cameras in the scene's node order (depth first, children in order), and the one
    // rendered through.
    let camera_nodes = cameras_in_node_order(&scene, nodes.len());
    let chosen = choose_camera(&camera_nodes, options.camera.as_ref()).map_err(err)?;
    // Render space: the chosen camera at the origin.
    let origin = nodes
        .iter()
        .find(|(n, _)| Some(n.index()) == chosen)
        .map_or(DVec3::ZERO, |(_, m)| m.transform_point3(DVec3::ZERO));
    let render_from_world = DMat4::from_translation(-origin);

    let json = checks::json_of(&bytes).unwrap_or_default();
    let (light_units, light_units_from) = match (options.light_units, file_units) {
        (Some(u), _) => (u, "--light-units"),
        (None, Some(u)) => (u, "extras.render.light_units"),
        (None, None) => (LightUnits::default(), "default"),
    };
    let mut out = LoadedScene {
        notes: checks::ignored_features(&json),
        light_units,
        light_units_from,
        cameras: camera_nodes
            .iter()
            .enumerate()
            .map(|(index, n)| camera_entry(index, n, Some(n.index()) == chosen))
            .collect(),
        ..LoadedScene::default()
    };
    let mut camera = None;
    let (mut surfaces, mut lights) = (Vec::new(), Vec::new());
    for (node, world_m) in nodes {
        let m: Mat4 = (render_from_world * world_m).as_mat4();
        let name = node.name().unwrap_or("").to_string();
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let (tri_mesh, translated, attributes) = read_primitive(&prim, &buffers).map_err(|r| {
                    err(format!(
                        "mesh {} ({}): {r}",
                        mesh.index(),
                        mesh.name().unwrap_or("")
                    ))
                })?;
                out.meshes += 1;
                out.triangles += tri_mesh.indices.len();
                for (list, item) in [
                    (&mut out.decisions, &translated.decision),
                    (&mut out.notes, &translated.note),
                ] {
                    if let Some(d) = item.as_ref().filter(|d| !list.contains(d)) {
                        list.push(d.clone());
                    }
                }
                let surface = SurfaceBundle {
                    mesh: tri_mesh,
                    transform: Transform(m),
                    material: translated.material,
                    label: Label(name.clone()),
                };
                let emissive = translated.emission.map(|radiance| Emissive {
                    radiance,
                    two_sided: prim.material().double_sided(),
                });
                let textures = translated.textures.map(|t| (t, attributes));
                surfaces.push((surface, emissive, textures, translated.interior));
            }
        }
        if let (Some(cam), true) = (node.camera(), Some(node.index()) == chosen) {
            let (c, frame) = read_camera(&cam, m, options.size, file_size).map_err(err)?;
            camera = Some(c);
            out.frame = frame;
        }
        if let Some(light) = node.light() {
            // The intensity as written, in f64: candela / 683 gives back the watts an
            // exporter multiplied exactly.
            let written = json["extensions"]["KHR_lights_punctual"]["lights"][light.index()]["intensity"]
                .as_f64()
                .unwrap_or(f64::from(light.intensity()));
            let intensity = match light_units {
                LightUnits::Photometric => (written / LUMENS_PER_WATT) as f32,
                LightUnits::Radiometric => written as f32,
            };
            if let Some(range) = light.range() {
                out.notes.push(format!(
                    "light {} ({name}): range {range} m not honoured (inverse-square falloff without a cut-off)",
                    light.index()
                ));
            }
            let c = Spectrum::from(light.color()) * intensity;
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
            lights.push((l, Label(name.clone())));
            out.lights += 1;
        }
    }
    let camera = camera.ok_or_else(|| err("no camera in the scene".into()))?;
    // The images textured materials read (decoded by the `image` crate: PNG, JPEG).
    let mut textures = Textures::default();
    let used: std::collections::BTreeSet<usize> = surfaces
        .iter()
        .filter_map(|s| s.2.as_ref())
        .flat_map(|(t, _)| {
            [
                t.base_color,
                t.metallic_roughness,
                t.normal.map(|n| n.0),
                t.emissive,
            ]
        })
        .flatten()
        .map(|r| r.image as usize)
        .collect();
    if !used.is_empty() {
        let mut images = vec![Image::default(); doc.images().len()];
        for image in doc.images().filter(|i| used.contains(&i.index())) {
            let data = gltf::image::Data::from_source(image.source(), base, &buffers)
                .map_err(|e| err(format!("image {}: {e}", image.index())))?;
            images[image.index()] = image_of(data);
        }
        textures.0 = std::sync::Arc::new(images);
    }
    if out.triangles == 0 {
        return Err(err("the scene has no triangles".into()));
    }
    Ok((
        out,
        Parsed {
            surfaces,
            textures,
            lights,
            camera,
            medium,
            environment,
            origin: RenderOrigin(origin),
        },
    ))
}

/// The camera nodes of `scene` in its node order: depth first, each node before its
/// children, children in the order the file lists them (at most `limit` nodes visited).
fn cameras_in_node_order<'a>(scene: &gltf::Scene<'a>, limit: usize) -> Vec<gltf::Node<'a>> {
    let (mut out, mut visited) = (Vec::new(), 0);
    let mut stack: Vec<gltf::Node> = scene.nodes().collect();
    stack.reverse();
    while let Some(node) = stack.pop() {
        visited += 1;
        if visited > limit {
            break;
        }
        if node.camera().is_some() {
            out.push(node.clone());
        }
        let first = stack.len();
        stack.extend(node.children());
        stack[first..].reverse();
    }
    out
}

/// The node index of the camera `choice` picks among `cameras` (the first without a
/// choice; `None` for a scene without cameras, which the loader refuses later), or why
/// there is none.
fn choose_camera(
    cameras: &[gltf::Node],
    choice: Option<&CameraChoice>,
) -> std::result::Result<Option<usize>, String> {
    let names = || {
        cameras
            .iter()
            .enumerate()
            .map(|(i, n)| format!("{i}: {}", camera_name(n)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match choice {
        None => Ok(cameras.first().map(|n| n.index())),
        Some(CameraChoice::Index(i)) => cameras.get(*i).map(|n| Some(n.index())).ok_or_else(|| {
            format!(
                "--camera {i}: the scene has {} cameras ({})",
                cameras.len(),
                names()
            )
        }),
        Some(CameraChoice::Name(name)) => cameras
            .iter()
            .find(|n| n.name() == Some(name.as_str()))
            .or_else(|| {
                cameras
                    .iter()
                    .find(|n| n.camera().and_then(|c| c.name()) == Some(name.as_str()))
            })
            .map(|n| Some(n.index()))
            .ok_or_else(|| format!("--camera {name}: no camera of that name ({})", names())),
    }
}

/// A camera node's name: the node's, else its camera's, else "camera N".
fn camera_name(n: &gltf::Node) -> String {
    n.name()
        .or_else(|| n.camera().and_then(|c| c.name()))
        .map_or_else(|| format!("camera {}", n.index()), str::to_string)
}

/// The camera's own aspect ratio, if it states one: `aspectRatio`, or `xmag / ymag`.
fn stated_aspect(cam: &gltf::Camera) -> Option<f32> {
    let a = match cam.projection() {
        gltf::camera::Projection::Perspective(p) => p.aspect_ratio()?,
        gltf::camera::Projection::Orthographic(o) => o.xmag() / o.ymag(),
    };
    (a.is_finite() && a > 0.0).then_some(a)
}

/// The report's entry for camera node `n`, the `index`-th in node order.
fn camera_entry(index: usize, n: &gltf::Node, chosen: bool) -> options::CameraEntry {
    let cam = n.camera().expect("a camera node");
    options::CameraEntry {
        index,
        name: camera_name(n),
        projection: match cam.projection() {
            gltf::camera::Projection::Perspective(_) => "perspective",
            gltf::camera::Projection::Orthographic(_) => "orthographic",
        },
        aspect_ratio: stated_aspect(&cam),
        chosen,
    }
}

/// The chosen camera at render-space transform `m` with the image size the caller, the
/// file (`file_size`) or the default gives it, and the frame it makes.
fn read_camera(
    cam: &gltf::Camera,
    m: Mat4,
    size: Option<ImageSize>,
    file_size: Option<(u32, u32)>,
) -> std::result::Result<(Camera, options::Frame), String> {
    let aspect = stated_aspect(cam);
    let (projection, vertical) = match cam.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let yfov = p.yfov();
            (
                Projection::Perspective { yfov },
                format!("yfov {:.2}°", yfov.to_degrees()),
            )
        }
        gltf::camera::Projection::Orthographic(o) => {
            let ymag = o.ymag().abs();
            (Projection::Orthographic { ymag }, format!("ymag {ymag} m"))
        }
    };
    let (width, height, size_from) = options::image_size(size, file_size, aspect);
    let (_, rot, pos) = m.to_scale_rotation_translation();
    let camera = Camera {
        world_from_camera: Mat4::from_rotation_translation(rot.normalize(), pos),
        projection,
        width,
        height,
    };
    validate::camera(&camera).map_err(|r| format!("camera {}: {r}", cam.index()))?;
    let frame = options::Frame {
        width,
        height,
        size_from,
        horizontal_fov_degrees: camera.horizontal_fov().map(f32::to_degrees),
        note: options::aspect_note(width, height, aspect, &vertical),
    };
    Ok((camera, frame))
}

/// Whether `mesh` encloses a volume: every edge, its vertices welded by position, shared
/// by exactly two triangles.
fn is_closed(mesh: &TriangleMesh) -> bool {
    let key = |i: u32| mesh.positions[i as usize].to_array().map(f32::to_bits);
    let mut edges: std::collections::HashMap<([u32; 3], [u32; 3]), u32> = std::collections::HashMap::new();
    for t in &mesh.indices {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (key(a), key(b));
            *edges.entry(if a < b { (a, b) } else { (b, a) }).or_default() += 1;
        }
    }
    !edges.is_empty() && edges.values().all(|&n| n == 2)
}

/// A decoded glTF image as 16-bit RGBA (8-bit channels widened exactly, 16-bit ones kept,
/// float ones clamped to [0, 1]; a missing alpha is opaque).
fn image_of(d: gltf::image::Data) -> Image {
    use gltf::image::Format;
    let (channels, bytes) = match d.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let value = |c: &[u8]| -> u16 {
        match bytes {
            1 => crate::materials::texture::code16(c[0]),
            2 => u16::from_le_bytes([c[0], c[1]]),
            _ => (f32::from_le_bytes([c[0], c[1], c[2], c[3]]).clamp(0.0, 1.0) * 65535.0).round() as u16,
        }
    };
    let texels = d
        .pixels
        .chunks_exact(channels * bytes)
        .map(|px| {
            let c: Vec<u16> = px.chunks_exact(bytes).map(value).collect();
            match channels {
                1 => [c[0], c[0], c[0], u16::MAX],
                2 => [c[0], c[0], c[0], c[1]],
                3 => [c[0], c[1], c[2], u16::MAX],
                _ => [c[0], c[1], c[2], c[3]],
            }
        })
        .collect();
    Image {
        width: d.width,
        height: d.height,
        texels,
    }
}

/// Reads one primitive: mesh, material, its texture coordinates and vertex colours.
fn read_primitive(
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(TriangleMesh, materials::Translated, VertexAttributes), String> {
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!(
            "primitive mode {:?} is not supported (triangles only)",
            prim.mode()
        ));
    }
    let pos_acc = prim
        .get(&gltf::Semantic::Positions)
        .ok_or("no POSITION attribute")?;
    use gltf::accessor::{DataType, Dimensions};
    let vec3 = |a: &gltf::Accessor, what: &str| {
        if a.dimensions() == Dimensions::Vec3 && a.data_type() == DataType::F32 {
            checks::accessor(a, buffers)
        } else {
            Err(format!("{what} accessor {} must be float VEC3", a.index()))
        }
    };
    vec3(&pos_acc, "POSITION")?;
    if let Some(n) = prim.get(&gltf::Semantic::Normals) {
        vec3(&n, "NORMAL")?;
    }
    if let Some(i) = prim.indices() {
        if i.dimensions() != Dimensions::Scalar
            || !matches!(i.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
        {
            return Err(format!(
                "index accessor {} must be an unsigned integer SCALAR",
                i.index()
            ));
        }
        checks::accessor(&i, buffers)?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("no POSITION attribute")?
        .map(Vec3::from)
        .collect();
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
    let indices = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();

    let mesh = TriangleMesh {
        positions,
        normals,
        indices,
    };
    validate::mesh(&mesh)?;
    let n = mesh.positions.len();
    let uv = |set: u32| -> Vec<glam::Vec2> {
        reader
            .read_tex_coords(set)
            .map(|t| t.into_f32().map(glam::Vec2::from).collect::<Vec<_>>())
            .filter(|t| t.len() == n)
            .unwrap_or_default()
    };
    let colors: Vec<glam::Vec4> = reader
        .read_colors(0)
        .map(|c| c.into_rgba_f32().map(glam::Vec4::from).collect::<Vec<_>>())
        .filter(|c| c.len() == n)
        .unwrap_or_default();
    let attributes = VertexAttributes {
        uv: [uv(0), uv(1)],
        colors,
    };
    let translated = materials::translate(&prim.material(), !attributes.colors.is_empty(), || {
        is_closed(&mesh)
    })?;
    Ok((mesh, translated, attributes))
}
