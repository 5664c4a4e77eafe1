//! The punctual light component (KHR_lights_punctual): points, spots and the sun.

use bevy_ecs::prelude::Component;
use glam::Vec3;

use crate::Spectrum;

/// A punctual light (KHR_lights_punctual), already in world space.
#[derive(Component, Clone, Copy, Debug)]
pub enum Light {
    /// Isotropic point light.
    Point {
        /// Position, m.
        position: Vec3,
        /// Radiant intensity I, W/sr (not candela).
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
        /// Irradiance on a surface facing the light, W/m².
        irradiance: Spectrum,
    },
}
