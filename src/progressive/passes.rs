//! Progressive photon mapping, the probabilistic form (Knaus & Zwicker 2011): pass i has
//! photon maps and camera samples of its own, drawn from (seed, i), and every photon
//! estimate is a kernel of a radius that depends only on the pass index. Averaging the
//! passes' images lowers the variance, and shrinking the radius as
//!
//! * r²ᵢ₊₁ = r²ᵢ (i + α) / (i + 1) for surface estimates (a disk: area ∝ r²), α = 2/3, and
//! * r³ᵢ₊₁ = r³ᵢ (i + α) / (i + 1) for the volume estimate (a ball: volume ∝ r³), α = 4/7
//!   (the MSE-optimal choice in 3-D),
//!
//! lowers the bias, so the error of the average keeps falling: as N^(−2/3) for surfaces
//! after N passes (MSE ∝ variance ∝ 1/(N r²_N) plus bias² ∝ r⁴_N).
//!
//! Pass sums are accumulated in fixed point ([`PassSums`]): integer addition is exactly
//! associative, so passes rendered in any order, on any machines, sum to the same bits.

use std::ops::Range;
use std::time::Instant;

use bevy_ecs::prelude::*;
use serde::Serialize;

use crate::Spectrum;
use crate::geometry::bvh::SceneGeometry;
use crate::photon::estimate::{Search, Searches};
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::store::ConsumeStoredPhotons;
use crate::photon::store::{
    Caustic, Global, Irradiance, MapLayout, PhotonRays, StoredPhotons, Volume, VolumeScatter,
};
use crate::pipeline::schedule::{RenderSet, schedule_sets};
use crate::pipeline::settings::RenderSettings;
use crate::render::aov::{AovPixel, Aovs};
use crate::render::film::Film;
use crate::scene::validate::InvalidScene;
use crate::util::error::{Error, Result};
use crate::util::report::{Progress, RenderStats};
use crate::util::sampler::SampleSequence;

/// The pass count of a render that a time budget ends: more than any budget holds.
pub const UNBOUNDED_PASSES: u32 = 100_000;

/// The knobs of a progressive render.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Progressive {
    /// Passes, N. Default 16.
    pub passes: u32,
    /// Render only passes `only.0..only.1` of the N and write their sums as a part for
    /// `photonmap merge` (`--only I..J`); `None` renders all. Not part of the settings a
    /// part records: parts of one render differ only here.
    #[serde(skip)]
    pub only: Option<(u32, u32)>,
    /// Stop starting passes once this many seconds are spent (`--time-budget`), counted from
    /// the scene's build (the pilot included): a pass starts while the time spent plus half
    /// a mean pass fits, so the render ends within half a pass of the budget. `None`: all
    /// passes.
    #[serde(skip)]
    pub time_budget: Option<f64>,
    /// α of the surface estimates' radius schedule, in (0, 1). Default 2/3.
    pub alpha: f64,
    /// α of the volume estimate's radius schedule, in (0, 1). Default 4/7.
    pub alpha_volume: f64,
}

impl Default for Progressive {
    fn default() -> Self {
        Self {
            passes: 16,
            only: None,
            time_budget: None,
            alpha: 2.0 / 3.0,
            alpha_volume: 4.0 / 7.0,
        }
    }
}

impl Progressive {
    /// The passes to render: `only`, or all N.
    pub fn range(&self) -> Range<u32> {
        self.only.map_or(0..self.passes, |(i, j)| i..j)
    }

    /// Checks the knobs.
    pub fn validate(&self) -> Result<()> {
        if self.passes == 0 {
            return Err(Error::Settings("passes must be at least 1".into()));
        }
        if self.only.is_some() && self.time_budget.is_some() {
            return Err(Error::Settings(
                "--only renders a fixed range of passes for a merge; a time budget would stop it early: use one or the other".into(),
            ));
        }
        if let Some((i, j)) = self.only
            && !(i < j && j <= self.passes)
        {
            return Err(Error::Settings(format!(
                "--only {i}..{j}: not a non-empty range within 0..{}",
                self.passes
            )));
        }
        for a in [self.alpha, self.alpha_volume] {
            if !(a > 0.0 && a < 1.0) {
                return Err(Error::Settings(format!("alpha {a} must lie in (0, 1)")));
            }
        }
        Ok(())
    }
}

/// One pass, for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassRecord {
    /// Pass index.
    pub index: u32,
    /// Wall time, s.
    pub seconds: f64,
    /// Kernel radii of the caustic, global and volume estimates, m.
    pub radii: [f32; 3],
}

/// What a progressive render did, for the report (a resource).
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize)]
pub struct ProgressiveReport {
    /// First-pass radii of the caustic, global and volume estimates from the pilot, m.
    pub first_radii: [f32; 3],
    /// Every pass rendered, in order.
    pub passes: Vec<PassRecord>,
}

/// The seed of pass `i` of a render seeded `seed` (and of the pilot, `u32::MAX`): every
/// random number of the pass derives from it.
pub fn pass_seed(seed: u64, i: u32) -> u64 {
    crate::util::rng::mix64(seed ^ crate::util::rng::mix64(0x5045_5253_0000_0000 | i as u64))
}

/// Renders passes `range` of the progressive render that `world`'s settings describe
/// (prepared with [`crate::pipeline::schedule::prepare_world`]; `settings.progressive` set), on a
/// pool of `threads`. Builds the scene once, runs a pilot photon pass (seeded apart from
/// every pass) whose k-nearest radii at its own photons (the median over up to 1024 of
/// them, capped at the maximum radius) set each map's first radius, then each pass with
/// its seed, its maps and its radii. Leaves the mean image in `Film`, the sums in
/// [`PassSums`] and the passes in [`ProgressiveReport`]; returns the sums.
pub fn render_passes(world: &mut World, range: Range<u32>, threads: Option<usize>) -> Result<PassSums> {
    let pool = crate::pipeline::schedule::checked_pool(world, threads)?;
    let base = world.resource::<RenderSettings>().clone();
    let p = base
        .progressive
        .clone()
        .ok_or_else(|| Error::Settings("not a progressive render".into()))?;
    if range.start >= range.end || range.end > p.passes {
        return Err(Error::Settings(format!(
            "passes {}..{} are not a range within 0..{}",
            range.start, range.end, p.passes
        )));
    }
    // The budget counts from here: the scene's build and the pilot are part of it.
    let started = Instant::now();
    pool.install(|| {
        schedule_sets(&base, RenderSet::BuildScene, RenderSet::BuildScene).run(world);
        if let Some(InvalidScene(e)) = world.remove_resource::<InvalidScene>() {
            return Err(e);
        }
        // ---- The pilot: first radii from photons no pass uses ----
        // Its maps are only measured: no irradiance cache, and memory as in a pass.
        let pilot = RenderSettings {
            seed: pass_seed(base.seed, u32::MAX),
            irradiance_stride: 0,
            ..base.clone()
        };
        world.insert_resource(pilot.clone());
        // The report counts the passes' photons only: the pilot's go with its stats.
        let mut stats = world.resource::<RenderStats>().clone();
        schedule_sets(&pilot, RenderSet::Emit, RenderSet::Bounce).run(world);
        build_maps_consuming(world, &mut schedule_sets(&pilot, RenderSet::BuildMaps, RenderSet::BuildMaps));
        let max = Searches::from_settings(&base, world.resource::<SceneGeometry>().bounds.radius);
        let first = [
            pilot_radius::<Caustic>(world, max.caustic),
            pilot_radius::<Global>(world, max.global),
            pilot_radius::<Volume>(world, max.volume),
        ];
        // ---- The passes ----
        let mut report = ProgressiveReport {
            first_radii: first,
            passes: Vec::new(),
        };
        let mut sums: Option<PassSums> = None;
        let mut photons = schedule_sets(&base, RenderSet::Emit, RenderSet::Bounce);
        let mut maps = schedule_sets(&base, RenderSet::BuildMaps, RenderSet::BuildMaps);
        let mut render = schedule_sets(&base, RenderSet::Render, RenderSet::Render);
        let verbose = world.resource::<Progress>().enabled;
        for i in range.clone() {
            let spent = started.elapsed().as_secs_f64();
            let mean = report.passes.iter().map(|p| p.seconds).sum::<f64>() / report.passes.len().max(1) as f64;
            if let Some(budget) = p.time_budget
                && !report.passes.is_empty()
                && spent + 0.5 * mean > budget
            {
                break;
            }
            let start = Instant::now();
            let radii = [
                pass_radius(first[0], p.alpha, 2, i),
                pass_radius(first[1], p.alpha, 2, i),
                pass_radius(first[2], p.alpha_volume, 3, i),
            ];
            world.insert_resource(RenderSettings {
                seed: pass_seed(base.seed, i),
                ..base.clone()
            });
            world.insert_resource(Searches {
                caustic: Search::within(radii[0]),
                global: Search::within(radii[1]),
                volume: Search::within(radii[2]),
            });
            // The previous pass's photons go before this pass's are traced, the rays once
            // they are, and the full-precision photons while the maps are built (each column
            // once encoded, the caustic map first): memory holds one pass.
            drop_photons(world, true);
            world.insert_resource(RenderStats::default());
            photons.run(world);
            build_maps_consuming(world, &mut maps);
            drop_photons(world, false);
            // Camera samples i·spp.. of every pixel's sequences: the passes' samples are
            // stratified together.
            world.insert_resource(SampleSequence {
                seed: base.seed,
                first: i.saturating_mul(base.spp.max(1)),
            });
            render.run(world);
            world.remove_resource::<SampleSequence>();
            let mut pass = world.remove_resource::<RenderStats>().unwrap_or_default();
            if let Some(v) = pass.first_invalid.as_mut() {
                v.path.push(format!(
                    "in progressive pass {i} (seeded from --seed {}): render it alone with --passes {} --only {i}..{}",
                    base.seed,
                    p.passes,
                    i + 1
                ));
            }
            stats.add_pass(pass, report.passes.len() as u32 + 1);
            let film = world.resource::<Film>();
            let aovs = world.get_resource::<Aovs>();
            let s = sums.get_or_insert_with(|| PassSums::new(film.width, film.height, aovs.is_some()));
            s.add_pass(&film.pixels, aovs)?;
            report.passes.push(PassRecord {
                index: i,
                seconds: start.elapsed().as_secs_f64(),
                radii,
            });
            if verbose {
                let spent = started.elapsed().as_secs_f64();
                let done = report.passes.len() as f64;
                let left = match p.time_budget {
                    Some(b) => (b - spent).max(0.0),
                    None => spent / done * (range.end - i - 1) as f64,
                };
                let of = match p.time_budget {
                    Some(b) => format!("(budget {b:.1} s)"),
                    None => format!("of {}", range.end),
                };
                eprintln!(
                    "pass {} {of}: {:.2} s, radii caustic {:.4} global {:.4} volume {:.4} m, ~{left:.0} s left",
                    i + 1,
                    start.elapsed().as_secs_f64(),
                    radii[0],
                    radii[1],
                    radii[2]
                );
            }
        }
        let sums = sums.expect("at least one pass");
        world.insert_resource(stats);
        world.insert_resource(base.clone());
        let mut film = Film::new(sums.width, sums.height);
        film.pixels = sums.mean();
        world.insert_resource(film);
        if let Some(a) = sums.aovs() {
            world.insert_resource(a);
        }
        world.insert_resource(sums.clone());
        world.insert_resource(report);
        Ok(sums)
    })
}

/// Drops the rays of the photons just traced, then runs the map schedule `maps` with each
/// build consuming its stored photons ([`ConsumeStoredPhotons`]).
fn build_maps_consuming(world: &mut World, maps: &mut Schedule) {
    world.remove_resource::<PhotonRays<Global>>();
    world.remove_resource::<PhotonRays<Caustic>>();
    world.insert_resource(ConsumeStoredPhotons);
    maps.run(world);
    world.remove_resource::<ConsumeStoredPhotons>();
}

/// Removes what is left of a pass's photons (rays, stored photons, volume photons,
/// subsurface deposits), and with `maps` its photon maps too.
fn drop_photons(world: &mut World, maps: bool) {
    world.remove_resource::<PhotonRays<Global>>();
    world.remove_resource::<PhotonRays<Caustic>>();
    world.remove_resource::<StoredPhotons<Global>>();
    world.remove_resource::<StoredPhotons<Caustic>>();
    world.remove_resource::<StoredPhotons<Volume>>();
    world.remove_resource::<VolumeScatter<Global>>();
    world.remove_resource::<VolumeScatter<Caustic>>();
    world.remove_resource::<crate::render::subsurface::SubsurfaceDeposits>();
    if maps {
        world.remove_resource::<crate::render::subsurface::Subsurface>();
        world.remove_resource::<PhotonMap<Global>>();
        world.remove_resource::<PhotonMap<Caustic>>();
        world.remove_resource::<PhotonMap<Volume>>();
        world.remove_resource::<PhotonMap<Irradiance>>();
    }
}

/// The median k-nearest radius (m) of `search` at up to 1024 of map `M`'s own photons,
/// capped at its maximum radius; the maximum radius for a map that was not built.
fn pilot_radius<M: MapLayout>(world: &World, search: Search) -> f32 {
    let max = search.max_r2.sqrt();
    let Some(map) = world.get_resource::<PhotonMap<M>>().filter(|m| !m.is_empty()) else {
        return max;
    };
    let stride = (map.len() / 1024).max(1);
    let mut scratch = KnnScratch::default();
    let mut r2: Vec<f32> = (0..map.len())
        .step_by(stride)
        .map(|i| {
            map.knn(
                map.position(i as u32),
                search.k,
                search.max_r2,
                &mut scratch,
                |_| true,
            )
        })
        .collect();
    r2.sort_by(f32::total_cmp);
    r2[r2.len() / 2].sqrt().min(max)
}

/// The radius of pass `i` (0-based) of a schedule that starts at `r1` (m) and shrinks by
/// the rule on r^`dim` (`dim` 2 for surfaces, 3 for the volume) with parameter `alpha`
/// in (0, 1): r^dim_i = r^dim_1 Π_{j=1}^{i} (j + α) / (j + 1).
pub fn pass_radius(r1: f32, alpha: f64, dim: i32, i: u32) -> f32 {
    let mut scale = 1.0f64;
    for j in 1..=i {
        scale *= (j as f64 + alpha) / (j as f64 + 1.0);
    }
    (r1 as f64 * scale.powf(1.0 / dim as f64)) as f32
}

/// The error of a fixed-point sum that left the i64 range.
fn overflow() -> Error {
    Error::Settings("pass sums overflow: a pixel's radiance summed over the passes exceeds 5e11".into())
}

/// Fixed-point units a unit of radiance is stored in (2⁻²⁴: 6e-8 W/(m² sr) a step).
const SCALE: f64 = (1u64 << 24) as f64;

/// Fixed-point units of a squared radiance in [`PassSums::squares`] (2⁻⁴⁸: the square of
/// a value rounded to 2⁻²⁴, so the variance reads one rounding of each pass's value).
const SQUARE_SCALE: f64 = (1u64 << 48) as f64;

/// Fixed-point channels a pixel has with layers: the beauty, the five path classes, albedo
/// and normal (RGB or XYZ each), depth.
pub const LAYER_CHANNELS: usize = 3 + 15 + 3 + 3 + 1;

/// Sums of pass images in fixed point: one i64 per channel and pixel, each pass's value
/// rounded once to a multiple of 2⁻²⁴ (radiance up to 5e11 a pixel, summed over passes,
/// stays in range). Adding passes, or other sums, is exact and order-free. With layers
/// ([`crate::render::aov`]) it also sums every layer that is a mean, the beauty's squares (for the
/// variance across passes) and the camera samples.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSums {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Passes summed.
    pub passes: u32,
    /// Fixed-point channels per pixel: 3 (the beauty) or, with layers, [`LAYER_CHANNELS`].
    pub channels: usize,
    /// Per pixel, `channels` sums in units of 2⁻²⁴, row-major: the beauty's RGB, then with
    /// layers each path class's RGB, the albedo's RGB, and the normal's XYZ and the depth
    /// each times the pass's hit count.
    pub sums: Vec<i64>,
    /// With layers: per pixel, the squares of the beauty's fixed-point values summed over
    /// passes, RGB, in units of 2⁻⁴⁸ (i128: a pass's radiance up to 1e11 stays in range).
    pub squares: Vec<[i128; 3]>,
    /// With layers: per pixel, the camera samples counted.
    pub samples: Vec<u64>,
    /// With layers: per pixel, the samples whose camera ray met a surface (the normal and
    /// depth channels sum their values times this count a pass).
    pub hits: Vec<u64>,
}

impl PassSums {
    /// Empty sums for a `width` x `height` image, with the layers' sums if `layers`.
    pub fn new(width: u32, height: u32, layers: bool) -> Self {
        let n = (width * height) as usize;
        let channels = if layers { LAYER_CHANNELS } else { 3 };
        Self {
            width,
            height,
            passes: 0,
            channels,
            sums: vec![0; n * channels],
            squares: if layers { vec![[0; 3]; n] } else { Vec::new() },
            samples: if layers { vec![0; n] } else { Vec::new() },
            hits: if layers { vec![0; n] } else { Vec::new() },
        }
    }

    /// Whether the layers are summed.
    pub fn has_layers(&self) -> bool {
        self.channels == LAYER_CHANNELS
    }

    /// Adds one pass's image (`pixels`, row-major radiance) and, when these sums hold
    /// layers, its `aovs`; refused if a sum would leave its integer range (a pixel's
    /// radiance summed over the passes beyond 5e11).
    pub fn add_pass(&mut self, pixels: &[Spectrum], aovs: Option<&Aovs>) -> Result<()> {
        let n = (self.width * self.height) as usize;
        assert_eq!(pixels.len(), n, "pass image of another size");
        let aovs = match (self.has_layers(), aovs) {
            (true, Some(a)) => Some(a),
            (false, _) => None,
            (true, None) => return Err(Error::Settings("a pass without the layers its sums hold".into())),
        };
        let mut values = Vec::with_capacity(self.channels);
        for i in 0..n {
            values.clear();
            values.extend(pixels[i].to_array());
            if let Some(a) = aovs {
                for layer in &a.light {
                    values.extend(layer[i].to_array());
                }
                values.extend(a.albedo[i].to_array());
                // Normal and depth are means over the pass's hits: summed weighted by them.
                let h = a.hits[i] as f32;
                values.extend((a.normal[i] * h).to_array());
                values.push(a.depth[i] * h);
                for (q, v) in self.squares[i].iter_mut().zip(pixels[i].to_array()) {
                    let v = (v as f64 * SCALE).round() as i128;
                    *q = q.checked_add(v * v).ok_or_else(overflow)?;
                }
                self.samples[i] += a.samples[i] as u64;
                self.hits[i] += a.hits[i] as u64;
            }
            for (c, v) in self.sums[i * self.channels..].iter_mut().zip(&values) {
                *c = c
                    .checked_add((*v as f64 * SCALE).round() as i64)
                    .ok_or_else(overflow)?;
            }
        }
        self.passes += 1;
        Ok(())
    }

    /// Adds another set of sums of the same image size and layout (refused on overflow, as
    /// [`PassSums::add_pass`]).
    pub fn merge(&mut self, other: &PassSums) -> Result<()> {
        assert_eq!(
            (self.width, self.height, self.channels),
            (other.width, other.height, other.channels),
            "sums of another size or layout"
        );
        for (c, v) in self.sums.iter_mut().zip(&other.sums) {
            *c = c.checked_add(*v).ok_or_else(overflow)?;
        }
        for (q, o) in self.squares.iter_mut().zip(&other.squares) {
            for (c, v) in q.iter_mut().zip(o) {
                *c = c.checked_add(*v).ok_or_else(overflow)?;
            }
        }
        for (c, v) in self.samples.iter_mut().zip(&other.samples) {
            *c += v;
        }
        for (c, v) in self.hits.iter_mut().zip(&other.hits) {
            *c += v;
        }
        self.passes += other.passes;
        Ok(())
    }

    /// Channel `c` of pixel `i`, the mean over the passes.
    fn mean_of(&self, i: usize, c: usize) -> f32 {
        (self.sums[i * self.channels + c] as f64 / (self.passes.max(1) as f64 * SCALE)) as f32
    }

    /// Channels `c..c + 3` of pixel `i`, means over the passes.
    fn mean3(&self, i: usize, c: usize) -> Spectrum {
        Spectrum::new(self.mean_of(i, c), self.mean_of(i, c + 1), self.mean_of(i, c + 2))
    }

    /// The mean image over the passes summed.
    pub fn mean(&self) -> Vec<Spectrum> {
        (0..(self.width * self.height) as usize)
            .map(|i| self.mean3(i, 0))
            .collect()
    }

    /// The layers of the mean image, if summed: each a mean over the passes, but the
    /// variance (across passes, of their mean: needs two passes, zero before) and the
    /// samples (summed).
    pub fn aovs(&self) -> Option<Aovs> {
        if !self.has_layers() {
            return None;
        }
        let mut out = Aovs::new(self.width, self.height);
        let n = self.passes as f64;
        for i in 0..(self.width * self.height) as usize {
            let mut light = [Spectrum::ZERO; 5];
            for (k, l) in light.iter_mut().enumerate() {
                *l = self.mean3(i, 3 + 3 * k);
            }
            let variance = if self.passes > 1 {
                let v: [f32; 3] = std::array::from_fn(|c| {
                    let sum = self.sums[i * self.channels + c] as f64 / SCALE;
                    let sq = self.squares[i][c] as f64 / SQUARE_SCALE;
                    ((sq - sum * sum / n).max(0.0) / (n * (n - 1.0))) as f32
                });
                Spectrum::from_array(v)
            } else {
                Spectrum::ZERO
            };
            // Normal and depth: their hit-weighted sums over all the passes' hits.
            let per_hit = n as f32 / self.hits[i].max(1) as f32;
            out.set(
                i,
                &AovPixel {
                    beauty: self.mean3(i, 0),
                    light,
                    albedo: self.mean3(i, 18),
                    normal: self.mean3(i, 21) * per_hit,
                    depth: self.mean_of(i, 24) * per_hit,
                    variance,
                    samples: self.samples[i].min(u32::MAX as u64) as u32,
                    hits: self.hits[i].min(u32::MAX as u64) as u32,
                },
            );
        }
        Some(out)
    }
}

/// Format tag of a part file.
const PART_FORMAT: &str = "photonmap-pass-sums/3";

/// What a part file says about itself (its first line, JSON).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartHeader {
    /// The format tag, `photonmap-pass-sums/3`.
    pub format: String,
    /// The scene file, as given (or "embedded:cornell-box").
    pub scene: String,
    /// FNV-1a hash of the scene's bytes: the file and the buffers and images it names (the
    /// name, for the embedded scene), hex.
    pub scene_hash: String,
    /// Every render setting (the pass range aside), as JSON.
    pub settings: serde_json::Value,
    /// Passes summed: `passes[0]..passes[1]`.
    pub passes: [u32; 2],
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Fixed-point channels per pixel ([`PassSums::channels`]); absent in older formats,
    /// which the format tag then refuses.
    #[serde(default)]
    pub channels: usize,
}

/// 64-bit FNV-1a of `bytes`, hex.
fn fnv1a(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// The bytes a scene is made of: the glTF file, then every external file its buffers and
/// images name (`uri`s that are not `data:`, percent-decoded, as the loader reads them; a
/// `.glb`'s from its JSON chunk), in the order listed; a part's scene hash covers them all,
/// so editing a `.bin` beside the `.gltf` changes it. A missing buffer is an error (the
/// scene could not load); a missing image is skipped.
fn scene_bytes(path: &std::path::Path) -> Result<Vec<u8>> {
    let read = |p: &std::path::Path| std::fs::read(p).map_err(|e| Error::scene(p, e.to_string()));
    let mut bytes = read(path)?;
    let Some(json) = crate::scene::loader::json_chunk(&bytes) else {
        return Ok(bytes);
    };
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    for (list, required) in [("buffers", true), ("images", false)] {
        for uri in json[list]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|b| b["uri"].as_str())
        {
            if uri.starts_with("data:") {
                continue;
            }
            let file = dir.join(percent_decode(uri));
            match std::fs::read(&file) {
                Ok(b) => bytes.extend(b),
                Err(e) if required => return Err(Error::scene(&file, e.to_string())),
                Err(_) => {}
            }
        }
    }
    Ok(bytes)
}

/// `%XX` escapes of a URI decoded (what glTF's relative URIs use for spaces and the like).
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl PartHeader {
    /// The header of passes `range` of `scene` (a glTF file, or the embedded scene) under
    /// `settings`, for `sums`.
    pub fn new(
        scene: Option<&std::path::Path>,
        settings: &RenderSettings,
        range: Range<u32>,
        sums: &PassSums,
    ) -> Result<Self> {
        let (name, hash) = match scene {
            Some(p) => (p.display().to_string(), fnv1a(&scene_bytes(p)?)),
            None => ("embedded:cornell-box".to_string(), fnv1a(b"embedded:cornell-box")),
        };
        Ok(Self {
            format: PART_FORMAT.to_string(),
            scene: name,
            scene_hash: hash,
            settings: serde_json::to_value(settings).map_err(|e| Error::Settings(e.to_string()))?,
            passes: [range.start, range.end],
            width: sums.width,
            height: sums.height,
            channels: sums.channels,
        })
    }
}

/// Writes a part: the header as one JSON line, then little-endian integers, each array
/// row-major: the i64 sums (`channels` a pixel), then with layers the i128 squares (RGB a
/// pixel), the u64 sample counts and the u64 hit counts. Written to a temporary file and
/// renamed.
pub fn write_part(path: &std::path::Path, header: &PartHeader, sums: &PassSums) -> Result<()> {
    let mut bytes = serde_json::to_vec(header).map_err(|e| Error::output(path, e))?;
    bytes.push(b'\n');
    for c in &sums.sums {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    for c in sums.squares.iter().flatten() {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    for c in sums.samples.iter().chain(&sums.hits) {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    let tmp = path.with_extension("sums.tmp");
    std::fs::write(&tmp, &bytes).map_err(|e| Error::output(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::output(path, e))
}

/// Reads a part written by [`write_part`].
pub fn read_part(path: &std::path::Path) -> Result<(PartHeader, PassSums)> {
    let bad = |reason: String| Error::Part {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let nl = bytes
        .iter()
        .position(|b| *b == b'\n')
        .ok_or_else(|| bad("not a part file (no header line)".into()))?;
    let header: PartHeader =
        serde_json::from_slice(&bytes[..nl]).map_err(|e| bad(format!("not a part file: {e}")))?;
    if header.format != PART_FORMAT {
        return Err(bad(format!("format {} is not {PART_FORMAT}", header.format)));
    }
    let layers = match header.channels {
        3 => false,
        LAYER_CHANNELS => true,
        c => {
            return Err(bad(format!(
                "{c} channels a pixel: neither 3 nor {LAYER_CHANNELS}"
            )));
        }
    };
    let n = header.width as usize * header.height as usize;
    let mut sums = PassSums::new(header.width, header.height, layers);
    let expected = n * (8 * header.channels + if layers { 3 * 16 + 8 + 8 } else { 0 });
    let body = &bytes[nl + 1..];
    if body.len() != expected {
        return Err(bad(format!(
            "{} bytes of sums for a {}x{} image of {} channels (expected {expected})",
            body.len(),
            header.width,
            header.height,
            header.channels,
        )));
    }
    let (a, rest) = body.split_at(n * 8 * header.channels);
    for (c, b) in sums.sums.iter_mut().zip(a.chunks_exact(8)) {
        *c = i64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
    let (q, counts) = rest.split_at(if layers { n * 48 } else { 0 });
    for (c, b) in sums.squares.iter_mut().flatten().zip(q.chunks_exact(16)) {
        *c = i128::from_le_bytes(b.try_into().expect("16 bytes"));
    }
    for (c, b) in sums
        .samples
        .iter_mut()
        .chain(&mut sums.hits)
        .zip(counts.chunks_exact(8))
    {
        *c = u64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
    sums.passes = header.passes[1].saturating_sub(header.passes[0]);
    Ok((header, sums))
}

/// Adds the parts in `paths` (any order) into the sums of one render: refused, naming the
/// file, if a part is of another scene, settings or image size, or overlaps another, and
/// refused if the parts do not cover all N passes.
pub fn merge_parts(paths: &[std::path::PathBuf]) -> Result<(PartHeader, PassSums)> {
    let first = paths
        .first()
        .ok_or_else(|| Error::Settings("merge: no parts given".into()))?;
    let mut parts = Vec::new();
    for p in paths {
        parts.push((p.clone(), read_part(p)?));
    }
    let h0 = parts[0].1.0.clone();
    let total = h0.settings["progressive"]["passes"]
        .as_u64()
        .ok_or_else(|| Error::Part {
            path: first.clone(),
            reason: "its settings name no progressive pass count".into(),
        })? as u32;
    for (p, (h, _)) in &parts[1..] {
        let differs = |what: &str| Error::Part {
            path: p.clone(),
            reason: format!("another {what} than {}", first.display()),
        };
        if h.scene_hash != h0.scene_hash {
            return Err(differs("scene"));
        }
        if h.settings != h0.settings {
            return Err(differs("settings"));
        }
        if (h.width, h.height, h.channels) != (h0.width, h0.height, h0.channels) {
            return Err(differs("image size or layout"));
        }
    }
    parts.sort_by_key(|(_, (h, _))| h.passes[0]);
    let mut next = 0;
    for (p, (h, _)) in &parts {
        let [i, j] = h.passes;
        if i < next {
            return Err(Error::Part {
                path: p.clone(),
                reason: format!("passes {i}..{j} overlap another part's passes before {next}"),
            });
        }
        if i > next {
            return Err(Error::Settings(format!("merge: passes {next}..{i} are missing")));
        }
        next = j;
    }
    if next != total {
        return Err(Error::Settings(format!(
            "merge: passes {next}..{total} are missing"
        )));
    }
    let mut sums = PassSums::new(h0.width, h0.height, h0.channels == LAYER_CHANNELS);
    for (_, (_, s)) in &parts {
        sums.merge(s)?;
    }
    let mut header = h0;
    header.passes = [0, total];
    Ok((header, sums))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_schedule_matches_its_closed_form() {
        // r²ᵢ / r²₁ = Π (j + α)/(j + 1) = Γ(i + 1 + α) / (Γ(1 + α) Γ(i + 2)) ~ i^(α − 1).
        let r1 = 0.1f32;
        assert_eq!(pass_radius(r1, 2.0 / 3.0, 2, 0), r1);
        let r2 = pass_radius(r1, 2.0 / 3.0, 2, 1);
        assert!((r2 * r2 / (r1 * r1) - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-6);
        // Volume: on r³.
        let r2v = pass_radius(r1, 4.0 / 7.0, 3, 1);
        assert!((r2v.powi(3) / r1.powi(3) - (1.0 + 4.0 / 7.0) / 2.0).abs() < 1e-6);
        // Asymptotically r²_N ∝ N^(α − 1): the ratio between N and 4N is 4^(α − 1).
        let (a, b) = (
            pass_radius(r1, 2.0 / 3.0, 2, 999),
            pass_radius(r1, 2.0 / 3.0, 2, 3999),
        );
        let ratio = (b * b / (a * a)) as f64;
        assert!((ratio / 4f64.powf(2.0 / 3.0 - 1.0) - 1.0).abs() < 1e-3, "{ratio}");
    }

    #[test]
    fn the_scene_hash_covers_external_buffers() {
        let dir = std::env::temp_dir().join(format!("photonmap-hash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("s.gltf");
        // A percent-encoded name (as the loader decodes it), a data URI, and an image that
        // is not there (skipped: the loader does not read it).
        std::fs::write(
            &gltf,
            r#"{"buffers":[{"uri":"s%20b.bin"},{"uri":"data:,x"}],"images":[{"uri":"gone.png"}]}"#,
        )
        .unwrap();
        let hash = |bin: &[u8]| {
            std::fs::write(dir.join("s b.bin"), bin).unwrap();
            let sums = PassSums::new(1, 1, false);
            PartHeader::new(Some(&gltf), &RenderSettings::default(), 0..1, &sums)
                .unwrap()
                .scene_hash
        };
        let (a, b, a2) = (hash(b"one"), hash(b"two"), hash(b"one"));
        assert_ne!(a, b, "editing the .bin must change the hash");
        assert_eq!(a, a2);
        std::fs::remove_file(dir.join("s b.bin")).unwrap();
        assert!(
            PartHeader::new(
                Some(&gltf),
                &RenderSettings::default(),
                0..1,
                &PassSums::new(1, 1, false)
            )
            .is_err(),
            "a missing buffer is an error"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn pass_sums_merge_exactly_in_any_order() {
        let pass = |i: u32| -> Vec<Spectrum> {
            (0..6)
                .map(|p| Spectrum::splat(((i * 7 + p) as f32 * 0.123_456_7).sin().abs() * 10.0 + 1e-7))
                .collect()
        };
        let mut all = PassSums::new(3, 2, false);
        for i in 0..8 {
            all.add_pass(&pass(i), None).unwrap();
        }
        // Parts 0..3, 3..5, 5..8, merged in reverse.
        let part = |r: std::ops::Range<u32>| {
            let mut s = PassSums::new(3, 2, false);
            for i in r {
                s.add_pass(&pass(i), None).unwrap();
            }
            s
        };
        let mut merged = part(5..8);
        merged.merge(&part(3..5)).unwrap();
        merged.merge(&part(0..3)).unwrap();
        assert_eq!(merged, all);
        let mean = all.mean();
        let direct: f64 = (0..8).map(|i| pass(i)[4].x as f64).sum::<f64>() / 8.0;
        assert!((mean[4].x as f64 - direct).abs() < 1e-6);
    }
}
