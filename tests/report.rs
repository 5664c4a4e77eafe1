//! Every kind of report the binary writes (a render, the oracle's, a time budget's, a
//! progressive part's and a merge's) validates against `docs/report.schema.json`, and its
//! named values read by name, as `jq .stages.final_gather.seconds` does.

#[path = "common/gltf.rs"]
mod gltf_writer;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn tmpdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("photonmap-report-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `photonmap ARGS --report REPORT` and returns the report.
fn report<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S], report: &Path) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args(args)
        .arg("--report")
        .arg(report)
        .output()
        .expect("run photonmap");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&std::fs::read(report).expect("report written")).expect("report is JSON")
}

#[test]
fn every_report_validates_against_the_schema_and_reads_by_name() {
    let schema: Value = serde_json::from_slice(
        &std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/report.schema.json")).unwrap(),
    )
    .expect("the schema is JSON");
    let validator = jsonschema::validator_for(&schema).expect("the schema compiles");
    let dir = tmpdir();
    // A name past ASCII: the EXR header escapes it (Python's OpenEXR refuses other bytes).
    let scene = dir.join("scène.gltf");
    std::fs::write(&scene, serde_json::to_vec(&gltf_writer::scene(None)).unwrap()).unwrap();
    let scene = scene.to_str().unwrap().to_string();
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let tiny = [
        "--quiet",
        "--spp",
        "1",
        "--gather-rays",
        "2",
        "--photons",
        "2000",
        "--caustic-photons",
        "0",
    ];
    let render = |extra: &[&str], out: &str| -> Vec<String> {
        let mut a: Vec<String> = vec!["render".into(), scene.clone(), "-o".into(), out.into()];
        a.extend(tiny.iter().chain(extra).map(|s| s.to_string()));
        a
    };
    let (single, oracle, budget, part0, part1) = (
        path("single.exr"),
        path("oracle.exr"),
        path("budget.exr"),
        path("part0.exr"),
        path("part1.exr"),
    );
    let passes = ["--progressive", "--passes", "2"];
    let reports = [
        (
            "render",
            report(&render(&["--aov", "all"], &single), &dir.join("single.json")),
        ),
        (
            "oracle",
            report(&render(&["--method", "path"], &oracle), &dir.join("oracle.json")),
        ),
        (
            "time budget",
            report(
                &render(&["--time-budget", "2"], &budget),
                &dir.join("budget.json"),
            ),
        ),
        (
            "part 0",
            report(
                &render(&[&passes[..], &["--only", "0..1"]].concat(), &part0),
                &dir.join("part0.json"),
            ),
        ),
        (
            "part 1",
            report(
                &render(&[&passes[..], &["--only", "1..2"]].concat(), &part1),
                &dir.join("part1.json"),
            ),
        ),
        (
            "merge",
            report(
                &[
                    "merge",
                    &path("part0.sums"),
                    &path("part1.sums"),
                    "-o",
                    &path("merged.exr"),
                ],
                &dir.join("merged.json"),
            ),
        ),
    ];
    for (name, r) in &reports {
        let errors: Vec<String> = validator
            .iter_errors(r)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{name}: {errors:#?}");
        assert_eq!(r["schema"], 2, "{name}");
        assert!(
            r["command_line"][0]
                .as_str()
                .is_some_and(|c| c.ends_with("photonmap")),
            "{name}"
        );
        assert!(
            r["stages"].as_object().is_some_and(|s| !s.is_empty()),
            "{name}: no stages"
        );
    }
    let single = &reports[0].1;
    assert_eq!(single["kind"], "render");
    assert!(
        single["stages"]["render_tiles"]["seconds"]
            .as_f64()
            .is_some_and(|t| t >= 0.0),
        "{}",
        single["stages"]
    );
    assert_eq!(
        single["stats"]["effects"]["caustics"]["on"], false,
        "{}",
        single["stats"]["effects"]
    );
    assert!(single["stats"]["emitted"].is_object(), "{}", single["stats"]);
    assert!(reports[1].1["stages"]["render_path_traced"]["seconds"].is_number());
    assert!(reports[2].1["budget"].is_object());
    let merged = &reports[5].1;
    assert_eq!(merged["kind"], "merge");
    assert_eq!(merged["passes"], serde_json::json!([0, 2]));
    // The merge sums the parts' stage times.
    let t = |r: &Value| r["stages"]["render_tiles"]["seconds"].as_f64().unwrap();
    assert!((t(merged) - t(&reports[3].1) - t(&reports[4].1)).abs() < 1e-9);
    // The EXR's header says how it was made; a pixel no sample hit is 1e10 m deep.
    let header: std::collections::HashMap<String, String> =
        photonmap::render::exr::read_header(Path::new(&path("single.exr")))
            .unwrap()
            .into_iter()
            .collect();
    for key in [
        "version",
        "commandLine",
        "scene",
        "seed",
        "method",
        "spp",
        "renderSeconds",
        "stage/render_tiles",
    ] {
        assert!(header.contains_key(key), "no {key} in the header: {header:?}");
    }
    assert_eq!(header["method"], "photon");
    assert!(
        header["scene"].ends_with("sc\\u{e8}ne.gltf") && header["scene"].is_ascii(),
        "{header:?}"
    );
    assert_eq!(header["spp"], "1");
    assert!(header["commandLine"].contains("--aov all"), "{header:?}");
    assert!(header["renderSeconds"].parse::<f64>().unwrap() > 0.0);
    let merged_header: std::collections::HashMap<String, String> =
        photonmap::render::exr::read_header(Path::new(&path("merged.exr")))
            .unwrap()
            .into_iter()
            .collect();
    assert_eq!(merged_header["passes"], "2", "{merged_header:?}");
    // Under a time budget the header counts the passes rendered, as the report does.
    let budget_header: std::collections::HashMap<String, String> =
        photonmap::render::exr::read_header(Path::new(&path("budget.exr")))
            .unwrap()
            .into_iter()
            .collect();
    let rendered = reports[2].1["progressive"]["passes"].as_array().unwrap().len();
    assert_eq!(budget_header["passes"], rendered.to_string(), "{budget_header:?}");
    // The command line pastes back into a shell: the non-ASCII path is one quoted word.
    assert!(
        header["commandLine"].contains(&format!(" '{}' ", header["scene"])),
        "{header:?}"
    );
    let (w, h, channels) = photonmap::render::exr::read_channels(Path::new(&path("single.exr"))).unwrap();
    let depth = &channels.iter().find(|(n, _)| n == "depth.Z").unwrap().1;
    let centre = depth[(h / 2 * w + w / 2) as usize];
    assert!((centre - 3.0).abs() < 0.05, "the quad is 3 m away: {centre}");
    assert_eq!(
        depth[0],
        photonmap::render::exr::MISS_DEPTH,
        "a corner sees only the background"
    );
    // Arrays of pairs, the old form, are refused.
    let mut old = single.clone();
    old["stages"] = serde_json::json!([["final_gather", 1.0]]);
    assert!(!validator.is_valid(&old), "the schema accepts schema 1's stages");
    std::fs::remove_dir_all(&dir).ok();
}
