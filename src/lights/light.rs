//! The punctual light component (KHR_lights_punctual): points, spots and the sun.

use bevy_ecs::prelude::Component;
use glam::Vec3;

use crate::Spectrum;

/// Luminous efficacy by which photometric light units become radiometric ones, lm/W: a
/// glTF file's candela and lux over this are W/sr and W/m² (`KHR_lights_punctual` states
/// photometric units; Blender's glTF importer and exporter convert by the same 683,
/// `PBR_WATTS_TO_LUMENS`).
pub const LUMENS_PER_WATT: f64 = 683.0;

/// A punctual light (KHR_lights_punctual), already in world space.
#[derive(Component, Clone, Copy, Debug)]
pub enum Light {
    /// Isotropic point light.
    Point {
        /// Position, m.
        position: Vec3,
        /// Radiant intensity I, W/sr (a file's candela / [`LUMENS_PER_WATT`]).
        intensity: Spectrum,
    },
    /// Spot light: a point light limited to a cone with a smooth edge.
    Spot {
        /// Position, m.
        position: Vec3,
        /// Unit axis of the cone.
        direction: Vec3,
        /// Radiant intensity on the axis, W/sr.
        intensity: Spectrum,
        /// Cosine of the inner cone angle (full intensity inside).
        cos_inner: f32,
        /// Cosine of the outer cone angle (zero outside).
        cos_outer: f32,
    },
    /// Distant light: parallel rays along `direction`.
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3,
        /// Irradiance on a surface facing the light, W/m² (a file's lux /
        /// [`LUMENS_PER_WATT`]).
        irradiance: Spectrum,
    },
}
