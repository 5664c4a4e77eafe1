//! The files a glTF scene is made of: the file itself, then every buffer and image its
//! `uri`s name beside it (percent-decoded, as the loader reads them): what a part file's
//! scene hash covers, so editing a `.bin` beside the `.gltf` changes the hash.

use crate::scene::loader::json_chunk;
use crate::util::error::{Error, Result};

/// The bytes a scene is made of: the glTF file, then every external file its buffers and
/// images name (`uri`s that are not `data:`, percent-decoded, as the loader reads them; a
/// `.glb`'s from its JSON chunk), in the order listed; a part's scene hash covers them all,
/// so editing a `.bin` beside the `.gltf` changes it. A missing buffer is an error (the
/// scene could not load); a missing image is skipped.
pub fn scene_bytes(path: &std::path::Path) -> Result<Vec<u8>> {
    let read = |p: &std::path::Path| std::fs::read(p).map_err(|e| Error::scene(p, e.to_string()));
    let mut bytes = read(path)?;
    let Some(json) = json_chunk(&bytes) else {
        return Ok(bytes);
    };
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    for (list, required) in [("buffers", true), ("images", false)] {
        for uri in json[list]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|b| b["uri"].as_str())
        {
            if uri.starts_with("data:") {
                continue;
            }
            let file = dir.join(percent_decode(uri));
            match std::fs::read(&file) {
                Ok(b) => bytes.extend(b),
                Err(e) if required => return Err(Error::scene(&file, e.to_string())),
                Err(_) => {}
            }
        }
    }
    Ok(bytes)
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
