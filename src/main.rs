//! `photonmap` command line: see `photonmap --help`.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    return_large_buffers_to_the_system();
    let cli = photonmap::app::cli::Cli::parse();
    match photonmap::app::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("photonmap: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Buffers of 4 MiB and more (a pass's photons, its maps) come from mmap and go back to the
/// system when freed. glibc raises that threshold to 32 MiB the first time such a buffer is
/// freed, so a progressive render's later passes took theirs from the heap, which keeps
/// freed memory: peak memory 302 MiB instead of 268 MiB at 7 million photons a pass.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn return_large_buffers_to_the_system() {
    // SAFETY: mallopt only sets an allocator parameter, before any other thread runs.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 4 << 20);
    }
}

/// Other platforms keep their allocator's defaults.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn return_large_buffers_to_the_system() {}
