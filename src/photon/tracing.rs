//! What bounds a photon's path: the roulette rule that picks its fate at each hit (the
//! rule itself is a type, [`crate::systems::bounce::InteractionRule`]), the guard on its
//! length and the bound on the volume photons one pass keeps.

use serde::Serialize;

use crate::util::error::{Error, Result};

/// Which rule turns reflectance and photon power into a survival probability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Interaction {
    /// P = max(r Φ) / max(Φ) (Jensen's chromatic rule).
    Max,
    /// P = Σ r Φ / Σ Φ (the total-power alternative).
    Total,
}

/// The photon pass's limits. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct TracingParams {
    /// Longest photon path, in segments: a guard against photons trapped forever (total
    /// internal reflection in a sphere); Russian roulette ends nearly all paths long before.
    /// Default 10 000.
    pub max_photon_segments: u32,
    /// Most volume photons one photon pass keeps: past it, the store is thinned without
    /// bias (each photon kept with probability ½, twice its power). Default 4 M.
    pub max_volume_photons: u32,
}

impl TracingParams {
    /// Refuses a bound of 0.
    pub fn validate(&self) -> Result<()> {
        if self.max_volume_photons == 0 {
            return Err(Error::Settings("max volume photons must be at least 1".into()));
        }
        if self.max_photon_segments == 0 {
            return Err(Error::Settings("max photon segments must be at least 1".into()));
        }
        Ok(())
    }
}
