//! Render settings: the knobs that trade error for seconds. One resource, validated once.

use bevy_ecs::prelude::Resource;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::estimate::{Estimate, Filter};

/// All quality knobs of a render, with the defaults of `photonmap render`.
#[derive(Resource, Clone, Debug, Serialize, PartialEq)]
pub struct RenderSettings {
    /// Photons emitted for the global map (all lights together). Default 200 000.
    pub global_photons: u32,
    /// Photons emitted towards specular objects for the caustic map. Default 500 000.
    pub caustic_photons: u32,
    /// k: photons per radiance estimate (global map, final gathering). Default 50.
    pub k_global: u32,
    /// k for the caustic map's estimate. Default 60.
    pub k_caustic: u32,
    /// Maximum search radius of a radiance estimate, as a fraction of the scene's bounding
    /// sphere radius. Default 0.1.
    pub max_radius: f32,
    /// Final-gather rays at the first diffuse hit of each camera sample. Default 16.
    pub gather_rays: u32,
    /// Final gathering looks up irradiance precomputed at every n-th global photon
    /// (Christensen); 0 runs a full k-NN estimate at every gather hit. Default 4.
    pub irradiance_stride: u32,
    /// k for the volume map's estimate. Default 50.
    pub k_volume: u32,
    /// Ray-marching points per camera-ray segment through the medium (stratified; the
    /// camera samples average them). Default 4.
    pub march_steps: u32,
    /// Camera samples per pixel (stratified, box filter). Default 32.
    pub spp: u32,
    /// Shadow rays per area light per shading point. Default 1.
    pub shadow_rays: u32,
    /// Longest photon or camera path, in segments (Russian roulette ends most earlier).
    pub max_depth: u32,
    /// Seed of every random number.
    pub seed: u64,
    /// Filter of the caustic map's estimate (seen directly). Default cone.
    pub filter: Filter,
    /// Photons the caustic estimate counts. Default sphere.
    pub caustic_estimate: Estimate,
    /// Photons the global estimate counts (final gathering, precomputed irradiance).
    /// Default sphere.
    pub global_estimate: Estimate,
    /// Russian-roulette probabilities of the photon bounce. Default max.
    pub interaction: Interaction,
    /// Debug view: show a map's radiance estimate at the first diffuse hit instead of the
    /// full solution.
    pub show: Option<ShowMap>,
}

/// Which rule turns reflectance and photon power into a survival probability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
pub enum Interaction {
    /// P = max(r Φ) / max(Φ) (Jensen's chromatic rule).
    Max,
    /// P = Σ r Φ / Σ Φ (the total-power alternative).
    Total,
}

/// A photon map to look at directly (`--show`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
pub enum ShowMap {
    /// The global map's estimate ρ/π E_g: all light, blotchy.
    Global,
    /// The caustic map's estimate ρ/π E_c.
    Caustic,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            global_photons: 200_000,
            caustic_photons: 500_000,
            k_global: 50,
            k_caustic: 60,
            max_radius: 0.1,
            gather_rays: 16,
            irradiance_stride: 4,
            k_volume: 50,
            march_steps: 4,
            spp: 32,
            shadow_rays: 1,
            max_depth: 64,
            seed: 1,
            filter: Filter::Cone,
            caustic_estimate: Estimate::Sphere,
            global_estimate: Estimate::Sphere,
            interaction: Interaction::Max,
            show: None,
        }
    }
}

impl RenderSettings {
    /// Checks every knob once, so the stages can trust them.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str| Err(Error::Settings(what.to_string()));
        if self.k_global == 0 || self.k_caustic == 0 {
            return bad("k must be at least 1");
        }
        if !(self.max_radius.is_finite() && self.max_radius > 0.0) {
            return bad("max radius must be a positive number");
        }
        if self.spp == 0 {
            return bad("spp must be at least 1");
        }
        if self.max_depth == 0 {
            return bad("max depth must be at least 1");
        }
        Ok(())
    }
}
