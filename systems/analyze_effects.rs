//! Stage `BuildScene` (after the BVH): scene analysis. Decides which effects the scene
//! calls for and writes [`Effects`].
//!
//! Reads: [`SceneGeometry`], [`LightSet`], [`ProjectionMaps`], `Medium`, [`EffectOverrides`].
//! Writes: [`Effects`].
//! Cost: a few thousand probe rays.
//!
//! * caustics: a volume glows (no shadow ray samples it), or a mirror or glass surface
//!   exists and a light reaches it: its caustic
//!   projection map marks a cell ([`ProjectionMaps`]) and probe rays from the light towards
//!   a specular object's bounding sphere hit a specular surface first;
//! * indirect diffuse: some diffuse surface sees another, directly or through mirrors and
//!   glass (cosine probe rays from a sample of diffuse triangles reach a diffuse surface);
//! * media: a scene medium with σ_t > 0 is present, or a closed mesh's inside scatters
//!   (and the dipole does not render it);
//! * glass absorption: some glass has a non-zero absorption coefficient;
//! * dispersion (spectral transport, [`crate::util::spectral`]): a volume's index varies with
//!   wavelength (`KHR_materials_dispersion`; the reason says whether probe rays from a
//!   light reach its surface first, as for caustics), or `--spectral-everywhere` asks;
//! * translucency (the dipole, [`crate::render::subsurface`]): a scattering volume behind smooth
//!   glass is thick enough in reduced mean free paths (the reason gives each volume's
//!   numbers and whether the dipole or photon tracing renders it);
//! * and, for the report only, the volumes closed transmissive meshes bound
//!   ([`crate::media::nested`]): ior, what fills them (a glowing one is a light: the caustic
//!   map carries its light on surfaces, the volume map its in-scattering), priority.

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::{Emitter, LightSet};
use crate::lights::light::Light;
use crate::lights::projection::ProjectionMaps;
use crate::materials::bsdf::Material;
use crate::materials::optics::TransportMode;
use crate::media::medium::Medium;
use crate::scene::effects::{Effect, EffectOverrides, Effects};
use crate::scene::translucency::TranslucencyPlan;
use crate::util::math::Frame;
use crate::util::report::RenderStats;
use crate::util::rng::kronecker;
use crate::util::sampling::cosine_hemisphere;
use crate::util::spectral::SpectralParams;

/// Diffuse triangles probed for interreflection (spread over the scene).
const PROBE_TRIANGLES: usize = 256;
/// Probe rays per triangle side, and per light and specular object.
const PROBE_RAYS: u64 = 16;

/// Writes [`Effects`] for the scene, applying the user's overrides.
pub fn analyze_scene_effects(
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    projection: Res<ProjectionMaps>,
    medium: Option<Res<Medium>>,
    overrides: Option<Res<EffectOverrides>>,
    spectral: Option<Res<SpectralParams>>,
    plan: Option<Res<TranslucencyPlan>>,
    cameras: Query<&crate::scene::components::Camera>,
    mut stats: ResMut<RenderStats>,
    mut commands: Commands,
) {
    let empty = TranslucencyPlan::default();
    let plan = plan.as_deref().unwrap_or(&empty);
    let powered = |i: usize| lights.power[i].max_element() > 0.0;
    let lit = (0..lights.emitters.len()).any(|i| powered(i) && projection.global[i].coverage > 0.0);
    let aimed = (0..lights.emitters.len()).any(|i| powered(i) && projection.caustic[i].coverage > 0.0);
    let glowing = lights
        .emitters
        .iter()
        .filter(|e| !e.sampled_by_shadow_rays())
        .count();
    let caustics = if glowing > 0 {
        Effect::on(format!(
            "{glowing} glowing volume(s): the caustic map carries their light on surfaces"
        ))
    } else if geom.specular_bounds.is_empty() {
        Effect::off("no specular material")
    } else if !lights.power.iter().any(|p| p.max_element() > 0.0) {
        Effect::off("no light has power")
    } else if !aimed {
        Effect::off("no light's projection map reaches a specular object")
    } else if !light_reaches(&geom, &lights, &projection, |_| true) {
        Effect::off("no light reaches a specular surface")
    } else {
        // Which of them are glossy: rough metal and glass below the roughness threshold.
        let alpha = geom.glossy_specular_alpha;
        let glossy = geom
            .surfaces
            .iter()
            .filter(|s| s.material.glossy_specular(alpha))
            .count();
        let lobes = if glossy > 0 {
            format!(
                " ({glossy} glossy surface(s) counted as specular: rough metal and glass below roughness {})",
                alpha.sqrt()
            )
        } else {
            String::new()
        };
        Effect::on(format!(
            "{} specular object(s) lit{lobes}",
            geom.specular_bounds.len()
        ))
    };
    let indirect_diffuse = if !lit {
        Effect::off("no light with power reaches the scene")
    } else if diffuse_sees_diffuse(&geom, plan) {
        Effect::on("diffuse surfaces see each other (directly or through mirrors and glass)")
    } else {
        Effect::off("no diffuse surface sees another")
    };
    // Scattering inside closed meshes the photon passes trace: every scattering volume
    // but those the dipole renders (unless the translucency effect is turned off).
    let dipole_off = overrides.as_ref().is_some_and(|o| {
        o.disable
            .contains(&crate::scene::effects::EffectName::Translucency)
    });
    let inside = geom.volumes.list.iter().enumerate().any(|(v, vol)| {
        vol.medium.is_some_and(|m| m.sigma_s.max_element() > 0.0)
            && (dipole_off || plan.diffusion(v as u16).is_none())
    });
    let media = match medium.as_deref() {
        Some(m) if m.sampling_sigma() > 0.0 => Effect::on(format!(
            "homogeneous medium, sigma_t {:?} /m{}",
            m.sigma_t().to_array(),
            if inside {
                ", and scattering inside closed meshes"
            } else {
                ""
            }
        )),
        _ if inside => Effect::on("scattering media inside closed meshes"),
        Some(_) => Effect::off("the medium has sigma_t = 0"),
        None => Effect::off("no medium in the scene"),
    };
    let absorbing = geom
        .surfaces
        .iter()
        .any(|s| matches!(s.material, Material::Glass { absorption, .. } | Material::Transmission { absorption, .. } if absorption.max_element() > 0.0));
    let glass_absorption = if absorbing {
        Effect::on("glass with KHR_materials_volume attenuation")
    } else {
        Effect::off("no absorbing glass")
    };
    let dispersive: Vec<f32> = geom
        .volumes
        .list
        .iter()
        .filter(|v| v.disperses())
        .map(|v| v.abbe)
        .collect();
    let disperses = |surface: u32| {
        geom.volumes
            .of_surface
            .get(surface as usize)
            .copied()
            .flatten()
            .is_some_and(|v| geom.volumes.list[v as usize].disperses())
    };
    let everywhere = spectral.is_some_and(|s| s.everywhere);
    let dispersion = if everywhere {
        Effect::on("--spectral-everywhere: every photon and camera path carries one wavelength")
    } else if dispersive.is_empty() {
        Effect::off("no dispersive material (RGB transport, no spectral sampling)")
    } else {
        // On whether lit or only seen: a camera path through the glass disperses too.
        let lit = caustics.on && light_reaches(&geom, &lights, &projection, disperses);
        Effect::on(format!(
            "{} dispersive volume(s) {} (Abbe number {}): paths take one wavelength at their interfaces",
            dispersive.len(),
            if lit {
                "lit"
            } else {
                "(no light reaches them directly)"
            },
            dispersive
                .iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    };
    let chosen = &plan.volumes;
    let lines: Vec<String> = chosen.iter().map(|t| t.describe()).collect();
    let translucency = if chosen.iter().any(|t| t.dipole.is_some()) {
        Effect::on(lines.join("; "))
    } else if chosen.is_empty() {
        Effect::off("no scattering volume behind a smooth dielectric boundary")
    } else {
        Effect::off(lines.join("; "))
    };
    let mut effects = Effects {
        caustics,
        indirect_diffuse,
        media,
        glass_absorption,
        dispersion,
        translucency,
    };
    if let Some(o) = overrides {
        for &name in &o.force {
            *effects.get_mut(name) = Effect::on("forced by --force-effect");
        }
        for &name in &o.disable {
            *effects.get_mut(name) = Effect::off("disabled by --disable-effect");
        }
    }
    stats.effects = effects.lines();
    if !geom.volumes.list.is_empty() {
        // What the nested dielectrics are (informational: nothing is gated on it).
        let each: Vec<String> = geom
            .volumes
            .list
            .iter()
            .map(|v| {
                let inside = match v.medium {
                    None => "clear",
                    Some(m) if m.sigma_s.max_element() > 0.0 => "scattering",
                    Some(_) => "absorbing",
                };
                let abbe = if v.disperses() {
                    format!(" Abbe {:.1}", v.abbe)
                } else {
                    String::new()
                };
                let glow = if v.emission.max_element() > 0.0 {
                    format!(" glowing ({:?} W/(m^3 sr))", v.emission.to_array())
                } else {
                    String::new()
                };
                format!("ior {}{abbe} {inside}{glow} priority {}", v.ior, v.priority)
            })
            .collect();
        stats.effects.push((
            "volumes".into(),
            format!(
                "{} closed transmissive volume(s): {}",
                each.len(),
                each.join("; ")
            ),
        ));
    }
    if let (Some((_, env)), Some(camera)) = (lights.environment(), cameras.iter().next()) {
        stats
            .effects
            .push(("environment".into(), environment_line(&geom, plan, env, camera)));
    }
    commands.insert_resource(effects);
}

/// Probe rays from every emitter whose caustic projection map marks a cell, from its
/// emission origins towards every specular object: does one hit a specular surface
/// (whose record index passes `accept`) first?
fn light_reaches(
    geom: &SceneGeometry,
    lights: &LightSet,
    projection: &ProjectionMaps,
    accept: impl Fn(u32) -> bool,
) -> bool {
    for (emitter, proj) in lights.emitters.iter().zip(&projection.caustic) {
        if proj.coverage <= 0.0 {
            continue;
        }
        for target in &geom.specular_bounds {
            for i in 0..PROBE_RAYS {
                let u = [0, 1, 2, 3].map(|d| kronecker(i, d, 0.5));
                // The map was built aiming at the scene's bounds: sample it the same way.
                let ray = emitter.sample_emission(geom, Some(&geom.bounds), u, proj);
                // Aim at a point of the target sphere from the sampled origin; a
                // directional light's rays keep its direction (its map's marked cells are
                // the ones whose beam meets a target).
                let d = if matches!(
                    emitter,
                    Emitter::Punctual(Light::Directional { .. }) | Emitter::Environment(_)
                ) {
                    ray.dir
                } else {
                    let aim = target.center + (Vec2::new(u[2], u[3]) - 0.5).extend(0.0) * target.radius;
                    (aim - ray.origin).normalize_or_zero()
                };
                if d == glam::Vec3::ZERO {
                    continue;
                }
                if let Some(hit) = geom.intersect(ray.origin, d, f32::INFINITY) {
                    let sp = geom.surface_point(&hit);
                    let m = geom.record(&sp).material;
                    if (m.has_specular() || m.glossy_specular(geom.glossy_specular_alpha))
                        && accept(sp.surface)
                    {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Mirror and glass bounces a probe ray follows before it gives up.
const PROBE_SPECULAR_DEPTH: u32 = 8;

/// Specular objects the interreflection probes aim at from each diffuse triangle.
const PROBE_SPECULAR_TARGETS: usize = 16;

/// Probe rays from a sample of diffuse triangles, on both sides, cosine-distributed and
/// aimed at each specular object (a small glass sphere on a floor is easily missed by
/// cosine rays alone): does one reach a diffuse surface, directly or through mirrors and
/// glass (L D S+ D: a floor lit again by its own light off a mirror, or under water by
/// total internal reflection)? At glass the probe takes the Fresnel-chosen branch, like a
/// photon.
fn diffuse_sees_diffuse(geom: &SceneGeometry, plan: &TranslucencyPlan) -> bool {
    let diffuse: Vec<usize> = (0..geom.len())
        .filter(|&t| !geom.surfaces[geom.surface_of[t] as usize].material.is_specular())
        .collect();
    let stride = diffuse.len().div_ceil(PROBE_TRIANGLES).max(1);
    let targets = geom.specular_bounds.len().div_ceil(PROBE_SPECULAR_TARGETS).max(1);
    for &t in diffuse.iter().step_by(stride) {
        let centre = geom.triangle_point(t, [1.0 / 3.0; 3]);
        for side in [1.0f32, -1.0] {
            let n = geom.ng[t] * side;
            let frame = Frame::from_normal(n);
            for i in 0..PROBE_RAYS {
                let w = frame.to_world(cosine_hemisphere(Vec2::new(
                    kronecker(i, 0, 0.5),
                    kronecker(i, 1, 0.5),
                )));
                if probe_reaches_diffuse(geom, plan, centre, n, w) {
                    return true;
                }
                for s in geom.specular_bounds.iter().step_by(targets) {
                    // A point of the object's disk facing the triangle.
                    let towards = Frame::from_normal((s.center - centre.p).normalize_or(n));
                    let disk = crate::util::sampling::concentric_disk(Vec2::new(
                        kronecker(i, 2, 0.5),
                        kronecker(i, 3, 0.5),
                    )) * s.radius;
                    let aim = s.center + towards.s * disk.x + towards.t * disk.y;
                    let w = (aim - centre.p).normalize_or_zero();
                    if w.dot(n) > 0.0 && probe_reaches_diffuse(geom, plan, centre, n, w) {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Does the probe ray from `centre` (normal `n`) along `w` reach a diffuse surface, through
/// at most [`PROBE_SPECULAR_DEPTH`] mirror and glass bounces? At glass it follows both the
/// reflection and the refraction (the rarer branch, reflection back onto the floor, is
/// often the one that arrives), up to [`PROBE_SEGMENTS`] segments a probe.
fn probe_reaches_diffuse(
    geom: &SceneGeometry,
    plan: &TranslucencyPlan,
    centre: crate::geometry::bvh::Origin,
    n: glam::Vec3,
    w: glam::Vec3,
) -> bool {
    let mut budget = PROBE_SEGMENTS;
    let start = (
        geom.spawn(centre, n, w),
        w,
        crate::media::nested::MediumStack::OUTSIDE,
    );
    probe_branch(geom, plan, start, 0, &mut budget, Goal::Diffuse)
}

/// What a probe ray looks for past mirrors and glass.
#[derive(Clone, Copy, PartialEq)]
enum Goal {
    /// A diffuse surface.
    Diffuse,
    /// The environment: the ray leaves the scene (a diffuse hit ends it unfound).
    Escape,
}

/// Segments one interreflection probe may trace over all its branches.
const PROBE_SEGMENTS: u32 = 64;

/// What a probe ray meets next.
enum ProbeHit {
    /// Nothing: it leaves the scene.
    Escaped,
    /// An index-matched boundary: the ray goes on from this origin in these volumes (not
    /// a bounce).
    Passed(glam::Vec3, crate::media::nested::MediumStack),
    /// A surface that is not mirror or glass, its geometric normal on the ray's side.
    Diffuse(crate::geometry::bvh::SurfacePoint, glam::Vec3),
    /// A mirror or glass interface: the point, its normals on the ray's side, the relative
    /// index and the volumes past it.
    Specular {
        sp: crate::geometry::bvh::SurfacePoint,
        material: Material,
        ng: glam::Vec3,
        ns: glam::Vec3,
        eta: f32,
        beyond: crate::media::nested::MediumStack,
    },
}

/// The next hit of the probe ray from `o` along `d` in the volumes `stack`.
fn probe_hit(
    geom: &SceneGeometry,
    (o, d, stack): (glam::Vec3, glam::Vec3, &crate::media::nested::MediumStack),
) -> ProbeHit {
    let Some(hit) = geom.intersect(o, d, f32::INFINITY) else {
        return ProbeHit::Escaped;
    };
    let sp = geom.surface_point(&hit);
    let material = geom.record(&sp).material;
    let front = d.dot(sp.ng) <= 0.0;
    let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
    if !material.is_specular() {
        return ProbeHit::Diffuse(sp, ng);
    }
    let rgb = crate::util::spectral::Wavelength::Rgb;
    match geom.volumes.crossing(stack, sp.surface, front, rgb) {
        Ok((eta, beyond)) => ProbeHit::Specular {
            sp,
            material,
            ng,
            ns,
            eta,
            beyond,
        },
        Err(passed) => ProbeHit::Passed(geom.spawn(sp.origin(), ng, d), passed),
    }
}

/// One branch of [`probe_reaches_diffuse`] at specular depth `depth`, looking for `goal`.
fn probe_branch(
    geom: &SceneGeometry,
    plan: &TranslucencyPlan,
    (mut o, d, mut stack): (glam::Vec3, glam::Vec3, crate::media::nested::MediumStack),
    depth: u32,
    budget: &mut u32,
    goal: Goal,
) -> bool {
    for _ in 0..PROBE_SPECULAR_DEPTH {
        if depth >= PROBE_SPECULAR_DEPTH || *budget == 0 {
            return false;
        }
        *budget -= 1;
        let (sp, material, ng, ns, eta, beyond) = match probe_hit(geom, (o, d, &stack)) {
            ProbeHit::Escaped => return goal == Goal::Escape,
            ProbeHit::Diffuse(..) => return goal == Goal::Diffuse,
            ProbeHit::Passed(next, passed) => {
                (o, stack) = (next, passed);
                continue;
            }
            ProbeHit::Specular {
                sp,
                material,
                ng,
                ns,
                eta,
                beyond,
            } => (sp, material, ng, ns, eta, beyond),
        };
        if plan.enters_diffusion(&geom.volumes, &stack, &beyond).is_some() {
            // A diffusion volume: its surface re-emits diffusely.
            return goal == Goal::Diffuse;
        }
        let Some(lobes) = material.specular_lobes(-d, ns, ng, eta, TransportMode::Importance) else {
            return goal == Goal::Diffuse;
        };
        return lobes.into_iter().flatten().any(|(s, _)| {
            let next = if s.transmitted { beyond } else { stack };
            let ray = (geom.spawn(sp.origin(), ng, s.wi), s.wi, next);
            probe_branch(geom, plan, ray, depth + 1, budget, goal)
        });
    }
    false
}

/// Camera rays per image side the environment's probe traces.
const PROBE_CAMERA_SIDE: u32 = 16;

/// Does the environment light what the camera sees? A grid of camera rays (does one leave
/// the scene, through mirrors and glass?), each then followed along the likelier lobe of
/// every mirror and glass to its first diffuse hit, and cosine probe rays from there: the
/// share of the rays that leave the scene (informational: nothing is gated on it).
fn environment_line(
    geom: &SceneGeometry,
    plan: &TranslucencyPlan,
    env: &crate::lights::environment::EnvironmentMap,
    camera: &crate::scene::components::Camera,
) -> String {
    let side = PROBE_CAMERA_SIDE;
    let (mut seen, mut probes, mut lit, mut points) = (0u32, 0u32, 0u32, 0u32);
    for k in 0..side * side {
        let (x, y) = (k % side, k / side);
        let (o, d) = camera.ray(
            (x as f32 + 0.5) * camera.width as f32 / side as f32,
            (y as f32 + 0.5) * camera.height as f32 / side as f32,
        );
        let mut budget = PROBE_SEGMENTS;
        let camera_stack = geom.volumes_at(o);
        if probe_branch(geom, plan, (o, d, camera_stack), 0, &mut budget, Goal::Escape) {
            seen += 1;
        }
        // The first diffuse hit: cosine probes from its camera side.
        let Some((origin, n, stack)) = first_diffuse_hit(geom, (o, d, camera_stack)) else {
            continue;
        };
        points += 1;
        let frame = Frame::from_normal(n);
        for i in 0..PROBE_RAYS {
            let w = frame.to_world(cosine_hemisphere(Vec2::new(
                kronecker(i, 0, 0.5),
                kronecker(i, 1, 0.5),
            )));
            let mut budget = PROBE_SEGMENTS;
            let start = (geom.spawn(origin, n, w), w, stack);
            probes += 1;
            if probe_branch(geom, plan, start, 0, &mut budget, Goal::Escape) {
                lit += 1;
            }
        }
    }
    let size = format!("{}x{} map", env.width, env.height);
    let rays = side * side;
    if lit == 0 && seen == 0 {
        format!(
            "{size}: lights nothing visible (none of {rays} camera rays and {probes} probe rays from the {points} diffuse points they hit leaves the scene)"
        )
    } else {
        format!(
            "{size}: {:.0}% of camera rays see it{}, {:.0}% of probe rays from the diffuse points they hit reach it",
            100.0 * seen as f64 / rays as f64,
            if env.visible {
                ""
            } else {
                " (rendered black: --env-visible off)"
            },
            100.0 * lit as f64 / probes.max(1) as f64
        )
    }
}

/// The first diffuse hit of the ray (origin, direction, volumes), following the likelier
/// lobe of each mirror and glass on the way (at most [`PROBE_SPECULAR_DEPTH`] hits): the
/// point, its normal on the ray's side and the volumes there.
fn first_diffuse_hit(
    geom: &SceneGeometry,
    (mut o, mut d, mut stack): (glam::Vec3, glam::Vec3, crate::media::nested::MediumStack),
) -> Option<(
    crate::geometry::bvh::Origin,
    glam::Vec3,
    crate::media::nested::MediumStack,
)> {
    for _ in 0..PROBE_SPECULAR_DEPTH {
        match probe_hit(geom, (o, d, &stack)) {
            ProbeHit::Escaped => return None,
            ProbeHit::Diffuse(sp, ng) => return Some((sp.origin(), ng, stack)),
            ProbeHit::Passed(next, passed) => (o, stack) = (next, passed),
            ProbeHit::Specular {
                sp,
                material,
                ng,
                ns,
                eta,
                beyond,
            } => {
                let lobes = material.specular_lobes(-d, ns, ng, eta, TransportMode::Importance)?;
                let (s, _) = lobes.into_iter().flatten().max_by(|a, b| a.1.total_cmp(&b.1))?;
                if s.transmitted {
                    stack = beyond;
                }
                (o, d) = (geom.spawn(sp.origin(), ng, s.wi), s.wi);
            }
        }
    }
    None
}
