//! Cargo's build script: the git revision the crate is built from, as the
//! `PHOTONMAP_GIT_REVISION` the report and the EXR header name (not set outside a git
//! checkout of this crate, or without git). Reruns when the checked-out commit moves: git's
//! log of HEAD changes with every commit, checkout and reset (worktrees included). Each
//! such move rebuilds the crate.

use std::path::Path;
use std::process::Command;

/// `git ARGS` in the crate's folder, its output trimmed, if it succeeded.
fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    let s = String::from_utf8_lossy(&o.stdout).trim().to_string();
    (o.status.success() && !s.is_empty()).then_some(s)
}

fn main() {
    // Only this crate's own checkout (not a repository it was vendored into).
    if !Path::new(".git").exists() {
        return;
    }
    for what in ["HEAD", "logs/HEAD"] {
        if let Some(p) = git(&["rev-parse", "--git-path", what])
            && Path::new(&p).is_file()
        {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    if let Some(r) = git(&["rev-parse", "--short=12", "HEAD"]) {
        println!("cargo:rustc-env=PHOTONMAP_GIT_REVISION={r}");
    }
}
