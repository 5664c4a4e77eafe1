//! The scene's ray-tracing view: every mesh's triangles in render space (see
//! [`crate::scene::components`]), flattened into BVH order (obvhs CWBVH), with per-triangle normals and
//! surface records. Built once by [`crate::systems::build_bvh`]; read by every tracing
//! stage. Rays meet triangles by the watertight test of [`crate::geometry::triangle`], and leave a
//! surface from a point offset by its own rounding-error bound
//! ([`SceneGeometry::spawn`]).

use glam::{Vec2, Vec3, Vec3A, Vec4};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};

use crate::Spectrum;
use crate::geometry::triangle::{ShearedRay, interpolate_with_error};
use crate::materials::bsdf::Material;
use crate::materials::texture::{Image, SurfaceTextures};
use crate::util::math::offset_ray_origin;

/// A textured triangle's vertex attributes (BVH order, kept only when some surface is
/// textured): both texture coordinate sets and the colour at its three vertices, and the
/// tangent frame of its normal map's coordinate set.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriangleShading {
    /// TEXCOORD_0 and TEXCOORD_1 at vertices 0, 1, 2 (zero where absent).
    pub uv: [[Vec2; 3]; 2],
    /// COLOR_0 at vertices 0, 1, 2 (white where absent).
    pub color: [Vec4; 3],
    /// ∂p/∂u of the normal map's set (zero where it is degenerate or absent), and in `w`
    /// the handedness: +1 when n × ∂p/∂u points along −∂p/∂v (the image's up, the
    /// normal map's +Y), −1 for mirrored coordinates.
    pub tangent: Vec4,
}

/// What a triangle is made of: one record per mesh entity.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceRecord {
    /// Scattering.
    pub material: Material,
    /// Emitted radiance from the front side, W/(m² sr), if the mesh is an area light.
    pub emission: Option<Spectrum>,
    /// The emission leaves the back side too.
    pub two_sided: bool,
}

impl SurfaceRecord {
    /// The radiance emitted towards a viewer on the front (`front`) or back side.
    #[inline]
    pub fn emission_towards(&self, front: bool) -> Option<Spectrum> {
        self.emission.filter(|_| front || self.two_sided)
    }
}

/// A bounding sphere (centre, radius in m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre, m.
    pub center: Vec3,
    /// Radius, m.
    pub radius: f32,
}

impl Sphere {
    /// Does the ray `o + t d` (t > 0, `d` unit) meet the sphere?
    #[inline]
    pub fn hit_by(&self, o: Vec3, d: Vec3) -> bool {
        let oc = self.center - o;
        let tc = oc.dot(d);
        let d2 = oc.length_squared() - tc * tc;
        let r2 = self.radius * self.radius;
        d2 <= r2 && (tc >= 0.0 || oc.length_squared() <= r2)
    }

    /// Smallest sphere around an axis-aligned box.
    pub fn around(min: Vec3, max: Vec3) -> Self {
        Self {
            center: 0.5 * (min + max),
            radius: 0.5 * (max - min).length(),
        }
    }
}

/// A closest hit: triangle (BVH order), distance and barycentrics.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Triangle index in BVH order.
    pub prim: u32,
    /// Ray parameter of the hit, m (the direction is unit length).
    pub t: f32,
    /// Barycentrics, P = (1-u-v) v0 + u v1 + v v2.
    pub uv: Vec2,
}

/// A point rays leave from: its position and the bound on its rounding error per axis, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Origin {
    /// Position, m.
    pub p: Vec3,
    /// Bound on the absolute rounding error of `p` per axis, m.
    pub error: Vec3,
}

impl Origin {
    /// A point known exactly (a test's chosen point, a light's position).
    pub fn exact(p: Vec3) -> Self {
        Self { p, error: Vec3::ZERO }
    }
}

/// Local geometry at a hit.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// Position, m.
    pub p: Vec3,
    /// Bound on the absolute rounding error of `p` per axis, m.
    pub p_error: Vec3,
    /// Unit geometric normal (front side, by winding).
    pub ng: Vec3,
    /// Unit shading normal, on the same side as `ng` (normal-mapped where the surface has
    /// a normal texture).
    pub ns: Vec3,
    /// The interpolated vertex normal before any normal map, on the side of `ng`: what
    /// stored photons keep and photon estimates compare (a normal map's texel-to-texel
    /// tilts would make neighbouring photons disagree).
    pub n_surface: Vec3,
    /// Index into [`SceneGeometry::surfaces`].
    pub surface: u32,
    /// Triangle index in BVH order.
    pub prim: u32,
    /// Barycentrics of the point, P = (1-u-v) v0 + u v1 + v v2.
    pub uv: Vec2,
}

/// Flat, BVH-ordered triangle tables and the acceleration structure.
#[derive(bevy_ecs::prelude::Resource, Default)]
pub struct SceneGeometry {
    /// The CWBVH over all triangles (`None` for an empty scene).
    pub bvh: Option<CwBvh>,
    /// Vertices of each triangle in the BVH's frame (see `bvh_center`), for the watertight
    /// test.
    pub tris: Vec<[Vec3A; 3]>,
    /// World-space vertices of each triangle.
    pub verts: Vec<[Vec3; 3]>,
    /// Unit geometric normal of each triangle, (v1 - v0) × (v2 - v0).
    pub ng: Vec<Vec3>,
    /// Per-vertex shading normals of each triangle (equal to `ng` for flat meshes).
    pub ns: Vec<[Vec3; 3]>,
    /// Surface record index of each triangle.
    pub surface_of: Vec<u32>,
    /// Area of each triangle, m².
    pub area: Vec<f32>,
    /// One record per mesh entity.
    pub surfaces: Vec<SurfaceRecord>,
    /// Bounding sphere of the whole scene.
    pub bounds: Sphere,
    /// GGX width below which glossy lobes count as specular in light paths
    /// ([`crate::materials::bsdf::LobeParams`]; 0 in a default geometry: none do).
    pub glossy_specular_alpha: f32,
    /// Targets of caustic photons: bounding spheres of specular and glossy-specular meshes
    /// ([`crate::materials::bsdf::Material::glossy_specular`]), and of glowing
    /// volumes (their light on surfaces is the caustic map's, [`crate::lights::volume::VolumeLight`]).
    pub specular_bounds: Vec<Sphere>,
    /// What global photons are aimed at: the bounding sphere of every mesh, or, past
    /// [`MAX_GLOBAL_TARGETS`] meshes, the scene's alone.
    pub global_targets: Vec<Sphere>,
    /// The BVH holds the triangles in a normalised frame, (x - `bvh_center`) · `bvh_scale`
    /// (a power of two), in which the scene's largest coordinate is about [`BVH_RADIUS`]:
    /// obvhs culls nodes nearer than 1e-4 along a ray (an absolute epsilon), which would
    /// lose every hit in a sub-millimetre scene and hits near a ray's origin in any scene.
    pub bvh_center: Vec3,
    /// See `bvh_center`.
    pub bvh_scale: f32,
    /// The images textured surfaces read.
    pub textures: std::sync::Arc<Vec<Image>>,
    /// Per surface record: its textures, if it has any.
    pub surface_textures: Vec<Option<SurfaceTextures>>,
    /// Per triangle (BVH order), when some surface is textured: its vertex attributes.
    pub shading: Vec<TriangleShading>,
    /// Some surface is alpha-masked (`alphaMode` MASK): every hit is tested against its
    /// coverage, and rays pass where it is below the cutoff.
    pub alpha_masked: bool,
    /// The volumes closed transmissive meshes bound, and which surface bounds which.
    pub volumes: crate::media::nested::Volumes,
}

/// Most meshes whose bounding spheres the global photons are aimed at one by one (each
/// emission sample tests them all).
pub const MAX_GLOBAL_TARGETS: usize = 64;

/// Largest coordinate of the scene in the BVH's normalised frame (to within a factor 2).
pub const BVH_RADIUS: f32 = 1e4;

impl SurfacePoint {
    /// The point as a ray origin.
    #[inline]
    pub fn origin(&self) -> Origin {
        Origin {
            p: self.p,
            error: self.p_error,
        }
    }
}

impl Default for Sphere {
    fn default() -> Self {
        Self {
            center: Vec3::ZERO,
            radius: 1.0,
        }
    }
}

impl SceneGeometry {
    /// Closest hit of the ray from `o` along unit `d` within (0, `tmax`].
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let ray = self.bvh_ray(o, d, tmax);
        let sheared = ShearedRay::new(ray.origin, ray.direction);
        let mut hit = RayHit::none();
        let test = |r: &Ray, id: usize| {
            sheared
                .intersect(&self.tris[id], r.tmax)
                .filter(|h| !self.alpha_masked || self.covered(id, h.b))
                .map_or(f32::INFINITY, |h| h.t)
        };
        if !bvh.ray_traverse(ray, &mut hit, test) {
            return None;
        }
        let prim = hit.primitive_id;
        let b = sheared.intersect(&self.tris[prim as usize], f32::INFINITY)?.b;
        Some(Hit {
            prim,
            t: hit.t / self.bvh_scale,
            uv: Vec2::new(b[1], b[2]),
        })
    }

    /// True when nothing blocks the segment from `o` along unit `d` up to `tmax`.
    #[inline]
    pub fn unoccluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        match &self.bvh {
            None => true,
            Some(bvh) => {
                let ray = self.bvh_ray(o, d, tmax);
                let sheared = ShearedRay::new(ray.origin, ray.direction);
                bvh.ray_traverse_miss(ray, |r, id| {
                    sheared
                        .intersect(&self.tris[id], r.tmax)
                        .filter(|h| !self.alpha_masked || self.covered(id, h.b))
                        .map_or(f32::INFINITY, |h| h.t)
                })
            }
        }
    }

    /// Whether triangle `prim` is present at barycentrics `b` (weights of vertices 0, 1,
    /// 2): false only where an alpha-masked surface's coverage is below its cutoff.
    #[inline]
    fn covered(&self, prim: usize, b: [f32; 3]) -> bool {
        match &self.surface_textures[self.surface_of[prim] as usize] {
            Some(t) if t.alpha_cutoff.is_some() => {
                let (uv, color) = self.attributes(prim, b);
                t.opaque(&self.textures, uv, color)
            }
            _ => true,
        }
    }

    /// Texture coordinates (both sets) and vertex colour of textured triangle `prim` at
    /// barycentrics `b` (weights of vertices 0, 1, 2).
    #[inline]
    pub fn attributes(&self, prim: usize, b: [f32; 3]) -> ([Vec2; 2], Vec4) {
        let s = &self.shading[prim];
        let at = |c: [Vec2; 3]| b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
        (
            [at(s.uv[0]), at(s.uv[1])],
            b[0] * s.color[0] + b[1] * s.color[1] + b[2] * s.color[2],
        )
    }

    /// The world ray (`o`, unit `d`, up to `tmax` m) in the BVH's normalised frame: what
    /// [`Self::bvh`] traverses (peers benchmarking the bare BVH need it too).
    #[inline]
    pub fn bvh_ray(&self, o: Vec3, d: Vec3, tmax: f32) -> Ray {
        let o = (o - self.bvh_center) * self.bvh_scale;
        // obvhs's CWBVH misses exactly axis-aligned rays against flat axis-aligned nodes
        // (a floor seen straight down); a 1e-9 tilt changes no physics and avoids it.
        let d = d.map(|c| if c == 0.0 { 1e-9 } else { c });
        Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax * self.bvh_scale)
    }

    /// The triangles (BVH order) bounding volume `v` ([`crate::media::nested`]).
    pub fn boundary_of(&self, v: crate::media::nested::VolumeId) -> Vec<u32> {
        (0..self.len() as u32)
            .filter(|&t| self.volumes.of_surface[self.surface_of[t as usize] as usize] == Some(v))
            .collect()
    }

    /// The bounding box (corners, m) of triangles `tris` and the volume they enclose, m³,
    /// by the divergence theorem (outward normals): V = Σ v₀ · (v₁ × v₂) / 6, about the
    /// box's centre so that a solid far from the origin keeps its digits.
    pub fn enclosed(&self, tris: &[u32]) -> (Vec3, Vec3, f64) {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &t in tris {
            for v in self.verts[t as usize] {
                (lo, hi) = (lo.min(v), hi.max(v));
            }
        }
        let c = (lo + hi) * 0.5;
        let six_v: f64 = tris
            .iter()
            .map(|&t| {
                let [a, b, d] = self.verts[t as usize].map(|v| (v - c).as_dvec3());
                a.dot(b.cross(d))
            })
            .sum();
        (lo, hi, six_v / 6.0)
    }

    /// The volumes containing `p` ([`crate::media::nested`]): a ray from `p` to infinity leaves
    /// each volume around it once more than it enters it (a closed mesh), counted per
    /// volume; entered in order of priority.
    pub fn volumes_at(&self, p: Vec3) -> crate::media::nested::MediumStack {
        let mut count = vec![0i32; self.volumes.list.len()];
        if count.is_empty() {
            return crate::media::nested::MediumStack::OUTSIDE;
        }
        // An oblique direction: no axis-aligned face is met edge-on.
        let d = Vec3::new(0.36, 0.80, 0.48).normalize();
        let mut o = p;
        for _ in 0..100_000 {
            let Some(hit) = self.intersect(o, d, f32::INFINITY) else {
                break;
            };
            let sp = self.surface_point(&hit);
            if let Some(Some(v)) = self.volumes.of_surface.get(sp.surface as usize) {
                count[*v as usize] += if d.dot(sp.ng) > 0.0 { 1 } else { -1 };
            }
            o = self.spawn(sp.origin(), sp.ng, d);
        }
        let mut inside: Vec<u16> = (0..count.len() as u16)
            .filter(|&v| count[v as usize] > 0)
            .collect();
        inside.sort_by_key(|&v| self.volumes.list[v as usize].priority);
        inside
            .into_iter()
            .fold(crate::media::nested::MediumStack::OUTSIDE, |s, v| s.entered(v))
    }

    /// Origin for a ray leaving the surface point `o` (unit geometric normal `ng`) along
    /// `w`: [`offset_ray_origin`].
    #[inline]
    pub fn spawn(&self, o: Origin, ng: Vec3, w: Vec3) -> Vec3 {
        offset_ray_origin(o.p, o.error, ng, w)
    }

    /// The point of triangle `prim` (BVH order) at barycentrics `b` of its vertices 0, 1, 2.
    #[inline]
    pub fn triangle_point(&self, prim: usize, b: [f32; 3]) -> Origin {
        let (p, error) = interpolate_with_error(&self.verts[prim], b);
        Origin { p, error }
    }

    /// Surface geometry at a hit; the position comes from the barycentrics (exact on the
    /// triangle's plane), the shading normal is interpolated and kept on the `ng` side.
    #[inline]
    pub fn surface_point(&self, hit: &Hit) -> SurfacePoint {
        let i = hit.prim as usize;
        let [v0, v1, v2] = self.verts[i];
        let (u, v) = (hit.uv.x.clamp(0.0, 1.0), hit.uv.y.clamp(0.0, 1.0));
        let w = (1.0 - u - v).max(0.0);
        let (p, p_error) = interpolate_with_error(&[v0, v1, v2], [w, u, v]);
        let ng = self.ng[i];
        let [n0, n1, n2] = self.ns[i];
        let mut ns = (w * n0 + u * n1 + v * n2).normalize_or(ng);
        if ns.dot(ng) < 0.0 {
            ns = -ns;
        }
        let n_surface = ns;
        if let Some(Some(SurfaceTextures {
            normal: Some((tex, scale)),
            ..
        })) = self.surface_textures.get(self.surface_of[i] as usize)
        {
            // The normal map, in the frame of the interpolated normal and the coordinate
            // set's tangent (glTF: +X along u, +Y the image's up, +Z the normal).
            let sh = &self.shading[i];
            let t = sh.tangent.truncate();
            let t = (t - ns * ns.dot(t)).normalize_or_zero();
            if t != Vec3::ZERO {
                let (uv, _) = self.attributes(i, [w, u, v]);
                let c = tex.sample(&self.textures, uv, false);
                let m = Vec3::new(
                    (2.0 * c.x - 1.0) * scale,
                    (2.0 * c.y - 1.0) * scale,
                    2.0 * c.z - 1.0,
                );
                let b = ns.cross(t) * sh.tangent.w;
                let mapped = (t * m.x + b * m.y + ns * m.z).normalize_or_zero();
                if mapped.dot(ng) > 0.0 {
                    ns = mapped;
                }
            }
        }
        SurfacePoint {
            p,
            p_error,
            ng,
            ns,
            n_surface,
            surface: self.surface_of[i],
            prim: hit.prim,
            uv: Vec2::new(u, v),
        }
    }

    /// Origin for rays leaving a smooth-shaded point on the side of `ng` (oriented to the
    /// viewer): the point lifted onto the curved surface its vertex normals describe
    /// (Hanika, "Hacking the shadow terminator", 2021). Shadow rays from the flat facet
    /// itself would hit the neighbouring facets near the terminator of a coarse sphere and
    /// paint it black; from the lifted point they see what the smooth surface sees. Flat
    /// triangles, and points the lift would move to the other side, keep `sp.p`. Returns
    /// the point with the bound on its rounding error (that of `sp.p` plus the lift's).
    #[inline]
    pub fn shading_origin(&self, sp: &SurfacePoint, ng: Vec3) -> Origin {
        let i = sp.prim as usize;
        let [n0, n1, n2] = self.ns[i];
        let g = self.ng[i];
        if n0 == g && n1 == g && n2 == g {
            return sp.origin();
        }
        let [v0, v1, v2] = self.verts[i];
        let (u, v) = (sp.uv.x, sp.uv.y);
        let w = 1.0 - u - v;
        // Vertex normals turned to the side being shaded.
        let side = if g.dot(ng) >= 0.0 { 1.0 } else { -1.0 };
        let lift = |vi: Vec3, ni: Vec3| sp.p - (sp.p - vi).dot(ni * side).min(0.0) * ni * side;
        let (lifted, lift_error) =
            interpolate_with_error(&[lift(v0, n0), lift(v1, n1), lift(v2, n2)], [w, u, v]);
        if (lifted - sp.p).dot(ng) > 0.0 && lifted.is_finite() {
            Origin {
                p: lifted,
                error: lift_error + 2.0 * sp.p_error,
            }
        } else {
            sp.origin()
        }
    }

    /// Surface record of a point: its material at the point (textures applied) and emission.
    #[inline]
    pub fn record(&self, sp: &SurfacePoint) -> SurfaceRecord {
        let rec = self.surfaces[sp.surface as usize];
        match self.surface_textures.get(sp.surface as usize) {
            Some(Some(t)) => {
                let b = [1.0 - sp.uv.x - sp.uv.y, sp.uv.x, sp.uv.y];
                let (uv, color) = self.attributes(sp.prim as usize, b);
                SurfaceRecord {
                    material: t.material(&self.textures, uv, color),
                    emission: self.emission_at(sp.prim as usize, b),
                    two_sided: rec.two_sided,
                }
            }
            _ => rec,
        }
    }

    /// Emitted radiance (W/(m² sr)) of triangle `prim` at barycentrics `b`: its surface's,
    /// times the emissive texture's (sRGB) texel there if it has one.
    #[inline]
    pub fn emission_at(&self, prim: usize, b: [f32; 3]) -> Option<Spectrum> {
        let surface = self.surface_of[prim] as usize;
        let e = self.surfaces[surface].emission?;
        match self.surface_textures.get(surface) {
            Some(Some(SurfaceTextures {
                emissive: Some(tex), ..
            })) => {
                let (uv, _) = self.attributes(prim, b);
                Some(e * tex.sample(&self.textures, uv, true).truncate())
            }
            _ => Some(e),
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True for a scene without triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }
}
