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
//! | environment | π R² ∫ L dω (through the scene's bounding disk) | uniform on the disk facing the direction | from the map's distribution |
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
use crate::lights::area::AreaLight;
use crate::lights::environment::EnvironmentMap;
use crate::lights::light::Light;
use crate::lights::projection_map::EmitterProjection;
use crate::lights::volume::VolumeLight;
use crate::util::math::Frame;
use crate::util::sampling::{cone_solid_angle, cosine_hemisphere_polar, uniform_cone};

/// One emitter, in world space.
#[derive(Clone, Debug)]
pub enum Emitter {
    /// A punctual light.
    Punctual(Light),
    /// An emissive mesh.
    Area(AreaLight),
    /// A glowing volume.
    Volume(VolumeLight),
    /// The environment: light from infinitely far away.
    Environment(EnvironmentMap),
}

/// Fraction of a shadow ray's length left untested at the emitter's end: it covers the
/// rounding of the hit distance (a few ulps of the coordinates, ~1e-7 relative) with a
/// wide margin, and hides occluders only within 0.1 mm of a light a metre away (pbrt-v4's
/// `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 1e-4;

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

impl LightSample {
    /// A direction sampled towards the environment (at infinity); `None` when it carries
    /// no light.
    #[inline]
    pub fn from_environment(s: crate::lights::environment::EnvironmentSample) -> Option<Self> {
        (s.pdf > 0.0 && s.radiance.max_element() > 0.0).then(|| LightSample {
            wi: s.wi,
            dist: f32::INFINITY,
            li_over_pdf: s.radiance / s.pdf,
            pdf: s.pdf,
        })
    }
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
            Emitter::Environment(e) => e.integral() * PI * bounds.radius * bounds.radius,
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
            Emitter::Punctual(Light::Directional { .. }) | Emitter::Volume(_) | Emitter::Environment(_) => {
                None
            }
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
                let ny = a.normal(geom, k);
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
            Emitter::Environment(e) => e.sample(u).and_then(LightSample::from_environment),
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
                let ny = a.normal(geom, k);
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
            Emitter::Environment(e) => {
                // A direction from the map's distribution (u₀, u₁), then a point of the
                // disk facing it (u₂, u₃), or of a target's footprint on it: the photon
                // carries L(ω) π R² / p(ω) over the emitter's power π R² ∫ L dω, per
                // channel (mean weight 1 unaimed).
                let bounds = aim.unwrap_or(&geom.bounds);
                let Some(s) = e.sample(u01) else {
                    return EmittedRay {
                        origin: bounds.center,
                        dir: Vec3::Y,
                        weight: Spectrum::ZERO,
                        start: None,
                    };
                };
                let dir = -s.wi;
                let u23 = Vec2::new(u[2], u[3]);
                // Aimed: a point of a target's footprint, the density there k / Σ π r²
                // where k footprints overlap, over the emitter's coverage Σ r² / R².
                let (offset, overlap) = match &proj.footprints {
                    Some(f) => {
                        let offset = f.sample(bounds, dir, u23);
                        (offset, f.overlap(bounds, dir, offset) as f32)
                    }
                    None => {
                        let frame = Frame::from_normal(dir);
                        let disk = crate::util::sampling::polar_disk(proj.maps[0].remap(u23)) * bounds.radius;
                        (frame.s * disk.x + frame.t * disk.y, 1.0)
                    }
                };
                let origin = bounds.center - dir * (bounds.radius * 1.01) + offset;
                let integral = e.integral();
                let weight = Spectrum::select(
                    integral.cmpgt(Spectrum::ZERO),
                    s.radiance / (s.pdf * overlap * integral.max(Spectrum::splat(f32::MIN_POSITIVE))),
                    Spectrum::ZERO,
                );
                EmittedRay {
                    origin,
                    dir,
                    weight,
                    start: None,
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
    /// Per triangle (BVH order): the area light it emits for and its entry there
    /// ([`Self::index_triangles`]; a two-sided emitter's triangle maps to its back entry,
    /// listed last, whose density is the front's), `None` for triangles that emit nothing.
    pub by_triangle: Vec<Option<(u32, u32)>>,
}

impl LightSet {
    /// Fills [`Self::by_triangle`] for a scene of `triangles` triangles.
    pub fn index_triangles(&mut self, triangles: usize) {
        self.by_triangle = vec![None; triangles];
        for (i, e) in self.emitters.iter().enumerate() {
            if let Emitter::Area(a) = e {
                for (k, &t) in a.tris.iter().enumerate() {
                    self.by_triangle[t as usize] = Some((i as u32, k as u32));
                }
            }
        }
    }

    /// The area light that emits from triangle `prim` and the solid-angle density (1/sr)
    /// with which its shadow rays from `from` sample the point `to` at barycentric (u, v)
    /// `uv` there, seen at cosine `cos_y` to its geometric normal ([`AreaLight::pdf_li`]);
    /// `None` if the triangle emits nothing.
    pub fn area_pdf(
        &self,
        geom: &SceneGeometry,
        (prim, uv): (u32, Vec2),
        (from, to): (Vec3, Vec3),
        cos_y: f32,
    ) -> Option<(usize, f32)> {
        let (e, k) = self.by_triangle.get(prim as usize).copied().flatten()?;
        let Emitter::Area(a) = &self.emitters[e as usize] else {
            return None;
        };
        let b = [1.0 - uv.x - uv.y, uv.x, uv.y];
        Some((
            e as usize,
            a.pdf_li(geom, k as usize, b, (to - from).length_squared(), cos_y),
        ))
    }

    /// The environment and its index, if the scene has one.
    pub fn environment(&self) -> Option<(usize, &EnvironmentMap)> {
        self.emitters.iter().enumerate().find_map(|(i, e)| match e {
            Emitter::Environment(m) => Some((i, m)),
            _ => None,
        })
    }

    /// Total emitted power, W per channel.
    pub fn total_power(&self) -> Spectrum {
        self.power.iter().copied().sum()
    }
}
