//! Textures through the loader and the geometry: a glTF quad whose material reads a PNG
//! (written here, embedded as a data URI) is probed by rays, and the material, coverage
//! and shading normal at each hit are checked against the image's texels: sRGB decoding,
//! glTF's orientation (v = 0 is the image's top row, no flip), wrap modes,
//! `KHR_texture_transform`, vertex colours, `alphaMode` MASK and the normal map's frame.

mod common;
#[path = "common/gltf.rs"]
mod gltf_writer;

use bevy_ecs::prelude::*;
use glam::Vec3;
use photonmap::Spectrum;
use photonmap::geometry::bvh::SceneGeometry;
use photonmap::materials::texture::{code16, srgb_to_linear};
use photonmap::pipeline::settings::RenderSettings;
use photonmap::scene::components::Material;
use photonmap::scene::loader::load_gltf;
use serde_json::{Value, json};

/// A 4 x 2 RGBA image: row 0 (top) red, green, blue, white; row 1 black, grey 128, the
/// code (200, 100, 50) and white with alpha 0.
const TEXELS: [[u8; 4]; 8] = [
    [255, 0, 0, 255],
    [0, 255, 0, 255],
    [0, 0, 255, 255],
    [255, 255, 255, 255],
    [0, 0, 0, 255],
    [128, 128, 128, 255],
    [200, 100, 50, 255],
    [255, 255, 255, 0],
];

fn png(texels: &[[u8; 4]], width: u32, height: u32) -> Vec<u8> {
    let img = image::RgbaImage::from_raw(width, height, texels.concat()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The test writer's quad (z = 0, facing +Z, x and y in [−1, 1]) with TEXCOORD_0 from
/// u = (x + 1)/2, v = (1 − y)/2 (the image upright), COLOR_0 `colors` if given, and a
/// Lambertian material (specularFactor 0) whose `material` fields are merged in, reading
/// the image `texels` (`width` x `height`) as texture 0 with sampler `sampler`.
fn textured_quad(
    material: Value,
    sampler: Value,
    texels: &[[u8; 4]],
    (w, h): (u32, u32),
    colors: Option<[[f32; 4]; 4]>,
) -> Value {
    let mut v = gltf_writer::scene(None);
    // The writer's buffer: 4 positions (48 bytes), 6 indices (24 bytes); append UVs and colours.
    let uri = v["buffers"][0]["uri"].as_str().unwrap().to_string();
    let mut buf = decode_base64(uri.split(',').nth(1).unwrap());
    let uv_offset = buf.len();
    for uv in [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]] {
        for c in uv {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    let color_offset = buf.len();
    if let Some(cs) = colors {
        for c in cs.iter().flatten() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    v["buffers"][0] = json!({"byteLength": buf.len(), "uri": format!("data:application/octet-stream;base64,{}", gltf_writer::base64(&buf))});
    v["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(json!({"buffer": 0, "byteOffset": uv_offset, "byteLength": 32}));
    v["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}));
    let attributes = &mut v["meshes"][0]["primitives"][0]["attributes"];
    attributes["TEXCOORD_0"] = json!(2);
    if colors.is_some() {
        v["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(json!({"buffer": 0, "byteOffset": color_offset, "byteLength": 64}));
        v["accessors"]
            .as_array_mut()
            .unwrap()
            .push(json!({"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC4"}));
        v["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(3);
    }
    v["images"] =
        json!([{"uri": format!("data:image/png;base64,{}", gltf_writer::base64(&png(texels, w, h)))}]);
    v["samplers"] = json!([sampler]);
    v["textures"] = json!([{"source": 0, "sampler": 0}]);
    let mut m = json!({
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
        "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}
    });
    merge(&mut m, material);
    v["materials"][0] = m;
    v["extensionsUsed"] = json!(["KHR_materials_specular", "KHR_texture_transform"]);
    v
}

fn merge(a: &mut Value, b: Value) {
    match (a, b) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, v) in b {
                merge(a.entry(k).or_insert(Value::Null), v);
            }
        }
        (a, b) => *a = b,
    }
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').map(val).collect();
    let mut out = Vec::new();
    for c in bytes.chunks(4) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | (b as u32) << (18 - 6 * i));
        for i in 0..c.len().saturating_sub(1) {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// Loads `v` and builds its geometry (a one-sample render of the 8 x 8 view).
fn geometry(v: &Value, name: &str) -> World {
    let dir = std::env::temp_dir().join(format!("photonmap-tex-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("quad.gltf");
    std::fs::write(&path, serde_json::to_vec(v).unwrap()).unwrap();
    let mut world = World::new();
    load_gltf(&path, &mut world).expect("load");
    std::fs::remove_dir_all(&dir).ok();
    let quick = RenderSettings {
        global_photons: 1000,
        caustic_photons: 0,
        spp: 1,
        gather_rays: 1,
        ..RenderSettings::default()
    };
    common::render(&mut world, quick);
    world
}

/// The surface point where the ray from (x, y, 3) straight down −Z meets the scene.
fn probe(geom: &SceneGeometry, x: f32, y: f32) -> Option<photonmap::geometry::bvh::SurfacePoint> {
    let hit = geom.intersect(Vec3::new(x, y, 3.0), -Vec3::Z, f32::INFINITY)?;
    Some(geom.surface_point(&hit))
}

/// The quad point at texture coordinates (u, v).
fn at_uv(u: f32, v: f32) -> (f32, f32) {
    (2.0 * u - 1.0, 1.0 - 2.0 * v)
}

fn albedo(geom: &SceneGeometry, (x, y): (f32, f32)) -> Spectrum {
    let sp = probe(geom, x, y).expect("hit");
    match geom.record(&sp).material {
        Material::Diffuse { albedo } => albedo,
        m => panic!("{m:?}"),
    }
}

fn srgb(t: [u8; 4]) -> Spectrum {
    let t = t.map(code16);
    Spectrum::new(srgb_to_linear(t[0]), srgb_to_linear(t[1]), srgb_to_linear(t[2]))
}

fn close(a: Spectrum, b: Spectrum) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn base_colour_texels_are_srgb_decoded_and_upright() {
    let clamp = json!({"wrapS": 33071, "wrapT": 33071});
    let v = textured_quad(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [0.5, 1.0, 1.0, 1.0]}}),
        clamp,
        &TEXELS,
        (4, 2),
        None,
    );
    let world = geometry(&v, "srgb");
    let geom = world.resource::<SceneGeometry>();
    for j in 0..2 {
        for i in 0..4 {
            let t = TEXELS[j * 4 + i];
            let want = srgb(t) * Spectrum::new(0.5, 1.0, 1.0);
            let got = albedo(geom, at_uv((i as f32 + 0.5) / 4.0, (j as f32 + 0.5) / 2.0));
            assert!(close(got, want), "texel ({i}, {j}): {got} against {want}");
        }
    }
    // Code 128 decodes to 0.2159, not 0.502: the texture is sRGB.
    assert!((albedo(geom, at_uv(0.375, 0.75)).y - 0.215_860_5).abs() < 1e-5);
}

#[test]
fn wrap_modes_and_the_texture_transform() {
    // Scale 2: u' = 2u; repeat tiles the image twice across the quad, mirrored repeat
    // reflects the second copy, clamp-to-edge holds the last texel.
    let material = json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
        "extensions": {"KHR_texture_transform": {"scale": [2.0, 1.0]}}}}});
    let row0 = |i: usize| srgb(TEXELS[i]);
    // u = 0.5 + (i + 0.5)/8 maps to u' = 1 + (i + 0.5)/4: texel i of the second copy.
    let second = |i: usize| at_uv(0.5 + (i as f32 + 0.5) / 8.0, 0.25);
    for (mode, want) in [
        (10497, [0, 1, 2, 3]), // REPEAT
        (33648, [3, 2, 1, 0]), // MIRRORED_REPEAT
        (33071, [3, 3, 3, 3]), // CLAMP_TO_EDGE
    ] {
        let v = textured_quad(
            material.clone(),
            json!({"wrapS": mode, "wrapT": 33071, "magFilter": 9728}),
            &TEXELS,
            (4, 2),
            None,
        );
        let world = geometry(&v, &format!("wrap{mode}"));
        let geom = world.resource::<SceneGeometry>();
        for (i, w) in want.into_iter().enumerate() {
            let got = albedo(geom, second(i));
            assert!(
                close(got, row0(w)),
                "wrap {mode}, texel {i}: {got} against texel {w}"
            );
        }
    }
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    // Red at the bottom vertices, blue at the top: halfway up, the mean.
    let colors = [
        [1.0, 0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
    ];
    let white = [[255u8; 4]; 4];
    let v = textured_quad(
        json!({"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0]}}),
        json!({}),
        &white,
        (2, 2),
        Some(colors),
    );
    let world = geometry(&v, "colours");
    let geom = world.resource::<SceneGeometry>();
    assert!(close(albedo(geom, (0.3, 0.0)), Spectrum::new(0.4, 0.0, 0.4)));
    assert!(close(albedo(geom, (-0.2, -0.5)), Spectrum::new(0.6, 0.0, 0.2)));
}

#[test]
fn alpha_mask_cuts_the_surface_out() {
    // Texel (3, 1) has alpha 0: with MASK (cutoff 0.5) camera and shadow rays pass there,
    // and hit elsewhere.
    let v = textured_quad(
        json!({"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
        json!({"magFilter": 9728, "wrapS": 33071, "wrapT": 33071}),
        &TEXELS,
        (4, 2),
        None,
    );
    let world = geometry(&v, "mask");
    let geom = world.resource::<SceneGeometry>();
    assert!(
        probe(geom, at_uv(0.875, 0.75).0, at_uv(0.875, 0.75).1).is_none(),
        "a ray through the cut-out hit"
    );
    assert!(probe(geom, at_uv(0.625, 0.75).0, at_uv(0.625, 0.75).1).is_some());
    assert!(probe(geom, at_uv(0.875, 0.25).0, at_uv(0.875, 0.25).1).is_some());
    // Render space has the camera (z = 3) at the origin: the quad lies at z = −3.
    assert!(!geom.unoccluded(Vec3::new(0.1, 0.3, -2.0), -Vec3::Z, 2.0));
    let (x, y) = at_uv(0.875, 0.75);
    assert!(
        geom.unoccluded(Vec3::new(x, y, -2.0), -Vec3::Z, 2.0),
        "a shadow ray through the cut-out was blocked"
    );
}

#[test]
fn normal_map_tilts_the_shading_normal_in_the_tangent_frame() {
    // Texel codes (m + 1)/2 · 255 of tangent-space normals: +X (along u, here world +x)
    // and +Y (the image's up, here world +y), 45° each; and the flat (0, 0, 1).
    let c = |x: f32, y: f32, z: f32| [x, y, z].map(|v| ((v + 1.0) / 2.0 * 255.0).round() as u8);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let [a, b, f] = [c(s, 0.0, s), c(0.0, s, s), c(0.0, 0.0, 1.0)];
    let texels = [
        [a[0], a[1], a[2], 255],
        [b[0], b[1], b[2], 255],
        [f[0], f[1], f[2], 255],
        [f[0], f[1], f[2], 255],
    ];
    let v = textured_quad(
        json!({"normalTexture": {"index": 0}}),
        json!({"magFilter": 9728}),
        &texels,
        (4, 1),
        None,
    );
    let world = geometry(&v, "normal");
    let geom = world.resource::<SceneGeometry>();
    let ns = |u: f32| probe(geom, at_uv(u, 0.5).0, 0.0).expect("hit").ns;
    let (na, nb, nf) = (ns(0.125), ns(0.375), ns(0.625));
    assert!((na - Vec3::new(s, 0.0, s)).length() < 0.01, "{na}");
    assert!((nb - Vec3::new(0.0, s, s)).length() < 0.01, "{nb}");
    assert!((nf - Vec3::Z).length() < 0.01, "{nf}");
    // What photons keep and estimates compare is the surface's normal, not the mapped one.
    let n_surface = probe(geom, at_uv(0.125, 0.5).0, 0.0).expect("hit").n_surface;
    assert!((n_surface - Vec3::Z).length() < 1e-6, "{n_surface}");
    // Half the strength: scale 0.5 halves the tangential part before normalising.
    let v = textured_quad(
        json!({"normalTexture": {"index": 0, "scale": 0.5}}),
        json!({"magFilter": 9728}),
        &texels,
        (4, 1),
        None,
    );
    let world = geometry(&v, "normal-half");
    let geom = world.resource::<SceneGeometry>();
    let na = probe(geom, at_uv(0.125, 0.5).0, 0.0).expect("hit").ns;
    let want = Vec3::new(0.5 * s, 0.0, s).normalize();
    assert!((na - want).length() < 0.01, "{na} against {want}");
}

/// An emissive texture multiplies the emitted radiance at each hit (sRGB decoded), and the
/// light's power is π ∫ L dA over its texels: the 2 m quad shows the 4 x 2 image's texels
/// (nearest), each an eighth of its 4 m², so Φ = π · 4 m² · factor · mean texel. The
/// per-triangle quadrature (16 x 16 points) resolves the texels that straddle the quad's
/// diagonal to within its grid: bound 1%.
#[test]
fn emissive_texels_set_the_radiance_and_the_power() {
    let v = textured_quad(
        json!({"emissiveFactor": [2.0, 2.0, 2.0], "emissiveTexture": {"index": 0}}),
        json!({"magFilter": 9728, "wrapS": 33071, "wrapT": 33071}),
        &TEXELS,
        (4, 2),
        None,
    );
    let world = geometry(&v, "emissive");
    let geom = world.resource::<SceneGeometry>();
    for (i, t) in TEXELS.iter().enumerate() {
        let (x, y) = at_uv(((i % 4) as f32 + 0.5) / 4.0, ((i / 4) as f32 + 0.5) / 2.0);
        let sp = probe(geom, x, y).expect("hit");
        let e = geom.record(&sp).emission.expect("emitter");
        assert!(close(e, srgb(*t) * 2.0), "texel {i}: {e}");
    }
    let mean: Spectrum = TEXELS.iter().map(|t| srgb(*t)).sum::<Spectrum>() / 8.0;
    let want = mean * (std::f32::consts::PI * 4.0 * 2.0);
    let lights = world.resource::<photonmap::lights::emitter::LightSet>();
    let got = lights.power[0];
    assert!(
        ((got - want) / want).abs().max_element() < 0.01,
        "power {got} against {want}"
    );
}

/// JPEG textures decode through the `image` crate as PNG ones do: a uniform 16 x 16 JPEG
/// of the sRGB code (200, 120, 40) gives that colour's linear albedo, within the two code
/// values a baseline JPEG's rounding moves a flat colour by.
#[test]
fn jpeg_textures_decode() {
    let img = image::RgbImage::from_pixel(16, 16, image::Rgb([200, 120, 40]));
    let mut jpeg = std::io::Cursor::new(Vec::new());
    img.write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    let mut v = textured_quad(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
        json!({}),
        &TEXELS,
        (4, 2),
        None,
    );
    v["images"] =
        json!([{"uri": format!("data:image/jpeg;base64,{}", gltf_writer::base64(&jpeg.into_inner()))}]);
    let world = geometry(&v, "jpeg");
    let geom = world.resource::<SceneGeometry>();
    let got = albedo(geom, (0.1, 0.2));
    for (c, code) in [200u8, 120, 40].into_iter().enumerate() {
        let (lo, hi) = (srgb_to_linear(code16(code - 2)), srgb_to_linear(code16(code + 2)));
        assert!(
            got[c] >= lo && got[c] <= hi,
            "channel {c}: {} not in [{lo}, {hi}]",
            got[c]
        );
    }
}

#[test]
fn sixteen_bit_png_textures_keep_sixteen_bits() {
    // Two dark grey texels, codes 1000 and 1003 of 65535, which 8 bits would both round to
    // code 4 (1000 / 257 = 3.89, 1003 / 257 = 3.90): decoded apart, each as its own sRGB
    // value (a 16-bit dark gradient that 8 bits would band).
    let codes = [1000u16, 1003];
    let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(2, 1, |x, _| {
        image::Rgb([codes[x as usize]; 3])
    });
    let mut png16 = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png16, image::ImageFormat::Png).unwrap();
    let mut v = textured_quad(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
        json!({"magFilter": 9728}),
        &TEXELS,
        (4, 2),
        None,
    );
    v["images"] =
        json!([{"uri": format!("data:image/png;base64,{}", gltf_writer::base64(&png16.into_inner()))}]);
    let world = geometry(&v, "png16");
    let geom = world.resource::<SceneGeometry>();
    for (i, code) in codes.into_iter().enumerate() {
        let got = albedo(geom, at_uv((i as f32 + 0.5) / 2.0, 0.5)).y as f64;
        // IEC 61966-2-1's linear segment (c ≤ 0.04045), in f64.
        let want = code as f64 / 65535.0 / 12.92;
        assert!(
            (got / want - 1.0).abs() <= 1e-6,
            "texel {i}: {got} against {want}"
        );
    }
}

/// A metal whose metallic-roughness texture makes some texels smooth (roughness factor 1,
/// texel G = 0: mirror texels among rough ones) is a caustic target, and its mirror texels
/// are mirrors at the hit while its others are glossy.
#[test]
fn textured_smooth_texels_are_mirrors_and_caustic_targets() {
    // Left column rough (G 255), right column smooth (G 0); metallic B 255.
    let texels = [
        [0, 255, 255, 255],
        [0, 0, 255, 255],
        [0, 255, 255, 255],
        [0, 0, 255, 255],
    ];
    let v = textured_quad(
        json!({"pbrMetallicRoughness": {"metallicFactor": 1.0, "roughnessFactor": 1.0, "metallicRoughnessTexture": {"index": 0}}}),
        json!({"magFilter": 9728}),
        &texels,
        (2, 2),
        None,
    );
    let world = geometry(&v, "mirror-texels");
    let geom = world.resource::<SceneGeometry>();
    assert!(!geom.specular_bounds.is_empty(), "not a caustic target");
    let at = |u: f32| {
        geom.record(&probe(geom, at_uv(u, 0.25).0, at_uv(u, 0.25).1).unwrap())
            .material
    };
    assert!(matches!(at(0.25), Material::Rough(_)), "{:?}", at(0.25));
    assert!(matches!(at(0.75), Material::Mirror { .. }), "{:?}", at(0.75));
}
