//! Which light transport a scene calls for. The scene-analysis stage writes [`Effects`]
//! right after the scene is built; every photon-map and gather system is gated on it with
//! a named run condition, and the report lists each effect with its reason.

use bevy_ecs::prelude::*;
use serde::Serialize;

/// An optional effect of the renderer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum EffectName {
    /// L S+ D paths through mirrors and glass: the caustic map.
    Caustics,
    /// Diffuse interreflection: the global map and final gathering.
    IndirectDiffuse,
    /// Participating media: the volume map and ray marching.
    Media,
    /// Beer-Lambert absorption inside glass.
    GlassAbsorption,
    /// Wavelength-dependent refraction: spectral transport past dispersive interfaces.
    Dispersion,
    /// Subsurface scattering by the dipole diffusion estimate ([`crate::render::subsurface`]).
    Translucency,
}

/// Whether one effect runs, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Effect {
    /// The effect runs.
    pub on: bool,
    /// Why ("off: no specular material").
    pub reason: String,
}

impl Effect {
    /// An enabled effect with its reason.
    pub fn on(reason: impl Into<String>) -> Self {
        Self {
            on: true,
            reason: reason.into(),
        }
    }

    /// A disabled effect with its reason.
    pub fn off(reason: impl Into<String>) -> Self {
        Self {
            on: false,
            reason: reason.into(),
        }
    }
}

/// The effects of the current scene.
#[derive(Resource, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Effects {
    /// Caustic map.
    pub caustics: Effect,
    /// Global map and final gathering.
    pub indirect_diffuse: Effect,
    /// Volume map and ray marching.
    pub media: Effect,
    /// Absorption in glass.
    pub glass_absorption: Effect,
    /// Spectral transport for dispersive glass ([`crate::util::spectral`]).
    pub dispersion: Effect,
    /// The dipole's irradiance samples for optically thick translucent volumes.
    pub translucency: Effect,
}

impl Effects {
    /// The effect of `name`, mutably.
    pub fn get_mut(&mut self, name: EffectName) -> &mut Effect {
        match name {
            EffectName::Caustics => &mut self.caustics,
            EffectName::IndirectDiffuse => &mut self.indirect_diffuse,
            EffectName::Media => &mut self.media,
            EffectName::GlassAbsorption => &mut self.glass_absorption,
            EffectName::Dispersion => &mut self.dispersion,
            EffectName::Translucency => &mut self.translucency,
        }
    }

    /// The effect of `name`.
    pub fn get(&self, name: EffectName) -> &Effect {
        match name {
            EffectName::Caustics => &self.caustics,
            EffectName::IndirectDiffuse => &self.indirect_diffuse,
            EffectName::Media => &self.media,
            EffectName::GlassAbsorption => &self.glass_absorption,
            EffectName::Dispersion => &self.dispersion,
            EffectName::Translucency => &self.translucency,
        }
    }

    /// (name, "on: ..." / "off: ...") for every effect, in a fixed order.
    pub fn lines(&self) -> Vec<(String, String)> {
        [
            ("caustics", &self.caustics),
            ("indirect diffuse", &self.indirect_diffuse),
            ("media", &self.media),
            ("glass absorption", &self.glass_absorption),
            ("dispersion", &self.dispersion),
            ("translucency", &self.translucency),
        ]
        .into_iter()
        .map(|(n, e)| {
            (
                n.to_string(),
                format!("{}: {}", if e.on { "on" } else { "off" }, e.reason),
            )
        })
        .collect()
    }
}

/// Run condition: the caustic map is built.
pub fn caustics_enabled(effects: Option<Res<Effects>>) -> bool {
    effects.is_some_and(|e| e.caustics.on)
}

/// Run condition: the global photon pass runs (for indirect diffuse light, for the
/// volume photons of a medium, or for the flux entering translucent volumes).
pub fn global_pass_enabled(effects: Option<Res<Effects>>) -> bool {
    effects.is_some_and(|e| e.indirect_diffuse.on || e.media.on || e.translucency.on)
}

/// Run condition: the dipole's irradiance samples are built.
pub fn translucency_enabled(effects: Option<Res<Effects>>) -> bool {
    effects.is_some_and(|e| e.translucency.on)
}

/// Run condition: the volume map is built and the camera marches the medium.
pub fn media_enabled(effects: Option<Res<Effects>>) -> bool {
    effects.is_some_and(|e| e.media.on)
}

/// Whether paths take one wavelength at dispersive interfaces (or everywhere, with
/// `SpectralParams::everywhere`): the dispersion effect is on.
pub fn spectral_enabled(effects: Option<&Effects>) -> bool {
    effects.is_some_and(|e| e.dispersion.on)
}

/// The medium the stages simulate: the scene's medium if the media effect is on.
pub fn active_medium<'a>(
    medium: Option<&'a crate::media::medium::Medium>,
    effects: Option<&Effects>,
) -> Option<&'a crate::media::medium::Medium> {
    medium.filter(|_| effects.is_some_and(|e| e.media.on))
}

/// User overrides of the analysis (`--force-effect`, `--disable-effect`).
#[derive(Resource, Clone, Debug, Default, Serialize, PartialEq)]
pub struct EffectOverrides {
    /// Effects turned on whatever the scene says.
    pub force: Vec<EffectName>,
    /// Effects turned off whatever the scene says (wins over `force`).
    pub disable: Vec<EffectName>,
}
