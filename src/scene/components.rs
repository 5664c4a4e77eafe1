//! Scene components: what a glTF file or a Rust builder spawns. Entities hold the few,
//! varied things (meshes, lights, cameras); the stages turn them into flat resources.
//!
//! Positions are in **render space**: world space translated so the camera is near the
//! origin, which keeps f32 coordinates precise wherever the scene sits in the world (the
//! glTF loader composes its node transforms in f64 and records the shift in
//! [`RenderOrigin`]; a Rust builder far from the origin should do the same).

use bevy_ecs::prelude::*;
use glam::{Mat4, Vec3};

use crate::Spectrum;
pub use crate::materials::bsdf::Material;
pub use crate::media::nested::Interior;

/// A triangle mesh in its local frame. Every triangle has a front side given by
/// counter-clockwise winding; `normals` (per vertex, optional) are shading normals.
#[derive(Component, Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions, m (local frame).
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (local frame), or empty for flat shading.
    pub normals: Vec<Vec3>,
    /// Vertex indices, three per triangle.
    pub indices: Vec<[u32; 3]>,
}

/// Per-vertex attributes textured materials read (a component next to a
/// [`TriangleMesh`], same vertex order): texture coordinate sets TEXCOORD_0 and
/// TEXCOORD_1 and colours COLOR_0 (linear RGBA), each empty where the mesh has none.
#[derive(Component, Clone, Debug, Default)]
pub struct VertexAttributes {
    /// TEXCOORD_0, TEXCOORD_1.
    pub uv: [Vec<glam::Vec2>; 2],
    /// COLOR_0.
    pub colors: Vec<glam::Vec4>,
}

/// World position of the render-space origin, m (render = world − origin): reported, so a
/// render-space point can be placed back in the world.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderOrigin(pub glam::DVec3);

/// Local-to-render-space transform of a mesh (the product of its node hierarchy).
#[derive(Component, Clone, Copy, Debug)]
pub struct Transform(pub Mat4);

impl Default for Transform {
    fn default() -> Self {
        Self(Mat4::IDENTITY)
    }
}

/// Makes a mesh an area light: uniform Lambertian emission from the front side, or from
/// both (a glTF `doubleSided` emissive material).
#[derive(Component, Clone, Copy, Debug)]
pub struct Emissive {
    /// Emitted radiance L_e, W/(m² sr), per RGB channel. Power = π L_e area per side.
    pub radiance: Spectrum,
    /// Emits from the back side too, with the same radiance (twice the power).
    pub two_sided: bool,
}

/// A name for diagnostics (glTF node name or builder label).
#[derive(Component, Clone, Debug)]
pub struct Label(pub String);

/// How a camera maps image positions to rays (glTF's two camera types).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Projection {
    /// Pinhole: rays from the camera's position.
    Perspective {
        /// Full vertical field of view, radians, in (0, π); the horizontal field follows
        /// the image's aspect ratio (`2·atan(aspect·tan(yfov/2))`).
        yfov: f32,
    },
    /// Parallel rays along the camera's −Z from its image plane.
    Orthographic {
        /// Half the view's height, m (glTF's `ymag`); the half width is `ymag·aspect`.
        ymag: f32,
    },
}

/// A camera. Looks down its local −Z, +Y up, +X to the image's right; the vertical extent
/// of the view is fixed and the horizontal one follows the image's aspect ratio (never
/// stretched).
#[derive(Component, Clone, Copy, Debug)]
pub struct Camera {
    /// Camera-to-world transform (rigid).
    pub world_from_camera: Mat4,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// Primary ray (origin, unit direction) through image position (`x`, `y`) in pixels,
    /// y down from the top row.
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let aspect = self.width as f32 / self.height as f32;
        let sx = (2.0 * x / self.width as f32 - 1.0) * aspect;
        let sy = 1.0 - 2.0 * y / self.height as f32;
        match self.projection {
            Projection::Perspective { yfov } => {
                let tan_half = (0.5 * yfov).tan();
                let origin = self.world_from_camera.transform_point3(Vec3::ZERO);
                let dir = self
                    .world_from_camera
                    .transform_vector3(Vec3::new(sx * tan_half, sy * tan_half, -1.0))
                    .normalize();
                (origin, dir)
            }
            Projection::Orthographic { ymag } => {
                let origin = self
                    .world_from_camera
                    .transform_point3(Vec3::new(sx * ymag, sy * ymag, 0.0));
                let dir = self.world_from_camera.transform_vector3(-Vec3::Z).normalize();
                (origin, dir)
            }
        }
    }

    /// Full horizontal field of view, radians, of a perspective camera at its image's
    /// aspect ratio (`None` for an orthographic one).
    pub fn horizontal_fov(&self) -> Option<f32> {
        match self.projection {
            Projection::Perspective { yfov } => {
                let aspect = self.width as f32 / self.height as f32;
                Some(2.0 * (aspect * (0.5 * yfov).tan()).atan())
            }
            Projection::Orthographic { .. } => None,
        }
    }

    /// Camera at `eye` looking at `target` with +Y up.
    pub fn look_at(eye: Vec3, target: Vec3, yfov: f32, width: u32, height: u32) -> Self {
        Self {
            world_from_camera: {
                // Camera looks down -Z: z axis points from the target to the eye.
                let z = (eye - target).normalize();
                let x = Vec3::Y.cross(z).normalize_or(Vec3::X);
                let y = z.cross(x);
                Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), eye.extend(1.0))
            },
            projection: Projection::Perspective { yfov },
            width,
            height,
        }
    }
}

/// Spawn bundle of a surface: mesh, transform, material.
#[derive(Bundle, Clone, Debug)]
pub struct SurfaceBundle {
    /// Geometry.
    pub mesh: TriangleMesh,
    /// Placement.
    pub transform: Transform,
    /// Scattering.
    pub material: Material,
    /// Name.
    pub label: Label,
}

impl SurfaceBundle {
    /// A surface named `label` with `mesh` in world space (identity transform).
    pub fn new(label: &str, mesh: TriangleMesh, material: Material) -> Self {
        Self {
            mesh,
            transform: Transform::default(),
            material,
            label: Label(label.to_string()),
        }
    }
}
