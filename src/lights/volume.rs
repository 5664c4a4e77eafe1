//! Glowing volumes as lights: a volume of emission ε W/(m³ sr) radiates 4π ε V; its photons
//! start at points drawn in its bounding box and kept where the volume fills the space.

use std::f32::consts::PI;

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;

/// A volume that emits ([`crate::media::nested::Interior::emission`]): where its photons start,
/// points drawn uniformly in its meshes' bounding box and kept where the volume fills the
/// space (it is the owner of the stack there, [`SceneGeometry::volumes_at`]).
#[derive(Clone, Debug)]
pub struct VolumeLight {
    /// The emitting volume.
    pub volume: crate::media::nested::VolumeId,
    /// Corners of the bounding box of its boundary, m.
    pub lo: Vec3,
    /// See `lo`.
    pub hi: Vec3,
    /// Its volume V, m³, by the divergence theorem over its boundary (outward normals):
    /// V = Σ (v₀ · (v₁ × v₂)) / 6.
    pub size: f32,
    /// Emission ε, W/(m³ sr).
    pub emission: Spectrum,
}

impl VolumeLight {
    /// The light of `volume` bounded by triangles `tris` (BVH order) with emission
    /// `emission`; `None` if they enclose no volume ([`SceneGeometry::enclosed`]).
    pub fn new(
        geom: &SceneGeometry,
        volume: crate::media::nested::VolumeId,
        tris: &[u32],
        emission: Spectrum,
    ) -> Option<Self> {
        let (lo, hi, size) = geom.enclosed(tris);
        let size = size as f32;
        (size > 0.0 && size.is_finite() && emission.max_element() > 0.0).then_some(Self {
            volume,
            lo,
            hi,
            size,
            emission,
        })
    }

    /// Emitted power Φ per channel, W: 4π ε V.
    pub fn power(&self) -> Spectrum {
        self.emission * (4.0 * PI * self.size)
    }

    /// Volume of the bounding box, m³.
    pub fn box_size(&self) -> f32 {
        (self.hi - self.lo).element_product()
    }
}
