//! The command line and what only it runs (feature `cli`): argument parsing and reports,
//! parameter sweeps against a reference, the time-budget planner and the Slurm farm.

pub mod budget;
#[cfg(feature = "cli")]
pub mod cli;
pub mod farm;
#[cfg(feature = "cli")]
pub mod sweep;
