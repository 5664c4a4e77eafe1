//! Bad input through the binary: every fault exits non-zero with one line that names the
//! file and the fault (no panic, no backtrace), and an existing output is never truncated.

#[path = "common/gltf.rs"]
mod gltf_writer;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{Value, json};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("photonmap-bad-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `photonmap render SCENE -o OUT` with tiny settings; returns (success, stderr).
fn render(scene: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let (code, err) = render_code(scene, out, extra);
    (code == 0, err)
}

/// [`render`]'s exit code and stderr.
fn render_code(scene: &Path, out: &Path, extra: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .arg("render")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args([
            "--quiet",
            "--spp",
            "1",
            "--gather-rays",
            "1",
            "--photons",
            "200",
            "--caustic-photons",
            "200",
        ])
        .args(extra)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run photonmap");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

/// Writes `json` (or raw bytes) as `name` and checks the binary refuses it cleanly with a
/// message naming the file and containing `fault`.
fn refuses(name: &str, contents: &[u8], fault: &str) {
    let dir = tmpdir(name);
    let scene = dir.join(format!("{name}.gltf"));
    std::fs::write(&scene, contents).unwrap();
    let out = dir.join("out.exr");
    let (code, err) = render_code(&scene, &out, &[]);
    assert_eq!(code, 3, "{name}: a scene file's fault exits 3: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{name}: expected one line, got:\n{err}");
    assert!(
        err.contains(&scene.display().to_string()),
        "{name}: message does not name the file: {err}"
    );
    assert!(
        err.to_lowercase().contains(&fault.to_lowercase()),
        "{name}: expected '{fault}' in: {err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{name}: {err}"
    );
    assert!(!out.exists(), "{name}: wrote an output");
    std::fs::remove_dir_all(&dir).ok();
}

fn with(mut v: Value, edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    edit(&mut v);
    serde_json::to_vec(&v).unwrap()
}

#[test]
fn a_valid_minimal_scene_renders() {
    let dir = tmpdir("valid");
    let scene = dir.join("ok.gltf");
    std::fs::write(&scene, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let out = dir.join("ok.exr");
    let (ok, err) = render(&scene, &out, &[]);
    assert!(ok, "{err}");
    assert!(
        std::fs::read(&out)
            .unwrap()
            .starts_with(&[0x76, 0x2f, 0x31, 0x01]),
        "not an EXR"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn malformed_json() {
    refuses(
        "malformed",
        br#"{"asset": {"version": "2.0"}, "scenes": [ "#,
        "EOF",
    );
}

#[test]
fn missing_buffer() {
    let v = with(gltf_writer::scene(None), |v| {
        v["buffers"][0]["uri"] = json!("does-not-exist.bin")
    });
    // The fault is the missing buffer file. The loader's message names the scene and the
    // OS error ("No such file or directory"), not the buffer's URI; an empty pattern here
    // would accept any message at all.
    refuses("missing-buffer", &v, "no such file or directory");
}

#[test]
fn out_of_range_accessor() {
    let v = with(gltf_writer::scene(None), |v| {
        v["accessors"][0]["count"] = json!(400)
    });
    refuses("accessor-range", &v, "accessor 0 needs");
}

#[test]
fn position_accessor_past_the_end() {
    // gltf-json 1.4.1 indexes this one unchecked while validating: the loader's own check
    // must refuse it first (no panic hook, no backtrace).
    let v = with(gltf_writer::scene(None), |v| {
        v["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99)
    });
    refuses("position-index", &v, "attribute POSITION names accessor 99");
}

#[test]
fn empty_accessor() {
    let v = with(gltf_writer::scene(None), |v| {
        v["accessors"][0]["count"] = json!(0)
    });
    refuses("empty-accessor", &v, "accessor 0 is empty");
}

#[test]
fn out_of_range_index() {
    let mut s = gltf_writer::scene(None);
    // Point the index view at a buffer holding index 7 for a 4-vertex mesh.
    let mut buf = Vec::new();
    for c in [0.0f32; 12] {
        buf.extend_from_slice(&c.to_le_bytes());
    }
    for i in [0u32, 1, 7, 0, 2, 3] {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    s["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        gltf_writer::base64(&buf)
    ));
    refuses(
        "index-range",
        &serde_json::to_vec(&s).unwrap(),
        "index 7 out of range",
    );
}

#[test]
fn nan_and_inf_positions() {
    let nan = gltf_writer::scene(Some([
        [f32::NAN, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ]));
    refuses("nan", &serde_json::to_vec(&nan).unwrap(), "non-finite position");
    let inf = gltf_writer::scene(Some([
        [-1.0, -1.0, 0.0],
        [f32::INFINITY, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ]));
    refuses("inf", &serde_json::to_vec(&inf).unwrap(), "non-finite position");
}

#[test]
fn unsupported_required_extension() {
    let v = with(gltf_writer::scene(None), |v| {
        v["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        v["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    });
    refuses("extension", &v, "KHR_draco_mesh_compression");
}

/// `json` in a binary glTF container: the 12-byte header and one JSON chunk (its buffers
/// keep their data URIs).
fn glb(json: &[u8]) -> Vec<u8> {
    let mut chunk = json.to_vec();
    chunk.resize(chunk.len().next_multiple_of(4), b' ');
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((20 + chunk.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&chunk);
    out
}

#[test]
fn glb_files_get_the_required_extension_checks() {
    // An unsupported required extension is refused in a .glb as in a .gltf.
    let draco = with(gltf_writer::scene(None), |v| {
        v["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        v["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    });
    let dir = tmpdir("glb");
    let scene = dir.join("draco.glb");
    std::fs::write(&scene, glb(&draco)).unwrap();
    let (ok, err) = render(&scene, &dir.join("out.exr"), &[]);
    assert!(!ok, "accepted a .glb requiring Draco");
    assert!(
        err.contains("draco.glb") && err.contains("KHR_draco_mesh_compression"),
        "{err}"
    );
    // A required KHR_materials_volume (which gltf-json refuses although it parses it) is
    // taken off the list inside the GLB's JSON chunk, and the file renders.
    let volume = with(gltf_writer::scene(None), |v| {
        v["extensionsUsed"] = json!(["KHR_materials_volume"]);
        v["extensionsRequired"] = json!(["KHR_materials_volume"]);
    });
    let scene = dir.join("volume.glb");
    std::fs::write(&scene, glb(&volume)).unwrap();
    let (ok, err) = render(&scene, &dir.join("out.exr"), &[]);
    assert!(ok, "a .glb requiring KHR_materials_volume: {err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn non_triangle_primitive() {
    let v = with(gltf_writer::scene(None), |v| {
        v["meshes"][0]["primitives"][0]["mode"] = json!(1)
    });
    refuses("lines", &v, "triangles only");
}

#[test]
fn negative_ior() {
    let v = with(gltf_writer::scene(None), |v| {
        v["extensionsUsed"] = json!(["KHR_materials_transmission", "KHR_materials_ior"]);
        v["materials"][0]["extensions"] = json!({
            "KHR_materials_transmission": {"transmissionFactor": 1.0},
            "KHR_materials_ior": {"ior": -1.5}
        });
    });
    refuses("ior", &v, "ior");
}

#[test]
fn empty_scene() {
    let v = with(gltf_writer::scene(None), |v| v["scenes"][0]["nodes"] = json!([1]));
    refuses("empty", &v, "no triangles");
}

#[test]
fn scene_without_camera() {
    let v = with(gltf_writer::scene(None), |v| v["scenes"][0]["nodes"] = json!([0]));
    refuses("camera", &v, "no camera in the scene");
}

#[test]
fn missing_file() {
    let dir = tmpdir("missing");
    let scene = dir.join("nothing-here.gltf");
    let (code, err) = render_code(&scene, &dir.join("o.exr"), &[]);
    assert!(
        code == 3
            && err.lines().count() == 1
            && err.contains("nothing-here.gltf")
            && !err.contains("panicked"),
        "exit {code}: {err}"
    );
    assert!(err.contains("photonmap scenes"), "the fix is named: {err}");
}

#[test]
fn output_folder_that_does_not_exist() {
    let dir = tmpdir("outdir");
    let scene = dir.join("ok.gltf");
    std::fs::write(&scene, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let out = dir.join("no/such/folder/out.exr");
    let (code, err) = render_code(&scene, &out, &[]);
    assert!(code == 4 && err.lines().count() == 1, "exit {code}: {err}");
    assert!(err.contains("out.exr") && err.contains("does not exist"), "{err}");
}

#[test]
fn photon_request_beyond_memory_is_refused_before_allocation() {
    let dir = tmpdir("memory");
    let scene = dir.join("ok.gltf");
    std::fs::write(&scene, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let start = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args([
            "render",
            "--quiet",
            "--photons",
            "4000000000",
            "--caustic-photons",
            "4000000000",
            "-o",
        ])
        .arg(dir.join("o.exr"))
        .arg(&scene)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(5) && err.contains("bytes") && err.lines().count() == 1,
        "exit {:?}: {err}",
        o.status.code()
    );
    assert!(
        start.elapsed().as_secs() < 10,
        "refusal must come before any work"
    );
}

#[test]
fn an_existing_output_is_never_truncated() {
    let dir = tmpdir("atomic");
    let out = dir.join("keep.exr");
    std::fs::write(&out, b"previous image").unwrap();
    let bad = dir.join("bad.gltf");
    std::fs::write(&bad, b"{ not json").unwrap();
    let (ok, _) = render(&bad, &out, &[]);
    assert!(!ok);
    assert_eq!(std::fs::read(&out).unwrap(), b"previous image");
    // A good render replaces it whole, and leaves no temporary file behind.
    let good = dir.join("good.gltf");
    std::fs::write(&good, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let (ok, err) = render(&good, &out, &[]);
    assert!(ok, "{err}");
    assert!(
        std::fs::read(&out)
            .unwrap()
            .starts_with(&[0x76, 0x2f, 0x31, 0x01])
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// `--strict` refuses a file asking for what photonmap does not render (here a material
/// extension it does not model and an animation), naming the file and each feature; the
/// same file renders without it (the features are noted, not fatal).
#[test]
fn strict_refuses_unrendered_features() {
    let dir = tmpdir("strict");
    let scene = dir.join("sheen.gltf");
    let mut v = gltf_writer::scene(None);
    v["materials"][0]["extensions"] = json!({"KHR_materials_sheen": {"sheenColorFactor": [1.0, 1.0, 1.0]}});
    v["animations"] = json!([{"channels": [], "samplers": []}]);
    std::fs::write(&scene, serde_json::to_vec(&v).unwrap()).unwrap();
    let out = dir.join("out.exr");
    let (ok, err) = render(&scene, &out, &["--strict"]);
    assert!(!ok && err.lines().count() == 1, "{err}");
    for want in [
        "sheen.gltf",
        "--strict",
        "KHR_materials_sheen ignored",
        "animations ignored",
    ] {
        assert!(err.contains(want), "no {want} in: {err}");
    }
    assert!(!out.exists());
    let (ok, err) = render(&scene, &out, &[]);
    assert!(ok && out.exists(), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `photonmap scenes` lists the project's scenes; `render --scene NAME` renders one of them
/// (the glossy Cornell box here, with its textures) and refuses an unknown name, listing
/// the known ones.
#[test]
fn named_scenes_render_and_unknown_names_are_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .arg("scenes")
        .output()
        .unwrap();
    let list = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && list.contains("cornell-box") && list.contains("cornell-glossy"),
        "{list}"
    );
    let dir = tmpdir("named");
    let out = dir.join("glossy.exr");
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args([
            "render",
            "--scene",
            "cornell-glossy",
            "--quiet",
            "--spp",
            "1",
            "--gather-rays",
            "1",
        ])
        .args(["--photons", "2000", "--caustic-photons", "0", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success() && out.exists(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args(["render", "--scene", "no-such-scene", "-o"])
        .arg(dir.join("x.exr"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && err.contains("no-such-scene") && err.contains("cornell-glossy"),
        "exit {:?}: {err}",
        o.status.code()
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Exit codes by class (docs/settings.md#exit-codes) from real failing commands, beside
/// those above (3 a scene file, 4 an output folder, 5 memory, 2 an unknown scene name):
/// 2 a flag clap does not know, 3 an image given to `merge` for its sums (named), 1 a farm
/// without Slurm.
#[test]
fn failures_exit_by_class_with_the_fix_named() {
    let run = |args: &[&str], path: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_photonmap"));
        c.args(args);
        if let Some(p) = path {
            c.env("PATH", p);
        }
        let o = c.output().expect("run photonmap");
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let (code, err) = run(&["render", "--no-such-flag"], None);
    assert_eq!(code, 2, "{err}");
    let dir = tmpdir("codes");
    let image = dir.join("part-0.exr");
    std::fs::write(&image, b"not read").unwrap();
    std::fs::write(image.with_extension("sums"), b"").unwrap();
    let out = dir.join("merged.exr");
    let (code, err) = run(
        &["merge", image.to_str().unwrap(), "-o", out.to_str().unwrap()],
        None,
    );
    assert_eq!(code, 3, "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("part-0.sums") && err.contains("an image"),
        "{err}"
    );
    let scene = dir.join("ok.gltf");
    std::fs::write(&scene, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let (code, err) = run(
        &[
            "farm",
            "slurm",
            scene.to_str().unwrap(),
            "-o",
            dir.join("farm.exr").to_str().unwrap(),
        ],
        Some("/nonexistent"),
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("farm: cannot run sbatch")
            && err.contains("slurm-local.sh")
            && !err.contains("invalid setting"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A render whose stderr goes to a file (a batch log) prints a plain line a pass, and
/// `--quiet` hides them but not a warning (here: what the file asks for that is not
/// rendered).
#[test]
fn a_batch_log_shows_progress_and_quiet_keeps_warnings() {
    let dir = tmpdir("log");
    let scene = dir.join("noted.gltf");
    let v = with(gltf_writer::scene(None), |v| {
        v["extensionsUsed"] = json!(["EXT_not_a_real_one"])
    });
    std::fs::write(&scene, v).unwrap();
    let out = dir.join("o.exr");
    let passes = ["--progressive", "--passes", "3"];
    let log = std::fs::File::create(dir.join("log.txt")).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .arg("render")
        .arg(&scene)
        .args([
            "--spp",
            "1",
            "--gather-rays",
            "1",
            "--photons",
            "500",
            "--caustic-photons",
            "0",
        ])
        .args(passes)
        .arg("-o")
        .arg(&out)
        .stderr(log)
        .status()
        .unwrap();
    let text = std::fs::read_to_string(dir.join("log.txt")).unwrap();
    assert!(status.success(), "{text}");
    for i in 1..=3 {
        assert!(
            text.contains(&format!("pass {i}/3 · ")),
            "pass {i} missing from the log:\n{text}"
        );
    }
    assert!(text.contains("eta"), "{text}");
    let (code, err) = render_code(&scene, &out, &passes);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("pass 1/3"), "--quiet shows progress: {err}");
    assert!(err.contains("EXT_not_a_real_one"), "--quiet hid a warning: {err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_bare_file_name_reads_its_buffers_and_sky_from_the_working_directory() {
    // `photonmap render blender-sky.gltf` run in the file's folder: its .bin and its
    // environment map are found there (the file's folder was "", which the loader took for
    // no folder at all: "external reference in slice only import").
    let dir = std::env::temp_dir().join(format!("photonmap-bare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/blender");
    for f in ["blender-sky.gltf", "blender-sky.bin", "blender-sky-env.exr"] {
        std::fs::copy(data.join(f), dir.join(f)).unwrap();
    }
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .current_dir(&dir)
        .args([
            "render",
            "blender-sky.gltf",
            "-o",
            "out.exr",
            "--quiet",
            "--resolution",
            "16x9",
            "--spp",
            "1",
            "--photons",
            "1000",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let film = photonmap::render::film::Film::read_exr(&dir.join("out.exr")).unwrap();
    assert!(film.mean().max_element() > 0.0, "lit by its sky");
}
