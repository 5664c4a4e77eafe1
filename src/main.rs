//! `photonmap` command line: see `photonmap --help`.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = photonmap::cli::Cli::parse();
    match photonmap::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("photonmap: {e}");
            ExitCode::FAILURE
        }
    }
}
