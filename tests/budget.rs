//! A time budget is kept: `--method path --time-budget 30` renders for 28.5 to 31.5 s
//! (±5%), calibration, scene build, passes and files included, as the photon method's
//! progressive passes do (their sweeps: docs/accuracy.md). The oracle's passes stop when
//! the clock says so, not when a prediction from the calibration does.

use std::process::Command;

#[test]
#[cfg_attr(
    not(feature = "full-tests"),
    ignore = "second tier (30 s of rendering): cargo test --release --features full-tests"
)]
fn the_oracle_keeps_its_time_budget_within_five_percent() {
    let dir = std::env::temp_dir().join(format!("photonmap-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("r.json");
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_photonmap"))
        .args([
            "render",
            "--scene",
            "cornell-glossy",
            "--method",
            "path",
            "--time-budget",
            "30",
            "--quiet",
        ])
        .arg("-o")
        .arg(dir.join("p.exr"))
        .arg("--report")
        .arg(&report)
        .output()
        .expect("photonmap runs");
    let wall = start.elapsed().as_secs_f64();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let total = r["total_seconds"].as_f64().expect("total_seconds");
    let passes = r["progressive"]["passes"].as_array().map_or(0, |p| p.len());
    println!("total {total:.2} s (process {wall:.2} s), {passes} passes");
    assert!(
        (28.5..=31.5).contains(&total),
        "used {total:.2} s of a 30 s budget"
    );
    assert!(wall <= 31.5 + 1.0, "the process took {wall:.2} s");
    assert!(passes >= 8, "{passes} passes");
    std::fs::remove_dir_all(&dir).ok();
}
