//! The render driver, in one place: load a scene, prepare the world (each stage's
//! parameters from the settings), then run the schedule once, or run the progressive
//! passes (build the scene, a pilot, then per pass its photons, maps and camera samples)
//! and sum them, and write the files. `render`, the farm's tasks, `sweep`, the budget
//! planner and the benches all come through here.

use std::ops::Range;
use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::geometry::bvh::SceneGeometry;
use crate::photon::deposits::SubsurfaceDeposits;
use crate::photon::estimate::CausticFilter;
use crate::photon::kdtree::{KnnScratch, PhotonMap};
use crate::photon::search::{Search, Searches};
use crate::photon::store::{
    Caustic, ConsumeStoredPhotons, Global, Irradiance, MapLayout, PhotonRays, StoredPhotons, Volume,
    VolumeScatter,
};
use crate::pipeline::schedule::{render_schedule, schedule_sets};
use crate::pipeline::sets::RenderSet;
use crate::pipeline::settings::RenderSettings;
use crate::progressive::part::{PartCrop, PartHeader, write_part};
use crate::progressive::schedule::{PassRecord, ProgressiveReport, pass_radius, pass_seed};
use crate::progressive::sums::PassSums;
use crate::render::aov::Aovs;
use crate::render::film::{Film, OutputPaths};
use crate::render::subsurface::Subsurface;
use crate::scene::effects::EffectOverrides;
use crate::scene::loader::LoadOptions;
use crate::scene::loader::options::image_size;
use crate::scene::validate::InvalidScene;
use crate::systems::write_film::WriteErrors;
use crate::util::error::{Error, Result};
use crate::util::report::{Progress, RenderStats, StageTimes};
use crate::util::sampler::SampleSequence;

/// Inserts the resources every stage expects (settings, outputs, counters).
pub fn prepare_world(world: &mut World, settings: RenderSettings, outputs: OutputPaths, progress: Progress) {
    world.insert_resource(CausticFilter(settings.filter));
    settings.insert_stage_params(world);
    world.insert_resource(outputs);
    world.insert_resource(progress);
    world.init_resource::<StageTimes>();
    world.insert_resource(crate::util::report::RenderClock(std::time::Instant::now()));
    world.init_resource::<EffectOverrides>();
    world.init_resource::<RenderStats>();
    world.init_resource::<WriteErrors>();
}

/// Checks the world's settings (every knob, and the photon passes' memory) and builds the
/// rayon pool of `threads` threads (all cores if `None`) a render runs in.
pub fn checked_pool(world: &World, threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let settings = world.resource::<RenderSettings>();
    settings.validate()?;
    settings.check_memory(world.contains_resource::<crate::media::medium::Medium>())?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Other(format!("thread pool: {e}")))
}

/// Runs `schedule` on `world` in a rayon pool of `threads` threads (all cores if `None`),
/// then returns the first write error, if any.
pub fn run(world: &mut World, schedule: &mut Schedule, threads: Option<usize>) -> Result<()> {
    checked_pool(world, threads)?.install(|| schedule.run(world));
    if let Some(InvalidScene(e)) = world.remove_resource::<InvalidScene>() {
        return Err(e);
    }
    match world.resource_mut::<WriteErrors>().0.drain(..).next() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Loads `scene` (a glTF file, or the embedded Cornell box for `None`) and renders it
/// ([`render_world`]).
pub fn render_scene(
    scene: Option<&std::path::Path>,
    settings: &RenderSettings,
    overrides: EffectOverrides,
    outputs: OutputPaths,
    progress: Progress,
    threads: Option<usize>,
) -> Result<World> {
    let world = load_scene(scene, &settings.load)?;
    render_world(world, scene, settings, overrides, outputs, progress, threads)
}

/// Renders the scene in `world` (loaded from `scene`, which part files name) with
/// `settings`: prepares each stage's parameters, then runs the render schedule, or every
/// progressive pass ([`render_passes`]) with their sums (written as a part file for
/// `--only`), and writes the files; returns the world with every stage's resources. What
/// `render`, the farm's tasks, `sweep` and the budget planner's calibration all run.
pub fn render_world(
    mut world: World,
    scene: Option<&std::path::Path>,
    settings: &RenderSettings,
    overrides: EffectOverrides,
    outputs: OutputPaths,
    progress: Progress,
    threads: Option<usize>,
) -> Result<World> {
    settings.validate()?;
    let (fw, fh) = camera_size(&mut world);
    if let Some(w) = settings.crop
        && !w.fits(fw, fh)
    {
        return Err(Error::Settings(format!(
            "--crop {}: outside the {fw}x{fh} frame (x1 at most {fw}, y1 at most {fh})",
            w.to_arg()
        )));
    }
    prepare_world(&mut world, settings.clone(), outputs, progress);
    world.insert_resource(overrides);
    if let Some(p) = &settings.progressive {
        let outputs = world.resource::<OutputPaths>().clone();
        let part = outputs
            .exr
            .as_ref()
            .filter(|_| p.only.is_some())
            .map(|e| e.with_extension("sums"));
        // The part file's header for passes `range` of this render.
        let header = |range: Range<u32>, sums: &PassSums| -> Result<PartHeader> {
            let mut h = PartHeader::new(scene, settings, range, sums)?;
            h.crop = settings.crop.map(|window| PartCrop {
                window,
                frame: [fw, fh],
            });
            Ok(h)
        };
        // A part of this render already on disk: its passes are not rendered again.
        // It must be of this render: its header line byte for byte what this render would
        // write for those passes (a parsed f32 setting could read back a bit off).
        let start = match (&part, outputs.resume) {
            (Some(path), true) if path.exists() => {
                // A part that cannot be read is started over; this render's own header
                // failing (its scene unreadable) is this render's error.
                let found = match crate::progressive::part::read_part(path) {
                    Ok((h, sums)) => {
                        let mine = header(h.passes[0]..h.passes[1], &sums)?;
                        let line = serde_json::to_vec(&mine).map_err(|e| Error::Other(e.to_string()))?;
                        Ok((line, mine, sums))
                    }
                    Err(e) => Err(e),
                };
                let on_disk = crate::progressive::part::read_part_header_line(path).unwrap_or_default();
                match found {
                    Ok((line, h, sums))
                        if line == on_disk
                            && h.passes[0] == p.range().start
                            && h.passes[1] <= p.range().end =>
                    {
                        eprintln!(
                            "photonmap: resuming: passes {}..{} are in {}; rendering {}..{}",
                            h.passes[0],
                            h.passes[1],
                            path.display(),
                            h.passes[1],
                            p.range().end
                        );
                        Some((sums, h))
                    }
                    Err(e) => {
                        eprintln!("photonmap: warning: {e}: starting over");
                        None
                    }
                    _ => {
                        eprintln!(
                            "photonmap: warning: {} is of another render or pass range: starting over",
                            path.display()
                        );
                        None
                    }
                }
            }
            _ => None,
        };
        // With --only, the part file after every pass (written atomically): a task killed
        // mid-run resumes at its first pass not in it. The scene is hashed once for them
        // (a resumed part's header is this render's).
        let (start, mut written) = start.unzip();
        let mut after_pass = |range: Range<u32>, sums: &PassSums| -> Result<()> {
            let Some(path) = &part else { return Ok(()) };
            let mut h = match written.take() {
                Some(h) => h,
                None => header(range.clone(), sums)?,
            };
            h.passes = [range.start, range.end];
            write_part(path, &h, sums)?;
            written = Some(h);
            Ok(())
        };
        render_passes_from(&mut world, p.range(), threads, start, &mut after_pass)?;
        let mut write = schedule_sets(settings, RenderSet::Write, RenderSet::Write);
        run(&mut world, &mut write, threads)?;
        return Ok(world);
    }
    let mut schedule = render_schedule(settings);
    run(&mut world, &mut schedule, threads)?;
    Ok(world)
}

/// A fresh world with `scene` (a glTF file read with `options`, or the embedded Cornell
/// box for `None`, sized by `options.size` at its camera's aspect).
pub fn load_scene(scene: Option<&std::path::Path>, options: &LoadOptions) -> Result<World> {
    let mut world = World::new();
    match scene {
        Some(path) => {
            crate::scene::loader::load_gltf_with(path, &mut world, options)?;
        }
        None => {
            crate::scenes::cornell_box(&mut world);
            if let Some(size) = options.size {
                let (w, h) = camera_size(&mut world);
                let (w, h, _) = image_size(Some(size), None, Some(w as f32 / h as f32));
                set_camera_size(&mut world, w, h);
            }
        }
    }
    if let (None, Some(spec)) = (scene, &options.environment) {
        let env =
            crate::scene::loader::environment::read_environment(spec).map_err(|e| match &spec.source {
                crate::scene::loader::options::EnvironmentSource::File(path) => Error::scene(path, e),
                crate::scene::loader::options::EnvironmentSource::Colour(_) => Error::Settings(e),
            })?;
        world.insert_resource(env);
    }
    Ok(world)
}

/// Image size of the first camera (0x0 without one).
pub fn camera_size(world: &mut World) -> (u32, u32) {
    world
        .query::<&crate::scene::components::Camera>()
        .iter(world)
        .next()
        .map_or((0, 0), |c| (c.width, c.height))
}

/// Sets the image size of every camera.
pub fn set_camera_size(world: &mut World, width: u32, height: u32) {
    for mut c in world
        .query::<&mut crate::scene::components::Camera>()
        .iter_mut(world)
    {
        c.width = width;
        c.height = height;
    }
}

/// Renders passes `range` of the progressive render that `world`'s settings describe
/// (prepared with [`prepare_world`]; `settings.progressive` set), on a
/// pool of `threads`. Builds the scene once, runs a pilot photon pass (seeded apart from
/// every pass) whose k-nearest radii at its own photons (the median over up to 1024 of
/// them, capped at the maximum radius) set each map's first radius, then each pass with
/// its seed, its maps and its radii. Leaves the mean image in `Film`, the sums in
/// [`PassSums`] and the passes in [`ProgressiveReport`]; returns the sums.
pub fn render_passes(world: &mut World, range: Range<u32>, threads: Option<usize>) -> Result<PassSums> {
    render_passes_from(world, range, threads, None, &mut |_, _| Ok(()))
}

/// [`render_passes`] continuing `start` (the sums of passes `range.start..range.start + n`,
/// which are not rendered again), calling `after_pass` with the passes summed so far and
/// their sums after every pass.
pub fn render_passes_from(
    world: &mut World,
    range: Range<u32>,
    threads: Option<usize>,
    start: Option<PassSums>,
    after_pass: &mut (dyn FnMut(Range<u32>, &PassSums) -> Result<()> + Send),
) -> Result<PassSums> {
    let pool = checked_pool(world, threads)?;
    let base = world.resource::<RenderSettings>().clone();
    let p = base
        .progressive
        .clone()
        .ok_or_else(|| Error::Other("not a progressive render".into()))?;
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
        pilot.insert_stage_params(world);
        // The report counts the passes' photons only: the pilot's go with its stats.
        let mut stats = world.resource::<RenderStats>().clone();
        schedule_sets(&pilot, RenderSet::Emit, RenderSet::Bounce).run(world);
        build_maps_consuming(world, &mut schedule_sets(&pilot, RenderSet::BuildMaps, RenderSet::BuildMaps));
        let max = Searches::from_params(&base.estimate_params(), world.resource::<SceneGeometry>().bounds.radius);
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
        let resumed = start.as_ref().map_or(0, |s| s.passes);
        let mut sums: Option<PassSums> = start;
        let mut photons = schedule_sets(&base, RenderSet::Emit, RenderSet::Bounce);
        let mut maps = schedule_sets(&base, RenderSet::BuildMaps, RenderSet::BuildMaps);
        let mut render = schedule_sets(&base, RenderSet::Render, RenderSet::Render);
        let verbose = world.resource::<Progress>().enabled;
        for i in range.start + resumed..range.end {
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
            RenderSettings {
                seed: pass_seed(base.seed, i),
                ..base.clone()
            }
            .insert_stage_params(world);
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
            s.add_pass(film, aovs)?;
            after_pass(range.start..i + 1, s)?;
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
                    Some(b) => format!(" (budget {b:.0} s)"),
                    None => format!("/{}", p.passes),
                };
                eprintln!(
                    "pass {}{of} · {spent:.0} s · eta {left:.0} s (this pass {:.2} s; radii caustic {:.4} global {:.4} volume {:.4} m)",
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
        base.insert_stage_params(world);
        world.insert_resource(sums.film());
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
    world.remove_resource::<SubsurfaceDeposits>();
    if maps {
        world.remove_resource::<Subsurface>();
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
