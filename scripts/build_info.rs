//! Cargo's build script: the git revision the crate is built from, as the
//! `PHOTONMAP_GIT_REVISION` the report names (not set outside a git checkout, or without
//! git). Reruns when the checked-out commit moves.

use std::path::Path;
use std::process::Command;

fn main() {
    let git = Path::new(".git");
    if git.join("HEAD").is_file() {
        println!("cargo:rerun-if-changed=.git/HEAD");
        let head = std::fs::read_to_string(git.join("HEAD")).unwrap_or_default();
        if let Some(branch) = head.strip_prefix("ref: ").map(str::trim)
            && git.join(branch).is_file()
        {
            println!("cargo:rerun-if-changed=.git/{branch}");
        }
        if git.join("packed-refs").is_file() {
            println!("cargo:rerun-if-changed=.git/packed-refs");
        }
    }
    let revision = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|r| !r.is_empty());
    if let Some(r) = revision {
        println!("cargo:rustc-env=PHOTONMAP_GIT_REVISION={r}");
    }
}
