//! The translucency plan: how each scattering volume behind a smooth dielectric boundary
//! is rendered, by the dipole's diffusion ([`crate::media::dipole`]) or by photon tracing
//! inside, and the numbers that decided it. Built once a scene, after its geometry, by
//! [`crate::systems::plan_translucency::plan_translucency`]; read by the photon pass, the
//! subsurface samples and the effects analysis.

use bevy_ecs::prelude::Resource;
use glam::Vec3;
use serde::Serialize;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::light::Light;
use crate::media::dipole::Dipole;
use crate::media::medium::Medium;
use crate::media::nested::{MediumStack, VolumeId, Volumes};
use crate::util::error::{Error, Result};

/// How a scattering volume under a smooth dielectric boundary is rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum TranslucencyMode {
    /// The dipole where it applies (`dipole_thickness`), photon tracing elsewhere.
    Auto,
    /// Photon tracing inside every volume (hundreds of collisions a photon in marble).
    Photons,
    /// The dipole in every volume it can model (reduced albedo high enough), however thin.
    Dipole,
}

/// What decides the plan. A resource.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct TranslucencyParams {
    /// How a scattering volume behind a smooth dielectric boundary is rendered. Default
    /// auto.
    pub mode: TranslucencyMode,
    /// Under [`TranslucencyMode::Auto`], the dipole takes a volume whose mean chord 4V/S
    /// spans at least this many reduced mean free paths 1/σ_t' (and whose reduced albedo
    /// is at least [`crate::media::dipole::MIN_REDUCED_ALBEDO`]). Default 20.
    pub dipole_thickness: f32,
}

impl TranslucencyParams {
    /// Refuses a thickness that is not a number ≥ 0.
    pub fn validate(&self) -> Result<()> {
        if !(self.dipole_thickness.is_finite() && self.dipole_thickness >= 0.0) {
            return Err(Error::Settings("dipole thickness must be a number >= 0".into()));
        }
        Ok(())
    }
}

/// How one scattering volume is rendered, and the numbers that decided it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Translucency {
    /// The volume.
    pub volume: VolumeId,
    /// Its mean chord 4V/S, m.
    pub chord: f32,
    /// Reduced mean free paths across the chord, in the least extinct channel.
    pub thickness: f32,
    /// Diffusion lengths 1/σ_tr across the chord, in the channel that diffuses farthest.
    pub lengths: f32,
    /// Its least reduced albedo over the channels.
    pub albedo: f32,
    /// The dipole, if it is rendered by diffusion.
    pub dipole: Option<Dipole>,
}

impl Translucency {
    /// The choice for volume `v` of medium `m` behind a smooth boundary of relative index
    /// `eta`, bounded by triangles `tris` of `geom`, under `settings`.
    pub fn choose(
        geom: &SceneGeometry,
        (v, m, eta): (VolumeId, &Medium, f32),
        tris: &[u32],
        settings: &TranslucencyParams,
    ) -> Self {
        use TranslucencyMode as Mode;
        let volume = geom.enclosed(tris).2;
        let area: f64 = tris.iter().map(|&t| geom.area[t as usize] as f64).sum();
        let chord = if area > 0.0 {
            (4.0 * volume.abs() / area) as f32
        } else {
            0.0
        };
        let dipole = Dipole::new(m, eta);
        let thickness = dipole.extinction.min_element() * chord;
        let albedo = dipole.albedo.min_element();
        let lengths = dipole.sigma_tr.min_element() * chord;
        let models =
            albedo >= crate::media::dipole::MIN_REDUCED_ALBEDO && dipole.sigma_tr.min_element() > 0.0;
        let chosen = models
            && match settings.mode {
                Mode::Auto => thickness >= settings.dipole_thickness,
                Mode::Photons => false,
                Mode::Dipole => true,
            };
        Self {
            volume: v,
            chord,
            thickness,
            lengths,
            albedo,
            dipole: chosen.then_some(dipole),
        }
    }

    /// The choice for every scattering volume of `geom` behind a smooth glass boundary
    /// (`lights`: the scene's punctual lights). The dipole models a refracting boundary of a
    /// volume that holds nothing; photon tracing keeps the rest: a null interface (crossed
    /// like a false hit), a glowing volume, one with a light or another surface inside
    /// (their light would start inside), a dispersive or rough one. The dipole's index is
    /// relative to the volume around it.
    pub fn for_scene(geom: &SceneGeometry, lights: &[Light], settings: &TranslucencyParams) -> Vec<Self> {
        use crate::lights::light::Light;
        use crate::scene::components::Material;
        let punctual: Vec<Vec3> = lights
            .iter()
            .filter_map(|l| match l {
                Light::Point { position, .. } | Light::Spot { position, .. } => Some(*position),
                Light::Directional { .. } => None,
            })
            .collect();
        let mut out = Vec::new();
        for (v, volume) in geom.volumes.list.iter().enumerate() {
            let v = v as VolumeId;
            let Some(m) = volume.medium.filter(|m| m.sigma_s.max_element() > 0.0) else {
                continue;
            };
            let tris = geom.boundary_of(v);
            let smooth = tris.iter().all(|&t| {
                matches!(
                    geom.surfaces[geom.surface_of[t as usize] as usize].material,
                    Material::Glass { .. }
                )
            });
            if tris.is_empty() || !smooth || volume.disperses() || volume.emission.max_element() > 0.0 {
                continue;
            }
            let (lo, hi, _) = geom.enclosed(&tris);
            let holds =
                |p: Vec3| p.cmpge(lo).all() && p.cmple(hi).all() && geom.volumes_at(p).entries().contains(&v);
            let others = (0..geom.len())
                .filter(|&t| geom.volumes.of_surface[geom.surface_of[t] as usize] != Some(v))
                .map(|t| geom.verts[t].iter().copied().sum::<Vec3>() / 3.0);
            if punctual.iter().copied().chain(others).any(holds) {
                continue;
            }
            let t0 = tris[0] as usize;
            let centre = geom.verts[t0].iter().copied().sum::<Vec3>() / 3.0;
            let around = geom.volumes_at(centre + geom.ng[t0] * (1e-4 * geom.bounds.radius));
            let n_out = geom
                .volumes
                .owner(&around)
                .map_or(1.0, |o| geom.volumes.list[o as usize].ior);
            if (volume.ior / n_out - 1.0).abs() < 1e-6 {
                continue; // a null interface
            }
            out.push(Self::choose(geom, (v, &m, volume.ior / n_out), &tris, settings));
        }
        out
    }

    /// The report's line for it.
    pub fn describe(&self) -> String {
        let how = if self.dipole.is_some() {
            "dipole diffusion"
        } else {
            "photon tracing"
        };
        format!(
            "volume {}: {how} (mean chord {:.3} m = {:.1} reduced mean free paths = {:.1} diffusion lengths, reduced albedo {:.4})",
            self.volume, self.chord, self.thickness, self.lengths, self.albedo
        )
    }
}

/// The choice for every scattering volume behind a smooth boundary. A resource.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct TranslucencyPlan {
    /// One entry a volume considered, in volume order.
    pub volumes: Vec<Translucency>,
}

impl TranslucencyPlan {
    /// The dipole of volume `v`, if it is rendered by diffusion.
    #[inline]
    pub fn diffusion(&self, v: VolumeId) -> Option<&Dipole> {
        self.volumes
            .iter()
            .find(|t| t.volume == v)
            .and_then(|t| t.dipole.as_ref())
    }

    /// The diffusion volume a ray entering `beyond` from `here` enters, if any (its light
    /// is the dipole's, not traced inside).
    #[inline]
    pub fn enters_diffusion(
        &self,
        volumes: &Volumes,
        here: &MediumStack,
        beyond: &MediumStack,
    ) -> Option<VolumeId> {
        if self.volumes.is_empty() {
            return None;
        }
        let v = volumes.owner(beyond)?;
        (volumes.owner(here) != Some(v) && self.diffusion(v).is_some()).then_some(v)
    }
}
