//! Camera paths: from the lens, through mirrors and glass (and rough glass and
//! glossy-specular lobes, [`Material::continues_camera_paths`], by sampling the BSDF, with
//! shadow rays at the vertex weighted against the sample's meeting an emitter: the power
//! heuristic, pbrt's SPPM camera pass), to visible points (at every surface with a diffuse
//! or glossy reflecting part; a mixed surface's mirror part continues the path). The specular
//! interactions use the rule every pass uses ([`Material::specular_lobes`], radiance mode:
//! a refraction divides radiance by (η_t/η_i)², radiance over n² is what crosses
//! unchanged). At the first [`SPLIT_DEPTH`] glass hits both lobes are followed, each
//! weighted by its probability; past them one is sampled. Emission seen on the way (of
//! surfaces, and of glowing volumes along the segments) is added to the sample; segments through scattering media (the scene's, or a volume's:
//! [`crate::media::nested`]) are recorded for the march, and every segment attenuates the path
//! by the transmittance of the medium it crosses.

use glam::Vec3;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::lights::emitter::LightSet;
use crate::materials::bsdf::Material;
use crate::materials::optics::TransportMode;
use crate::media::medium::Medium;
use crate::media::nested::MediumStack;
use crate::render::direct::glossy_reflected;
use crate::render::roulette::chain_roulette;
use crate::render::visible::VisiblePoints;
use crate::scene::components::Camera;
use crate::util::rng::{Domain, Rng};
use crate::util::sampler::{PointSource, SampleSequence};
use crate::util::sampling::power_heuristic;
use crate::util::spectral::Wavelength;
use serde::Serialize;

/// Glass hits (along a camera path) at which both Fresnel branches are traced.
pub const SPLIT_DEPTH: u32 = 2;

/// BSDF samples a camera path takes at a rough-glass vertex met before any glass (its
/// first glass vertex), each a branch of weight 1/n: light seen through frosted glass (refracted, reflected inside) is its
/// image's largest noise. 4, measured on cornell-glossy at `--time-budget 60` (relMSE
/// against the oracle, two seeds): 5.5e-4 and 6.6e-4 unsplit, 3.7e-4 and 4.0e-4 at 2, 3.2e-4
/// and 3.3e-4 at 4 (55-57 passes instead of 72).
pub const GLOSSY_SPLIT: u32 = 4;

/// What a camera path reads.
pub struct CameraPaths<'a> {
    /// Triangles and BVH.
    pub geom: &'a SceneGeometry,
    /// The emitters: the environment escaping rays see (none: black), and those the
    /// shadow rays at glossy vertices sample (none: no next-event estimation there).
    pub lights: Option<&'a LightSet>,
    /// Shadow rays per area light (and for the environment) at a glossy vertex
    /// ([`CameraParams::shadow_rays`]).
    pub shadow_rays: u32,
    /// The medium outside closed objects, if simulated.
    pub medium: Option<&'a Medium>,
    /// Longest path, in specular bounces.
    pub max_depth: u32,
    /// Stop at the first surface, recording nothing there (the volume-map view).
    pub media_only: bool,
    /// The volumes the camera is in.
    pub start: MediumStack,
    /// Paths take one wavelength at dispersive interfaces (the dispersion effect).
    pub spectral: bool,
    /// Every path takes one wavelength at the lens ([`crate::util::spectral::SpectralParams::everywhere`]).
    pub everywhere: bool,
    /// Shift of the van der Corput sequence over sample keys that picks the wavelengths.
    pub lambda_shift: f32,
    /// How the wavelengths are picked.
    pub wavelengths: crate::util::spectral::WavelengthSampling,
    /// The diffusion volumes' irradiance samples, if built (the translucency effect).
    pub subsurface: Option<&'a crate::render::subsurface::Subsurface>,
    /// Where each pixel's film positions come from (point n of its film sequence).
    pub sequence: SampleSequence,
    /// Branches the depth cap ended.
    pub capped: std::sync::atomic::AtomicU64,
    /// Vertices the paths went on from through a glossy lobe.
    pub glossy_vertices: std::sync::atomic::AtomicU64,
}

/// The vertices of a camera sample still to trace, kept between samples so tracing one
/// allocates nothing (one per thread).
#[derive(Default)]
pub struct PathStack(Vec<Vertex>);

/// A camera path's state at one vertex.
#[derive(Clone, Copy)]
struct Vertex {
    o: Vec3,
    d: Vec3,
    weight: Spectrum,
    depth: u32,
    glass_hits: u32,
    /// The volumes the ray is inside.
    stack: MediumStack,
    /// What the path carries (`weight` is one scalar in every channel at a wavelength).
    w: Wavelength,
    /// Geometric normal of the medium boundary the ray leaves (zero at the camera, and past
    /// a false hit, inside one medium).
    from: Vec3,
    /// The glossy vertex the ray was sampled at (its position and the direction's
    /// solid-angle density, 1/sr), whose shadow rays also sample the emitter it may meet
    /// (on either side of rough glass): its emission is then weighted against them. `None`
    /// at the camera and after a specular bounce.
    mis: Option<(Vec3, f32)>,
}

impl CameraPaths<'_> {
    /// Traces camera sample `s` of pixel (`x`, `y`) of `camera` (at the point of the
    /// pixel's film sequence that the sample takes, [`SampleSequence`]) into `out`; `key` is the sample's
    /// `pixel · spp + s`, `rng` the pixel's stream, `stack` the thread's scratch.
    #[allow(clippy::too_many_arguments)]
    pub fn trace_sample(
        &self,
        camera: &Camera,
        (x, y): (u32, u32),
        s: u32,
        spp: u32,
        key: u64,
        rng: &mut Rng,
        stack: &mut PathStack,
        out: &mut VisiblePoints,
    ) {
        let u = self.sequence.points(Domain::Pixel, key << 16, spp).point(0, 0, 1);
        let (o, d) = camera.ray(x as f32 + u.x, y as f32 + u.y);
        let sample = out.samples() as u32;
        out.sample_pixel.push(y * camera.width + x);
        out.sample_number.push(s);
        out.emitted.push(Spectrum::ZERO);
        out.first_depth.push(f32::INFINITY);
        out.first_normal.push(Vec3::ZERO);
        let mut n = 0u64;
        let stack = &mut stack.0;
        stack.clear();
        let (w, weight) = if self.spectral && self.everywhere {
            Wavelength::split_throughput(Spectrum::ONE, self.u_lambda(key), self.wavelengths)
        } else {
            (Wavelength::Rgb, Spectrum::ONE)
        };
        stack.push(Vertex {
            o,
            d,
            weight,
            depth: 0,
            glass_hits: 0,
            stack: self.start,
            w,
            from: Vec3::ZERO,
            mis: None,
        });
        while let Some(v) = stack.pop() {
            self.extend(v, (sample, spp), key, &mut n, rng, out, stack);
        }
    }

    /// The weight of emission a continuation sampled with density `pdf_b` (1/sr, times
    /// its branches) meets, against its glossy vertex's shadow rays, which sample that
    /// point with density `pdf_light` each (the power heuristic).
    #[inline]
    fn against_shadow_rays(&self, pdf_b: f32, pdf_light: f32) -> f32 {
        power_heuristic(pdf_b, self.shadow_rays.max(1) as f32 * pdf_light)
    }

    /// The uniform number that picks the wavelength of the sample with key `key`.
    #[inline]
    fn u_lambda(&self, key: u64) -> f32 {
        crate::util::spectral::wavelength_u(self.lambda_shift, key)
    }

    /// One segment of a path and what it meets: a visible point, emission, or the next
    /// specular vertices (pushed on `stack`, in the order they are to be traced).
    #[allow(clippy::too_many_arguments)]
    fn extend(
        &self,
        v: Vertex,
        (sample, spp): (u32, u32),
        key: u64,
        n: &mut u64,
        rng: &mut Rng,
        out: &mut VisiblePoints,
        stack: &mut Vec<Vertex>,
    ) {
        if v.depth >= self.max_depth {
            self.capped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return;
        }
        // Long specular chains end by Russian roulette, not by a cap.
        let mut v = v;
        if !chain_roulette(&mut v.weight, v.depth, rng) {
            return;
        }
        let mut next_key = || {
            *n += 1;
            (key << 16) + *n - 1
        };
        let hit = self.geom.intersect(v.o, v.d, f32::INFINITY);
        let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
        let surface = hit.map(|h| self.geom.surface_point(&h));
        // ---- The segment: the transmittance of its medium, marched if it scatters ----
        let beta = match self
            .geom
            .volumes
            .medium(&v.stack, self.medium)
            .map(|m| m.seen_by(v.w))
        {
            Some(m) => {
                if m.sigma_s.max_element() > 0.0 {
                    // The boundary it ends on: the surface hit, unless a false hit inside
                    // one medium.
                    let to = surface.as_ref().map_or(Vec3::ZERO, |sp| {
                        let front = v.d.dot(sp.ng) <= 0.0;
                        let volumes = &self.geom.volumes;
                        match volumes.crossing(&v.stack, sp.surface, front, v.w) {
                            Err(p) if volumes.owner(&p) == volumes.owner(&v.stack) => Vec3::ZERO,
                            _ => sp.ng,
                        }
                    });
                    let seg = &mut out.segments;
                    seg.planes.push([v.from, to]);
                    seg.sample.push(sample);
                    seg.key.push(next_key());
                    seg.weight.push(v.weight);
                    seg.origin.push(v.o);
                    seg.dir.push(v.d);
                    seg.length.push(t_hit);
                    seg.medium.push(m);
                    seg.stack.push(v.stack);
                    seg.wavelength.push(v.w);
                }
                m.transmittance(t_hit)
            }
            None => Spectrum::ONE,
        };
        // A glowing volume's emission along the segment (E S* V_e: seen, not lit).
        let glow = self.geom.volumes.emitted_along(&v.stack, t_hit, v.w);
        if glow.max_element() > 0.0 {
            out.emitted[sample as usize] += v.w.weigh(v.weight, glow);
        }
        let (Some(hit), Some(sp)) = (hit, surface) else {
            // Escaped: the environment seen directly or through mirrors and glass (past a
            // glossy vertex, weighted against its shadow rays).
            let env = self.lights.and_then(|l| l.environment()).map(|(_, e)| e);
            if let Some(env) = env.filter(|e| e.visible || v.depth > 0) {
                let mis = v
                    .mis
                    .map_or(1.0, |(_, pdf_b)| self.against_shadow_rays(pdf_b, env.pdf(v.d)));
                out.emitted[sample as usize] += v.w.weigh(v.weight * beta, env.radiance(v.d) * mis);
            }
            return;
        };
        let mut weight = v.weight * beta;
        let rec = self.geom.record(&sp);
        let wo = -v.d;
        let front = wo.dot(sp.ng) >= 0.0;
        let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
        if v.depth == 0 {
            out.first_depth[sample as usize] = hit.t;
            out.first_normal[sample as usize] = ns;
        }
        // The volume debug view stops at the first surface, which still covers the pixel.
        if self.media_only {
            return;
        }
        if let Some(le) = rec.emission_towards(front) {
            // Past a glossy vertex, weighted against the shadow rays there.
            let mis = v.mis.and_then(|(p, pdf_b)| {
                let (_, pdf) =
                    self.lights?
                        .area_pdf(self.geom, (hit.prim, sp.uv), (p, sp.p), wo.dot(sp.ng))?;
                Some(self.against_shadow_rays(pdf_b, pdf))
            });
            out.emitted[sample as usize] += v.w.weigh(weight, le * mis.unwrap_or(1.0));
        }
        let m = rec.material;
        // An RGB path meeting a dispersive interface takes one wavelength here.
        let mut w = v.w;
        if self.spectral
            && w == Wavelength::Rgb
            && self.geom.volumes.disperses_at(&v.stack, sp.surface, front)
        {
            (w, weight) = Wavelength::split_throughput(weight, self.u_lambda(key), self.wavelengths);
        }
        // The interface's relative index (at the path's wavelength) and the volumes past
        // it; a false hit (a volume's boundary inside a higher-priority one) is crossed
        // without interacting.
        let (eta, beyond) = match self.geom.volumes.crossing(&v.stack, sp.surface, front, w) {
            Ok(c) => c,
            Err(passed) => {
                let volumes = &self.geom.volumes;
                let same = volumes.owner(&passed) == volumes.owner(&v.stack);
                stack.push(Vertex {
                    o: self.geom.spawn(sp.origin(), ng, v.d),
                    weight,
                    depth: v.depth + 1,
                    stack: passed,
                    w,
                    from: if same { Vec3::ZERO } else { sp.ng },
                    ..v
                });
                return;
            }
        };
        if m.continues_camera_paths(self.geom.glossy_specular_alpha) {
            // Rough glass and glossy-specular lobes: the path goes on by sampling the BSDF
            // (pbrt's SPPM does the same at glossy vertices), since photon estimates under a
            // narrow lobe are too sparse to read (sparkles). Its direct light: shadow rays
            // here, weighted against the continuation's meeting the emitters (MIS).
            let mode = TransportMode::Radiance;
            // A rough-glass vertex before any glass splits the path into `GLOSSY_SPLIT`
            // branches, each of weight 1/n (the shadow rays are weighted against all n).
            let n = if m.transmits_glossy() && v.glass_hits == 0 {
                GLOSSY_SPLIT
            } else {
                1
            };
            // Rough glass's shadow rays leave from the surface itself (both sides).
            let origin = if m.transmits_glossy() {
                sp.origin()
            } else {
                self.geom.shading_origin(&sp, ng)
            };
            if let Some(lights) = self.lights {
                let mut points = self.sequence.points(Domain::DirectLight, next_key(), spp);
                let medium = (&v.stack, self.medium);
                let (at, seen) = ((origin, ng, ns), (m, wo, eta));
                let continued = Some((n, m.transmits_glossy().then_some(&beyond)));
                let l = glossy_reflected(
                    self.geom,
                    lights,
                    medium,
                    self.shadow_rays,
                    at,
                    seen,
                    &mut points,
                    continued,
                );
                out.emitted[sample as usize] += w.weigh(weight, l);
            }
            self.glossy_vertices
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            for _ in 0..n {
                let Some(s) = m.sample_glossy(None, wo, ns, ng, eta, rng.uniform(), rng.uniform2(), mode)
                else {
                    continue;
                };
                stack.push(Vertex {
                    o: self.geom.spawn(sp.origin(), ng, s.wi),
                    d: s.wi,
                    weight: weight * w.tint(s.weight) / n as f32,
                    depth: v.depth + 1,
                    glass_hits: v.glass_hits + m.transmits_glossy() as u32,
                    stack: if s.transmitted { beyond } else { v.stack },
                    w,
                    from: sp.ng,
                    mis: Some((origin.p, n as f32 * s.pdf)),
                });
            }
            return;
        }
        if !m.is_specular() {
            // A diffuse or glossy part: a visible point. A mixed surface's mirror part is
            // followed too, weighted by its reflectance s (both parts, no sampling).
            out.sample.push(sample);
            out.key.push(next_key());
            out.weight.push(weight);
            out.origin.push(self.geom.shading_origin(&sp, ng));
            out.ng.push(ng);
            out.ns.push(ns);
            out.n_surface
                .push(if front { sp.n_surface } else { -sp.n_surface });
            out.wo.push(wo);
            out.eta.push(eta);
            out.stack.push([v.stack, beyond]);
            out.material.push(m);
            out.wavelength.push(w);
            if !m.has_specular() {
                return;
            }
        }
        let lobes = m
            .specular_lobes(wo, ns, ng, eta, TransportMode::Radiance)
            .expect("not diffuse");
        let is_glass = matches!(m, Material::Glass { .. } | Material::Transmission { .. });
        // Into a diffusion volume: its refracted branch is the dipole's radiance
        // F_t(θ_o)/(c π) M_o (added like emission: the irradiance samples hold the light),
        // and only the reflection is followed.
        let lobes = match crate::render::subsurface::entered(
            self.subsurface,
            &self.geom.volumes,
            &v.stack,
            &beyond,
        ) {
            Some(cloud) => {
                if lobes[1].is_some() {
                    out.emitted[sample as usize] += w.weigh(weight, cloud.radiance(sp.p, ng, wo.dot(ns)));
                }
                [lobes[0], None]
            }
            None => lobes,
        };
        let follow = |s: &crate::materials::bsdf::SpecularSample, p: f32| {
            // Refraction crosses the interface into the volumes past it.
            Vertex {
                o: self.geom.spawn(sp.origin(), ng, s.wi),
                d: s.wi,
                weight: weight * w.tint(s.weight) * p,
                depth: v.depth + 1,
                glass_hits: v.glass_hits + is_glass as u32,
                stack: if s.transmitted { beyond } else { v.stack },
                w,
                from: sp.ng,
                mis: None,
            }
        };
        match lobes {
            [Some((r, p)), Some((t, _))] if v.glass_hits >= SPLIT_DEPTH => {
                let chosen = if rng.uniform() < p { r } else { t };
                stack.push(follow(&chosen, 1.0));
            }
            lobes => {
                // Pushed in reverse so the first lobe is traced first; a lobe of probability
                // 0 (an index-matched interface reflects nothing) is not traced at all.
                for (s, p) in lobes.iter().rev().flatten().filter(|(_, p)| *p > 0.0) {
                    stack.push(follow(s, *p));
                }
            }
        }
    }
}

/// A photon map to look at directly (`--show`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ShowMap {
    /// The global map's estimate ρ/π E_g: all light, blotchy.
    Global,
    /// The caustic map's estimate ρ/π E_c.
    Caustic,
    /// The volume map's in-scattered radiance along camera rays (black without a medium).
    Volume,
}

/// The camera's sampling: samples per pixel, how many the render stage holds at once, the
/// depth of camera paths, shadow rays per light and the debug view. A resource.
#[derive(bevy_ecs::prelude::Resource, Clone, Copy, Debug, PartialEq)]
pub struct CameraParams {
    /// Camera samples per pixel (stratified, box filter). Default 32.
    pub spp: u32,
    /// Camera samples the render stage works on at a time (whole pixels, at least one):
    /// bounds the visible points held in memory; the image does not depend on it.
    /// Default 32 768.
    pub tile_samples: u32,
    /// Longest camera path, in specular bounces; for the oracle, in scattering vertices of
    /// any kind (`u32::MAX`: unbounded, ended by Russian roulette).
    pub max_depth: u32,
    /// Shadow rays per area light per shading point. Default 1.
    pub shadow_rays: u32,
    /// Debug view: a map's estimate at the first diffuse hit instead of the full solution.
    pub show: Option<ShowMap>,
    /// The pixels rendered (`--crop`); `None`: the whole frame.
    pub crop: Option<crate::render::window::PixelWindow>,
}

impl CameraParams {
    /// Refuses counts of 0.
    pub fn validate(&self) -> crate::util::error::Result<()> {
        let bad = |what: &str| Err(crate::util::error::Error::Settings(what.to_string()));
        if self.tile_samples == 0 {
            return bad("tile_samples must be at least 1");
        }
        if self.spp == 0 {
            return bad("spp must be at least 1");
        }
        if self.max_depth == 0 {
            return bad("max depth must be at least 1");
        }
        Ok(())
    }
}
