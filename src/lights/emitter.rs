//! Emitters in one flat list: punctual lights from `Light` components and area lights from
//! emissive meshes. Two services: sampling incident light at a point (direct lighting) and
//! sampling an emitted photon (pass 1).
//!
//! | emitter | power Φ (W) | photon origin | photon direction |
//! |---|---|---|---|
//! | point | 4π I | position | uniform sphere (cone towards the scene if outside it) |
//! | spot | ∫ I(ω) dω over the outer cone | position | uniform in the outer cone, weighted by falloff |
//! | directional | E · π R² (scene's bounding disk) | uniform on the disk | parallel |
//! | area | π L_e A | uniform on the surface | cosine-weighted about the front normal |
//! | volume | 4π ε V | uniform in the volume | uniform sphere |
//!
//! A volume emitter (a glowing medium inside a closed mesh, [`VolumeLight`]) is not sampled
//! by shadow rays (a shadow ray cannot cross its boundary): its photons carry all its light,
//! the caustic map its first diffuse hits, the volume map its first collisions, and camera
//! paths add its emission along their segments ([`crate::media::nested::Volumes::emitted_along`]).
//!
//! Photons go only where the light's projection maps ([`crate::lights::projection`]) say they can
//! reach the map's targets; the emitted share of the power is the maps' coverage.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::Spectrum;
use crate::geometry::bvh::{SceneGeometry, Sphere};
use crate::lights::light::Light;
use crate::lights::projection_map::EmitterProjection;
use crate::util::math::Frame;
use crate::util::sampling::{
    Distribution1D, cone_solid_angle, cosine_hemisphere_polar, uniform_cone, uniform_triangle,
};

/// One emitter, in world space.
#[derive(Clone, Debug)]
pub enum Emitter {
    /// A punctual light.
    Punctual(Light),
    /// An emissive mesh.
    Area(AreaLight),
    /// A glowing volume.
    Volume(VolumeLight),
}

/// Fraction of a shadow ray's length left untested at the emitter's end: it covers the
/// rounding of the hit distance (a few ulps of the coordinates, ~1e-7 relative) with a
/// wide margin, and hides occluders only within 0.1 mm of a light a metre away (pbrt-v4's
/// `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 1e-4;

/// An emissive mesh: its triangles (BVH order) and a distribution over them by emitted
/// power (by area for a uniform emitter).
#[derive(Clone, Debug)]
pub struct AreaLight {
    /// Triangle indices (BVH order).
    pub tris: Vec<u32>,
    /// Distribution over `tris` by area, or by area × mean radiance (its channels' sum)
    /// for a textured emitter: what points are sampled by.
    pub by_power: Distribution1D,
    /// Total area, m².
    pub area: f32,
    /// Emitted radiance L_e, W/(m² sr): the emitter's, or its emissive factor, which an
    /// emissive texture multiplies.
    pub radiance: Spectrum,
    /// A textured emitter's mean radiance over each of `tris` (W/(m² sr), by quadrature of
    /// its texture); empty for a uniform emitter.
    pub mean: Vec<Spectrum>,
    /// A textured emitter's ∫ L_e dA = Σ mean_k A_k, W/sr (zero for a uniform one).
    pub integral: Spectrum,
    /// A textured emitter's distribution over each triangle's [`EMISSION_CELLS`]²
    /// equal-area cells (the unit square mapped onto the triangle by
    /// [`uniform_triangle`]), by the radiance at each cell's centre: points are sampled in
    /// proportion to the texels' power.
    pub cells: Vec<Distribution1D>,
    /// A textured emitter's sampling weight per unit area of each triangle (what
    /// `by_power` is over, divided by the triangle's area).
    pub per_area: Vec<f32>,
}

/// Cells per axis of a textured emitter's triangle (see [`AreaLight::cells`]).
pub const EMISSION_CELLS: usize = 16;

impl AreaLight {
    /// A uniform emitter of radiance `radiance` over triangles `tris` (BVH order); `None`
    /// if they have no area.
    pub fn uniform(geom: &SceneGeometry, tris: Vec<u32>, radiance: Spectrum) -> Option<Self> {
        let areas: Vec<f32> = tris.iter().map(|&t| geom.area[t as usize]).collect();
        let by_power = Distribution1D::new(&areas);
        (by_power.total() > 0.0).then(|| Self {
            tris,
            area: by_power.total(),
            by_power,
            radiance,
            mean: Vec::new(),
            integral: Spectrum::ZERO,
            cells: Vec::new(),
            per_area: Vec::new(),
        })
    }

    /// An emitter whose radiance `geom` evaluates per point (an emissive texture times
    /// `radiance`): each triangle's cells by the radiance at their centres, the triangles by
    /// area × mean radiance, each mixed with a tenth of uniform (a defensive mixture: a
    /// cell whose centre misses a bright texel, or a triangle whose centres all do, keeps a
    /// positive density); `None` if it emits nothing.
    pub fn textured(geom: &SceneGeometry, tris: Vec<u32>, radiance: Spectrum) -> Option<Self> {
        let n = EMISSION_CELLS;
        let (mut cells, mut mean, mut sums) = (Vec::new(), Vec::new(), Vec::new());
        let (mut area, mut integral, mut flux) = (0.0, Spectrum::ZERO, 0.0);
        for &t in &tris {
            let values: Vec<Spectrum> = (0..n * n)
                .map(|c| {
                    let u = Vec2::new(
                        ((c % n) as f32 + 0.5) / n as f32,
                        ((c / n) as f32 + 0.5) / n as f32,
                    );
                    let b = uniform_triangle(u);
                    geom.emission_at(t as usize, [1.0 - b.x - b.y, b.x, b.y])
                        .unwrap_or(Spectrum::ZERO)
                })
                .collect();
            let m = values.iter().copied().sum::<Spectrum>() / (n * n) as f32;
            let s = m.element_sum();
            let floor = if s > 0.0 { 0.1 * s } else { 1.0 };
            let w: Vec<f32> = values.iter().map(|v| v.element_sum() + floor).collect();
            let a = geom.area[t as usize];
            cells.push(Distribution1D::new(&w));
            sums.push(s);
            mean.push(m);
            area += a;
            integral += m * a;
            flux += s * a;
        }
        if flux <= 0.0 {
            return None;
        }
        let floor = 0.1 * flux / area;
        let per_area: Vec<f32> = sums.iter().map(|s| s + floor).collect();
        let weights: Vec<f32> = tris
            .iter()
            .zip(&per_area)
            .map(|(&t, w)| geom.area[t as usize] * w)
            .collect();
        Some(Self {
            tris,
            by_power: Distribution1D::new(&weights),
            area,
            radiance,
            mean,
            integral,
            cells,
            per_area,
        })
    }

    /// Where `u` lands: a triangle by power with `u.x` (its index `k` among the emitter's and
    /// in the scene), then a point in it ([`Self::sample_point`]: barycentrics and density).
    #[inline]
    pub fn pick(&self, u: Vec2) -> (usize, usize, [f32; 3], f32) {
        let (k, _, ux) = self.by_power.sample_remap(u.x);
        let (b, density) = self.sample_point(k, Vec2::new(ux, u.y));
        (k, self.tris[k] as usize, b, density)
    }

    /// A point of triangle `k` for `u` in [0, 1)²: its barycentrics and its area density
    /// relative to uniform (1 for a uniform emitter; a textured one picks a cell by its
    /// power with `u.y`, then a uniform point in it with `u.x` and what is left of `u.y`).
    #[inline]
    pub fn sample_point(&self, k: usize, u: Vec2) -> ([f32; 3], f32) {
        let (sq, density) = match self.cells.get(k) {
            None => (u, 1.0),
            Some(d) => {
                let n = EMISSION_CELLS;
                let (c, p, uy) = d.sample_remap(u.y);
                let cell = Vec2::new((c % n) as f32, (c / n) as f32);
                ((cell + Vec2::new(u.x, uy)) / n as f32, p * (n * n) as f32)
            }
        };
        let b = uniform_triangle(sq);
        ([1.0 - b.x - b.y, b.x, b.y], density)
    }

    /// The area density of [`Self::sample_point`] at barycentrics `b` of triangle `k`,
    /// relative to uniform.
    #[inline]
    fn density(&self, k: usize, b: [f32; 3]) -> f32 {
        let Some(d) = self.cells.get(k) else {
            return 1.0;
        };
        let sq = crate::util::sampling::uniform_triangle_inverse(Vec2::new(b[1], b[2]));
        let n = EMISSION_CELLS;
        let cell = |v: f32| ((v * n as f32) as usize).min(n - 1);
        d.pmf(cell(sq.y) * n + cell(sq.x)) * (n * n) as f32
    }

    /// Solid-angle pdf (sr⁻¹) with which [`Emitter::sample_li`] picks the point at
    /// barycentrics `b` of triangle `k` (of `tris`) of this light, at squared distance `d2`
    /// (m²), whose normal makes cosine `cos_y` with the direction back to the shading
    /// point: the area density (1/A, or p_k · cell density / A_k for a textured emitter)
    /// turned into solid angle.
    #[inline]
    pub fn pdf_li(&self, geom: &SceneGeometry, k: usize, b: [f32; 3], d2: f32, cos_y: f32) -> f32 {
        if cos_y <= 0.0 {
            0.0
        } else if self.mean.is_empty() {
            d2 / (cos_y * self.area)
        } else {
            self.by_power.pmf(k) * self.density(k, b) * d2 / (cos_y * geom.area[self.tris[k] as usize])
        }
    }

    /// Emitted radiance at barycentrics `b` of triangle `k`, W/(m² sr).
    #[inline]
    fn radiance_at(&self, geom: &SceneGeometry, k: usize, b: [f32; 3]) -> Spectrum {
        if self.mean.is_empty() {
            self.radiance
        } else {
            geom.emission_at(self.tris[k] as usize, b)
                .unwrap_or(Spectrum::ZERO)
        }
    }

    /// Emitted power Φ per channel, W: π ∫ L_e dA.
    pub fn power(&self) -> Spectrum {
        if self.mean.is_empty() {
            self.radiance * PI * self.area
        } else {
            self.integral * PI
        }
    }
}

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

/// Incident light at a point from one emitter sample.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction towards the light.
    pub wi: Vec3,
    /// Origin for the shadow ray's far end: the ray is unoccluded if nothing is hit before
    /// `dist` (m); `f32::INFINITY` for directional lights.
    pub dist: f32,
    /// Incident radiance over the solid-angle pdf, L_i / p(ω), in W/(m² sr) / sr⁻¹; the
    /// estimator of reflected radiance is f · `li_over_pdf` · |cos θ_i|.
    pub li_over_pdf: Spectrum,
    /// Solid-angle pdf of `wi`, sr⁻¹; `f32::INFINITY` for punctual and directional lights
    /// (a delta distribution, which no other strategy can sample).
    pub pdf: f32,
}

/// A photon leaving an emitter.
#[derive(Clone, Copy, Debug)]
pub struct EmittedRay {
    /// Origin, m.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Power of the sample relative to the emitter's mean photon, per channel (1 for
    /// uniform emitters).
    pub weight: Spectrum,
    /// The volumes the photon starts in, where the emitter found them on the way (a volume
    /// light's origin); `None`: those around the light.
    pub start: Option<crate::media::nested::MediumStack>,
}

/// Smooth spot falloff, as glTF defines it (linear in cos between the two cones, squared).
#[inline]
pub fn spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    if cos_theta >= cos_inner {
        1.0
    } else if cos_theta <= cos_outer {
        0.0
    } else {
        let t = (cos_theta - cos_outer) / (cos_inner - cos_outer).max(1e-6);
        t * t
    }
}

/// Mean of the spot falloff over the outer cone's solid angle (closed form of the
/// integral of t² over cos θ, divided by 1 - cos_outer).
fn spot_mean_falloff(cos_inner: f32, cos_outer: f32) -> f32 {
    let inner = 1.0 - cos_inner;
    let band = (cos_inner - cos_outer).max(0.0);
    (inner + band / 3.0) / (1.0 - cos_outer).max(1e-9)
}

impl Emitter {
    /// Emitted power Φ per channel, W. Directional lights count the flux through the
    /// scene's bounding disk.
    pub fn power(&self, geom: &SceneGeometry) -> Spectrum {
        let bounds = &geom.bounds;
        match self {
            Emitter::Punctual(Light::Point { intensity, .. }) => *intensity * 4.0 * PI,
            Emitter::Punctual(Light::Spot {
                intensity,
                cos_inner,
                cos_outer,
                ..
            }) => *intensity * cone_solid_angle(*cos_outer) * spot_mean_falloff(*cos_inner, *cos_outer),
            Emitter::Punctual(Light::Directional { irradiance, .. }) => {
                *irradiance * PI * bounds.radius * bounds.radius
            }
            Emitter::Area(a) => a.power(),
            Emitter::Volume(v) => v.power(),
        }
    }

    /// True for emitters shadow rays sample ([`Self::sample_li`]); a volume's light is
    /// left to its photons.
    #[inline]
    pub fn sampled_by_shadow_rays(&self) -> bool {
        !matches!(self, Emitter::Volume(_))
    }

    /// The point [`Self::sample_li`] with `u` samples on this emitter, m, which does not
    /// depend on the receiving point (`None` for a directional light, no position, and a
    /// volume's light, which shadow rays do not sample).
    pub fn position_for(&self, geom: &SceneGeometry, u: Vec2) -> Option<Vec3> {
        match self {
            Emitter::Punctual(Light::Point { position, .. } | Light::Spot { position, .. }) => {
                Some(*position)
            }
            Emitter::Punctual(Light::Directional { .. }) | Emitter::Volume(_) => None,
            Emitter::Area(a) => {
                let (_, tri, b, _) = a.pick(u);
                Some(geom.triangle_point(tri, b).p)
            }
        }
    }

    /// Samples incident light at `p` (normal `n`) with uniforms `u`; `None` if the sample
    /// carries no light (back of an emitter, outside a spot cone) and for a volume emitter
    /// ([`Self::sampled_by_shadow_rays`]).
    #[inline]
    pub fn sample_li(&self, geom: &SceneGeometry, p: Vec3, u: Vec2) -> Option<LightSample> {
        match self {
            Emitter::Punctual(Light::Point { position, intensity }) => {
                let d = *position - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let dist = d2.sqrt();
                Some(LightSample {
                    wi: d / dist,
                    dist,
                    li_over_pdf: *intensity / d2,
                    pdf: f32::INFINITY,
                })
            }
            Emitter::Punctual(Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            }) => {
                let d = *position - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let dist = d2.sqrt();
                let wi = d / dist;
                let f = spot_falloff((-wi).dot(*direction), *cos_inner, *cos_outer);
                (f > 0.0).then(|| LightSample {
                    wi,
                    dist,
                    li_over_pdf: *intensity * f / d2,
                    pdf: f32::INFINITY,
                })
            }
            Emitter::Punctual(Light::Directional {
                direction,
                irradiance,
            }) => Some(LightSample {
                wi: -*direction,
                dist: f32::INFINITY,
                li_over_pdf: *irradiance,
                pdf: f32::INFINITY,
            }),
            Emitter::Area(a) => {
                let (k, tri, b, density) = a.pick(u);
                let y = geom.triangle_point(tri, b);
                let ny = geom.ng[tri];
                let d = y.p - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let dist = d2.sqrt();
                let wi = d / dist;
                let cos_y = -wi.dot(ny);
                if cos_y <= 0.0 {
                    return None;
                }
                // The shadow ray stops short of the emitter by two of its ray offsets along the
                // ray (the offsets bound the rounding of the point) plus `SHADOW_EPSILON` of
                // its length (which bounds the rounding of the hit distance and of `dist`):
                // short of that, the emitter, or its neighbour on a curved emitter, shadows
                // its own light (2% on a wall 3 mm under the ceiling, 2% inside a sphere).
                let off = (geom.spawn(y, ny, ny) - y.p).length();
                let dist = (dist * (1.0 - SHADOW_EPSILON) - 2.0 * off / cos_y).max(0.0);
                // The density the point was drawn with (not re-derived from its cell: a
                // point on a cell's edge may round into the neighbour).
                let (pdf, li_over_pdf) = if a.mean.is_empty() {
                    (
                        a.pdf_li(geom, k, b, d2, cos_y),
                        a.radiance * (cos_y * a.area / d2),
                    )
                } else {
                    let pdf = a.by_power.pmf(k) * density * d2 / (cos_y * geom.area[tri]);
                    if !(pdf > 0.0 && pdf.is_finite()) {
                        return None;
                    }
                    (pdf, a.radiance_at(geom, k, b) / pdf)
                };
                Some(LightSample {
                    wi,
                    dist,
                    li_over_pdf,
                    pdf,
                })
            }
            Emitter::Volume(_) => None,
        }
    }

    /// Samples an emitted photon ray from four uniforms, into the marked cells of `proj`.
    /// `aim` is the sphere the photons should reach (`None`: anywhere): point lights
    /// outside it emit into a cone at it ([`point_emission_cone`]), directional lights
    /// cover its disk (the scene's bounds if `None`). Directions (and the directional
    /// disk) are polar in the two uniforms the projection grid covers: u₀ sets θ (or the
    /// radius), u₁ the angle φ. The returned weight scales the photon's share of the
    /// emitter's emitted power, `proj.coverage` times its power.
    #[inline]
    pub fn sample_emission(
        &self,
        geom: &SceneGeometry,
        aim: Option<&Sphere>,
        u: [f32; 4],
        proj: &EmitterProjection,
    ) -> EmittedRay {
        let u01 = Vec2::new(u[0], u[1]);
        match self {
            Emitter::Punctual(Light::Point { position, .. }) => {
                let (frame, cos_max) = point_emission_cone(*position, aim);
                EmittedRay {
                    origin: *position,
                    dir: frame.to_world(uniform_cone(proj.maps[0].remap(u01), cos_max)),
                    weight: Spectrum::ONE,
                    start: None,
                }
            }
            Emitter::Punctual(Light::Spot {
                position,
                direction,
                cos_inner,
                cos_outer,
                ..
            }) => {
                let frame = Frame::from_normal(*direction);
                let local = uniform_cone(proj.maps[0].remap(u01), *cos_outer);
                let f = spot_falloff(local.z, *cos_inner, *cos_outer);
                EmittedRay {
                    origin: *position,
                    dir: frame.to_world(local),
                    weight: Spectrum::splat(f / spot_mean_falloff(*cos_inner, *cos_outer)),
                    start: None,
                }
            }
            Emitter::Punctual(Light::Directional { direction, .. }) => {
                let bounds = aim.unwrap_or(&geom.bounds);
                let frame = Frame::from_normal(*direction);
                let disk = crate::util::sampling::polar_disk(proj.maps[0].remap(u01)) * bounds.radius;
                let origin =
                    bounds.center - *direction * (bounds.radius * 1.01) + frame.s * disk.x + frame.t * disk.y;
                EmittedRay {
                    origin,
                    dir: *direction,
                    weight: Spectrum::ONE,
                    start: None,
                }
            }
            Emitter::Area(a) => {
                let (k, _, ux) = proj.by_weight.sample_remap(u[0]);
                let tri = a.tris[k] as usize;
                let (b, density) = a.sample_point(k, Vec2::new(ux, u[1]));
                let y = geom.triangle_point(tri, b);
                // A textured emitter's triangles are picked by area × their weight per area
                // t_k (mean radiance's channel sum, plus the defensive share) and points by
                // their cells' power (relative density ρ): the photon carries L(y) / (t_k ρ),
                // normalised so the mean photon carries the emitter's power share,
                // (Σ A t) / (Σ A L̄) per channel.
                let weight = if a.mean.is_empty() {
                    Spectrum::ONE
                } else {
                    let s = a.per_area[k] * density;
                    let norm = Spectrum::splat(a.by_power.total()) / a.integral;
                    let norm = Spectrum::select(a.integral.cmpgt(Spectrum::ZERO), norm, Spectrum::ZERO);
                    if s > 0.0 {
                        a.radiance_at(geom, k, b) / s * norm
                    } else {
                        Spectrum::ZERO
                    }
                };
                let ny = geom.ng[tri];
                let local = cosine_hemisphere_polar(proj.maps[k].remap(Vec2::new(u[2], u[3])));
                let dir = Frame::from_normal(ny).to_world(local);
                EmittedRay {
                    origin: geom.spawn(y, ny, dir),
                    dir,
                    weight,
                    start: None,
                }
            }
            Emitter::Volume(v) => {
                // The point: uniform in the box by a stream the four uniforms seed (three
                // box coordinates and two direction uniforms need more than four), kept
                // where the volume fills the space, else weight 0 and the caller retries.
                // A kept photon carries the box's share, V_box / V, of the mean photon:
                // the mean over every attempt is then the volume's power.
                let bits = u.map(f32::to_bits);
                let seed = (bits[0] as u64) << 32 | bits[1] as u64;
                let index = (bits[2] as u64) << 32 | bits[3] as u64;
                let mut rng =
                    crate::util::rng::Rng::new(seed, crate::util::rng::Domain::VolumeEmission, index);
                let t = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
                let origin = v.lo + (v.hi - v.lo) * t;
                let stack = geom.volumes_at(origin);
                let inside = geom.volumes.owner(&stack) == Some(v.volume);
                EmittedRay {
                    origin,
                    dir: crate::util::sampling::uniform_sphere(proj.maps[0].remap(u01)),
                    weight: if inside {
                        Spectrum::splat(v.box_size() / v.size)
                    } else {
                        Spectrum::ZERO
                    },
                    start: Some(stack),
                }
            }
        }
    }
}

/// The cone a point light at `position` emits into: towards `aim` when outside it, else
/// the whole sphere (cos_max = −1): its frame (+Z the axis) and cosine of the half-angle.
pub fn point_emission_cone(position: Vec3, aim: Option<&Sphere>) -> (Frame, f32) {
    match aim {
        Some(s) if (s.center - position).length() > s.radius * 1.0001 => {
            let to_c = s.center - position;
            let dist = to_c.length();
            let cos_max = (1.0 - (s.radius / dist).powi(2)).max(0.0).sqrt();
            (Frame::from_normal(to_c / dist), cos_max)
        }
        _ => (Frame::from_normal(Vec3::Z), -1.0),
    }
}

/// Every emitter of the scene, with its power. Built by [`crate::systems::build_bvh`].
#[derive(bevy_ecs::prelude::Resource, Default, Clone, Debug)]
pub struct LightSet {
    /// The emitters.
    pub emitters: Vec<Emitter>,
    /// Power of each emitter, W per channel.
    pub power: Vec<Spectrum>,
}

impl LightSet {
    /// Total emitted power, W per channel.
    pub fn total_power(&self) -> Spectrum {
        self.power.iter().copied().sum()
    }
}
