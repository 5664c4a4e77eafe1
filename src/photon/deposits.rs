//! What the global photon pass leaves at the surfaces of diffusion volumes (the
//! translucency plan's dipole volumes): the flux refracted in, where and into which
//! volume, read by the subsurface irradiance samples ([`crate::render::subsurface`]).

use bevy_ecs::prelude::Resource;
use glam::Vec3;

use crate::Spectrum;
use crate::media::nested::VolumeId;

/// Flux refracted into diffusion volumes by the global pass's photons (not those straight
/// from a light), W: the indirect part of the irradiance samples.
#[derive(Resource, Clone, Debug, Default)]
pub struct SubsurfaceDeposits {
    /// Where the photon entered, m.
    pub position: Vec<Vec3>,
    /// The flux it carried in, W per channel.
    pub power: Vec<Spectrum>,
    /// The surface's outward normal there.
    pub normal: Vec<Vec3>,
    /// The volume it entered.
    pub volume: Vec<VolumeId>,
}

impl SubsurfaceDeposits {
    /// Appends `other`'s deposits.
    pub fn append(&mut self, mut other: SubsurfaceDeposits) {
        self.position.append(&mut other.position);
        self.power.append(&mut other.power);
        self.normal.append(&mut other.normal);
        self.volume.append(&mut other.volume);
    }
}
