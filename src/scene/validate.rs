//! The rules every scene obeys, whatever its source (a glTF file or Rust bundles), so the
//! stages can trust it: finite geometry within reach of f32, indices in range, physical
//! material and light parameters, a camera that can render. The loader applies them while
//! it reads a file (naming the file); [`crate::systems::validate_scene`] applies them to
//! every entity at the start of the build set (naming the entity).

use bevy_ecs::prelude::Resource;
use glam::{Mat4, Vec3};

use crate::Spectrum;
use crate::lights::light::Light;
use crate::materials::bsdf::Material;
use crate::scene::components::{Camera, Projection, TriangleMesh};
use crate::util::error::Error;
use crate::util::math::is_valid_sample;

/// Largest coordinate a vertex may have, m: f32 geometry beyond it is meaningless next to
/// anything of human scale.
pub const MAX_COORD: f32 = 1e12;

/// Largest image side, pixels.
pub const MAX_IMAGE_SIDE: u32 = 1 << 15;

/// Positions finite and within [`MAX_COORD`], normals one per vertex or none, indices in
/// range.
pub fn mesh(m: &TriangleMesh) -> Result<(), String> {
    if let Some(bad) = m.positions.iter().position(|p| !p.is_finite()) {
        return Err(format!("vertex {bad} has a non-finite position"));
    }
    if let Some(bad) = m.positions.iter().position(|p| p.abs().max_element() > MAX_COORD) {
        return Err(format!(
            "vertex {bad} at {} m is farther than {MAX_COORD:e} m from the origin",
            m.positions[bad]
        ));
    }
    if !m.normals.is_empty() && m.normals.len() != m.positions.len() {
        return Err(format!(
            "{} normals for {} vertices",
            m.normals.len(),
            m.positions.len()
        ));
    }
    if let Some(bad) = m.normals.iter().position(|n| !n.is_finite()) {
        return Err(format!("normal {bad} is not finite"));
    }
    if let Some(bad) = m
        .indices
        .iter()
        .flatten()
        .find(|&&i| i as usize >= m.positions.len())
    {
        return Err(format!(
            "index {bad} out of range ({} vertices)",
            m.positions.len()
        ));
    }
    Ok(())
}

/// The mesh placed by `m`: every vertex finite and within [`MAX_COORD`] of the origin
/// (a finite transform can still carry finite local positions out of f32's reach).
pub fn placed_mesh(mesh: &TriangleMesh, m: &Mat4) -> Result<(), String> {
    let far = mesh
        .positions
        .iter()
        .map(|p| m.transform_point3(*p))
        .position(|p| !p.is_finite() || p.abs().max_element() > MAX_COORD);
    match far {
        Some(bad) => Err(format!(
            "vertex {bad} placed at {} m, beyond {MAX_COORD:e} m from the origin",
            m.transform_point3(mesh.positions[bad])
        )),
        None => Ok(()),
    }
}

/// Reflectances in [0, 1] (energy conserving), ior positive, absorption non-negative.
pub fn material(m: &Material) -> Result<(), String> {
    let reflectance = |c: Spectrum, what: &str| {
        if is_valid_sample(c) && c.max_element() <= 1.0 {
            Ok(())
        } else {
            Err(format!("{what} {c} must be in [0, 1]"))
        }
    };
    match *m {
        Material::Diffuse { albedo } => reflectance(albedo, "albedo"),
        Material::Mirror { reflectance: r } => reflectance(r, "mirror reflectance"),
        Material::Mixed { diffuse, specular } => {
            reflectance(diffuse, "diffuse reflectance")?;
            reflectance(specular, "specular reflectance")?;
            reflectance(diffuse + specular, "diffuse + specular reflectance")
        }
        Material::Glass { ior, absorption } => glass(ior, absorption),
        Material::Transmission {
            ior,
            absorption,
            transmission,
            base,
            ..
        } => {
            if !(transmission > 0.0 && transmission <= 1.0) {
                return Err(format!("transmission {transmission} must be in (0, 1]"));
            }
            reflectance(base, "base colour")?;
            glass(ior, absorption)
        }
        Material::RoughGlass {
            ior,
            alpha,
            absorption,
        } => {
            roughness(alpha)?;
            glass(ior, absorption)
        }
        Material::Rough(b) => {
            reflectance(b.base, "base colour")?;
            reflectance(b.f0, "specular F0")?;
            reflectance(Spectrum::splat(b.metallic), "metallic")?;
            reflectance(Spectrum::splat(b.f90), "specular factor")?;
            roughness(b.alpha)
        }
    }
}

/// A GGX width in (0, 1].
fn roughness(alpha: f32) -> Result<(), String> {
    if alpha > 0.0 && alpha <= 1.0 {
        Ok(())
    } else {
        Err(format!("GGX alpha (roughness²) {alpha} must be in (0, 1]"))
    }
}

/// A dielectric's ior and interior absorption.
fn glass(ior: f32, absorption: Spectrum) -> Result<(), String> {
    if !(ior.is_finite() && ior > 0.0) {
        return Err(format!("ior {ior} must be a positive number"));
    }
    if !is_valid_sample(absorption) {
        return Err(format!(
            "glass absorption {absorption} must be finite and non-negative"
        ));
    }
    Ok(())
}

/// Emitted radiance finite and non-negative.
pub fn emission(radiance: Spectrum) -> Result<(), String> {
    if is_valid_sample(radiance) {
        Ok(())
    } else {
        Err(format!("emission {radiance} must be finite and non-negative"))
    }
}

/// A finite transform.
pub fn transform(m: &Mat4) -> Result<(), String> {
    if m.is_finite() {
        Ok(())
    } else {
        Err("non-finite transform".into())
    }
}

/// Power finite and non-negative, position finite, directions finite and non-zero, spot
/// cones ordered within [−1, 1].
pub fn light(l: &Light) -> Result<(), String> {
    let direction = |d: Vec3| {
        if d.is_finite() && (d.length() - 1.0).abs() <= 1e-3 {
            Ok(())
        } else {
            Err(format!("light direction {d} must be a unit vector"))
        }
    };
    let position = |p: Vec3| {
        if p.is_finite() {
            Ok(())
        } else {
            Err(format!("light position {p} must be finite"))
        }
    };
    let power = |c: Spectrum| {
        if is_valid_sample(c) {
            Ok(())
        } else {
            Err(format!("light power {c} must be finite and non-negative"))
        }
    };
    match *l {
        Light::Point {
            position: p,
            intensity,
        } => position(p).and(power(intensity)),
        Light::Spot {
            position: p,
            direction: d,
            intensity,
            cos_inner,
            cos_outer,
        } => {
            position(p)?;
            direction(d)?;
            power(intensity)?;
            if !(cos_outer.is_finite()
                && cos_inner.is_finite()
                && (-1.0..1.0).contains(&cos_outer)
                && cos_outer < cos_inner
                && cos_inner <= 1.0)
            {
                return Err(format!(
                    "spot cones: cos_outer {cos_outer} must be below cos_inner {cos_inner}, both in [-1, 1]"
                ));
            }
            Ok(())
        }
        Light::Directional {
            direction: d,
            irradiance,
        } => direction(d).and(power(irradiance)),
    }
}

/// An image of 1 to [`MAX_IMAGE_SIDE`] pixels a side, a field of view in (0, π) (or a
/// positive orthographic height), a finite rigid transform.
pub fn camera(c: &Camera) -> Result<(), String> {
    if c.width == 0 || c.height == 0 || c.width > MAX_IMAGE_SIDE || c.height > MAX_IMAGE_SIDE {
        return Err(format!("image size {}x{} out of range", c.width, c.height));
    }
    match c.projection {
        Projection::Perspective { yfov } => {
            if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                return Err(format!("yfov {yfov} out of range"));
            }
        }
        Projection::Orthographic { ymag } => {
            if !(ymag.is_finite() && ymag > 0.0) {
                return Err(format!("ymag {ymag} must be positive"));
            }
        }
    }
    transform(&c.world_from_camera).map_err(|_| "non-finite camera transform".to_string())
}

/// The first rule the scene breaks: what [`crate::pipeline::driver::run`] returns.
#[derive(Resource, Debug)]
pub struct InvalidScene(pub Error);
