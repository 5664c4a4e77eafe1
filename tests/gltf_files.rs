//! A user's own glTF file renders as it states itself: punctual lamps in candela and lux
//! (`KHR_lights_punctual`) against their closed forms, the spot's cone edge and falloff, the
//! camera's frame (aspect ratio, orthographic views, the camera chosen).

mod common;
#[path = "common/gltf.rs"]
mod gltf_writer;

use bevy_ecs::prelude::*;
use glam::DVec3;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::loader::{
    CameraChoice, ImageSize, LightUnits, LoadOptions, LoadedScene, load_gltf_with,
};
use serde_json::{Value, json};

/// Lambertian albedo of the floor.
const RHO: f64 = 0.5;
/// Lumens per watt of the photometric units.
const LM_PER_W: f64 = 683.0;

/// A buffer of `quads` (four positions each, two CCW triangles) as a base64 URI, with
/// accessors and views appended to `doc`; returns the mesh indices.
fn add_quads(doc: &mut Value, quads: &[([[f32; 3]; 4], usize)]) -> Vec<usize> {
    let mut buf = Vec::new();
    let mut meshes = Vec::new();
    for (quad, material) in quads {
        let at = buf.len();
        for p in quad {
            for c in p {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        for i in [0u32, 1, 2, 0, 2, 3] {
            buf.extend_from_slice(&i.to_le_bytes());
        }
        let lo: Vec<f32> = (0..3)
            .map(|a| quad.iter().map(|p| p[a]).fold(f32::INFINITY, f32::min))
            .collect();
        let hi: Vec<f32> = (0..3)
            .map(|a| quad.iter().map(|p| p[a]).fold(f32::NEG_INFINITY, f32::max))
            .collect();
        let views = doc["bufferViews"].as_array_mut().unwrap();
        views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": 48}));
        views.push(json!({"buffer": 0, "byteOffset": at + 48, "byteLength": 24}));
        let v = views.len();
        let accessors = doc["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": v - 2, "componentType": 5126, "count": 4, "type": "VEC3", "min": lo, "max": hi}));
        accessors.push(json!({"bufferView": v - 1, "componentType": 5125, "count": 6, "type": "SCALAR"}));
        let a = accessors.len();
        let m = doc["meshes"].as_array_mut().unwrap();
        m.push(json!({"primitives": [{"attributes": {"POSITION": a - 2}, "indices": a - 1, "material": material}]}));
        meshes.push(m.len() - 1);
    }
    doc["buffers"] = json!([{"byteLength": buf.len(),
        "uri": format!("data:application/octet-stream;base64,{}", gltf_writer::base64(&buf))}]);
    meshes
}

/// A Lambertian material of albedo `rho` (glTF: metallic 0, roughness 1, specular 0).
fn lambertian(rho: f64) -> Value {
    json!({"pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1.0], "metallicFactor": 0.0,
        "roughnessFactor": 1.0}, "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}})
}

/// Half-size of the floor and of the orthographic view, m.
const FLOOR: f32 = 4.0;
const VIEW: f32 = 1.0;
/// Image side, pixels.
const SIDE: u32 = 16;

/// A floor of albedo [`RHO`] at y = 0 (2·FLOOR wide, facing +Y) seen straight down by an
/// orthographic camera 3 m up whose view is 2·VIEW m across ([`SIDE`]² pixels; image up is
/// world −Z), lit by `light` at node `light_node` (its KHR_lights_punctual entry).
fn floor_scene(light: Value, light_node: Value) -> Value {
    let s = FLOOR;
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2], "extras": {"render": {"width": SIDE, "height": SIDE}}}],
        "cameras": [{"type": "orthographic", "orthographic": {"xmag": VIEW, "ymag": VIEW, "znear": 0.0, "zfar": 100.0}}],
        "materials": [lambertian(RHO)],
        "meshes": [], "accessors": [], "bufferViews": [],
        "extensions": {"KHR_lights_punctual": {"lights": [light]}},
    });
    add_quads(
        &mut doc,
        &[([[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s], [s, 0.0, -s]], 0)],
    );
    let mut lamp = light_node;
    lamp["extensions"] = json!({"KHR_lights_punctual": {"light": 0}});
    let down = std::f32::consts::FRAC_1_SQRT_2;
    doc["nodes"] = json!([
        {"mesh": 0},
        {"camera": 0, "translation": [0.0, 3.0, 0.0], "rotation": [-down, 0.0, 0.0, down]},
        lamp,
    ]);
    doc
}

/// Writes `doc` to a temporary file named `name` and loads it with `options`, returning
/// the world and what the loader chose.
fn load(doc: &Value, name: &str, options: &LoadOptions) -> (World, LoadedScene) {
    let dir = std::env::temp_dir().join(format!("photonmap-gltf-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec(doc).unwrap()).unwrap();
    let mut world = World::new();
    let info = load_gltf_with(&path, &mut world, options).expect("loads");
    (world, info)
}

/// The floor point (x, z) that image position (u, v) (pixels) of the orthographic camera
/// sees.
fn floor_point(u: f64, v: f64) -> (f64, f64) {
    let side = SIDE as f64;
    let x = (2.0 * u / side - 1.0) * VIEW as f64;
    let z = -(1.0 - 2.0 * v / side) * VIEW as f64;
    (x, z)
}

/// Settings with direct light alone mattering: a floor under a lamp sees nothing else, so
/// its radiance is ρ/π · E exactly (no photons needed beyond a few).
fn settings() -> RenderSettings {
    RenderSettings {
        global_photons: 2_000,
        caustic_photons: 0,
        spp: 64,
        gather_rays: 4,
        ..RenderSettings::default()
    }
}

/// Asserts each pixel whose footprint `expected` reports as defined (it returns the mean of
/// its closed form over the footprint, or `None` to skip the pixel) within `tol` relative
/// plus [`ABS`]; returns how many pixels were scored.
fn assert_pixels(
    film: &photonmap::render::film::Film,
    tol: f64,
    mut expected: impl FnMut(u32, u32) -> Option<f64>,
) -> usize {
    let mut scored = 0;
    for y in 0..film.height {
        for x in 0..film.width {
            let Some(want) = expected(x, y) else { continue };
            let got = film.pixels[(y * film.width + x) as usize].as_dvec3();
            for c in got.to_array() {
                let err = (c - want).abs();
                assert!(
                    err <= tol * want + ABS,
                    "pixel ({x}, {y}): {c} W/(m² sr), closed form {want} (error {err:.2e})"
                );
            }
            scored += 1;
        }
    }
    scored
}

/// The mean of `f` over pixel (x, y)'s footprint on the floor (an 8 x 8 grid: the closed
/// forms curve over a pixel by a few 1e-4).
fn footprint_mean(x: u32, y: u32, f: impl Fn(f64, f64) -> f64) -> f64 {
    let n = 8;
    let mut sum = 0.0;
    for j in 0..n {
        for i in 0..n {
            let (px, pz) = floor_point(
                x as f64 + (i as f64 + 0.5) / n as f64,
                y as f64 + (j as f64 + 0.5) / n as f64,
            );
            sum += f(px, pz);
        }
    }
    sum / (n * n) as f64
}

/// The pixel error the test allows: the closed form is the footprint's mean, so what is
/// left is the 64 stratified samples' error over a footprint on which E varies by up to
/// 15% (in the spot's falloff band; at 16 samples it reached 0.85% there, at 1024 it is
/// below 0.2%), and f32 rounding.
const TOL: f64 = 2e-3;
/// Plus this, W/(m² sr): 0.14% of the brightest floor pixel of the lamps' tests
/// (ρ/π · 1 W/sr / (1.5 m)² = 0.071), for pixels at a spot's outer edge, where the falloff
/// t² rises from 0 within the footprint and 16 samples resolve it to about that.
const ABS: f64 = 1e-4;

#[test]
fn a_point_lamp_in_candela_lights_the_floor_as_its_closed_form() {
    // I = 2 W/sr, written as 2·683 cd, 1.5 m above the floor: E = I cos θ / d² = I h / d³.
    let (i, h) = (2.0, 1.5);
    let doc = floor_scene(
        json!({"type": "point", "intensity": i * LM_PER_W}),
        json!({"translation": [0.0, h, 0.0]}),
    );
    let (mut world, info) = load(&doc, "point", &LoadOptions::default());
    assert_eq!(
        (info.light_units, info.light_units_from),
        (LightUnits::Photometric, "default")
    );
    let film = common::render(&mut world, settings());
    let e = |x: f64, z: f64| i * h / (x * x + z * z + h * h).powf(1.5);
    let n = assert_pixels(&film, TOL, |x, y| {
        Some(RHO / std::f64::consts::PI * footprint_mean(x, y, e))
    });
    assert_eq!(n, (SIDE * SIDE) as usize);

    // The same file with raw W/sr, marked radiometric by the file or by the caller, renders
    // the same image.
    let mut raw = doc.clone();
    raw["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = json!(i);
    raw["scenes"][0]["extras"]["render"]["light_units"] = json!("radiometric");
    let (mut world, info) = load(&raw, "point-raw", &LoadOptions::default());
    assert_eq!(info.light_units_from, "extras.render.light_units");
    assert_eq!(common::render(&mut world, settings()).pixels, film.pixels);
    raw["scenes"][0]["extras"]["render"]
        .as_object_mut()
        .unwrap()
        .remove("light_units");
    let radiometric = LoadOptions {
        light_units: Some(LightUnits::Radiometric),
        ..LoadOptions::default()
    };
    let (mut world, info) = load(&raw, "point-flag", &radiometric);
    assert_eq!(info.light_units_from, "--light-units");
    assert_eq!(common::render(&mut world, settings()).pixels, film.pixels);
}

#[test]
fn a_sun_in_lux_gives_the_floor_s_cos_theta() {
    // S = 3 W/m² (3·683 lx), the node turned −30° about X: the light travels along
    // R·(0, 0, −1) = (0, −sin 30°, −cos 30°), 60° from the vertical, so E = S cos 60°.
    let (s, tilt) = (3.0, -std::f64::consts::FRAC_PI_6);
    let half = 0.5 * tilt;
    let doc = floor_scene(
        json!({"type": "directional", "intensity": s * LM_PER_W, "color": [1.0, 1.0, 1.0]}),
        json!({"rotation": [half.sin(), 0.0, 0.0, half.cos()]}),
    );
    let (mut world, _) = load(&doc, "sun", &LoadOptions::default());
    let film = common::render(&mut world, settings());
    let d = glam::DQuat::from_rotation_x(tilt) * DVec3::NEG_Z;
    assert!((-d.y - 0.5).abs() < 1e-12);
    let want = RHO / std::f64::consts::PI * s * (-d.y);
    assert_pixels(&film, TOL, |_, _| Some(want));
}

/// A spot 1.5 m above the floor pointing straight down with the given cone angles, in
/// candela (1 W/sr on the axis); returns the render and the closed form of E at (x, z).
fn spot(inner: f64, outer: f64, name: &str) -> (photonmap::render::film::Film, impl Fn(f64, f64) -> f64) {
    let (i, h) = (1.0, 1.5);
    let down = std::f64::consts::FRAC_1_SQRT_2;
    let doc = floor_scene(
        json!({"type": "spot", "intensity": i * LM_PER_W, "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}),
        json!({"translation": [0.0, h, 0.0], "rotation": [-down, 0.0, 0.0, down]}),
    );
    let (mut world, _) = load(&doc, name, &LoadOptions::default());
    let film = common::render(&mut world, settings());
    // KHR_lights_punctual's reference falloff: t = (cos θ − cos outer)/(cos inner − cos
    // outer), clamped to [0, 1], squared.
    let (ci, co) = (inner.cos(), outer.cos());
    let e = move |x: f64, z: f64| {
        let d2 = x * x + z * z + h * h;
        let cos = h / d2.sqrt();
        let t = ((cos - co) / (ci - co).max(1e-3)).clamp(0.0, 1.0);
        i * cos / d2 * t * t
    };
    (film, e)
}

#[test]
fn a_spot_whose_cones_are_equal_has_a_hard_edge() {
    // Blender writes innerConeAngle == outerConeAngle for a blend of 0. At 25° and 1.5 m
    // the edge is a circle of radius 0.70 m inside the 2 m view: pixels wholly inside get
    // the point lamp's E, pixels wholly outside nothing; those the edge crosses are skipped.
    let a = 25f64.to_radians();
    let (film, _) = spot(a, a, "spot-hard");
    let (i, h) = (1.0, 1.5);
    let (mut inside, mut outside) = (0, 0);
    let scored = assert_pixels(&film, TOL, |x, y| {
        let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
            .map(|(du, dv)| floor_point(x as f64 + du, y as f64 + dv))
            .map(|(px, pz)| (px * px + pz * pz).sqrt() < h * a.tan());
        if corners.iter().all(|c| *c) {
            inside += 1;
            Some(
                RHO / std::f64::consts::PI
                    * footprint_mean(x, y, |px, pz| i * h / (px * px + pz * pz + h * h).powf(1.5)),
            )
        } else if corners.iter().all(|c| !*c) {
            outside += 1;
            Some(0.0)
        } else {
            None
        }
    });
    assert!(
        inside > 20 && outside > 20 && scored == inside + outside,
        "{inside} in, {outside} out"
    );
}

#[test]
fn a_spot_falls_off_as_the_extension_defines() {
    // Inner 15°, outer 30°: the band between them spans radii 0.40 to 0.87 m.
    let (film, e) = spot(15f64.to_radians(), 30f64.to_radians(), "spot-soft");
    let mut band = 0;
    assert_pixels(&film, TOL, |x, y| {
        let (px, pz) = floor_point(x as f64 + 0.5, y as f64 + 0.5);
        let r = (px * px + pz * pz).sqrt();
        if r > 0.45 && r < 0.8 {
            band += 1;
        }
        // The footprint mean of the closed form holds everywhere (the falloff is smooth).
        Some(RHO / std::f64::consts::PI * footprint_mean(x, y, &e))
    });
    assert!(band > 20, "{band} pixels in the falloff band");
}

/// A camera at the origin looking down −Z at a black wall 2 m away that carries two thin
/// emissive strips, at ±`x` m, each `w` m wide; the camera's aspect ratio `aspect`.
fn marker_scene(aspect: f64, yfov: f64, x: f32, w: f32) -> Value {
    let (d, hgt) = (-2.0f32, 10.0f32);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_specular", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "aspectRatio": aspect, "znear": 0.01}}],
        "materials": [lambertian(0.0), {
            "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "emissiveFactor": [1.0, 1.0, 1.0],
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}
        }],
        "meshes": [], "accessors": [], "bufferViews": [],
    });
    let strip = |cx: f32| {
        (
            [
                [cx - 0.5 * w, -hgt, d],
                [cx + 0.5 * w, -hgt, d],
                [cx + 0.5 * w, hgt, d],
                [cx - 0.5 * w, hgt, d],
            ],
            1,
        )
    };
    let wall = (
        [
            [-20.0, -20.0, d - 0.01],
            [20.0, -20.0, d - 0.01],
            [20.0, 20.0, d - 0.01],
            [-20.0, 20.0, d - 0.01],
        ],
        0,
    );
    add_quads(&mut doc, &[wall, strip(x), strip(-x)]);
    doc["nodes"] = json!([{"mesh": 0}, {"mesh": 1}, {"mesh": 2}, {"camera": 0}]);
    doc
}

#[test]
fn a_wide_camera_sees_its_horizontal_field_of_view() {
    // 16:9, yfov 40°: the horizontal field is 2·atan(16/9 · tan 20°) = 65.9°. A strip a
    // quarter of a pixel wide at the centre of the last column (and its mirror image in the
    // first) must land there and nowhere else. The default size is 512 on the long side
    // (512 x 288); `--width 128` gives 128 x 72.
    let (aspect, yfov) = (16.0 / 9.0, 40f64.to_radians());
    let width = 128u32;
    let half = 2.0 * aspect * (0.5 * yfov).tan();
    let pixel = 2.0 * half / width as f64;
    let x = (half - 0.5 * pixel) as f32;
    let doc = marker_scene(aspect, yfov, x, (0.25 * pixel) as f32);
    let (_, info) = load(&doc, "marker-default", &LoadOptions::default());
    assert_eq!(
        (info.frame.width, info.frame.height, info.frame.size_from),
        (512, 288, "default")
    );
    let options = LoadOptions {
        size: Some(ImageSize::Width(width)),
        ..LoadOptions::default()
    };
    let (mut world, info) = load(&doc, "marker", &options);
    assert_eq!((info.frame.width, info.frame.height), (128, 72));
    assert!(info.frame.note.is_none());
    let hfov = info.frame.horizontal_fov_degrees.unwrap() as f64;
    let want = 2.0 * (aspect * (0.5 * yfov).tan()).atan();
    assert!(
        (hfov - want.to_degrees()).abs() < 1e-3,
        "{hfov}° against {}°",
        want.to_degrees()
    );
    let film = common::render(&mut world, settings());
    let row = film.height / 2;
    let column = |c: u32| film.pixels[(row * film.width + c) as usize].x as f64;
    // A quarter of the pixel is the strip's (L_e = 1): 0.25 within the 64 samples' noise.
    for c in [0, width - 1] {
        assert!((column(c) - 0.25).abs() < 0.1, "column {c}: {}", column(c));
    }
    for c in 1..width - 1 {
        assert_eq!(column(c), 0.0, "column {c}");
    }

    // A square image of the same camera keeps yfov and narrows the horizontal field: the
    // strips fall outside, and the report says so.
    let square = LoadOptions {
        size: Some(ImageSize::Exact {
            width: 72,
            height: 72,
        }),
        ..LoadOptions::default()
    };
    let (_, info) = load(&doc, "marker-square", &square);
    assert!(
        info.frame.note.as_deref().unwrap().contains("narrowed"),
        "{:?}",
        info.frame.note
    );
    assert!((info.frame.horizontal_fov_degrees.unwrap() as f64 - 40.0).abs() < 1e-3);
}

#[test]
fn the_first_camera_in_node_order_is_the_default_and_the_origin_follows_the_choice() {
    // Node 0 is a group whose child (node 3) is a camera; node 2 is a top-level camera
    // after it. Node order (depth first) puts node 3 first.
    let mut doc = gltf_writer::scene(None);
    doc["cameras"] = json!([
        {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}, "name": "lens"},
        {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.0, "zfar": 10.0}}
    ]);
    doc["scenes"][0]["nodes"] = json!([0, 1, 2]);
    doc["nodes"] = json!([
        {"name": "group", "children": [3], "translation": [0.0, 0.0, 1.0]},
        {"mesh": 0},
        {"name": "top", "camera": 1, "translation": [0.0, 0.0, 5.0]},
        {"name": "child", "camera": 0, "translation": [0.0, 0.0, 2.0]},
    ]);
    let (_, info) = load(&doc, "cameras", &LoadOptions::default());
    let names: Vec<(&str, bool)> = info.cameras.iter().map(|c| (c.name.as_str(), c.chosen)).collect();
    assert_eq!(names, [("child", true), ("top", false)]);
    let origin = |w: &World| w.resource::<photonmap::scene::components::RenderOrigin>().0;
    let pick = |c: CameraChoice| LoadOptions {
        camera: Some(c),
        ..LoadOptions::default()
    };
    let (w, _) = load(&doc, "cameras-default", &LoadOptions::default());
    assert_eq!(origin(&w), DVec3::new(0.0, 0.0, 3.0));
    let (w, info) = load(&doc, "cameras-1", &pick(CameraChoice::Index(1)));
    assert_eq!(origin(&w), DVec3::new(0.0, 0.0, 5.0));
    assert_eq!(info.cameras[1].projection, "orthographic");
    let (w, _) = load(&doc, "cameras-name", &pick(CameraChoice::Name("top".into())));
    assert_eq!(origin(&w), DVec3::new(0.0, 0.0, 5.0));
    // By the camera's own name too; an unknown choice names the cameras there are.
    let (w, _) = load(&doc, "cameras-lens", &pick(CameraChoice::Name("lens".into())));
    assert_eq!(origin(&w), DVec3::new(0.0, 0.0, 3.0));
    let path = std::env::temp_dir().join(format!(
        "photonmap-gltf-files-{}/cameras.gltf",
        std::process::id()
    ));
    let e = load_gltf_with(&path, &mut World::new(), &pick(CameraChoice::Index(2))).unwrap_err();
    assert!(e.to_string().contains("0: child, 1: top"), "{e}");
}

/// A 0.5 m square emitter (L_e = 1) at y = 1 facing down, `double_sided` or not, between a
/// floor at y = 0 and a ceiling at y = 2 (albedo [`RHO`]); two orthographic cameras look at
/// the 0.1 m patch under and over the emitter's centre: "floor" from y = 0.5 looking down,
/// "ceiling" from y = 1.5 looking up.
fn two_sided_scene(double_sided: bool) -> Value {
    let (s, a) = (FLOOR, 0.25f32);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4], "extras": {"render": {"width": 8, "height": 8}}}],
        "cameras": [{"type": "orthographic", "orthographic": {"xmag": 0.05, "ymag": 0.05, "znear": 0.0, "zfar": 10.0}}],
        "materials": [lambertian(RHO), {
            "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "emissiveFactor": [1.0, 1.0, 1.0], "doubleSided": double_sided,
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}
        }],
        "meshes": [], "accessors": [], "bufferViews": [],
    });
    add_quads(
        &mut doc,
        &[
            ([[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s], [s, 0.0, -s]], 0),
            ([[-s, 2.0, -s], [s, 2.0, -s], [s, 2.0, s], [-s, 2.0, s]], 0),
            ([[-a, 1.0, -a], [a, 1.0, -a], [a, 1.0, a], [-a, 1.0, a]], 1),
        ],
    );
    let r = std::f32::consts::FRAC_1_SQRT_2;
    doc["nodes"] = json!([
        {"mesh": 0}, {"mesh": 1}, {"mesh": 2},
        {"name": "floor", "camera": 0, "translation": [0.0, 0.5, 0.0], "rotation": [-r, 0.0, 0.0, r]},
        {"name": "ceiling", "camera": 0, "translation": [0.0, 1.5, 0.0], "rotation": [r, 0.0, 0.0, r]},
    ]);
    doc
}

/// The mean direct and total radiance of the view through camera `name` with `settings`.
fn direct_and_total(doc: &Value, name: &str, settings: RenderSettings) -> (f64, f64) {
    let options = LoadOptions {
        camera: Some(CameraChoice::Name(name.into())),
        ..LoadOptions::default()
    };
    let (mut world, _) = load(doc, &format!("two-sided-{name}"), &options);
    let film = common::render(&mut world, settings);
    let aovs = world.resource::<photonmap::render::aov::Aovs>();
    let mean = |v: &[photonmap::Spectrum]| v.iter().map(|c| c.as_dvec3().y).sum::<f64>() / v.len() as f64;
    (
        mean(&aovs.light[photonmap::render::aov::PathClass::Direct as usize]),
        mean(&film.pixels),
    )
}

#[test]
fn a_double_sided_emitter_lights_both_sides_equally() {
    // Irradiance at distance h under the centre of a square of half-side a and radiance L:
    // E = 4 L (a/s) atan(a/s), s = √(a² + h²) (the rectangle-corner form factor, four
    // times). The 0.1 m patch sees E fall by 0.4% from its centre to its corners, so the
    // closed form is its mean to 0.2%; 8 x 8 pixels of 64 shadow-ray samples each leave
    // about 0.1% of noise.
    let (a, h) = (0.25f64, 1.0f64);
    let corner = |x: f64, z: f64| {
        // Sum over the four quadrants' rectangles of sides (a ∓ x, a ∓ z) above the point.
        let f = |p: f64, q: f64| {
            let (sp, sq) = ((p * p + h * h).sqrt(), (q * q + h * h).sqrt());
            0.5 * (p / sp * (q / sp).atan() + q / sq * (p / sq).atan())
        };
        f(a - x, a - z) + f(a + x, a - z) + f(a - x, a + z) + f(a + x, a + z)
    };
    let centre = corner(0.0, 0.0);
    let s = (a * a + h * h).sqrt();
    assert!((centre - 4.0 * (a / s) * (a / s).atan()).abs() < 1e-12);
    let patch = (0..16)
        .map(|i| {
            corner(
                -0.05 + 0.1 * ((i % 4) as f64 + 0.5) / 4.0,
                -0.05 + 0.1 * ((i / 4) as f64 + 0.5) / 4.0,
            )
        })
        .sum::<f64>()
        / 16.0;
    let want = RHO / std::f64::consts::PI * patch;

    let doc = two_sided_scene(true);
    let photons = RenderSettings {
        global_photons: 20_000,
        ..settings()
    };
    let (floor, floor_total) = direct_and_total(&doc, "floor", photons.clone());
    let (ceiling, ceiling_total) = direct_and_total(&doc, "ceiling", photons.clone());
    for (side, got) in [("floor", floor), ("ceiling", ceiling)] {
        assert!(
            (got / want - 1.0).abs() < 4e-3,
            "{side}: direct {got}, closed form {want}"
        );
    }
    // With the interreflections the two sides' totals are equal by symmetry: within the
    // final gather's noise (measured 0.1% apart; 0.04% each for the direct parts).
    assert!(
        (floor_total / ceiling_total - 1.0).abs() < 0.01,
        "totals {floor_total} and {ceiling_total}"
    );
    // The oracle, whose emitter hits are weighted against next-event estimation by the
    // back side's density too, agrees: at 256 paths a pixel it was 1.4% off, at 4096 0.1%,
    // so at 2048 its noise is about 0.5%.
    let oracle = RenderSettings {
        method: photonmap::pipeline::settings::Method::Path,
        spp: 2048,
        ..settings()
    };
    let (_, ceiling_path) = direct_and_total(&doc, "ceiling", oracle);
    assert!(
        (ceiling_path / ceiling_total - 1.0).abs() < 0.015,
        "oracle {ceiling_path}, photon mapping {ceiling_total}"
    );
    // A single-sided emitter leaves the ceiling without direct light and the floor as it was.
    let doc = two_sided_scene(false);
    let (floor1, _) = direct_and_total(&doc, "floor", photons.clone());
    let (ceiling1, _) = direct_and_total(&doc, "ceiling", photons);
    assert!(
        (floor1 / want - 1.0).abs() < 4e-3 && ceiling1 == 0.0,
        "{floor1}, {ceiling1}"
    );
}

/// A 4 m square emitter (L_e = 1) facing down at y = 2, an open sheet at y = 1 with
/// transmission `t` (ior 1.5, white, no `KHR_materials_volume`: thin-walled), a floor of
/// albedo [`RHO`] at y = 0; orthographic cameras "up" (y = 0.5, looking up through the
/// sheet at the emitter) and "down" (y = 0.5, looking down at the floor).
fn sheet_scene(t: f64) -> Value {
    let (s, e) = (FLOOR, 2.0f32);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_ior"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4], "extras": {"render": {"width": 16, "height": 16}}}],
        "cameras": [{"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.0, "zfar": 10.0}}],
        "materials": [lambertian(RHO), {
            "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "emissiveFactor": [1.0, 1.0, 1.0],
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}
        }, {
            "name": "sheet",
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.0},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": t}, "KHR_materials_ior": {"ior": 1.5}}
        }],
        "meshes": [], "accessors": [], "bufferViews": [],
    });
    add_quads(
        &mut doc,
        &[
            ([[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s], [s, 0.0, -s]], 0),
            ([[-e, 2.0, -e], [e, 2.0, -e], [e, 2.0, e], [-e, 2.0, e]], 1),
            ([[-s, 1.0, -s], [-s, 1.0, s], [s, 1.0, s], [s, 1.0, -s]], 2),
        ],
    );
    let r = std::f32::consts::FRAC_1_SQRT_2;
    doc["nodes"] = json!([
        {"mesh": 0}, {"mesh": 1}, {"mesh": 2},
        {"name": "up", "camera": 0, "translation": [0.0, 0.5, 0.0], "rotation": [r, 0.0, 0.0, r]},
        {"name": "down", "camera": 0, "translation": [0.0, 0.5, 0.0], "rotation": [-r, 0.0, 0.0, r]},
    ]);
    doc
}

#[test]
fn a_thin_sheet_at_half_transmission_transmits_half() {
    let view = |t: f64, camera: &str| {
        let options = LoadOptions {
            camera: Some(CameraChoice::Name(camera.into())),
            ..LoadOptions::default()
        };
        let (mut world, info) = load(&sheet_scene(t), &format!("sheet-{t}-{camera}"), &options);
        assert!(
            info.decisions
                .iter()
                .any(|d| d.contains("sheet") && d.contains("thin-walled")),
            "{:?}",
            info.decisions
        );
        let settings = RenderSettings {
            caustic_photons: 400_000,
            ..settings()
        };
        let film = common::render(&mut world, settings);
        let aovs = world.resource::<photonmap::render::aov::Aovs>();
        let mean = |v: &[photonmap::Spectrum]| v.iter().map(|c| c.as_dvec3().y).sum::<f64>() / v.len() as f64;
        assert!(film.pixels.iter().all(|p| p.is_finite()));
        (
            mean(&aovs.light[photonmap::render::aov::PathClass::Emission as usize]),
            mean(&aovs.light[photonmap::render::aov::PathClass::Caustic as usize]),
        )
    };
    // Seen through the sheet at normal incidence, the emitter's L_e = 1 comes through as
    // T (1 − F), F = ((1.5 − 1)/(1.5 + 1))² = 0.04: exact in the emission layer (the
    // camera follows both lobes of its first glass hits; the reflected one sees the floor).
    for t in [1.0, 0.5] {
        let (through, _) = view(t, "up");
        assert!((through - t * 0.96).abs() < 1e-5, "T = {t}: {through}");
    }
    // The floor's light through the sheet (its caustic layer: shadow rays stop at glass)
    // halves with T, within the caustic estimates' noise over the 256 pixels (0.3% between
    // seeds; the full sheet's 0.2473 is the quadrature of L (1 − F) cos cos / d², 0.2471).
    // The photon pass once reused the roulette's uniform for the Fresnel split, which then
    // never reflected: 0.525.
    let (_, full) = view(1.0, "down");
    let (_, half) = view(0.5, "down");
    assert!(
        full > 0.0 && (half / full - 0.5).abs() < 0.5 * 0.02,
        "{half} / {full}"
    );
}

/// Appends one primitive of `quads` (each four CCW positions) with `material` to `doc`
/// after [`add_quads`] has made its buffer: a closed mesh when the quads close.
fn add_primitive(doc: &mut Value, quads: &[[[f32; 3]; 4]], material: usize) -> usize {
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let b64 = uri.split(',').nth(1).unwrap();
    let mut buf = decode_base64(b64);
    let at = buf.len();
    for q in quads {
        for p in q {
            for c in p {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let indices_at = buf.len();
    for k in 0..quads.len() as u32 {
        for i in [0u32, 1, 2, 0, 2, 3] {
            buf.extend_from_slice(&(4 * k + i).to_le_bytes());
        }
    }
    let n = quads.len();
    let all: Vec<[f32; 3]> = quads.iter().flatten().copied().collect();
    let lo: Vec<f32> = (0..3)
        .map(|a| all.iter().map(|p| p[a]).fold(f32::INFINITY, f32::min))
        .collect();
    let hi: Vec<f32> = (0..3)
        .map(|a| all.iter().map(|p| p[a]).fold(f32::NEG_INFINITY, f32::max))
        .collect();
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": 48 * n}));
    views.push(json!({"buffer": 0, "byteOffset": indices_at, "byteLength": 24 * n}));
    let v = views.len();
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": v - 2, "componentType": 5126, "count": 4 * n, "type": "VEC3", "min": lo, "max": hi}));
    accessors.push(json!({"bufferView": v - 1, "componentType": 5125, "count": 6 * n, "type": "SCALAR"}));
    let a = accessors.len();
    let meshes = doc["meshes"].as_array_mut().unwrap();
    meshes.push(
        json!({"primitives": [{"attributes": {"POSITION": a - 2}, "indices": a - 1, "material": material}]}),
    );
    let mesh = meshes.len() - 1;
    doc["buffers"][0] = json!({"byteLength": buf.len(),
        "uri": format!("data:application/octet-stream;base64,{}", gltf_writer::base64(&buf))});
    mesh
}

/// Standard base64 decoding (the writer's inverse).
fn decode_base64(s: &str) -> Vec<u8> {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let val = |c: u8| T.iter().position(|&t| t == c).unwrap() as u32;
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | val(c) << (18 - 6 * i));
        for i in 0..chunk.len() - 1 {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

#[test]
fn a_tinted_glass_block_tints_what_crosses_it_at_each_crossing() {
    // The sheet scene with its sheet replaced by a closed glass block (no volume
    // extension: read as a solid) of baseColor (0.5, 1, 1) between y = 0.9 and 1.1. Seen
    // straight through it, the emitter comes through as b² (1 − F)² / (1 − F²) per
    // channel (the reflections inside are not tinted): red over green is b_r² = 0.25.
    let mut doc = sheet_scene(1.0);
    doc["materials"][2]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.5, 1.0, 1.0, 1.0]);
    let (s, lo, hi) = (1.0f32, 0.9f32, 1.1f32);
    let c = |x: f32, y: f32, z: f32| [x, y, z];
    let block = [
        [c(-s, hi, -s), c(-s, hi, s), c(s, hi, s), c(s, hi, -s)],
        [c(-s, lo, -s), c(s, lo, -s), c(s, lo, s), c(-s, lo, s)],
        [c(-s, lo, s), c(s, lo, s), c(s, hi, s), c(-s, hi, s)],
        [c(-s, lo, -s), c(-s, hi, -s), c(s, hi, -s), c(s, lo, -s)],
        [c(s, lo, -s), c(s, hi, -s), c(s, hi, s), c(s, lo, s)],
        [c(-s, lo, -s), c(-s, lo, s), c(-s, hi, s), c(-s, hi, -s)],
    ];
    let mesh = add_primitive(&mut doc, &block, 2);
    doc["nodes"][2] = json!({"mesh": mesh});
    let options = LoadOptions {
        camera: Some(CameraChoice::Name("up".into())),
        ..LoadOptions::default()
    };
    let (mut world, info) = load(&doc, "tinted-block", &options);
    assert!(
        info.decisions.iter().any(|d| d.contains("closed mesh")),
        "{:?}",
        info.decisions
    );
    common::render(&mut world, settings());
    let aovs = world.resource::<photonmap::render::aov::Aovs>();
    let layer = &aovs.light[photonmap::render::aov::PathClass::Emission as usize];
    let mean = layer.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / layer.len() as f64;
    let f = 0.04f64;
    let green = (1.0 - f).powi(2) / (1.0 - f * f);
    assert!(
        (mean.y / green - 1.0).abs() < 1e-3,
        "green {} against {green}",
        mean.y
    );
    assert!(
        (mean.x / mean.y - 0.25).abs() < 1e-3,
        "red / green {}",
        mean.x / mean.y
    );
}
