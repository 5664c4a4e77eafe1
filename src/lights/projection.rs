//! Projection maps (Jensen, "Global illumination using photon maps", 1996; the seed's
//! "project a bounding sphere for objects; photons not wasted on background"): for each
//! light and each photon map, the cells of a grid over the light's emission domain whose
//! photons can reach the map's targets. Photons are emitted only into marked cells, with
//! the power scaled by the marked share (the *coverage*), so a light aimed away from the
//! scene costs nothing and takes no share of the photon budget.
//!
//! The grid covers the unit square of the two uniforms that choose a photon's direction
//! (for a directional light, its position on the emission disk), in polar form so that a
//! cell is a patch θ ∈ [θ₀, θ₁], φ ∈ [φ₀, φ₁] (or r ∈ [r₀, r₁] on the disk). A cell is
//! marked by a conservative test, never by sampling it: every direction of the patch lies
//! within α = (θ₁ − θ₀)/2 + sin θ_m (φ₁ − φ₀)/2 of its centre direction (a path along the
//! meridian, then along the centre's latitude), and a cone of half-angle α meets a sphere
//! seen under half-angle β exactly when their axes are at most α + β apart. That is exact
//! for point and spot lights; for area lights the sphere is dilated by the triangle's
//! extent around its centroid (a ray from any point of the triangle that hits the sphere
//! passes within that extent of it from the centroid); for directional lights the disk
//! sector's distance to the target's projected centre is tested. The environment, whose
//! photons cross the scene's disk from every direction, is aimed exactly instead: by its
//! targets' footprints on the disk facing each photon ([`Footprints`]).

use glam::Vec3;

use crate::geometry::bvh::{SceneGeometry, Sphere};
use crate::lights::emitter::{Emitter, LightSet};
use crate::lights::light::Light;
use crate::lights::projection_map::{EmitterProjection, Footprints, ProjectionMap, SIDE};
use crate::util::math::Frame;
use crate::util::sampling::Distribution1D;

impl EmitterProjection {
    /// Maps with every cell marked: plain rejection sampling (`aim` as in [`Self::build`]).
    pub fn full(emitter: &Emitter, geom: &SceneGeometry, aim: Option<&Sphere>) -> Self {
        let maps = match emitter {
            Emitter::Area(a) => vec![ProjectionMap::full(); a.tris.len()],
            Emitter::Punctual(_) | Emitter::Volume(_) | Emitter::Environment(_) => {
                vec![ProjectionMap::full()]
            }
        };
        Self::from_maps(emitter, geom, maps, aim, None)
    }

    fn from_maps(
        emitter: &Emitter,
        geom: &SceneGeometry,
        maps: Vec<ProjectionMap>,
        aim: Option<&Sphere>,
        footprints: Option<Footprints>,
    ) -> Self {
        let (by_weight, coverage) = match emitter {
            Emitter::Area(a) => {
                // By area × coverage, times the mean radiance (channel sum) of a textured
                // emitter's triangle: the power each triangle sends into the map.
                let w: Vec<f32> = a
                    .tris
                    .iter()
                    .zip(&maps)
                    .enumerate()
                    .map(|(k, (&t, m))| {
                        let s = a.per_area.get(k).copied().unwrap_or(1.0);
                        geom.area[t as usize] * s * m.coverage() as f32
                    })
                    .collect();
                let d = Distribution1D::new(&w);
                let c = (d.total() / a.by_power.total()) as f64;
                (d, c.min(1.0))
            }
            // A point light outside `aim` emits only into the cone towards it: Ω / 4π of
            // its power.
            Emitter::Punctual(Light::Point { position, .. }) => {
                let (_, cos_max) = crate::lights::emitter::point_emission_cone(*position, aim);
                let cone =
                    crate::util::sampling::cone_solid_angle(cos_max) as f64 / (4.0 * std::f64::consts::PI);
                (Distribution1D::new(&[1.0]), maps[0].coverage() * cone)
            }
            Emitter::Environment(_) => {
                let c = match (&footprints, aim) {
                    (Some(f), Some(bounds)) => f.coverage(bounds),
                    _ => 1.0,
                };
                (Distribution1D::new(&[1.0]), maps[0].coverage() * c)
            }
            Emitter::Punctual(_) | Emitter::Volume(_) => (Distribution1D::new(&[1.0]), maps[0].coverage()),
        };
        Self {
            maps,
            by_weight,
            coverage,
            footprints,
        }
    }

    /// The maps of `emitter` for photons aimed at `targets` (`None`: anywhere, as in an
    /// unbounded medium). `aim` is the sphere the emitter's sampling is confined to (the
    /// scene's bounds).
    pub fn build(
        emitter: &Emitter,
        geom: &SceneGeometry,
        aim: Option<&Sphere>,
        targets: Option<&[Sphere]>,
    ) -> Self {
        let Some(targets) = targets else {
            return Self::full(emitter, geom, aim);
        };
        let maps = match emitter {
            Emitter::Area(a) => a
                .tris
                .iter()
                .enumerate()
                .map(|(k, &t)| {
                    let [v0, v1, v2] = geom.verts[t as usize];
                    let centroid = (v0 + v1 + v2) / 3.0;
                    let extent = [v0, v1, v2]
                        .map(|v| (v - centroid).length())
                        .into_iter()
                        .fold(0.0, f32::max);
                    let frame = Frame::from_normal(a.normal(geom, k));
                    // Cosine-weighted polar directions: sin θ = √u₀.
                    let theta = |u: f32| u.sqrt().min(1.0).asin();
                    ProjectionMap::build(|x, y| {
                        let (axis, alpha) = polar_patch(x, y, theta);
                        targets
                            .iter()
                            .any(|s| cone_meets_sphere(centroid, frame.to_world(axis), alpha, s, extent))
                    })
                })
                .collect(),
            Emitter::Punctual(light) => vec![punctual_map(light, aim, targets)],
            // Inside its own boundary, a target of both maps (a transmissive object and a
            // mesh): every direction reaches one.
            Emitter::Volume(_) => vec![ProjectionMap::full()],
            // Aimed by its targets' footprints instead of a grid.
            Emitter::Environment(_) => {
                let footprints = aim.and_then(|bounds| Footprints::new(targets, bounds));
                return Self::from_maps(emitter, geom, vec![ProjectionMap::full()], aim, footprints);
            }
        };
        Self::from_maps(emitter, geom, maps, aim, None)
    }
}

/// The map of a punctual light (see [`Emitter::sample_emission`] for its domains).
fn punctual_map(light: &Light, aim: Option<&Sphere>, targets: &[Sphere]) -> ProjectionMap {
    match *light {
        Light::Point { position, .. } => {
            let (frame, cos_max) = crate::lights::emitter::point_emission_cone(position, aim);
            cone_map(position, frame, cos_max, targets)
        }
        Light::Spot {
            position,
            direction,
            cos_outer,
            ..
        } => cone_map(position, Frame::from_normal(direction), cos_outer, targets),
        Light::Directional { direction, .. } => {
            let Some(aim) = aim else {
                return ProjectionMap::full();
            };
            let frame = Frame::from_normal(direction);
            let side = SIDE as f32;
            ProjectionMap::build(|x, y| {
                // Disk sector r ∈ [r₀, r₁] (r = R √u₀), φ ∈ [φ₀, φ₁]: every point within
                // (r₁ − r₀)/2 + r_m Δφ/2 of its centre.
                let (r0, r1) = ((x as f32 / side).sqrt(), ((x + 1) as f32 / side).sqrt());
                let rm = 0.5 * (r0 + r1);
                let dphi = 2.0 * std::f32::consts::PI / side;
                let phim = (y as f32 + 0.5) * dphi;
                let reach = aim.radius * (0.5 * (r1 - r0) + rm * 0.5 * dphi);
                let centre = aim.center + aim.radius * rm * (frame.s * phim.cos() + frame.t * phim.sin());
                targets.iter().any(|s| {
                    // Distance from the sector's centre to the target's centre, across the beam.
                    let d = s.center - centre;
                    let across = d - direction * d.dot(direction);
                    across.length() <= s.radius + reach
                })
            })
        }
    }
}

/// The map of directions sampled uniformly in the cone of half-angle acos(`cos_max`) about
/// `frame`'s +Z from `apex` (`uniform_cone`: cos θ = 1 − u₀ (1 − cos_max), φ = 2π u₁).
fn cone_map(apex: Vec3, frame: Frame, cos_max: f32, targets: &[Sphere]) -> ProjectionMap {
    let theta = |u: f32| (1.0 - u * (1.0 - cos_max)).clamp(-1.0, 1.0).acos();
    ProjectionMap::build(|x, y| {
        let (axis, alpha) = polar_patch(x, y, theta);
        targets
            .iter()
            .any(|s| cone_meets_sphere(apex, frame.to_world(axis), alpha, s, 0.0))
    })
}

/// The centre direction (local frame, +Z the pole) and bounding half-angle of grid cell
/// (x, y) under the polar map θ = `theta(u₀)` (monotone), φ = 2π u₁.
fn polar_patch(x: u32, y: u32, theta: impl Fn(f32) -> f32) -> (Vec3, f32) {
    let side = SIDE as f32;
    let (ta, tb) = (theta(x as f32 / side), theta((x + 1) as f32 / side));
    let (t0, t1) = (ta.min(tb), ta.max(tb));
    let tm = 0.5 * (t0 + t1);
    let dphi = 2.0 * std::f32::consts::PI / side;
    let pm = (y as f32 + 0.5) * dphi;
    let axis = Vec3::new(tm.sin() * pm.cos(), tm.sin() * pm.sin(), tm.cos());
    // A few ulps of margin for the rounding of the angles themselves.
    let alpha = 0.5 * (t1 - t0) + tm.sin() * 0.5 * dphi + 1e-5;
    (axis, alpha)
}

/// Does the cone from `apex` around unit `axis` with half-angle `alpha` meet the sphere
/// `s` dilated by `extent` (m)? Exact for a point apex and `extent` 0.
fn cone_meets_sphere(apex: Vec3, axis: Vec3, alpha: f32, s: &Sphere, extent: f32) -> bool {
    let to_c = s.center - apex;
    let dist = to_c.length();
    let r = s.radius + extent;
    if dist <= r {
        return true;
    }
    let beta = (r / dist).asin();
    let gamma = axis.dot(to_c / dist).clamp(-1.0, 1.0).acos();
    gamma <= alpha + beta
}

/// Where a photon map's photons are aimed: its targets (`None`: anywhere, as in an
/// unbounded medium, which scatters photons back from every direction) and the sphere
/// emission is confined to. The caustic map aims at the specular objects, the global map
/// at every mesh; both confine emission to the scene's bounds.
pub fn photon_targets(
    geom: &SceneGeometry,
    caustic: bool,
    unbounded_medium: bool,
) -> (Option<&[Sphere]>, Option<&Sphere>) {
    if caustic {
        (Some(&geom.specular_bounds), Some(&geom.bounds))
    } else if unbounded_medium {
        (None, None)
    } else {
        (Some(&geom.global_targets), Some(&geom.bounds))
    }
}

/// Both photon maps' projections for every emitter of a scene, in [`LightSet`] order.
#[derive(bevy_ecs::prelude::Resource, Clone, Debug)]
pub struct ProjectionMaps {
    /// Towards the meshes' bounding spheres (`SceneGeometry::global_targets`; every cell
    /// with an unbounded medium).
    pub global: Vec<EmitterProjection>,
    /// Towards the bounding spheres of the specular objects.
    pub caustic: Vec<EmitterProjection>,
    /// The global maps mark every cell because an unbounded medium can scatter a photon
    /// back from any direction (emission aims nowhere then).
    pub unbounded_medium: bool,
}

impl ProjectionMaps {
    /// The maps of every light; `medium`: the scene has an unbounded medium, which can
    /// scatter a photon back from any direction; `full`: every cell marked (plain
    /// rejection sampling, a test path).
    pub fn build(geom: &SceneGeometry, lights: &LightSet, medium: bool, full: bool) -> Self {
        let per = |targets: Option<&[Sphere]>, aim: Option<&Sphere>| -> Vec<EmitterProjection> {
            lights
                .emitters
                .iter()
                .map(|e| {
                    if full {
                        EmitterProjection::full(e, geom, aim)
                    } else {
                        EmitterProjection::build(e, geom, aim, targets)
                    }
                })
                .collect()
        };
        let (global, global_aim) = photon_targets(geom, false, medium);
        let (caustic, caustic_aim) = photon_targets(geom, true, medium);
        Self {
            global: per(global, global_aim),
            caustic: per(caustic, caustic_aim),
            unbounded_medium: medium,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn remap_stays_in_marked_cells_and_covers_them_uniformly() {
        let map = ProjectionMap::build(|x, y| (x + 2 * y) % 7 == 0);
        let mut hits = vec![0u32; (SIDE * SIDE) as usize];
        let n = 200_000;
        for i in 0..n {
            let u = Vec2::new(
                crate::util::rng::kronecker(i, 0, 0.5),
                crate::util::rng::kronecker(i, 1, 0.5),
            );
            let p = map.remap(u);
            let (x, y) = ((p.x * SIDE as f32) as u32, (p.y * SIDE as f32) as u32);
            assert!(
                map.marked.contains(&(y * SIDE + x)),
                "{p} outside the marked cells"
            );
            hits[(y * SIDE + x) as usize] += 1;
        }
        let mean = n as f64 / map.marked.len() as f64;
        for &c in &map.marked {
            assert!((hits[c as usize] as f64 / mean - 1.0).abs() < 0.02);
        }
    }

    #[test]
    fn patch_cone_bounds_every_direction_of_its_cell() {
        let theta = |u: f32| (1.0 - 2.0 * u).acos();
        for (x, y) in [(0, 0), (5, 9), (16, 31), (31, 3)] {
            let (axis, alpha) = polar_patch(x, y, theta);
            for i in 0..=10 {
                for j in 0..=10 {
                    let u = Vec2::new(
                        (x as f32 + i as f32 / 10.0) / SIDE as f32,
                        (y as f32 + j as f32 / 10.0) / SIDE as f32,
                    );
                    let d = crate::util::sampling::uniform_sphere(u);
                    assert!(d.dot(axis).clamp(-1.0, 1.0).acos() <= alpha, "cell ({x}, {y})");
                }
            }
        }
    }
}
