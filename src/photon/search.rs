//! Which photons each estimate counts: the k nearest within a maximum radius (the
//! settings' k and radius, [`EstimateParams`]), or every photon within a progressive
//! pass's radius. Planned once a scene ([`crate::systems::plan_searches`]) and replaced
//! before each progressive pass.

use serde::Serialize;

use crate::photon::estimate::Estimate;

/// How an estimate finds its photons: the k nearest within a maximum radius, or every
/// photon within a fixed radius (a kernel estimate, as progressive passes need).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Search {
    /// Photons the estimate counts at most (the k nearest); [`Search::ALL`] for a fixed
    /// radius.
    pub k: usize,
    /// Squared radius, m²: the most a k-nearest search reaches, or the kernel's radius.
    pub max_r2: f32,
}

impl Search {
    /// `k` for "every photon within the radius".
    pub const ALL: usize = u32::MAX as usize;

    /// The `k` nearest photons within `max_r` (m).
    pub fn nearest(k: u32, max_r: f32) -> Self {
        Self {
            k: k as usize,
            max_r2: max_r * max_r,
        }
    }

    /// Every photon within `r` (m).
    pub fn within(r: f32) -> Self {
        Self {
            k: Self::ALL,
            max_r2: r * r,
        }
    }
}

/// The searches the render's estimates use, per map (a resource): from the settings (k
/// nearest within the maximum radius), or a progressive pass's radii.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Searches {
    /// The caustic map's estimate.
    pub caustic: Search,
    /// The global map's estimates (final gathering, precomputed irradiance, the
    /// `MEDIUM_LAST` lookup).
    pub global: Search,
    /// The volume map's estimate.
    pub volume: Search,
}

impl Searches {
    /// The k-nearest searches of `settings`, the maximum radius scaled to a scene of
    /// bounding-sphere radius `scene_radius` (m).
    pub fn from_params(settings: &EstimateParams, scene_radius: f32) -> Self {
        let max_r = settings.search_radius(scene_radius);
        Self {
            caustic: Search::nearest(settings.k_caustic, max_r),
            global: Search::nearest(settings.k_global, max_r),
            volume: Search::nearest(settings.k_volume, max_r),
        }
    }
}

/// The radiance estimates' parameters: how many photons each counts, how far it looks,
/// which photons it counts (the caustic filter is a type, [`crate::photon::estimate::CausticFilter`]). A resource, read when the searches are
/// planned ([`Searches::from_params`]) and by each estimate.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct EstimateParams {
    /// k: photons per radiance estimate (global map, final gathering). Default 50.
    pub k_global: u32,
    /// k for the caustic map's estimate. Default 60.
    pub k_caustic: u32,
    /// k for the volume map's estimate. Default 50.
    pub k_volume: u32,
    /// Maximum search radius, as a fraction of the scene's bounding sphere radius.
    /// Default 0.1.
    pub max_radius: f32,
    /// Photons the caustic estimate counts. Default sphere.
    pub caustic_estimate: Estimate,
    /// Photons the global estimate counts (final gathering, precomputed irradiance).
    /// Default disk.
    pub global_estimate: Estimate,
}

impl EstimateParams {
    /// Refuses k = 0 and a radius that is not a positive number.
    pub fn validate(&self) -> crate::util::error::Result<()> {
        let bad = |what: &str| Err(crate::util::error::Error::Settings(what.to_string()));
        if self.k_global == 0 || self.k_caustic == 0 {
            return bad("k must be at least 1");
        }
        if !(self.max_radius.is_finite() && self.max_radius > 0.0) {
            return bad("max radius must be a positive number");
        }
        Ok(())
    }

    /// The maximum estimate radius in metres for a scene of bounding radius `scene_radius`.
    pub fn search_radius(&self, scene_radius: f32) -> f32 {
        self.max_radius * scene_radius
    }
}
