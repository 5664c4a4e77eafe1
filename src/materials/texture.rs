//! Textures and the textured materials they parameterise: images (8-bit RGBA, decoded by
//! the `image` crate through gltf: PNG and JPEG), glTF samplers (wrap modes, nearest or
//! bilinear magnification), `KHR_texture_transform`, and [`SurfaceTextures`], which
//! turns a mesh's factors, texels and vertex colours into the [`Material`] at a hit with
//! the loader's own mapping ([`MaterialParams::material`]).
//!
//! Texture coordinates follow glTF: (0, 0) is the image's first (top-left) texel's corner,
//! u to the right, v down; texel (x, y) covers u in [x/W, (x+1)/W), v in [y/H, (y+1)/H),
//! its centre at ((x + ½)/W, (y + ½)/H).

use std::sync::OnceLock;

use bevy_ecs::prelude::{Component, Resource};
use glam::{Mat3, Vec2, Vec4};

use crate::Spectrum;
use crate::materials::bsdf::Material;
use crate::materials::glossy::{MetalRough, SMOOTH_ROUGHNESS};

/// How coordinates outside [0, 1) map onto the image (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Tile (GL_REPEAT, glTF's default).
    #[default]
    Repeat,
    /// The edge texel extends (GL_CLAMP_TO_EDGE).
    ClampToEdge,
    /// Tile, every other copy mirrored (GL_MIRRORED_REPEAT).
    MirroredRepeat,
}

impl Wrap {
    /// The texel index `i` wraps to in an axis of `n` texels.
    #[inline]
    fn index(self, i: i64, n: i64) -> usize {
        (match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
        }) as usize
    }
}

/// An image, 8-bit RGBA, rows from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Texels as 16-bit codes (an 8-bit code c is c · 257), row-major from the top-left.
    pub texels: Vec<[u16; 4]>,
}

impl Default for Image {
    /// One white texel.
    fn default() -> Self {
        Self {
            width: 1,
            height: 1,
            texels: vec![[u16::MAX; 4]],
        }
    }
}

/// The sRGB transfer function's inverse (IEC 61966-2-1) for each 16-bit code (256 KiB,
/// built on first use; an 8-bit code's entry, at c · 257, is the 8-bit value exactly).
fn srgb_table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=u16::MAX as u32)
            .map(|i| {
                let c = i as f32 / 65535.0;
                if c <= 0.04045 {
                    c / 12.92
                } else {
                    ((c + 0.055) / 1.055).powf(2.4)
                }
            })
            .collect()
    })
}

/// Linear value of a 16-bit sRGB code.
#[inline]
pub fn srgb_to_linear(code: u16) -> f32 {
    srgb_table()[code as usize]
}

/// The 16-bit code of an 8-bit one (255 → 65535).
#[inline]
pub fn code16(code: u8) -> u16 {
    code as u16 * 257
}

impl Image {
    /// Texel (x, y) as RGBA in [0, 1], the colour channels sRGB-decoded when `srgb` (alpha
    /// is always linear).
    #[inline]
    pub fn texel(&self, x: usize, y: usize, srgb: bool) -> Vec4 {
        let t = self.texels[y * self.width as usize + x];
        if srgb {
            Vec4::new(
                srgb_to_linear(t[0]),
                srgb_to_linear(t[1]),
                srgb_to_linear(t[2]),
                t[3] as f32 / 65535.0,
            )
        } else {
            Vec4::from_array(t.map(|c| c as f32 / 65535.0))
        }
    }

    /// The image at texture coordinates `uv`: bilinear between the four nearest texel
    /// centres (of the decoded values), or the nearest texel, each axis wrapped by `wrap`.
    pub fn lookup(&self, uv: Vec2, wrap: [Wrap; 2], nearest: bool, srgb: bool) -> Vec4 {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x * self.width as f32;
        let y = uv.y * self.height as f32;
        if !x.is_finite() || !y.is_finite() {
            return self.texel(0, 0, srgb);
        }
        if nearest {
            let (i, j) = (x.floor() as i64, y.floor() as i64);
            return self.texel(wrap[0].index(i, w), wrap[1].index(j, h), srgb);
        }
        let (x, y) = (x - 0.5, y - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i0, j0) = (x0 as i64, y0 as i64);
        let (i1, j1) = (wrap[0].index(i0 + 1, w), wrap[1].index(j0 + 1, h));
        let (i0, j0) = (wrap[0].index(i0, w), wrap[1].index(j0, h));
        let top = self.texel(i0, j0, srgb).lerp(self.texel(i1, j0, srgb), fx);
        let bottom = self.texel(i0, j1, srgb).lerp(self.texel(i1, j1, srgb), fx);
        top.lerp(bottom, fy)
    }
}

/// Every image the scene's textures read, by index (a resource; the geometry shares it).
#[derive(Resource, Clone, Debug, Default)]
pub struct Textures(pub std::sync::Arc<Vec<Image>>);

/// One texture slot of a material: which image, which coordinate set, how it wraps and
/// filters, and its `KHR_texture_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into [`Textures`].
    pub image: u32,
    /// TEXCOORD_n set: 0 or 1.
    pub texcoord: u32,
    /// Wrap mode of u, then v.
    pub wrap: [Wrap; 2],
    /// Magnification by the nearest texel instead of bilinear.
    pub nearest: bool,
    /// `KHR_texture_transform` as a matrix: translation · rotation · scale (the
    /// extension's order), applied to (u, v, 1).
    pub transform: Mat3,
}

impl TextureRef {
    /// The slot's value at the hit whose coordinate sets are `uv`.
    #[inline]
    pub fn sample(&self, images: &[Image], uv: [Vec2; 2], srgb: bool) -> Vec4 {
        let st = self.transform.transform_point2(uv[self.texcoord.min(1) as usize]);
        images[self.image as usize].lookup(st, self.wrap, self.nearest, srgb)
    }
}

/// `KHR_texture_transform`'s matrix from its offset, rotation (radians) and scale:
/// translation · rotation · scale with u' = c u + s v, v' = −s u + c v, the rotation of the
/// extension's example (offset (0, 1), rotation π/2, scale ½ shows the lower-left
/// quadrant) and of three.js and Cesium; the GLSL snippet in the extension's text, read
/// column-major, turns the other way.
pub fn uv_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Mat3 {
    let (s, c) = rotation.sin_cos();
    let translation = Mat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, offset[0], offset[1], 1.0]);
    let rotation = Mat3::from_cols_array(&[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]);
    let scale = Mat3::from_diagonal(glam::Vec3::new(scale[0], scale[1], 1.0));
    translation * rotation * scale
}

/// A glTF material's factors, everything [`MaterialParams::material`] needs to choose and
/// parameterise a [`Material`] once the textures have modulated base colour, metallic and
/// roughness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialParams {
    /// baseColorFactor (RGBA, linear).
    pub base: Vec4,
    /// metallicFactor.
    pub metallic: f32,
    /// roughnessFactor.
    pub roughness: f32,
    /// `KHR_materials_specular` specularFactor.
    pub specular: f32,
    /// `KHR_materials_specular` specularColorFactor.
    pub specular_tint: Spectrum,
    /// `KHR_materials_ior` (1.5 by default).
    pub ior: f32,
    /// `KHR_materials_transmission` factor T in [0, 1]: above 0, a dielectric interface
    /// of weight T over a Lambertian base.
    pub transmission: f32,
    /// The transmissive surface is a thin-walled sheet, not the boundary of a solid.
    pub thin: bool,
    /// `KHR_materials_volume` Beer-Lambert absorption inside, 1/m.
    pub absorption: Spectrum,
}

impl MaterialParams {
    /// The material for base colour `base`, metallic `metallic` and roughness `rough`
    /// (factors times texels, all in [0, 1]): glass or rough glass for full, untinted
    /// transmission through a solid, [`Material::Transmission`] for a smooth partial or
    /// tinted one or a thin sheet (rough ones render as rough glass, which the loader
    /// notes);
    /// smooth (roughness ≤ [`SMOOTH_ROUGHNESS`]) mirror, Lambertian or the seed's mixed
    /// surface; the metallic-roughness BRDF otherwise, Lambertian where it has neither
    /// metal nor a specular layer. The one mapping of `crate::scene::loader`'s table.
    pub fn material(&self, base: Spectrum, metallic: f32, rough: f32) -> Material {
        let alpha = rough * rough;
        let smooth = rough <= SMOOTH_ROUGHNESS;
        if self.transmission > 0.0 {
            return if smooth && self.transmission >= 1.0 && !self.thin && base == Spectrum::ONE {
                Material::Glass {
                    ior: self.ior,
                    absorption: self.absorption,
                }
            } else if smooth {
                Material::Transmission {
                    ior: self.ior,
                    absorption: if self.thin {
                        Spectrum::ZERO
                    } else {
                        self.absorption
                    },
                    transmission: self.transmission.min(1.0),
                    base,
                    thin: self.thin,
                }
            } else {
                Material::RoughGlass {
                    ior: self.ior,
                    alpha,
                    absorption: self.absorption,
                }
            };
        }
        match metallic {
            1.0 if smooth => Material::Mirror { reflectance: base },
            0.0 if smooth || self.specular == 0.0 => Material::Diffuse { albedo: base },
            m if smooth => Material::Mixed {
                diffuse: base * (1.0 - m),
                specular: base * m,
            },
            metallic => Material::Rough(MetalRough {
                base,
                metallic,
                alpha,
                f0: (self.specular_tint * ((self.ior - 1.0) / (self.ior + 1.0)).powi(2)).min(Spectrum::ONE)
                    * self.specular,
                f90: self.specular,
            }),
        }
    }

    /// The untextured material.
    pub fn untextured(&self) -> Material {
        self.material(
            self.base.truncate().min(Spectrum::ONE),
            self.metallic,
            self.roughness,
        )
    }
}

/// A mesh's textures (a component next to its [`Material`], which is the untextured
/// value): base colour (sRGB; its alpha, times the factor's, is the coverage for
/// `alphaMode` MASK), metallic-roughness (linear: roughness in G, metallic in B), the
/// tangent-space normal map, emission (sRGB, times the emitted radiance), and whether
/// vertex colours (COLOR_0) multiply the base colour.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SurfaceTextures {
    /// The factors.
    pub params: MaterialParams,
    /// baseColorTexture.
    pub base_color: Option<TextureRef>,
    /// metallicRoughnessTexture.
    pub metallic_roughness: Option<TextureRef>,
    /// normalTexture and its scale.
    pub normal: Option<(TextureRef, f32)>,
    /// emissiveTexture (sRGB): multiplies the emitted radiance.
    pub emissive: Option<TextureRef>,
    /// `alphaMode` MASK's alphaCutoff: the surface is absent where coverage is below it.
    pub alpha_cutoff: Option<f32>,
    /// COLOR_0 multiplies the base colour.
    pub vertex_colors: bool,
}

impl SurfaceTextures {
    /// The base colour's RGBA at a hit (factor × texel × vertex colour).
    #[inline]
    pub fn base_rgba(&self, images: &[Image], uv: [Vec2; 2], color: Vec4) -> Vec4 {
        let mut c = self.params.base;
        if let Some(t) = &self.base_color {
            c *= t.sample(images, uv, true);
        }
        if self.vertex_colors {
            c *= color;
        }
        c
    }

    /// The material at a hit with coordinate sets `uv` and interpolated vertex colour
    /// `color`.
    #[inline]
    pub fn material(&self, images: &[Image], uv: [Vec2; 2], color: Vec4) -> Material {
        let base = self
            .base_rgba(images, uv, color)
            .truncate()
            .clamp(Spectrum::ZERO, Spectrum::ONE);
        let (mut metallic, mut rough) = (self.params.metallic, self.params.roughness);
        if let Some(t) = &self.metallic_roughness {
            let mr = t.sample(images, uv, false);
            rough *= mr.y;
            metallic *= mr.z;
        }
        self.params
            .material(base, metallic.clamp(0.0, 1.0), rough.clamp(0.0, 1.0))
    }

    /// Whether the surface is present at a hit (always, unless `alphaMode` MASK says its
    /// coverage is below the cutoff there).
    #[inline]
    pub fn opaque(&self, images: &[Image], uv: [Vec2; 2], color: Vec4) -> bool {
        match self.alpha_cutoff {
            None => true,
            Some(cut) => self.base_rgba(images, uv, color).w >= cut,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Image {
        // 2 x 2: black, white / red, (0, 0, 255, 128).
        Image {
            width: 2,
            height: 2,
            texels: [
                [0, 0, 0, 255],
                [255, 255, 255, 255],
                [255, 0, 0, 255],
                [0, 0, 255, 128],
            ]
            .map(|t: [u8; 4]| t.map(code16))
            .to_vec(),
        }
    }

    #[test]
    fn wrap_modes_map_indices() {
        assert_eq!(Wrap::Repeat.index(-1, 4), 3);
        assert_eq!(Wrap::Repeat.index(9, 4), 1);
        assert_eq!(Wrap::ClampToEdge.index(-3, 4), 0);
        assert_eq!(Wrap::ClampToEdge.index(7, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.index(4, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.index(-1, 4), 0);
        assert_eq!(Wrap::MirroredRepeat.index(9, 4), 1);
    }

    #[test]
    fn lookups_return_the_texels() {
        let img = checker();
        let rep = [Wrap::Repeat; 2];
        // Texel centres give the texels: v = 0 is the top row (no flip).
        let at = |u: f32, v: f32| img.lookup(Vec2::new(u, v), rep, false, false);
        assert_eq!(at(0.25, 0.25), Vec4::new(0.0, 0.0, 0.0, 1.0));
        assert_eq!(at(0.75, 0.25), Vec4::ONE);
        assert_eq!(at(0.25, 0.75), Vec4::new(1.0, 0.0, 0.0, 1.0));
        // Halfway between the top texels: their mean; one period on, the same.
        assert!(
            (at(0.5, 0.25) - Vec4::new(0.5, 0.5, 0.5, 1.0))
                .abs()
                .max_element()
                < 1e-6
        );
        assert!((at(1.5, 1.25) - at(0.5, 0.25)).abs().max_element() < 1e-6);
        // Clamped at the edge: the edge texel, not the far side's.
        let clamp = img.lookup(Vec2::new(0.0, 0.25), [Wrap::ClampToEdge; 2], false, false);
        assert_eq!(clamp, Vec4::new(0.0, 0.0, 0.0, 1.0));
        // Nearest filtering picks the texel containing the point.
        assert_eq!(img.lookup(Vec2::new(0.9, 0.9), rep, true, false).w, 128.0 / 255.0);
    }

    #[test]
    fn srgb_decoding_matches_the_standard() {
        // IEC 61966-2-1: code 128 → 0.2158605, 255 → 1, 10 → 10/255/12.92.
        assert!((srgb_to_linear(code16(128)) - 0.215_860_5).abs() < 1e-6);
        assert_eq!(srgb_to_linear(u16::MAX), 1.0);
        assert!((srgb_to_linear(code16(10)) - 10.0 / 255.0 / 12.92).abs() < 1e-8);
        // Colour decoded, alpha linear.
        let t = checker().texel(1, 1, true);
        assert_eq!((t.z, t.w), (1.0, 128.0 / 255.0));
    }

    #[test]
    fn texture_transform_is_translation_rotation_scale() {
        // The extension's first example: offset (0, 1), rotation π/2, scale ½ maps the unit
        // square onto the image's lower-left quadrant, u in [0, ½], v in [½, 1].
        let m = uv_transform([0.0, 1.0], std::f32::consts::FRAC_PI_2, [0.5, 0.5]);
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.3, 0.7)] {
            let p = m.transform_point2(Vec2::new(u, v));
            assert!(
                (-1e-6..=0.5 + 1e-6).contains(&p.x) && (0.5 - 1e-6..=1.0 + 1e-6).contains(&p.y),
                "{p}"
            );
        }
        // Its order: scale, then rotate, then offset: (1, 0) → (½, 0) → (0, −½) → (0, ½).
        let p = m.transform_point2(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.0, 0.5)).length() < 1e-6, "{p}");
    }
}
