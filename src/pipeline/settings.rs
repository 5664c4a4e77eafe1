//! Render settings: every knob of a render in one serialisable group, the form the
//! command line, the report and part files use. Stages never read it:
//! [`RenderSettings::insert_stage_params`] splits it into each stage's own parameter
//! resource, each validated where it is defined.

use bevy_ecs::prelude::{Resource, World};
use serde::Serialize;

use crate::photon::emission::{Aiming, EmissionParams};
use crate::photon::estimate::{Estimate, Filter};
use crate::photon::kdtree::{BUILD_SCRATCH_BYTES_PER_PHOTON, MAX_BYTES_PER_PHOTON};
use crate::photon::roulette::Interaction;
use crate::photon::search::EstimateParams;
use crate::photon::store::{RAY_BYTES_PER_PHOTON, STORED_BYTES_PER_PHOTON};
use crate::photon::tracing::TracingParams;
use crate::render::aov::OutputParams;
use crate::render::camera_path::{CameraParams, ShowMap};
use crate::render::final_gather::GatherParams;
use crate::render::march::MediaParams;
use crate::scene::translucency::{TranslucencyMode, TranslucencyParams};
use crate::util::error::{Error, Result};
use crate::util::rng::Seed;
use crate::util::spectral::SpectralParams;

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
    /// Roughness below which a glossy lobe (rough metal, rough glass) counts as specular
    /// in light paths: caustic photons, gather rays and camera paths go on through it
    /// ([`crate::materials::bsdf::LobeParams`]). Default 0.4; 0: no lobe does.
    pub glossy_specular_roughness: f32,
    /// Longest path: a photon-mapped render's camera paths, in specular bounces; the
    /// oracle's paths, in scattering vertices of any kind. `None`: unbounded, both ended by
    /// Russian roulette alone ([`crate::render::roulette`]), so unbiased at any albedo, as
    /// Mitsuba 3's `max_depth = -1`. Paths a cap ends are counted in the report. Default
    /// `None`.
    pub max_depth: Option<u32>,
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
    pub progressive: Option<crate::progressive::schedule::Progressive>,
    /// Region render (`--crop`): only these pixels of the frame, each as the full render
    /// makes it. Default the whole frame. Not among the settings parts compare (crops of
    /// one render differ in it alone).
    #[serde(skip)]
    pub crop: Option<crate::render::window::PixelWindow>,
    /// How photons are aimed. Default projection maps; rejection sampling alone is kept as
    /// the unbiased-by-construction reference the tests compare them with (not on the
    /// command line).
    pub emission: Aiming,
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
    pub translucency: TranslucencyMode,
    /// Under `Translucency::Auto`, the dipole takes a volume whose mean chord 4V/S spans at
    /// least this many reduced mean free paths 1/σ_t' (and whose reduced albedo is at least
    /// [`crate::media::dipole::MIN_REDUCED_ALBEDO`]). Default 20.
    pub dipole_thickness: f32,
    /// How a scene file is read: its lamps' units, the camera, the image size
    /// (`--light-units`, `--camera`, `--resolution`, `--width`). Default as the file states.
    pub load: crate::scene::loader::LoadOptions,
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
            glossy_specular_roughness: crate::materials::bsdf::GLOSSY_SPECULAR_ROUGHNESS,
            max_depth: None,
            max_photon_segments: 10_000,
            max_volume_photons: 4_000_000,
            seed: 1,
            filter: Filter::Cone,
            caustic_estimate: Estimate::Sphere,
            global_estimate: Estimate::Disk,
            interaction: Interaction::Max,
            show: None,
            progressive: None,
            crop: None,
            emission: Aiming::ProjectionMaps,
            aov: crate::render::aov::AovMode::All,
            spectral_everywhere: false,
            wavelengths: crate::util::spectral::WavelengthSampling::Visible,
            translucency: TranslucencyMode::Auto,
            dipole_thickness: 20.0,
            load: crate::scene::loader::LoadOptions::default(),
        }
    }
}

impl RenderSettings {
    /// Checks every knob once, each by the parameters that hold it, so the stages can
    /// trust them.
    pub fn validate(&self) -> Result<()> {
        if let Some(env) = &self.load.environment
            && !(env.strength.is_finite() && env.strength >= 0.0)
        {
            return Err(crate::util::error::Error::Settings(format!(
                "--env-strength {}: must be a finite non-negative number",
                env.strength
            )));
        }
        if !(0.0..=1.0).contains(&self.glossy_specular_roughness) {
            return Err(Error::Settings(format!(
                "--glossy-specular-roughness {}: must be in [0, 1]",
                self.glossy_specular_roughness
            )));
        }
        self.estimate_params().validate()?;
        self.translucency_params().validate()?;
        self.camera_params().validate()?;
        self.tracing_params().validate()?;
        self.spectral_params().validate()?;
        if let Some(p) = &self.progressive {
            p.validate()?;
            if self.filter == Filter::Differential {
                return Err(Error::Settings(
                    "the differential filter picks its radius from the photons it finds: \
                     not allowed with --progressive (use cone, gaussian or none)"
                        .into(),
                ));
            }
        }
        Ok(())
    }

    /// Inserts each stage's parameters into `world`: [`Seed`], [`EmissionParams`],
    /// [`TracingParams`], [`EstimateParams`], [`GatherParams`], [`CameraParams`],
    /// [`MediaParams`], [`TranslucencyParams`], [`SpectralParams`], [`OutputParams`] and
    /// [`crate::materials::bsdf::LobeParams`],
    /// and the settings themselves (for the report).
    pub fn insert_stage_params(&self, world: &mut World) {
        world.insert_resource(Seed(self.seed));
        world.insert_resource(self.emission_params());
        world.insert_resource(self.tracing_params());
        world.insert_resource(self.estimate_params());
        world.insert_resource(self.gather_params());
        world.insert_resource(self.camera_params());
        world.insert_resource(MediaParams {
            march_steps: self.march_steps,
        });
        world.insert_resource(self.translucency_params());
        world.insert_resource(self.spectral_params());
        world.insert_resource(OutputParams { aov: self.aov });
        world.insert_resource(crate::materials::bsdf::LobeParams {
            glossy_specular_alpha: self.glossy_specular_roughness.powi(2),
        });
        world.insert_resource(self.clone());
    }

    /// The emission stage's parameters.
    pub fn emission_params(&self) -> EmissionParams {
        EmissionParams {
            global_photons: self.global_photons,
            caustic_photons: self.caustic_photons,
            aim: self.emission,
        }
    }

    /// The photon tracer's limits.
    pub fn tracing_params(&self) -> TracingParams {
        TracingParams {
            max_photon_segments: self.max_photon_segments,
            max_volume_photons: self.max_volume_photons,
        }
    }

    /// The radiance estimates' parameters.
    pub fn estimate_params(&self) -> EstimateParams {
        EstimateParams {
            k_global: self.k_global,
            k_caustic: self.k_caustic,
            k_volume: self.k_volume,
            max_radius: self.max_radius,
            caustic_estimate: self.caustic_estimate,
            global_estimate: self.global_estimate,
        }
    }

    /// Final gathering's parameters.
    pub fn gather_params(&self) -> GatherParams {
        GatherParams {
            gather_rays: self.gather_rays,
            irradiance_stride: self.irradiance_stride,
        }
    }

    /// The camera's sampling.
    pub fn camera_params(&self) -> CameraParams {
        CameraParams {
            spp: self.spp,
            tile_samples: self.tile_samples,
            max_depth: self.max_depth.unwrap_or(u32::MAX),
            shadow_rays: self.shadow_rays,
            show: self.show,
            crop: self.crop,
        }
    }

    /// What decides the translucency plan.
    pub fn translucency_params(&self) -> TranslucencyParams {
        TranslucencyParams {
            mode: self.translucency,
            dipole_thickness: self.dipole_thickness,
        }
    }

    /// Wavelength sampling.
    pub fn spectral_params(&self) -> SpectralParams {
        SpectralParams {
            everywhere: self.spectral_everywhere,
            wavelengths: self.wavelengths,
        }
    }

    /// Upper estimate of the memory the photon passes need, in bytes: per global photon
    /// its emission record (2 B) plus up to 4 stored photons (27 B each) with their
    /// balancing scratch (24 B) and their bytes in the map (15 B); per caustic photon the
    /// same with one stored; with a
    /// medium (`medium`), each pass's volume store at its bound (`max_volume_photons`) plus
    /// one wave of chunks over it, and the merged volume map.
    pub fn photon_bytes(&self, medium: bool) -> u64 {
        const STORED: u64 =
            (STORED_BYTES_PER_PHOTON + BUILD_SCRATCH_BYTES_PER_PHOTON + MAX_BYTES_PER_PHOTON) as u64;
        const GLOBAL: u64 = RAY_BYTES_PER_PHOTON as u64 + 4 * STORED;
        const CAUSTIC: u64 = RAY_BYTES_PER_PHOTON as u64 + STORED;
        const VOLUME: u64 = STORED;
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
            return Err(Error::Resource(format!(
                "{} global + {} caustic photons need about {need} bytes ({:.1} GiB) but only {avail} bytes ({:.1} GiB) of memory are available: ask for fewer (--photons, --caustic-photons) or split them over --progressive passes",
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
