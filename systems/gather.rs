//! Stage `Gather`: the rendering pass. For each pixel, `spp` stratified camera samples (box
//! pixel filter); each camera path follows mirrors and glass (splitting at the first
//! `SPLIT_DEPTH` glass hits, one Fresnel-chosen branch after) to its first diffuse hit, where
//! the outgoing radiance is the sum of
//!
//! * **direct light**: shadow rays to every emitter (`shadow_rays` per area light: soft
//!   shadows), the one term computed exactly;
//! * **caustics**: the caustic map's estimate (cone filter), ρ/π E_c;
//! * **indirect diffuse**: final gathering, `gather_rays` cosine-distributed rays whose
//!   first diffuse hit returns the global map's estimate ρ'/π E_g (the map holds that
//!   point's complete incident light, direct photons included); emitters and caustic paths
//!   seen by gather rays are skipped because the two terms above already hold them.
//!
//! Reads: [`Camera`], [`SceneGeometry`], [`LightSet`], [`PhotonMap<Global>`],
//! [`PhotonMap<Caustic>`] (each optional), [`RenderSettings`]. Writes: [`Film`], and in
//! [`RenderStats::non_finite_samples`] the camera samples dropped for a non-finite or
//! negative channel (counted, never clamped into the image).
//! Cost: pixels · spp · (gather_rays k-NN queries + rays); the dominant stage. Each thread's
//! [`PartClock`] splits the stage's time into camera and specular rays, direct light,
//! caustics, final gathering, volume and filtering, reported as
//! [`StageTimes::gather_parts`].

use std::f32::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use bevy_ecs::prelude::*;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::Spectrum;
use crate::bsdf::{Material, SpecularSample, TransportMode};
use crate::effects::Effects;
use crate::estimate::{
    CausticFilter, DISK_THICKNESS, Filter, NORMAL_AGREEMENT, PhotonFilter, boundary_photon,
    filtered_irradiance, irradiance, nearest_photons,
};
use crate::film::Film;
use crate::geometry::{Origin, SceneGeometry};
use crate::kdtree::{KnnScratch, PhotonMap};
use crate::lights::{Emitter, LightSet};
use crate::math::{Frame, beer_lambert, is_valid_sample};
use crate::medium::{Medium, henyey_greenstein};
use crate::photon::{Caustic, Global, Irradiance, Volume, flags};
use crate::report::{
    GatherPart, InvalidValue, PartClock, PartTotals, Progress, RenderStats, Stage, StageTimes,
};
use crate::rng::{Domain, Rng};
use crate::sampling::cosine_hemisphere;
use crate::scene::Camera;
use crate::settings::{RenderSettings, ShowMap};
use crate::systems::precompute_irradiance::NORMAL_AGREEMENT as IRRADIANCE_NORMAL_AGREEMENT;

/// Glass hits (along a camera path) at which both Fresnel branches are traced.
const SPLIT_DEPTH: u32 = 2;
/// Specular bounces a final-gather ray follows before it gives up.
const GATHER_SPECULAR_DEPTH: u32 = 8;

/// Everything a camera path reads, borrowed from the world for the length of the stage;
/// `F` filters the caustic estimate.
pub struct Integrator<'a, F: PhotonFilter = Filter> {
    /// Triangles and BVH.
    pub geom: &'a SceneGeometry,
    /// Emitters.
    pub lights: &'a LightSet,
    /// Global map, if built.
    pub global: Option<&'a PhotonMap<Global>>,
    /// Final gathering runs (the scene has diffuse interreflection).
    pub final_gather: bool,
    /// Caustic map, if built.
    pub caustic: Option<&'a PhotonMap<Caustic>>,
    /// Precomputed irradiance at radiance photons, if built (fast final gathering).
    pub irradiance: Option<&'a PhotonMap<Irradiance>>,
    /// Volume map, if the scene has a medium.
    pub volume: Option<&'a PhotonMap<Volume>>,
    /// The medium outside closed objects, if any.
    pub medium: Option<&'a Medium>,
    /// Knobs.
    pub settings: &'a RenderSettings,
    /// Squared maximum search radius, m².
    pub max_r2: f32,
    /// Filter of the caustic estimate.
    pub caustic_filter: &'a F,
}

/// Per-thread mutable state of a camera path.
pub struct PathState {
    /// The pixel's random stream.
    pub rng: Rng,
    /// k-NN buffers.
    pub scratch: KnnScratch,
    /// Time per part of the stage.
    pub clock: PartClock,
    /// When set, the camera path's vertices are written here (to report where an invalid
    /// sample came from).
    pub trace: Option<Vec<String>>,
}

impl<'a> Integrator<'a, Filter> {
    /// An integrator with no photon maps and no medium: direct lighting and specular
    /// recursion only (for probing the scene outside the render stage, e.g. in tests).
    pub fn direct_only(geom: &'a SceneGeometry, lights: &'a LightSet, settings: &'a RenderSettings) -> Self {
        Integrator {
            caustic_filter: &settings.filter,
            geom,
            lights,
            global: None,
            final_gather: false,
            caustic: None,
            irradiance: None,
            volume: None,
            medium: None,
            settings,
            max_r2: 0.0,
        }
    }
}

impl<'a, F: PhotonFilter> Integrator<'a, F> {
    /// Radiance arriving at the camera along the ray (`o`, unit `d`). `inside` is the
    /// absorption coefficient of the glass the ray travels in, if any (glass is clear of the
    /// medium); outside glass the ray marches the medium.
    pub fn camera_radiance(
        &self,
        o: Vec3,
        d: Vec3,
        depth: u32,
        glass_hits: u32,
        inside: Option<Spectrum>,
        st: &mut PathState,
    ) -> Spectrum {
        if depth >= self.settings.max_depth {
            return Spectrum::ZERO;
        }
        let hit = self.geom.intersect(o, d, f32::INFINITY);
        let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
        // ---- The segment: glass absorption, or the medium's in-scattering and transmittance ----
        let (mut l, beta) = match (inside, self.medium) {
            (Some(sigma), _) => (Spectrum::ZERO, beer_lambert(sigma, t_hit)),
            (None, Some(m)) => {
                let prev = st.clock.switch(GatherPart::Volume);
                let marched = self.march_medium(m, o, d, t_hit, st);
                st.clock.switch(prev);
                marched
            }
            (None, None) => (Spectrum::ZERO, Spectrum::ONE),
        };
        let Some(hit) = hit else {
            return l;
        };
        if self.settings.show == Some(ShowMap::Volume) {
            return l;
        }
        let sp = self.geom.surface_point(&hit);
        let rec = *self.geom.record(&sp);
        if let Some(trace) = st.trace.as_mut() {
            trace.push(format!(
                "{:?} at {} (depth {depth}), medium and glass: {l} x {beta}",
                rec.material, sp.p
            ));
        }
        let wo = -d;
        let front = wo.dot(sp.ng) >= 0.0;
        let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
        let mut ls = match rec.emission {
            Some(le) if front => le,
            _ => Spectrum::ZERO,
        };
        match rec.material {
            Material::Diffuse { albedo } => {
                let p = self.geom.shading_origin(&sp, ng);
                ls += self.diffuse_radiance(p, ng, ns, albedo, st)
            }
            m => {
                // Mirrors and glass by the rule every pass uses, in radiance mode (a
                // refraction divides radiance by (η_t/η_i)²: radiance over n² is what crosses
                // unchanged). At the first `SPLIT_DEPTH` glass hits both lobes are followed,
                // each weighted by its probability; past them, one is sampled.
                let lobes = m
                    .specular_lobes(wo, ns, ng, front, TransportMode::Radiance)
                    .expect("not diffuse");
                let is_glass = matches!(m, Material::Glass { .. });
                let trace = |s: &SpecularSample, st: &mut PathState| {
                    // Refraction crosses the interface: entering from the front puts the ray
                    // in the glass, leaving from the back puts it outside.
                    let ins = match (s.transmitted, m) {
                        (true, Material::Glass { absorption, .. }) => front.then_some(absorption),
                        _ => inside,
                    };
                    s.weight
                        * self.camera_radiance(
                            self.geom.spawn(sp.origin(), ng, s.wi),
                            s.wi,
                            depth + 1,
                            glass_hits + is_glass as u32,
                            ins,
                            st,
                        )
                };
                match lobes {
                    [Some((r, p)), Some((t, _))] if glass_hits >= SPLIT_DEPTH => {
                        ls += if st.rng.uniform() < p {
                            trace(&r, st)
                        } else {
                            trace(&t, st)
                        };
                    }
                    lobes => {
                        for (s, p) in lobes.iter().flatten() {
                            ls += *p * trace(s, st);
                        }
                    }
                }
            }
        }
        l += beta * ls;
        l
    }

    /// Ray marching through the medium from `o` along `d` up to `t_end` (m): the radiance
    /// scattered towards `o` and the transmittance to `t_end`. `march_steps` stratified
    /// points per segment; at each, single scattering by shadow rays to every emitter and
    /// multiple scattering from the volume map, Σ p Φ / ((4/3) π r³).
    fn march_medium(
        &self,
        m: &Medium,
        o: Vec3,
        d: Vec3,
        t_end: f32,
        st: &mut PathState,
    ) -> (Spectrum, Spectrum) {
        let sigma = m.sampling_sigma();
        if sigma <= 0.0 {
            return (Spectrum::ZERO, Spectrum::ONE);
        }
        // Surface-map debug views keep the medium's attenuation but not its glow.
        if matches!(self.settings.show, Some(ShowMap::Global | ShowMap::Caustic)) {
            return (Spectrum::ZERO, m.transmittance(t_end));
        }
        // Rays leaving the scene march until the transmittance of the clearest channel that
        // scatters at all falls below 1e-3 (a channel with σ_t = 0 has σ_s = 0: no glow).
        let sigma_min = m
            .sigma_t()
            .to_array()
            .into_iter()
            .filter(|s| *s > 0.0)
            .fold(f32::INFINITY, f32::min);
        let t_max = t_end.min(6.9 / sigma_min);
        let n = self.settings.march_steps.max(1);
        let dt = t_max / n as f32;
        let mut l = Spectrum::ZERO;
        for i in 0..n {
            let t = (i as f32 + st.rng.uniform()) * dt;
            let x = o + d * t;
            let mut source = Spectrum::ZERO;
            // ---- Single scattering: shadow rays through the medium ----
            let single = self.settings.show != Some(ShowMap::Volume);
            for emitter in self.lights.emitters.iter().filter(|_| single) {
                let Some(ls) = emitter.sample_li(self.geom, x, st.rng.uniform2()) else {
                    continue;
                };
                if self.geom.unoccluded(x, ls.wi, ls.dist) {
                    let phase = henyey_greenstein(ls.wi.dot(d), m.g);
                    source += m.sigma_s * phase * ls.li_over_pdf * m.transmittance(ls.dist);
                }
            }
            // ---- Multiple scattering (and volume caustics): the volume map ----
            if let Some(map) = self.volume {
                let r2 = map.knn(
                    x,
                    self.settings.k_volume as usize,
                    self.max_r2,
                    &mut st.scratch,
                    |_| true,
                );
                if !st.scratch.is_empty() && r2 > 0.0 {
                    let skip = boundary_photon(&st.scratch, r2);
                    let mut sum = Spectrum::ZERO;
                    for (j, _) in st.scratch.found().filter(|(j, _)| Some(*j) != skip) {
                        sum += map.power(j) * henyey_greenstein(map.dir(j).dot(d), m.g);
                    }
                    source += sum / (4.0 / 3.0 * PI * r2 * r2.sqrt());
                }
            }
            l += m.transmittance(t) * source * dt;
        }
        (l, m.transmittance(t_end))
    }

    /// Outgoing radiance of a Lambertian point (albedo ρ) towards the side of `ng`.
    pub fn diffuse_radiance(
        &self,
        o: Origin,
        ng: Vec3,
        ns: Vec3,
        albedo: Spectrum,
        st: &mut PathState,
    ) -> Spectrum {
        let s = self.settings;
        let p = o.p;
        // ---- Debug view: a map's estimate seen directly ----
        match s.show {
            Some(ShowMap::Global) => return albedo / PI * self.global_irradiance(p, ns, st),
            Some(ShowMap::Caustic) => return albedo / PI * self.caustic_irradiance(p, ns, st),
            Some(ShowMap::Volume) => return Spectrum::ZERO,
            None => {}
        }
        let prev = st.clock.switch(GatherPart::Direct);
        let mut l = albedo / PI * self.direct_irradiance(o, ng, ns, &mut st.rng);
        // ---- Caustics: the caustic map's estimate ----
        l += albedo / PI * self.caustic_irradiance(p, ns, st);
        // ---- Light scattered by the medium onto the surface, directly or through mirrors
        // and glass (L M S* D): global photons whose last event other than a specular
        // bounce was in the medium, read directly (gather rays only see surfaces) ----
        if let (Some(map), Some(_)) = (self.global, self.medium) {
            st.clock.switch(GatherPart::Volume);
            let k = s.k_global as usize;
            let r2 = map.knn(p, k, self.max_r2, &mut st.scratch, |i| {
                map.photon_flags(i) & flags::MEDIUM_LAST != 0 && map.dir(i).dot(ns) > NORMAL_AGREEMENT
            });
            let skip = boundary_photon(&st.scratch, r2);
            let e: Spectrum = st
                .scratch
                .found()
                .filter(|(i, _)| Some(*i) != skip)
                .map(|(i, _)| map.power(i))
                .sum();
            if r2 > 0.0 {
                l += albedo / PI * e / (PI * r2);
            }
        }
        // ---- Indirect diffuse: final gathering against the global map ----
        if self.final_gather && self.global.is_some() && s.gather_rays > 0 {
            st.clock.switch(GatherPart::FinalGather);
            let n = s.gather_rays;
            let side = (n as f32).sqrt().floor().max(1.0) as u32;
            let frame = Frame::from_normal(ns);
            let mut sum = Spectrum::ZERO;
            for i in 0..n {
                let j = st.rng.uniform2();
                // Stratified over a side x side grid; leftover rays are uniform.
                let u = if i < side * side {
                    (Vec2::new((i % side) as f32, (i / side) as f32) + j) / side as f32
                } else {
                    j
                };
                let wi = frame.to_world(cosine_hemisphere(u));
                if wi.dot(ng) <= 0.0 {
                    continue;
                }
                sum += self.gather_radiance(self.geom.spawn(o, ng, wi), wi, st);
            }
            // Estimator ρ/π L cos / (cos/π) = ρ L, averaged over the rays.
            l += albedo * sum / n as f32;
        }
        st.clock.switch(prev);
        l
    }

    /// Irradiance at the surface point `o` from all emitters by shadow rays, W/m².
    pub fn direct_irradiance(&self, o: Origin, ng: Vec3, ns: Vec3, rng: &mut Rng) -> Spectrum {
        let mut e = Spectrum::ZERO;
        for emitter in &self.lights.emitters {
            let m = if matches!(emitter, Emitter::Area(_)) {
                self.settings.shadow_rays.max(1)
            } else {
                1
            };
            for _ in 0..m {
                let Some(ls) = emitter.sample_li(self.geom, o.p, rng.uniform2()) else {
                    continue;
                };
                let cos = ns.dot(ls.wi);
                if cos <= 0.0 || ng.dot(ls.wi) <= 0.0 {
                    continue;
                }
                if self
                    .geom
                    .unoccluded(self.geom.spawn(o, ng, ls.wi), ls.wi, ls.dist)
                {
                    let t = self.medium.map_or(Spectrum::ONE, |md| md.transmittance(ls.dist));
                    e += t * ls.li_over_pdf * (cos / m as f32);
                }
            }
        }
        e
    }

    /// Irradiance at a final-gather hit: the nearest precomputed value with an agreeing
    /// normal if the irradiance map exists (falling back to a full estimate where no
    /// radiance photon is near), else the global map's k-NN estimate.
    #[inline]
    fn gathered_irradiance(&self, p: Vec3, n: Vec3, st: &mut PathState) -> Spectrum {
        if let Some(cache) = self.irradiance {
            // The nearest radiance photon with an agreeing normal that lies near the tangent
            // plane (within the disk estimate's slab), so a wall's far side does not answer.
            cache.knn(p, 1, self.max_r2, &mut st.scratch, |i| {
                let off = (cache.position(i) - p).dot(n);
                cache.dir(i).dot(n) > IRRADIANCE_NORMAL_AGREEMENT
                    && off * off <= DISK_THICKNESS * DISK_THICKNESS * self.max_r2
            });
            if let Some((i, _)) = st.scratch.found().next() {
                return cache.power(i);
            }
        }
        self.global_irradiance(p, n, st)
    }

    /// The caustic map's irradiance estimate (zero without a caustic map), W/m².
    #[inline]
    pub fn caustic_irradiance(&self, p: Vec3, n: Vec3, st: &mut PathState) -> Spectrum {
        let s = self.settings;
        let Some(map) = self.caustic else {
            return Spectrum::ZERO;
        };
        let prev = st.clock.switch(GatherPart::Caustic);
        let r2 = nearest_photons(map, p, n, s.k_caustic as usize, self.max_r2, &mut st.scratch);
        st.clock.switch(GatherPart::Filter);
        let e = filtered_irradiance(
            map,
            p,
            n,
            r2,
            s.caustic_estimate,
            self.caustic_filter,
            &mut st.scratch,
        );
        st.clock.switch(prev);
        e
    }

    /// The global map's irradiance estimate (zero without a global map), W/m².
    #[inline]
    pub fn global_irradiance(&self, p: Vec3, n: Vec3, st: &mut PathState) -> Spectrum {
        let s = self.settings;
        self.global.map_or(Spectrum::ZERO, |map| {
            irradiance(
                map,
                p,
                n,
                s.k_global as usize,
                self.max_r2,
                s.global_estimate,
                &Filter::None,
                &mut st.scratch,
            )
        })
    }

    /// Radiance returned along a final-gather ray: the global map's estimate at its first
    /// diffuse hit, through any mirrors and glass on the way.
    /// Outside glass, the medium only attenuates the segment: light it scatters onto the
    /// gathering point is the `MEDIUM_LAST` estimate.
    fn gather_radiance(&self, mut o: Vec3, mut d: Vec3, st: &mut PathState) -> Spectrum {
        let mut beta = Spectrum::ONE;
        let mut inside: Option<Spectrum> = None;
        for _ in 0..GATHER_SPECULAR_DEPTH {
            let Some(hit) = self.geom.intersect(o, d, f32::INFINITY) else {
                return Spectrum::ZERO;
            };
            beta *= match (inside, self.medium) {
                (Some(sigma), _) => beer_lambert(sigma, hit.t),
                (None, Some(m)) => m.transmittance(hit.t),
                (None, None) => Spectrum::ONE,
            };
            let sp = self.geom.surface_point(&hit);
            let wo = -d;
            let front = wo.dot(sp.ng) >= 0.0;
            let (ng, ns) = if front { (sp.ng, sp.ns) } else { (-sp.ng, -sp.ns) };
            match self.geom.record(&sp).material {
                Material::Diffuse { albedo } => {
                    return beta * albedo / PI * self.gathered_irradiance(sp.p, ns, st);
                }
                m => {
                    let Some(s) =
                        m.sample_specular(wo, ns, ng, front, st.rng.uniform(), TransportMode::Radiance)
                    else {
                        return Spectrum::ZERO;
                    };
                    beta *= s.weight;
                    if let (true, Material::Glass { absorption, .. }) = (s.transmitted, m) {
                        inside = front.then_some(absorption);
                    }
                    d = s.wi;
                }
            }
            o = self.geom.spawn(sp.origin(), ng, d);
        }
        Spectrum::ZERO
    }
}

/// The photon maps the render reads, each present only if its effect ran.
#[derive(bevy_ecs::system::SystemParam)]
pub struct RenderMaps<'w> {
    /// Global map.
    pub global: Option<Res<'w, PhotonMap<Global>>>,
    /// Caustic map.
    pub caustic: Option<Res<'w, PhotonMap<Caustic>>>,
    /// Precomputed irradiance.
    pub irradiance: Option<Res<'w, PhotonMap<Irradiance>>>,
    /// Volume map.
    pub volume: Option<Res<'w, PhotonMap<Volume>>>,
}

/// Renders the film from the first camera, the caustic estimate filtered by `F` (the
/// world's [`CausticFilter<F>`]).
#[allow(clippy::too_many_arguments)]
pub fn render_image<F: PhotonFilter>(
    cameras: Query<&Camera>,
    filter: Res<CausticFilter<F>>,
    geom: Res<SceneGeometry>,
    lights: Res<LightSet>,
    maps: RenderMaps,
    medium: Option<Res<Medium>>,
    effects: Option<Res<Effects>>,
    settings: Res<RenderSettings>,
    progress: Res<Progress>,
    mut stats: ResMut<RenderStats>,
    mut times: ResMut<StageTimes>,
    mut commands: Commands,
) {
    let start = Instant::now();
    let Some(camera) = cameras.iter().next().copied() else {
        commands.insert_resource(Film::default());
        return;
    };
    let max_r = settings.search_radius(geom.bounds.radius);
    let integrator = Integrator {
        geom: &geom,
        lights: &lights,
        global: maps.global.as_deref().filter(|m| !m.is_empty()),
        final_gather: effects.as_ref().is_some_and(|e| e.indirect_diffuse.on),
        caustic: maps.caustic.as_deref().filter(|m| !m.is_empty()),
        irradiance: maps.irradiance.as_deref().filter(|m| !m.is_empty()),
        volume: maps.volume.as_deref().filter(|m| !m.is_empty()),
        medium: crate::effects::active_medium(medium.as_deref(), effects.as_deref()),
        settings: &settings,
        max_r2: max_r * max_r,
        caustic_filter: &filter.0,
    };
    let (w, h) = (camera.width, camera.height);
    let spp = settings.spp;
    let side = (spp as f32).sqrt().floor().max(1.0) as u32;
    let bar = progress.bar(h as u64, "rendering");
    let mut film = Film::new(w, h);
    let parts = PartTotals::default();
    let non_finite = AtomicU64::new(0);
    // The first invalid sample: (pixel index, sample), lowest pixel first.
    let first_invalid = std::sync::Mutex::new(None::<(u64, u32)>);
    let sample = |st: &mut PathState, x: u32, y: u32, s: u32| {
        let j = st.rng.uniform2();
        let u = if s < side * side {
            (Vec2::new((s % side) as f32, (s / side) as f32) + j) / side as f32
        } else {
            j
        };
        let (o, d) = camera.ray(x as f32 + u.x, y as f32 + u.y);
        integrator.camera_radiance(o, d, 0, 0, None, st)
    };
    film.pixels
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            let mut scratch = KnnScratch::default();
            let mut clock = if progress.profile_parts {
                PartClock::on()
            } else {
                PartClock::off()
            };
            let (mut invalid, mut first) = (0u64, None);
            for (x, px) in row.iter_mut().enumerate() {
                let index = y as u64 * w as u64 + x as u64;
                let mut st = PathState {
                    rng: Rng::new(settings.seed, Domain::Pixel, index),
                    scratch: std::mem::take(&mut scratch),
                    clock: std::mem::take(&mut clock),
                    trace: None,
                };
                let mut sum = Spectrum::ZERO;
                for s in 0..spp {
                    let l = sample(&mut st, x as u32, y as u32, s);
                    if is_valid_sample(l) {
                        sum += l;
                    } else {
                        invalid += 1;
                        first = first.or(Some((index, s)));
                    }
                }
                *px = sum / spp as f32;
                (scratch, clock) = (st.scratch, st.clock);
            }
            clock.flush(&parts);
            non_finite.fetch_add(invalid, Ordering::Relaxed);
            if let Some(f) = first {
                let mut g = first_invalid.lock().expect("no panics while held");
                *g = Some(g.map_or(f, |a| a.min(f)));
            }
            bar.inc(1);
        });
    bar.finish_and_clear();
    stats.non_finite_samples += non_finite.into_inner();
    // Replay the first invalid sample with the path recorded (the pixel's stream is
    // deterministic): where it happened, for the report.
    if let Some((index, s)) = first_invalid.into_inner().expect("no panics while held") {
        let (x, y) = ((index % w as u64) as u32, (index / w as u64) as u32);
        let mut st = PathState {
            rng: Rng::new(settings.seed, Domain::Pixel, index),
            scratch: KnnScratch::default(),
            clock: PartClock::default(),
            trace: None,
        };
        for k in 0..s {
            sample(&mut st, x, y, k);
        }
        st.trace = Some(vec![format!(
            "camera ray, pixel ({x}, {y}), sample {s}, seed {}",
            settings.seed
        )]);
        let l = sample(&mut st, x, y, s);
        stats.note_invalid(Some(InvalidValue {
            kind: "camera sample".to_string(),
            at: [x as u64, y as u64],
            sample: s,
            path: st.trace.unwrap_or_default(),
            value: l.to_array(),
        }));
    }
    commands.insert_resource(film);
    let elapsed = start.elapsed();
    times.record(Stage::RenderImage, elapsed);
    if progress.profile_parts {
        times.gather_parts = parts.apportion(elapsed.as_secs_f64());
    }
}
