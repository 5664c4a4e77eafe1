//! Region renders (`--crop`): a window's pixels are the full render's, bit for bit, for
//! photon mapping and the oracle, in every channel (beauty, alpha, layers), on the embedded
//! Cornell box (direct light, caustics of its glass and chrome spheres, final gathering:
//! every stage's random numbers must follow the frame's pixel, not the window's); the EXR
//! places the window by its data window in the frame's display window; parts of four
//! quadrants (`--progressive --only`, one quadrant's passes split in two) merge
//! bit-identical to the full progressive render; crops that do not tile the frame, that
//! overlap, or a window missing passes are refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use photonmap::render::exr::read_channels;

/// The frame, pixels (odd on purpose: the quadrants are unequal).
const FRAME: (u32, u32) = (17, 11);
/// The quadrants' split.
const SPLIT: (u32, u32) = (7, 5);

fn tmpdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("photonmap-crop-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `photonmap ARGS`; its status and stderr.
fn run(args: &[String]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args(args)
        .output()
        .expect("run photonmap");
    (o.status.success(), String::from_utf8_lossy(&o.stderr).to_string())
}

/// Runs `photonmap ARGS` and fails the test if it fails.
fn ok(args: &[String]) {
    let (success, stderr) = run(args);
    assert!(success, "{args:?}: {stderr}");
}

/// The four quadrants as `--crop` values (x0,y0,x1,y1).
fn quadrants() -> [String; 4] {
    let ((w, h), (sx, sy)) = (FRAME, SPLIT);
    [
        format!("0,0,{sx},{sy}"),
        format!("{sx},0,{w},{sy}"),
        format!("0,{sy},{sx},{h}"),
        format!("{sx},{sy},{w},{h}"),
    ]
}

/// An EXR's data window (origin, size) and display window size.
fn windows(path: &Path) -> ((i32, i32), (usize, usize), (usize, usize)) {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let h = &meta.headers[0];
    let pos = h.own_attributes.layer_position;
    let display = h.shared_attributes.display_window.size;
    (
        (pos.x(), pos.y()),
        (h.layer_size.x(), h.layer_size.y()),
        (display.x(), display.y()),
    )
}

/// Asserts that `crop`'s channels equal the full frame's `full` over `window`, bit for bit.
fn same_pixels(crop: &Path, full: &Path, window: &str) {
    let v: Vec<u32> = window.split(',').map(|w| w.parse().unwrap()).collect();
    let ((ox, oy), (cw, ch), display) = windows(crop);
    assert_eq!(
        (ox as u32, oy as u32, cw as u32, ch as u32),
        (v[0], v[1], v[2] - v[0], v[3] - v[1])
    );
    assert_eq!(
        display,
        (FRAME.0 as usize, FRAME.1 as usize),
        "display window: the frame"
    );
    let (_, _, crop_channels) = read_channels(crop).unwrap();
    let (fw, _, full_channels) = read_channels(full).unwrap();
    assert_eq!(
        crop_channels.iter().map(|c| &c.0).collect::<Vec<_>>(),
        full_channels.iter().map(|c| &c.0).collect::<Vec<_>>()
    );
    for ((name, c), (_, f)) in crop_channels.iter().zip(&full_channels) {
        for y in 0..ch {
            for x in 0..cw {
                let (a, b) = (
                    c[y * cw + x],
                    f[(y + oy as usize) * fw as usize + x + ox as usize],
                );
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{}: {name} at ({x}, {y}) of crop {window}: {a} against the full render's {b}",
                    crop.display()
                );
            }
        }
    }
}

#[test]
fn crops_are_the_full_renders_pixels_and_quadrants_merge_into_it() {
    let dir = tmpdir();
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let render = |out: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["render", "-o", out, "--quiet", "--seed", "5"]
            .map(String::from)
            .to_vec();
        a.extend(
            [
                "--resolution",
                &format!("{}x{}", FRAME.0, FRAME.1),
                "--spp",
                "2",
                "--gather-rays",
                "2",
                "--photons",
                "4000",
                "--caustic-photons",
                "4000",
            ]
            .iter()
            .chain(extra)
            .map(|s| s.to_string()),
        );
        a
    };
    // One pass (photon mapping) and the oracle: each quadrant's pixels as the full frame's.
    for (name, extra) in [("photon", vec![]), ("path", vec!["--method", "path"])] {
        let full = path(&format!("{name}-full.exr"));
        ok(&render(&full, &extra));
        for (k, q) in quadrants().iter().enumerate() {
            let out = path(&format!("{name}-q{k}.exr"));
            let mut e = extra.clone();
            e.extend(["--crop", q]);
            ok(&render(&out, &e));
            same_pixels(Path::new(&out), Path::new(&full), q);
        }
    }
    // Progressive: the four quadrants' parts (the last one's passes in two parts) merge
    // into the full progressive render, bit for bit.
    let passes = ["--progressive", "--passes", "2"];
    let full = path("progressive-full.exr");
    ok(&render(&full, &passes));
    let mut parts = Vec::new();
    for (k, q) in quadrants().iter().enumerate() {
        let ranges: &[&str] = if k == 3 { &["0..1", "1..2"] } else { &["0..2"] };
        for (j, r) in ranges.iter().enumerate() {
            let out = path(&format!("part-q{k}-{j}.exr"));
            let mut e = passes.to_vec();
            e.extend(["--only", r, "--crop", q]);
            ok(&render(&out, &e));
            parts.push(path(&format!("part-q{k}-{j}.sums")));
        }
    }
    let merged = path("merged.exr");
    let mut merge: Vec<String> = vec!["merge".into()];
    merge.extend(parts.iter().cloned());
    merge.extend(["-o".into(), merged.clone()]);
    ok(&merge);
    same_pixels(
        Path::new(&merged),
        Path::new(&full),
        &format!("0,0,{},{}", FRAME.0, FRAME.1),
    );
    // One quadrant alone merges into its window; three of four are refused.
    let alone = path("alone.exr");
    ok(&["merge", &parts[0], "-o", &alone].map(String::from));
    same_pixels(
        Path::new(&alone),
        Path::new(&path("part-q0-0.exr")),
        &quadrants()[0],
    );
    let mut three: Vec<String> = vec!["merge".into()];
    three.extend(parts[..3].iter().cloned());
    three.extend(["-o".into(), path("three.exr")]);
    let (success, stderr) = run(&three);
    assert!(!success && stderr.contains("tile the frame"), "{stderr}");
    // Overlapping crops, and a window whose passes are not all there, are refused.
    let overlap = path("overlap.exr");
    ok(&render(
        &overlap,
        &[&passes[..], &["--only", "0..2", "--crop", "0,0,9,6"]].concat(),
    ));
    let mut both: Vec<String> = vec!["merge".into()];
    both.extend(parts.iter().cloned());
    both.extend([path("overlap.sums"), "-o".into(), path("both.exr")]);
    let (success, stderr) = run(&both);
    assert!(!success && stderr.contains("overlap"), "{stderr}");
    let mut gap: Vec<String> = vec!["merge".into()];
    gap.extend(parts[..4].iter().cloned());
    gap.extend(["-o".into(), path("gap.exr")]);
    let (success, stderr) = run(&gap);
    assert!(!success && stderr.contains("passes 1..2 are missing"), "{stderr}");
    // A window outside the frame is a usage error naming the frame.
    let (success, stderr) = run(&render(&path("out.exr"), &["--crop", "0,0,18,4"]));
    assert!(!success && stderr.contains("17x11"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}
