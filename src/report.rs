//! What a render measured: stage wall times, photon counts, bytes per photon, settings.

use std::time::Duration;

use bevy_ecs::prelude::Resource;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

/// Wall time of every stage that ran, in schedule order.
#[derive(Resource, Default, Clone, Debug, Serialize)]
pub struct StageTimes {
    /// (stage name, seconds).
    pub stages: Vec<(String, f64)>,
}

impl StageTimes {
    /// Adds a stage's wall time.
    pub fn record(&mut self, name: &str, elapsed: Duration) {
        self.stages.push((name.to_string(), elapsed.as_secs_f64()));
    }

    /// Seconds of the named stage, if it ran.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.stages.iter().find(|(n, _)| n == name).map(|(_, s)| *s)
    }

    /// Sum over all stages, s.
    pub fn total(&self) -> f64 {
        self.stages.iter().map(|(_, s)| s).sum()
    }
}

/// Counters the stages fill in for the report.
#[derive(Resource, Default, Clone, Debug, Serialize)]
pub struct RenderStats {
    /// Emission samples per map (including skipped directions), by map name.
    pub emitted: Vec<(String, u64)>,
    /// Photons stored per map, by map name.
    pub stored: Vec<(String, u64)>,
    /// Ray segments traced per photon pass, by map name.
    pub photon_segments: Vec<(String, u64)>,
    /// Mean and variance of the stored photons' power (sum of channels, W), by map name.
    pub photon_power: Vec<(String, f64, f64)>,
    /// Which optional effects ran, with the reason.
    pub effects: Vec<(String, String)>,
}

/// Whether the stages show progress bars (off for `--quiet` and in tests).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct Progress {
    /// Show bars on stderr.
    pub enabled: bool,
}

impl Progress {
    /// A bar over `len` items, or a hidden one.
    pub fn bar(&self, len: u64, what: &str) -> ProgressBar {
        if !self.enabled {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::new(len);
        bar.set_style(
            ProgressStyle::with_template("{msg:>16} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        bar
    }
}
