//! Resuming a part (`render --only I..J --resume`): the part file is written after every
//! pass; a run that finds the first passes of its own render in it renders only the rest,
//! and its sums are bit-identical to one uninterrupted run's; a part of another render, or
//! one that cannot be read, is started over. (The Slurm test kills a farm task mid-run and
//! checks the same end to end.)

use std::path::PathBuf;
use std::process::Command;

fn tmpdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("photonmap-resume-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `photonmap render` (the embedded scene, small) with `extra`, writing `out`; stderr.
fn render(out: &std::path::Path, extra: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args([
            "render",
            "--quiet",
            "--resolution",
            "24x24",
            "--spp",
            "2",
            "--gather-rays",
            "2",
        ])
        .args([
            "--photons",
            "3000",
            "--caustic-photons",
            "3000",
            "--progressive",
            "--passes",
            "4",
        ])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .expect("run photonmap");
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{extra:?}: {stderr}");
    stderr
}

#[test]
fn a_resumed_part_renders_only_its_missing_passes_and_sums_to_the_same_bits() {
    let dir = tmpdir();
    let full = dir.join("full.exr");
    render(&full, &["--only", "0..4"]);
    let sums = |name: &str| std::fs::read(dir.join(name)).unwrap();
    // Passes 0..2 of the same render, as a killed run leaves them (the header names the
    // passes done; --only is not among the settings parts compare).
    let part = dir.join("part.exr");
    render(&part, &["--only", "0..2"]);
    let stderr = render(&part, &["--only", "0..4", "--resume"]);
    assert!(
        stderr.contains("resuming: passes 0..2") && stderr.contains("rendering 2..4"),
        "{stderr}"
    );
    assert_eq!(
        sums("part.sums"),
        sums("full.sums"),
        "resumed sums differ from one run's"
    );
    // Complete: nothing left to render, the same bits.
    let stderr = render(&part, &["--only", "0..4", "--resume"]);
    assert!(stderr.contains("rendering 4..4"), "{stderr}");
    assert_eq!(sums("part.sums"), sums("full.sums"));
    // A part of another render (another seed) is started over, not added to.
    let other = dir.join("other.exr");
    render(&other, &["--only", "0..2", "--seed", "9"]);
    let stderr = render(&other, &["--only", "0..4", "--resume"]);
    assert!(stderr.contains("starting over"), "{stderr}");
    assert_eq!(sums("other.sums"), sums("full.sums"));
    // A part that cannot be read (truncated, another format) is started over too.
    let bad = dir.join("bad.exr");
    std::fs::write(dir.join("bad.sums"), b"{\"format\":\"photonmap-pass-sums/4\"}\n").unwrap();
    let stderr = render(&bad, &["--only", "0..4", "--resume"]);
    assert!(stderr.contains("starting over"), "{stderr}");
    assert_eq!(sums("bad.sums"), sums("full.sums"));
    std::fs::remove_dir_all(&dir).ok();
}
