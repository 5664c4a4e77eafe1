//! Progressive photon mapping, the probabilistic form (Knaus & Zwicker 2011): pass i has
//! photon maps and camera samples of its own, drawn from (seed, i), and every photon
//! estimate is a kernel of a radius that depends only on the pass index. Averaging the
//! passes' images lowers the variance, and shrinking the radius as
//!
//! * r²ᵢ₊₁ = r²ᵢ (i + α) / (i + 1) for surface estimates (a disk: area ∝ r²), α = 2/3, and
//! * r³ᵢ₊₁ = r³ᵢ (i + α) / (i + 1) for the volume estimate (a ball: volume ∝ r³), α = 4/7
//!   (the MSE-optimal choice in 3-D),
//!
//! lowers the bias, so the error of the average keeps falling: as N^(−2/3) for surfaces
//! after N passes (MSE ∝ variance ∝ 1/(N r²_N) plus bias² ∝ r⁴_N).
//!
//! This file holds the passes' parameters, seeds and radii; the sums live in
//! [`crate::progressive::sums`], the part files in [`crate::progressive::part`], and the
//! driver that runs the passes in [`crate::pipeline::driver`].

use std::ops::Range;

use bevy_ecs::prelude::Resource;
use serde::Serialize;

use crate::util::error::{Error, Result};

/// The pass count of a render that a time budget ends: more than any budget holds.
pub const UNBOUNDED_PASSES: u32 = 100_000;

/// The knobs of a progressive render.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Progressive {
    /// Passes, N. Default 16.
    pub passes: u32,
    /// Render only passes `only.0..only.1` of the N and write their sums as a part for
    /// `photonmap merge` (`--only I..J`); `None` renders all. Not part of the settings a
    /// part records: parts of one render differ only here.
    #[serde(skip)]
    pub only: Option<(u32, u32)>,
    /// Stop starting passes once this many seconds are spent (`--time-budget`), counted from
    /// the scene's build (the pilot included): a pass starts while the time spent plus half
    /// a mean pass fits, so the render ends within half a pass of the budget. `None`: all
    /// passes.
    #[serde(skip)]
    pub time_budget: Option<f64>,
    /// α of the surface estimates' radius schedule, in (0, 1). Default 2/3.
    pub alpha: f64,
    /// α of the volume estimate's radius schedule, in (0, 1). Default 4/7.
    pub alpha_volume: f64,
}

impl Default for Progressive {
    fn default() -> Self {
        Self {
            passes: 16,
            only: None,
            time_budget: None,
            alpha: 2.0 / 3.0,
            alpha_volume: 4.0 / 7.0,
        }
    }
}

impl Progressive {
    /// The passes to render: `only`, or all N.
    pub fn range(&self) -> Range<u32> {
        self.only.map_or(0..self.passes, |(i, j)| i..j)
    }

    /// Checks the knobs.
    pub fn validate(&self) -> Result<()> {
        if self.passes == 0 {
            return Err(Error::Settings("passes must be at least 1".into()));
        }
        if self.only.is_some() && self.time_budget.is_some() {
            return Err(Error::Settings(
                "--only renders a fixed range of passes for a merge; a time budget would stop it early: use one or the other".into(),
            ));
        }
        if let Some((i, j)) = self.only
            && !(i < j && j <= self.passes)
        {
            return Err(Error::Settings(format!(
                "--only {i}..{j}: not a non-empty range within 0..{}",
                self.passes
            )));
        }
        for a in [self.alpha, self.alpha_volume] {
            if !(a > 0.0 && a < 1.0) {
                return Err(Error::Settings(format!("alpha {a} must lie in (0, 1)")));
            }
        }
        Ok(())
    }
}

/// One pass, for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassRecord {
    /// Pass index.
    pub index: u32,
    /// Wall time, s.
    pub seconds: f64,
    /// Kernel radii of the caustic, global and volume estimates, m.
    pub radii: [f32; 3],
}

/// What a progressive render did, for the report (a resource).
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize)]
pub struct ProgressiveReport {
    /// First-pass radii of the caustic, global and volume estimates from the pilot, m.
    pub first_radii: [f32; 3],
    /// Every pass rendered, in order.
    pub passes: Vec<PassRecord>,
}

/// The seed of pass `i` of a render seeded `seed` (and of the pilot, `u32::MAX`): every
/// random number of the pass derives from it.
pub fn pass_seed(seed: u64, i: u32) -> u64 {
    crate::util::rng::mix64(seed ^ crate::util::rng::mix64(0x5045_5253_0000_0000 | i as u64))
}

/// The radius of pass `i` (0-based) of a schedule that starts at `r1` (m) and shrinks by
/// the rule on r^`dim` (`dim` 2 for surfaces, 3 for the volume) with parameter `alpha`
/// in (0, 1): r^dim_i = r^dim_1 Π_{j=1}^{i} (j + α) / (j + 1).
pub fn pass_radius(r1: f32, alpha: f64, dim: i32, i: u32) -> f32 {
    let mut scale = 1.0f64;
    for j in 1..=i {
        scale *= (j as f64 + alpha) / (j as f64 + 1.0);
    }
    (r1 as f64 * scale.powf(1.0 / dim as f64)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_schedule_matches_its_closed_form() {
        // r²ᵢ / r²₁ = Π (j + α)/(j + 1) = Γ(i + 1 + α) / (Γ(1 + α) Γ(i + 2)) ~ i^(α − 1).
        let r1 = 0.1f32;
        assert_eq!(pass_radius(r1, 2.0 / 3.0, 2, 0), r1);
        let r2 = pass_radius(r1, 2.0 / 3.0, 2, 1);
        assert!((r2 * r2 / (r1 * r1) - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-6);
        // Volume: on r³.
        let r2v = pass_radius(r1, 4.0 / 7.0, 3, 1);
        assert!((r2v.powi(3) / r1.powi(3) - (1.0 + 4.0 / 7.0) / 2.0).abs() < 1e-6);
        // Asymptotically r²_N ∝ N^(α − 1): the ratio between N and 4N is 4^(α − 1).
        let (a, b) = (
            pass_radius(r1, 2.0 / 3.0, 2, 999),
            pass_radius(r1, 2.0 / 3.0, 2, 3999),
        );
        let ratio = (b * b / (a * a)) as f64;
        assert!((ratio / 4f64.powf(2.0 / 3.0 - 1.0) - 1.0).abs() < 1e-3, "{ratio}");
    }
}
