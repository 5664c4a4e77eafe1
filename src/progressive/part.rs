//! Part files: a range of passes' sums with a header that names the scene (and its hash),
//! the settings and the passes, so parts rendered apart (the farm's tasks, `--only`) merge
//! into one render, or are refused naming the file and the reason.

use std::ops::Range;

use crate::progressive::sums::{LAYER_CHANNELS, PLAIN_CHANNELS, PassSums};
use crate::render::window::PixelWindow;
use crate::util::error::{Error, Result};

/// Format tag of a part file.
const PART_FORMAT: &str = "photonmap-pass-sums/5";

/// What a part file says about itself (its first line, JSON).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartHeader {
    /// The format tag, `photonmap-pass-sums/5` (4: `max_depth` became optional; 5: the
    /// coverage summed as the last channel).
    pub format: String,
    /// The scene file, as given (or "embedded:cornell-box").
    pub scene: String,
    /// FNV-1a hash of the scene's bytes: the file and the buffers and images it names (the
    /// name, for the embedded scene), hex.
    pub scene_hash: String,
    /// Every render setting (the pass range aside), as JSON.
    pub settings: serde_json::Value,
    /// Passes summed: `passes[0]..passes[1]`.
    pub passes: [u32; 2],
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Fixed-point channels per pixel ([`PassSums::channels`]); absent in older formats,
    /// which the format tag then refuses.
    #[serde(default)]
    pub channels: usize,
    /// A region render's place (`--crop`): its window of the frame, whose width and
    /// height are `frame`; absent, the sums are the whole frame's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crop: Option<PartCrop>,
}

/// Where a part's sums lie in the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PartCrop {
    /// The window the sums cover.
    pub window: PixelWindow,
    /// The frame's width and height, pixels.
    pub frame: [u32; 2],
}

/// 64-bit FNV-1a of `bytes`, hex.
fn fnv1a(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// The hash a part's header names its scene by: FNV-1a of the scene's bytes (the file and
/// every file it names, [`crate::scene::loader::files::scene_bytes`]), or of the embedded
/// scene's name for `None`; hex.
pub fn scene_hash(scene: Option<&std::path::Path>) -> Result<String> {
    Ok(match scene {
        Some(p) => fnv1a(&crate::scene::loader::files::scene_bytes(p)?),
        None => fnv1a(b"embedded:cornell-box"),
    })
}

impl PartHeader {
    /// The header of passes `range` of `scene` (a glTF file, or the embedded scene) under
    /// `settings`, for `sums`.
    pub fn new(
        scene: Option<&std::path::Path>,
        settings: &impl serde::Serialize,
        range: Range<u32>,
        sums: &PassSums,
    ) -> Result<Self> {
        let name = scene.map_or("embedded:cornell-box".to_string(), |p| p.display().to_string());
        let hash = scene_hash(scene)?;
        Ok(Self {
            format: PART_FORMAT.to_string(),
            scene: name,
            scene_hash: hash,
            settings: serde_json::to_value(settings).map_err(|e| Error::Other(e.to_string()))?,
            passes: [range.start, range.end],
            width: sums.width,
            height: sums.height,
            channels: sums.channels,
            crop: None,
        })
    }

    /// The frame's width and height (the sums' own, for a part of the whole frame).
    pub fn frame(&self) -> [u32; 2] {
        self.crop.map_or([self.width, self.height], |c| c.frame)
    }
}

/// Writes a part: the header as one JSON line, then little-endian integers, each array
/// row-major: the i64 sums (`channels` a pixel), then with layers the i128 squares (RGB a
/// pixel), the u64 sample counts and the u64 hit counts. Written to a temporary file and
/// renamed.
pub fn write_part(path: &std::path::Path, header: &PartHeader, sums: &PassSums) -> Result<()> {
    let mut bytes = serde_json::to_vec(header).map_err(|e| Error::output(path, e))?;
    bytes.push(b'\n');
    for c in &sums.sums {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    for c in sums.squares.iter().flatten() {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    for c in sums.samples.iter().chain(&sums.hits) {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    // The temporary name is the host's and process's own: two attempts of one task (on one
    // node or two) never share it.
    let host = crate::util::report::host_name().unwrap_or_default();
    let tmp = path.with_extension(format!("sums.{host}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, &bytes).map_err(|e| Error::output(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::output(path, e))
}

/// A part file's first line, its header as written (JSON, no newline), without its sums.
pub fn read_part_header_line(path: &std::path::Path) -> Result<Vec<u8>> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).map_err(|e| Error::Part {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut line = Vec::new();
    std::io::BufReader::new(file)
        .read_until(b'\n', &mut line)
        .map_err(|e| Error::Part {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    if line.last() == Some(&b'\n') {
        line.pop();
    }
    Ok(line)
}

/// The header of a part file alone (its first line), without reading its sums.
pub fn read_part_header(path: &std::path::Path) -> Result<PartHeader> {
    serde_json::from_slice(&read_part_header_line(path)?).map_err(|e| Error::Part {
        path: path.to_path_buf(),
        reason: format!("not a part file: {e}"),
    })
}

/// Reads a part written by [`write_part`].
pub fn read_part(path: &std::path::Path) -> Result<(PartHeader, PassSums)> {
    let bad = |reason: String| Error::Part {
        path: path.to_path_buf(),
        reason,
    };
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        let sums = path.with_extension("sums");
        return Err(bad(if sums.exists() {
            format!(
                "an image, not a part's sums: merge {} (written beside it)",
                sums.display()
            )
        } else {
            "an image, not a part's sums: `render --only I..J -o X.exr` writes them as X.sums".into()
        }));
    }
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let nl = bytes
        .iter()
        .position(|b| *b == b'\n')
        .ok_or_else(|| bad("not a part file (no header line)".into()))?;
    let header: PartHeader =
        serde_json::from_slice(&bytes[..nl]).map_err(|e| bad(format!("not a part file: {e}")))?;
    if header.format != PART_FORMAT {
        return Err(bad(format!("format {} is not {PART_FORMAT}", header.format)));
    }
    let layers = match header.channels {
        PLAIN_CHANNELS => false,
        LAYER_CHANNELS => true,
        c => {
            return Err(bad(format!(
                "{c} channels a pixel: neither {PLAIN_CHANNELS} nor {LAYER_CHANNELS}"
            )));
        }
    };
    if let Some(c) = header.crop {
        let w = c.window;
        if (w.width(), w.height()) != (header.width, header.height) || !w.fits(c.frame[0], c.frame[1]) {
            return Err(bad(format!(
                "its crop {} is not its {}x{} sums or outside its {}x{} frame",
                w.to_arg(),
                header.width,
                header.height,
                c.frame[0],
                c.frame[1]
            )));
        }
    }
    let n = header.width as usize * header.height as usize;
    let mut sums = PassSums::new(header.width, header.height, layers);
    let expected = n * (8 * header.channels + if layers { 3 * 16 + 8 + 8 } else { 0 });
    let body = &bytes[nl + 1..];
    if body.len() != expected {
        return Err(bad(format!(
            "{} bytes of sums for a {}x{} image of {} channels (expected {expected})",
            body.len(),
            header.width,
            header.height,
            header.channels,
        )));
    }
    let (a, rest) = body.split_at(n * 8 * header.channels);
    for (c, b) in sums.sums.iter_mut().zip(a.chunks_exact(8)) {
        *c = i64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
    let (q, counts) = rest.split_at(if layers { n * 48 } else { 0 });
    for (c, b) in sums.squares.iter_mut().flatten().zip(q.chunks_exact(16)) {
        *c = i128::from_le_bytes(b.try_into().expect("16 bytes"));
    }
    for (c, b) in sums
        .samples
        .iter_mut()
        .chain(&mut sums.hits)
        .zip(counts.chunks_exact(8))
    {
        *c = u64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
    sums.passes = header.passes[1].saturating_sub(header.passes[0]);
    Ok((header, sums))
}

/// A part read from its file.
type Part = (std::path::PathBuf, (PartHeader, PassSums));

/// Checks that `parts` (of one window, sorted by first pass) cover passes 0..`total` once.
fn check_passes(parts: &[&Part], total: u32) -> Result<()> {
    let mut next = 0;
    for (p, (h, _)) in parts {
        let [i, j] = h.passes;
        if i < next {
            return Err(Error::Part {
                path: p.clone(),
                reason: format!("passes {i}..{j} overlap another part's passes before {next}"),
            });
        }
        if i > next {
            return Err(Error::Part {
                path: p.clone(),
                reason: format!("passes {next}..{i} are missing (before this part's): merge every part"),
            });
        }
        next = j;
    }
    if next != total {
        let (p, (h, _)) = parts[0];
        let of = h
            .crop
            .map_or(String::new(), |c| format!(" of crop {}", c.window.to_arg()));
        return Err(Error::Part {
            path: p.clone(),
            reason: format!("passes {next}..{total} are missing (of {total}){of}: merge every part"),
        });
    }
    Ok(())
}

/// Adds the parts in `paths` (any order) into the sums of one render: refused, naming the
/// file, if a part is of another scene, settings, frame or layout, or overlaps another, and
/// refused if the parts do not cover all N passes. Parts of region renders (`--crop`) sum
/// pass by pass within their window; the windows of several must tile the frame, and are
/// assembled into it (one window alone merges into that window).
pub fn merge_parts(paths: &[std::path::PathBuf]) -> Result<(PartHeader, PassSums)> {
    let first = paths
        .first()
        .ok_or_else(|| Error::Settings("merge: no parts given".into()))?;
    let mut parts: Vec<Part> = Vec::new();
    for p in paths {
        parts.push((p.clone(), read_part(p)?));
    }
    let h0 = parts[0].1.0.clone();
    let total = h0.settings["progressive"]["passes"]
        .as_u64()
        .ok_or_else(|| Error::Part {
            path: first.clone(),
            reason: "its settings name no progressive pass count".into(),
        })? as u32;
    for (p, (h, _)) in &parts[1..] {
        let differs = |what: &str| Error::Part {
            path: p.clone(),
            reason: format!("another {what} than {}", first.display()),
        };
        if h.scene_hash != h0.scene_hash {
            return Err(differs("scene"));
        }
        if h.settings != h0.settings {
            return Err(differs("settings"));
        }
        if (h.frame(), h.channels) != (h0.frame(), h0.channels) {
            return Err(differs("image size or layout"));
        }
    }
    parts.sort_by_key(|(_, (h, _))| h.passes[0]);
    // One group of parts per window, each covering every pass.
    let mut windows: Vec<Option<PixelWindow>> = Vec::new();
    for (_, (h, _)) in &parts {
        let w = h.crop.map(|c| c.window);
        if !windows.contains(&w) {
            windows.push(w);
        }
    }
    let [fw, fh] = h0.frame();
    let layers = h0.channels == LAYER_CHANNELS;
    // A part's window in the frame: its crop, or the whole frame.
    let window = |w: Option<PixelWindow>| w.unwrap_or(PixelWindow::full(fw, fh));
    let mut merged = Vec::new();
    for w in &windows {
        let group: Vec<&Part> = parts
            .iter()
            .filter(|(_, (h, _))| h.crop.map(|c| c.window) == *w)
            .collect();
        check_passes(&group, total)?;
        let mut sums = PassSums::new(window(*w).width(), window(*w).height(), layers);
        for (_, (_, s)) in &group {
            sums.merge(s)?;
        }
        merged.push((group[0].0.clone(), *w, sums));
    }
    let mut header = h0;
    header.passes = [0, total];
    if merged.len() == 1 {
        let (_, w, sums) = merged.pop().expect("one window");
        header.crop = w.map(|window| PartCrop {
            window,
            frame: [fw, fh],
        });
        (header.width, header.height) = (sums.width, sums.height);
        return Ok((header, sums));
    }
    // Several windows: they must tile the frame.
    for (k, (p, w, _)) in merged.iter().enumerate() {
        let w = window(*w);
        for (q, v, _) in &merged[..k] {
            if window(*v).overlaps(&w) {
                return Err(Error::Part {
                    path: p.clone(),
                    reason: format!("its pixels {} overlap those of {}", w.to_arg(), q.display()),
                });
            }
        }
    }
    let covered: u32 = merged.iter().map(|(_, w, _)| window(*w).len()).sum();
    if covered != fw * fh {
        return Err(Error::Part {
            path: first.clone(),
            reason: format!(
                "the crops cover {covered} of the frame's {fw}x{fh} pixels: merge crops that tile the frame"
            ),
        });
    }
    let mut sums = PassSums::new(fw, fh, layers);
    for (_, w, s) in &merged {
        sums.place(s, window(*w));
    }
    header.crop = None;
    (header.width, header.height) = (fw, fh);
    Ok((header, sums))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_hash_covers_external_buffers() {
        let dir = std::env::temp_dir().join(format!("photonmap-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("s.gltf");
        // A percent-encoded name (as the loader decodes it), a data URI, and an image that
        // is not there (skipped: the loader does not read it).
        std::fs::write(
            &gltf,
            r#"{"buffers":[{"uri":"s%20b.bin"},{"uri":"data:,x"}],"images":[{"uri":"gone.png"}]}"#,
        )
        .unwrap();
        let hash = |bin: &[u8]| {
            std::fs::write(dir.join("s b.bin"), bin).unwrap();
            let sums = PassSums::new(1, 1, false);
            PartHeader::new(Some(&gltf), &serde_json::json!({}), 0..1, &sums)
                .unwrap()
                .scene_hash
        };
        let (a, b, a2) = (hash(b"one"), hash(b"two"), hash(b"one"));
        assert_ne!(a, b, "editing the .bin must change the hash");
        assert_eq!(a, a2);
        std::fs::remove_file(dir.join("s b.bin")).unwrap();
        assert!(
            PartHeader::new(
                Some(&gltf),
                &serde_json::json!({}),
                0..1,
                &PassSums::new(1, 1, false)
            )
            .is_err(),
            "a missing buffer is an error"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
