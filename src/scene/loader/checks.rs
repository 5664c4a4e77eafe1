//! The loader's checks on a file before and while the gltf crate reads it: required
//! extensions, index references (gltf-json 1.4.1 indexes the POSITION accessor unchecked
//! while validating, so an index past the end must be refused before it parses), and
//! accessor bounds.

use serde_json::Value;

/// Extensions the loader implements.
pub const SUPPORTED_EXTENSIONS: [&str; 9] = [
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
    "KHR_materials_volume",
    "KHR_materials_specular",
    "KHR_materials_volume_scatter",
    "KHR_materials_dispersion",
    "KHR_texture_transform",
];

/// Refuses a file (`.gltf`, or a `.glb`'s JSON chunk) that requires an extension we do not
/// implement. gltf-json refuses a *required* KHR_materials_volume, KHR_materials_specular
/// KHR_materials_volume_scatter or KHR_materials_dispersion (extensions it does not know;
/// we read their JSON) although
/// they are implemented here, so those are taken off the required
/// list (we do implement them), the GLB rebuilt around its edited JSON chunk.
pub fn required_extensions(bytes: Vec<u8>) -> std::result::Result<Vec<u8>, String> {
    let glb = bytes.starts_with(b"glTF");
    let Some(mut json) = json_of(&bytes) else {
        return Ok(bytes); // malformed: gltf reports it
    };
    let Some(required) = json.get_mut("extensionsRequired").and_then(|r| r.as_array_mut()) else {
        return Ok(bytes);
    };
    if let Some(bad) = required
        .iter()
        .filter_map(|e| e.as_str())
        .find(|e| !SUPPORTED_EXTENSIONS.contains(e))
    {
        return Err(format!(
            "requires extension {bad}, which photonmap does not support"
        ));
    }
    let before = required.len();
    required.retain(|e| {
        !matches!(
            e.as_str(),
            Some(
                "KHR_materials_volume"
                    | "KHR_materials_specular"
                    | "KHR_materials_volume_scatter"
                    | "KHR_materials_dispersion"
            )
        )
    });
    if required.len() == before {
        return Ok(bytes);
    }
    let text = serde_json::to_vec(&json).map_err(|e| e.to_string())?;
    if !glb {
        return Ok(text);
    }
    // GLB: a 12-byte header (magic, version, total length), the JSON chunk (length, type,
    // data padded with spaces to 4 bytes), then the rest (the BIN chunk) unchanged.
    let old_len = u32::from_le_bytes(bytes[12..16].try_into().map_err(|_| "short GLB")?) as usize;
    let rest = bytes
        .get(20 + old_len..)
        .ok_or("GLB: JSON chunk past the end of the file")?;
    let mut chunk = text;
    chunk.resize(chunk.len().next_multiple_of(4), b' ');
    let mut out = Vec::with_capacity(20 + chunk.len() + rest.len());
    out.extend_from_slice(&bytes[0..8]);
    out.extend_from_slice(&((20 + chunk.len() + rest.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
    out.extend_from_slice(&bytes[16..20]);
    out.extend_from_slice(&chunk);
    out.extend_from_slice(rest);
    Ok(out)
}

/// Checks that an accessor's bytes lie inside its buffer view and the view inside its
/// buffer, so reading it cannot go out of bounds.
pub fn accessor(acc: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> std::result::Result<(), String> {
    if acc.sparse().is_some() {
        return Err(format!(
            "accessor {}: sparse accessors are not supported",
            acc.index()
        ));
    }
    let view = acc
        .view()
        .ok_or_else(|| format!("accessor {} has no buffer view", acc.index()))?;
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem).max(elem);
    // glTF requires count ≥ 1 (the gltf crate's reader computes count − 1 unchecked).
    if acc.count() == 0 {
        return Err(format!("accessor {} is empty (count 0)", acc.index()));
    }
    let need = acc.offset() + stride * (acc.count() - 1) + elem;
    if need > view.length() {
        return Err(format!(
            "accessor {} needs {need} bytes but buffer view {} holds {}",
            acc.index(),
            view.index(),
            view.length()
        ));
    }
    let buf = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer {} is missing", view.buffer().index()))?;
    if view.offset() + view.length() > buf.len() {
        return Err(format!(
            "buffer view {} (bytes {}..{}) exceeds buffer {} of {} bytes",
            view.index(),
            view.offset(),
            view.offset() + view.length(),
            view.buffer().index(),
            buf.len()
        ));
    }
    Ok(())
}

/// Refuses a mesh primitive whose attribute, index or morph-target accessor does not
/// exist, before gltf-json's validation indexes it. A file that is not JSON (GLB, or
/// malformed) is checked on its JSON chunk, or left for the gltf crate to report.
pub fn indices(bytes: &[u8]) -> std::result::Result<(), String> {
    let Some(json) = json_of(bytes) else {
        return Ok(());
    };
    let count = |key: &str| json.get(key).and_then(Value::as_array).map_or(0, Vec::len);
    let accessors = count("accessors");
    let check = |what: String, v: &Value| match v.as_u64() {
        Some(i) if (i as usize) < accessors => Ok(()),
        Some(i) => Err(format!("{what} names accessor {i}, but the file has {accessors}")),
        None => Ok(()), // not an index: gltf-json reports the type error
    };
    let meshes = json.get("meshes").and_then(Value::as_array);
    for (m, mesh) in meshes.into_iter().flatten().enumerate() {
        let prims = mesh.get("primitives").and_then(Value::as_array);
        for (p, prim) in prims.into_iter().flatten().enumerate() {
            let at = || format!("mesh {m} primitive {p}");
            let maps = prim.get("attributes").into_iter().chain(
                prim.get("targets")
                    .and_then(Value::as_array)
                    .into_iter()
                    .flatten(),
            );
            for map in maps.filter_map(Value::as_object) {
                for (name, v) in map {
                    check(format!("{} attribute {name}", at()), v)?;
                }
            }
            if let Some(v) = prim.get("indices") {
                check(format!("{} indices", at()), v)?;
            }
        }
    }
    Ok(())
}

/// What the file asks for that photonmap does not render yet, one note each (the render
/// goes on; the notes are printed and reported, so nothing is dropped silently): occlusion
/// textures, alpha blending, a roughness rendered smooth, a smooth dielectric
/// specular layer, material extensions not modelled, animations, skins, morph targets,
/// and extensions used but not implemented.
pub fn ignored_features(json: &Value) -> Vec<String> {
    let mut notes: Vec<String> = Vec::new();
    let mut note = |n: String| {
        if !notes.contains(&n) {
            notes.push(n);
        }
    };
    for e in json["extensionsUsed"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
    {
        if !SUPPORTED_EXTENSIONS.contains(&e) {
            note(format!("extension {e} is used but not implemented: ignored"));
        }
    }
    for (i, m) in json["materials"].as_array().into_iter().flatten().enumerate() {
        let name = m["name"]
            .as_str()
            .map_or(format!("material {i}"), |n| format!("material '{n}'"));
        let pbr = &m["pbrMetallicRoughness"];
        let ext = &m["extensions"];
        for (key, what) in [
            (
                &ext["KHR_materials_specular"]["specularTexture"],
                "specularTexture",
            ),
            (
                &ext["KHR_materials_specular"]["specularColorTexture"],
                "specularColorTexture",
            ),
            (
                &ext["KHR_materials_transmission"]["transmissionTexture"],
                "transmissionTexture",
            ),
            (
                &ext["KHR_materials_volume"]["thicknessTexture"],
                "thicknessTexture",
            ),
            (
                &ext["KHR_materials_volume_scatter"]["multiscatterColorTexture"],
                "multiscatterColorTexture",
            ),
            (
                &m["normalTexture"]["extensions"]["KHR_texture_transform"],
                "the normal texture's KHR_texture_transform",
            ),
        ] {
            if !key.is_null() {
                note(format!("{name}: {what} ignored (rendered with its factor)"));
            }
        }
        if !m["occlusionTexture"].is_null() {
            note(format!(
                "{name}: occlusionTexture ignored (global illumination computes occlusion)"
            ));
        }
        for e in m["extensions"].as_object().into_iter().flat_map(|o| o.keys()) {
            if !SUPPORTED_EXTENSIONS.contains(&e.as_str()) {
                note(format!("{name}: {e} ignored"));
            }
        }
        if m["alphaMode"].as_str() == Some("BLEND") {
            note(format!("{name}: alphaMode BLEND ignored (rendered opaque)"));
        }
        let metallic = pbr["metallicFactor"].as_f64().unwrap_or(1.0);
        let roughness = pbr["roughnessFactor"].as_f64().unwrap_or(1.0);
        let transmission = m["extensions"]["KHR_materials_transmission"]["transmissionFactor"]
            .as_f64()
            .unwrap_or(0.0);
        let specular = m["extensions"]["KHR_materials_specular"]["specularFactor"]
            .as_f64()
            .unwrap_or(1.0);
        let smooth = roughness <= crate::materials::glossy::SMOOTH_ROUGHNESS as f64;
        if smooth && metallic < 1.0 && transmission < 1.0 && specular > 0.0 {
            note(format!(
                "{name}: the dielectric's smooth specular layer (specularFactor {specular} at roughness {roughness}) is not rendered: its base is Lambertian"
            ));
        }
        if roughness > 0.0 && smooth && (metallic > 0.0 || transmission > 0.0) {
            note(format!(
                "{name}: roughnessFactor {roughness} rendered perfectly smooth (at most {})",
                crate::materials::glossy::SMOOTH_ROUGHNESS
            ));
        }
    }
    for (key, what) in [
        ("animations", "animations ignored (the scene is rendered at rest)"),
        ("skins", "skins ignored (meshes rendered unskinned)"),
    ] {
        if json[key].as_array().is_some_and(|a| !a.is_empty()) {
            note(what.into());
        }
    }
    for (i, mesh) in json["meshes"].as_array().into_iter().flatten().enumerate() {
        let morphs = mesh["primitives"]
            .as_array()
            .into_iter()
            .flatten()
            .any(|p| p["targets"].as_array().is_some_and(|t| !t.is_empty()));
        if morphs {
            let name = mesh["name"]
                .as_str()
                .map_or(format!("mesh {i}"), |n| format!("mesh '{n}'"));
            note(format!(
                "{name}: morph targets ignored (rendered with the base shape)"
            ));
        }
    }
    notes
}

/// The JSON of a `.gltf` file, or of a `.glb` file's first chunk.
pub(crate) fn json_of(bytes: &[u8]) -> Option<Value> {
    if let Some(rest) = bytes.strip_prefix(b"glTF") {
        // GLB: version (4), length (4), then the JSON chunk's length (4) and type (4).
        let len = u32::from_le_bytes(rest.get(8..12)?.try_into().ok()?) as usize;
        let chunk = rest.get(16..16 + len)?;
        return serde_json::from_slice(chunk).ok();
    }
    serde_json::from_slice(bytes).ok()
}
