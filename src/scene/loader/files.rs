//! The files a glTF scene is made of: the file itself, then every buffer and image its
//! `uri`s name beside it (percent-decoded, as the loader reads them) and the environment
//! map its `extras.render.environment` names: what a part file's scene hash covers (so
//! editing a `.bin` beside the `.gltf` changes the hash) and what a farm copies.

use crate::scene::loader::json_chunk;
use crate::util::error::{Error, Result};

/// The external files a scene names, each as its path relative to the scene's folder (the
/// decoded `uri`): every buffer and image (`uri`s that are not `data:`, percent-decoded, as
/// the loader reads them; a `.glb`'s from its JSON chunk), then the environment map of the
/// default scene's `extras.render.environment.uri`, in that order. A missing buffer is an error
/// (the scene could not load); a missing image or map is left out.
pub fn scene_files(path: &std::path::Path) -> Result<Vec<String>> {
    let bytes = std::fs::read(path).map_err(|e| Error::scene(path, e.to_string()))?;
    named_files(path, &bytes)
}

/// [`scene_files`] of the scene at `path` whose bytes are `bytes`.
fn named_files(path: &std::path::Path, bytes: &[u8]) -> Result<Vec<String>> {
    let Some(json) = json_chunk(bytes) else {
        return Ok(Vec::new());
    };
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let mut out = Vec::new();
    for (list, required) in [("buffers", true), ("images", false)] {
        let uris = json[list].as_array().into_iter().flatten();
        for uri in uris
            .filter_map(|b| b["uri"].as_str())
            .filter(|u| !u.starts_with("data:"))
        {
            let rel = percent_decode(uri);
            match dir.join(&rel).metadata() {
                Ok(_) => out.push(rel),
                Err(e) if required => return Err(Error::scene(dir.join(&rel), e.to_string())),
                Err(_) => {}
            }
        }
    }
    // The default scene's environment map, its uri as the loader reads it (not decoded).
    let scene = json["scene"].as_u64().unwrap_or(0) as usize;
    let environment = json["scenes"][scene]["extras"]["render"]["environment"]["uri"].as_str();
    if let Some(uri) = environment.filter(|u| !u.starts_with("data:") && dir.join(u).metadata().is_ok()) {
        out.push(uri.to_string());
    }
    Ok(out)
}

/// The bytes a scene is made of: the glTF file, then every file [`scene_files`] lists, in
/// order; a part's scene hash covers them all, so editing a `.bin` beside the `.gltf`
/// changes it.
pub fn scene_bytes(path: &std::path::Path) -> Result<Vec<u8>> {
    let read = |p: &std::path::Path| std::fs::read(p).map_err(|e| Error::scene(p, e.to_string()));
    let mut bytes = read(path)?;
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    for rel in named_files(path, &bytes)? {
        bytes.extend(read(&dir.join(rel))?);
    }
    Ok(bytes)
}

/// Copies the scene at `path` and every file it names into folder `to` (their paths
/// relative to it kept); the copy's glTF path. Refused for a file named outside the scene's
/// folder (`..` or an absolute path), which the copy could not place.
pub fn copy_scene(path: &std::path::Path, to: &std::path::Path) -> Result<std::path::PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::scene(path, "not a file name"))?;
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let copy = |from: &std::path::Path, into: &std::path::Path| -> Result<()> {
        if let Some(parent) = into.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::output(parent, e))?;
        }
        std::fs::copy(from, into)
            .map(|_| ())
            .map_err(|e| Error::output(into, e))
    };
    for rel in scene_files(path)? {
        let r = std::path::Path::new(&rel);
        if r.is_absolute() || r.components().any(|c| c == std::path::Component::ParentDir) {
            return Err(Error::scene(
                path,
                format!("it names {rel} outside its folder: a farm cannot copy it beside the scene"),
            ));
        }
        copy(&dir.join(r), &to.join(r))?;
    }
    let target = to.join(name);
    copy(path, &target)?;
    Ok(target)
}

/// `%XX` escapes of a URI decoded (what glTF's relative URIs use for spaces and the like).
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copied_scene_has_the_same_files_and_bytes() {
        let dir = std::env::temp_dir().join(format!("photonmap-copy-{}", std::process::id()));
        let (from, to) = (dir.join("from"), dir.join("to"));
        std::fs::create_dir_all(from.join("sub")).unwrap();
        let gltf = from.join("s.gltf");
        std::fs::write(
            &gltf,
            r#"{"buffers":[{"uri":"sub/b%20c.bin"},{"uri":"data:,x"}],"images":[{"uri":"gone.png"}],
               "scenes":[{"extras":{"render":{"environment":{"uri":"sky.exr"}}}}]}"#,
        )
        .unwrap();
        std::fs::write(from.join("sub/b c.bin"), b"buffer").unwrap();
        std::fs::write(from.join("sky.exr"), b"map").unwrap();
        assert_eq!(scene_files(&gltf).unwrap(), ["sub/b c.bin", "sky.exr"]);
        let copy = copy_scene(&gltf, &to).unwrap();
        assert_eq!(copy, to.join("s.gltf"));
        assert_eq!(scene_bytes(&copy).unwrap(), scene_bytes(&gltf).unwrap());
        // A file named outside the scene's folder cannot be placed beside the copy.
        std::fs::write(&gltf, r#"{"buffers":[{"uri":"../x.bin"}]}"#).unwrap();
        std::fs::write(dir.join("x.bin"), b"x").unwrap();
        assert!(copy_scene(&gltf, &dir.join("to2")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
