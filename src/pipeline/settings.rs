//! Render settings: the knobs that trade error for seconds. One resource, validated once.

use bevy_ecs::prelude::Resource;
use serde::Serialize;

use crate::photon::estimate::{Estimate, Filter};
use crate::util::error::{Error, Result};

/// All quality knobs of a render, with the defaults of `photonmap render`.
#[derive(Resource, Clone, Debug, Serialize, PartialEq)]
pub struct RenderSettings {
    /// How the image is computed. Default photon mapping.
    pub method: Method,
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
    /// Camera samples the render stage works on at a time (whole pixels, at least one):
    /// bounds the visible points held in memory, about 150 B each (with the tile's
    /// columns), whatever the image size; the image does not depend on it. Default 32 768.
    pub tile_samples: u32,
    /// Shadow rays per area light per shading point. Default 1.
    pub shadow_rays: u32,
    /// Longest camera path, in specular bounces (mirror and glass recursion); for
    /// `--method path`, in scattering vertices of any kind. Default 64.
    pub max_depth: u32,
    /// Longest photon path, in segments: a guard against photons trapped forever (total
    /// internal reflection in a sphere); Russian roulette ends nearly all paths long before
    /// (albedo 0.999 needs ~1000 bounces on average). Default 10 000.
    pub max_photon_segments: u32,
    /// Most volume photons one photon pass keeps: past it, the store is thinned without
    /// bias (each photon kept with probability ½, twice its power; see
    /// `systems::bounce`), so a high-albedo medium cannot exhaust memory. Default 4 M
    /// (about 370 MB in flight and in the map).
    pub max_volume_photons: u32,
    /// Seed of every random number.
    pub seed: u64,
    /// Filter of the caustic map's estimate (seen directly). Default cone.
    pub filter: Filter,
    /// Photons the caustic estimate counts. Default sphere.
    pub caustic_estimate: Estimate,
    /// Photons the global estimate counts (final gathering, precomputed irradiance).
    /// Default disk: photons off the tangent plane (the far side of a thin wall, the
    /// adjacent wall in a corner) do not leak into the estimate.
    pub global_estimate: Estimate,
    /// Russian-roulette probabilities of the photon bounce. Default max.
    pub interaction: Interaction,
    /// Debug view: show a map's radiance estimate at the first diffuse hit instead of the
    /// full solution.
    pub show: Option<ShowMap>,
    /// Progressive photon mapping (`--progressive`): passes of their own photons and camera
    /// samples with shrinking fixed-radius estimates, averaged. Default off (one pass of
    /// k-nearest estimates).
    pub progressive: Option<crate::progressive::passes::Progressive>,
    /// How photons are aimed. Default projection maps; rejection sampling alone is kept as
    /// the unbiased-by-construction reference the tests compare them with (not on the
    /// command line).
    pub emission: Emission,
    /// Layers written beside the beauty ([`crate::render::aov`]). Default all.
    pub aov: crate::render::aov::AovMode,
    /// Every photon and camera path carries one wavelength from its start
    /// (`--spectral-everywhere`), not only past dispersive interfaces
    /// ([`crate::util::spectral`]): for comparing spectral with RGB transport. Default off.
    pub spectral_everywhere: bool,
    /// How paths that take one wavelength pick it: by the eye's sensitivity, or always one
    /// (`--wavelength NM`, a monochromatic render). Default the former.
    pub wavelengths: crate::util::spectral::WavelengthSampling,
    /// How light crosses a scattering volume behind a smooth dielectric boundary: photon
    /// tracing inside, or the dipole diffusion estimate ([`crate::render::subsurface`]). Default
    /// auto.
    pub translucency: Translucency,
    /// Under `Translucency::Auto`, the dipole takes a volume whose mean chord 4V/S spans at
    /// least this many reduced mean free paths 1/σ_t' (and whose reduced albedo is at least
    /// [`crate::media::dipole::MIN_REDUCED_ALBEDO`]). Default 20.
    pub dipole_thickness: f32,
}

/// How a scattering volume under a smooth dielectric boundary is rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Translucency {
    /// The dipole where it applies (`dipole_thickness`), photon tracing elsewhere.
    Auto,
    /// Photon tracing inside every volume (hundreds of collisions a photon in marble).
    Photons,
    /// The dipole in every volume it can model (reduced albedo high enough), however thin.
    Dipole,
}

/// How emission aims photons at a map's targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Emission {
    /// Only into the cells of the projection maps that can reach a target
    /// ([`crate::lights::projection`]), retrying the misses within them.
    ProjectionMaps,
    /// Anywhere the light emits, retrying every miss (up to 4096 tries a photon).
    Rejection,
}

/// The light-transport algorithm of a render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// Two-pass photon mapping (Jensen): the product.
    Photon,
    /// The path-tracing oracle ([`crate::render::path`]): unbiased, no photon maps; only `spp`,
    /// `max_depth` and `seed` apply.
    Path,
}

impl Method {
    /// Name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Photon => "photon",
            Method::Path => "path",
        }
    }
}

/// Which rule turns reflectance and photon power into a survival probability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Interaction {
    /// P = max(r Φ) / max(Φ) (Jensen's chromatic rule).
    Max,
    /// P = Σ r Φ / Σ Φ (the total-power alternative).
    Total,
}

/// A photon map to look at directly (`--show`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ShowMap {
    /// The global map's estimate ρ/π E_g: all light, blotchy.
    Global,
    /// The caustic map's estimate ρ/π E_c.
    Caustic,
    /// The volume map's in-scattered radiance along camera rays (black without a medium).
    Volume,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            method: Method::Photon,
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
            tile_samples: 1 << 15,
            shadow_rays: 1,
            max_depth: 64,
            max_photon_segments: 10_000,
            max_volume_photons: 4_000_000,
            seed: 1,
            filter: Filter::Cone,
            caustic_estimate: Estimate::Sphere,
            global_estimate: Estimate::Disk,
            interaction: Interaction::Max,
            show: None,
            progressive: None,
            emission: Emission::ProjectionMaps,
            aov: crate::render::aov::AovMode::All,
            spectral_everywhere: false,
            wavelengths: crate::util::spectral::WavelengthSampling::Visible,
            translucency: Translucency::Auto,
            dipole_thickness: 20.0,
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
        if !(self.dipole_thickness.is_finite() && self.dipole_thickness >= 0.0) {
            return bad("dipole thickness must be a number >= 0");
        }
        if self.tile_samples == 0 {
            return bad("tile_samples must be at least 1");
        }
        if !(self.max_radius.is_finite() && self.max_radius > 0.0) {
            return bad("max radius must be a positive number");
        }
        if self.spp == 0 {
            return bad("spp must be at least 1");
        }
        if self.max_volume_photons == 0 {
            return bad("max volume photons must be at least 1");
        }
        if self.max_photon_segments == 0 {
            return bad("max photon segments must be at least 1");
        }
        if self.max_depth == 0 {
            return bad("max depth must be at least 1");
        }
        if let crate::util::spectral::WavelengthSampling::Fixed(l) = self.wavelengths
            && !(crate::util::spectral::LAMBDA_MIN..=crate::util::spectral::LAMBDA_MAX).contains(&l)
        {
            return bad("the wavelength must be within 360-830 nm");
        }
        if let Some(p) = &self.progressive {
            p.validate()?;
            if self.filter == Filter::Differential {
                return bad(
                    "the differential filter picks its radius from the photons it finds: \
                     not allowed with --progressive (use cone, gaussian or none)",
                );
            }
        }
        Ok(())
    }

    /// The maximum estimate radius in metres for a scene of bounding radius `scene_radius`.
    pub fn search_radius(&self, scene_radius: f32) -> f32 {
        self.max_radius * scene_radius
    }

    /// Upper estimate of the memory the photon passes need, in bytes: per global photon
    /// 2 B of emission record plus up to 4 stored photons of 27 B, 24 B of balancing
    /// scratch and 15 B in the map; per caustic photon the same with one stored; with a
    /// medium (`medium`), each pass's volume store at its bound (`max_volume_photons`) plus
    /// one wave of chunks over it, and the merged volume map.
    pub fn photon_bytes(&self, medium: bool) -> u64 {
        const GLOBAL: u64 = 2 + 4 * (27 + 24 + 15);
        const CAUSTIC: u64 = 2 + 27 + 24 + 15;
        const VOLUME: u64 = 27 + 24 + 15;
        let volume = if medium {
            2 * (self.max_volume_photons as u64 + self.max_volume_photons as u64 / 2) * VOLUME
        } else {
            0
        };
        self.global_photons as u64 * GLOBAL + self.caustic_photons as u64 * CAUSTIC + volume
    }

    /// Refuses a photon request that would not fit in the available memory, before any
    /// allocation, with the bytes it would need (`medium`: the scene has one).
    pub fn check_memory(&self, medium: bool) -> Result<()> {
        let need = self.photon_bytes(medium);
        if let Some(avail) = available_memory()
            && need > avail
        {
            let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
            return Err(Error::Settings(format!(
                "{} global + {} caustic photons need about {need} bytes ({:.1} GiB) but only {avail} bytes ({:.1} GiB) of memory are available",
                self.global_photons,
                self.caustic_photons,
                gib(need),
                gib(avail)
            )));
        }
        Ok(())
    }
}

/// `MemAvailable` from /proc/meminfo, in bytes (None where there is no such file).
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
