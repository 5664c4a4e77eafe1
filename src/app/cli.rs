//! The `photonmap` command line.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Parser, Subcommand};
use serde::Serialize;

use crate::photon::estimate::{Estimate, Filter};
use crate::photon::kdtree::PhotonMap;
use crate::photon::roulette::Interaction;
use crate::photon::store::{Caustic, Global, Volume};
use crate::pipeline::driver::render_scene;
use crate::pipeline::settings::{Method, RenderSettings};
use crate::render::aov::AovMode;
use crate::render::camera_path::ShowMap;
use crate::render::film::{Film, OutputPaths};
use crate::render::view::{View, ViewTransform};
use crate::scene::effects::{EffectName, EffectOverrides};
use crate::scene::loader::ImageSize;
use crate::util::error::{Error, Result};
use crate::util::report::{Progress, RenderStats, StageTimes};

/// photonmap: two-pass photon mapping (Jensen) on a bevy_ecs schedule.
#[derive(Parser, Debug)]
#[command(version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a glTF scene (or the embedded Cornell box) to EXR and PNG.
    Render(Box<RenderArgs>),
    /// Measure what accuracy costs: render parameter variations, score each against a
    /// reference, write DIR/sweep.csv and DIR/sweep.png (relMSE against seconds).
    Sweep(crate::app::sweep::SweepArgs),
    /// Add the pass sums of a progressive render's parts (`render --only I..J`, in any
    /// order, from any machines) into one image, bit-identical to rendering all passes.
    Merge(MergeArgs),
    /// List the project's scenes (`render --scene NAME`): name, source and what each shows.
    Scenes,
    /// Render on a cluster: progressive passes as a batch job array, merged by a job that
    /// depends on it.
    #[command(subcommand)]
    Farm(FarmCommand),
    /// Write one of the project's Rust-built scenes as glTF (`.gltf` and `.bin`): how the
    /// files under `scenes/` are made.
    Export(ExportArgs),
}

/// Batch systems `photonmap farm` submits to.
#[derive(Subcommand, Debug)]
pub enum FarmCommand {
    /// Slurm: `sbatch` a job array of `render --only` tasks and a merge job (`afterany`).
    Slurm(crate::app::farm::SlurmArgs),
    /// How far a farm job has got: each task's passes done, running or missing, and the job
    /// ids (from the farm directory `farm slurm` wrote).
    Status {
        /// The farm directory (`--dir`, default the output's path with `.farm`).
        dir: PathBuf,
    },
    /// What a farm's calibration job runs: one pass of the tasks' render timed here, the
    /// pass count written into the farm directory.
    #[command(hide = true)]
    Calibrate(crate::app::farm::CalibrateArgs),
}

/// Arguments of `photonmap export`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExportArgs {
    /// The scene (`photonmap scenes` lists them; those with a Rust builder).
    #[arg(long = "scene", value_name = "NAME")]
    pub scene: String,
    /// The `.gltf` to write (its `.bin` beside it).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The PNG preview's view transform and exposure (`render` and `merge`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ViewArgs {
    /// View transform of the PNG: standard (clamp and the sRGB curve), neutral (Khronos PBR
    /// Neutral, as glTF viewers) or agx (Blender 4.5's default view).
    #[arg(long = "view", value_enum, default_value_t = ViewTransform::Standard)]
    pub transform: ViewTransform,
    /// Exposure of the PNG, stops (radiance times 2^EV before the view transform).
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
}

impl ViewArgs {
    /// The view these arguments ask for.
    pub fn view(&self) -> View {
        View {
            transform: self.transform,
            exposure: self.exposure,
        }
    }
}

/// Arguments of `photonmap merge`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// Part files (`.sums`), each written by `render --progressive --only I..J`.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Linear float EXR output.
    #[arg(short, long)]
    pub output: PathBuf,
    /// sRGB PNG preview [default: the EXR path with .png].
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// How the PNG preview maps radiance to the display (the EXR stays linear).
    #[command(flatten)]
    pub view: ViewArgs,
    /// JSON report summing the parts' stage times (each part's `--report`, read from the
    /// part's path with `.json`).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Refuse parts whose scene hash is not HEX (what `farm slurm` gives its merge job).
    #[arg(long, value_name = "HEX")]
    pub scene_hash: Option<String>,
}

/// Parses `I..J` (half-open).
fn parse_range(s: &str) -> std::result::Result<(u32, u32), String> {
    let (i, j) = s.split_once("..").ok_or_else(|| format!("{s}: expected I..J"))?;
    let n = |x: &str| x.trim().parse::<u32>().map_err(|e| format!("{s}: {e}"));
    Ok((n(i)?, n(j)?))
}

/// `photonmap merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let (header, sums) = crate::progressive::part::merge_parts(&args.parts)?;
    if let Some(h) = args.scene_hash.as_ref().filter(|h| **h != header.scene_hash) {
        return Err(Error::Part {
            path: args.parts[0].clone(),
            reason: format!(
                "its scene hashes to {}, not the {h} submitted: the scene changed since",
                header.scene_hash
            ),
        });
    }
    let film = sums.film();
    let mut text = Provenance::now("merge").exr_text();
    text.push(("scene".to_string(), header.scene.clone()));
    text.push(("passes".to_string(), header.passes[1].to_string()));
    for key in ["seed", "method", "spp"] {
        let v = &header.settings[key];
        let v = v.as_str().map_or_else(|| v.to_string(), str::to_lowercase);
        text.push((key.to_string(), v));
    }
    if let Some(c) = header.crop {
        text.push(("crop".to_string(), c.window.to_arg()));
    }
    let exr_header = crate::render::exr::ExrHeader {
        text,
        seconds: Vec::new(),
        crop: header.crop.map(|c| (c.window, c.frame[0], c.frame[1])),
    };
    crate::render::exr::write_exr_with(&args.output, &film, sums.aovs().as_ref(), &exr_header)?;
    let png = args
        .png
        .clone()
        .unwrap_or_else(|| args.output.with_extension("png"));
    film.write_png(&png, &args.view.view())?;
    if let Some(path) = &args.report {
        merged_report(&args.parts, &header, path)?;
    }
    eprintln!(
        "merged {} parts: passes 0..{} of {} -> {} and {}",
        args.parts.len(),
        header.passes[1],
        header.scene,
        args.output.display(),
        png.display()
    );
    Ok(())
}

/// Writes the report of a merge: the parts' stage times summed by stage (each part's
/// report is its `.sums` path with `.json`), their total, and the parts whose report is
/// missing.
fn merged_report(
    parts: &[PathBuf],
    header: &crate::progressive::part::PartHeader,
    path: &std::path::Path,
) -> Result<()> {
    /// The merge's report (its form: `docs/report.schema.json`, kind "merge").
    #[derive(Serialize)]
    struct MergeReport {
        #[serde(flatten)]
        provenance: Provenance,
        scene: String,
        passes: [u32; 2],
        parts: Vec<String>,
        #[serde(serialize_with = "crate::util::report::keyed::seconds")]
        stages: Vec<(String, f64)>,
        total_seconds: f64,
        missing_reports: Vec<String>,
    }
    let mut stages: Vec<(String, f64)> = Vec::new();
    let (mut total, mut missing) = (0.0f64, Vec::new());
    for part in parts {
        let report = part.with_extension("json");
        let Some(json) = std::fs::read(&report)
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        else {
            missing.push(report.display().to_string());
            continue;
        };
        if json["schema"] != REPORT_SCHEMA {
            missing.push(format!(
                "{} (schema {}, not {REPORT_SCHEMA})",
                report.display(),
                json["schema"]
            ));
            continue;
        }
        total += json["total_seconds"].as_f64().unwrap_or(0.0);
        for (name, s) in json["stages"].as_object().into_iter().flatten() {
            let Some(secs) = s["seconds"].as_f64() else {
                continue;
            };
            match stages.iter_mut().find(|(n, _)| n == name) {
                Some((_, t)) => *t += secs,
                None => stages.push((name.to_string(), secs)),
            }
        }
    }
    let out = MergeReport {
        provenance: Provenance::now("merge"),
        scene: header.scene.clone(),
        passes: header.passes,
        parts: parts.iter().map(|p| p.display().to_string()).collect(),
        stages,
        total_seconds: total,
        missing_reports: missing,
    };
    let text = serde_json::to_string_pretty(&out).map_err(|e| Error::output(path, e))?;
    std::fs::write(path, text).map_err(|e| Error::output(path, e))
}

/// Arguments of `photonmap render`. Defaults render the shared 256x256 scenes in well under
/// a minute on 2 cores.
#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// glTF 2.0 scene; without it, the embedded Cornell box with a chrome and a glass sphere.
    pub scene: Option<PathBuf>,
    /// One of the project's scenes by name instead of a file (`photonmap scenes` lists them).
    #[arg(long = "scene", value_name = "NAME", conflicts_with = "scene")]
    pub scene_name: Option<String>,
    /// The settings the scene file proposes (read from it before the render).
    #[arg(skip)]
    pub scene_defaults: crate::scene::loader::SceneDefaults,
    /// Linear float EXR output.
    #[arg(short, long, default_value = "photonmap.exr")]
    pub output: PathBuf,
    /// sRGB PNG preview [default: the EXR path with .png].
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// How the PNG preview maps radiance to the display (the EXR stays linear).
    #[command(flatten)]
    pub view: ViewArgs,
    /// Light-transport algorithm: photon mapping, or the path-tracing oracle (unbiased; only
    /// --spp, --seed and --threads apply; cannot see caustics of point, spot or directional
    /// lights).
    #[arg(long, value_enum, default_value_t = Method::Photon)]
    pub method: Method,
    /// Photons for the global map [default: the scene file's `extras.render.photons`, else
    /// 200000].
    #[arg(long)]
    pub photons: Option<u32>,
    /// Photons for the caustic map (aimed at specular objects) [default: the scene's, else
    /// 500000].
    #[arg(long)]
    pub caustic_photons: Option<u32>,
    /// Most volume photons a photon pass keeps; past it the store is thinned without bias
    /// (each photon kept with probability 1/2, twice its power).
    #[arg(long, default_value_t = RenderSettings::default().max_volume_photons)]
    pub max_volume_photons: u32,
    /// Camera samples the render stage holds at a time (bounds its memory; the image does
    /// not depend on it).
    #[arg(long, default_value_t = RenderSettings::default().tile_samples)]
    pub tile_samples: u32,
    /// Photons per global-map estimate (k nearest) [default: the scene's, else 50].
    #[arg(long)]
    pub k: Option<u32>,
    /// Photons per caustic-map estimate [default: the scene's, else 60].
    #[arg(long)]
    pub k_caustic: Option<u32>,
    /// Maximum estimate radius, as a fraction of the scene's bounding-sphere radius
    /// [default: the scene's, else 0.1].
    #[arg(long, value_name = "FRACTION")]
    pub max_radius: Option<f32>,
    /// Final-gather rays per diffuse camera hit.
    #[arg(long, default_value_t = RenderSettings::default().gather_rays)]
    pub gather_rays: u32,
    /// Final gathering reads irradiance precomputed at every n-th global photon; 0 = full
    /// k-NN estimate at every gather hit.
    #[arg(long, default_value_t = RenderSettings::default().irradiance_stride)]
    pub precompute_every: u32,
    /// Camera samples per pixel.
    #[arg(long, default_value_t = RenderSettings::default().spp)]
    pub spp: u32,
    /// Shadow rays per area light per shading point.
    #[arg(long, default_value_t = RenderSettings::default().shadow_rays)]
    pub shadow_rays: u32,
    /// Roughness below which rough metal and rough glass count as specular in light paths
    /// (caustic photons, gather rays and camera paths go on through them); 0: none do.
    #[arg(long, value_name = "R", default_value_t = RenderSettings::default().glossy_specular_roughness)]
    pub glossy_specular_roughness: f32,
    /// Longest path: camera paths' specular bounces for photon mapping, the oracle's
    /// scattering vertices for `--method path` [default: unbounded, ended by Russian
    /// roulette alone].
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    /// Filter of the caustic estimate.
    #[arg(long, value_enum, default_value_t = Filter::Cone)]
    pub filter: Filter,
    /// Photons the caustic estimate counts.
    #[arg(long, value_enum, default_value_t = Estimate::Sphere)]
    pub caustic_estimate: Estimate,
    /// Photons the global estimate counts (final gathering); the disk keeps photons on the
    /// far side of thin walls out of the estimate.
    #[arg(long, value_enum, default_value_t = Estimate::Disk)]
    pub global_estimate: Estimate,
    /// Russian-roulette rule of the photon bounce.
    #[arg(long, value_enum, default_value_t = Interaction::Max)]
    pub interaction: Interaction,
    /// Debug view: a map's radiance estimate at the first diffuse hit.
    #[arg(long, value_enum)]
    pub show: Option<ShowMap>,
    /// Progressive photon mapping (Knaus & Zwicker): `--passes` passes, each with photons
    /// and camera samples of its own (`--photons`, `--spp` a pass) and fixed-radius
    /// estimates that shrink pass by pass; the image is their mean.
    #[arg(long)]
    pub progressive: bool,
    /// Passes of a progressive render.
    #[arg(long, default_value_t = crate::progressive::schedule::Progressive::default().passes, requires = "progressive")]
    pub passes: u32,
    /// Render only passes I to J−1 of the `--passes` and write their sums beside the EXR
    /// (`OUTPUT.sums`) for `photonmap merge`.
    #[arg(long, value_name = "I..J", value_parser = parse_range, requires = "progressive")]
    pub only: Option<(u32, u32)>,
    /// Refuse to render unless the scene's files hash to HEX (the part files' scene hash):
    /// what `farm slurm` gives its tasks, so a scene changed since submission is not rendered.
    #[arg(long, value_name = "HEX")]
    pub scene_hash: Option<String>,
    /// With --only: continue the passes already in `OUTPUT.sums` when it is a part of this
    /// render (scene, settings, first pass), rendering only the rest; the part file is
    /// written after every pass, so a killed run resumes where it stopped.
    #[arg(long, requires = "only")]
    pub resume: bool,
    /// α of the surface radius schedule r²ᵢ₊₁ = r²ᵢ (i + α)/(i + 1).
    #[arg(long, default_value_t = crate::progressive::schedule::Progressive::default().alpha, requires = "progressive")]
    pub alpha: f64,
    /// α of the volume radius schedule (on r³).
    #[arg(long, default_value_t = crate::progressive::schedule::Progressive::default().alpha_volume, requires = "progressive")]
    pub alpha_volume: f64,
    /// Layers written beside the beauty in the EXR: all (emission, direct, caustic,
    /// indirect, volume, albedo, normal, depth, variance, samples) or none.
    #[arg(long, value_enum, default_value_t = AovMode::All)]
    pub aov: AovMode,
    /// Every photon and camera path carries one wavelength from its start (spectral
    /// transport everywhere, not only past dispersive glass): to compare with RGB.
    #[arg(long)]
    pub spectral_everywhere: bool,
    /// Every path that takes one wavelength takes this one, nm (a monochromatic render of
    /// where that wavelength goes, 360-830).
    #[arg(long, value_name = "NM")]
    pub wavelength: Option<f32>,
    /// How scattering volumes under smooth glass-like boundaries are rendered: the dipole
    /// diffusion estimate where it applies (auto), photon tracing inside, or the dipole.
    #[arg(long, value_enum, default_value_t = crate::scene::translucency::TranslucencyMode::Auto)]
    pub translucency: crate::scene::translucency::TranslucencyMode,
    /// Under auto translucency, the dipole takes a volume whose mean chord spans at least
    /// this many reduced mean free paths.
    #[arg(long, default_value_t = RenderSettings::default().dipole_thickness)]
    pub dipole_thickness: f32,
    /// Turn an effect on whatever the scene analysis says (repeatable).
    #[arg(long, value_enum)]
    pub force_effect: Vec<EffectName>,
    /// Turn an effect off whatever the scene analysis says (repeatable; wins over force).
    #[arg(long, value_enum)]
    pub disable_effect: Vec<EffectName>,
    /// Render for about this many seconds: progressive passes until the budget is spent,
    /// each of 4 spp with 4 gather rays and the photons given, shrunk if a pass would exceed 1/8 of the budget
    /// (a calibrated cost model; the choice is printed and reported). With `--progressive`:
    /// passes of the knobs given. With `--single-pass` (or `--method path`): photons,
    /// gather rays and spp of one pass picked to fit.
    #[arg(long, value_name = "SECONDS")]
    pub time_budget: Option<f64>,
    /// Render only pixels x0..x1, y0..y1 of the frame (half-open), each bit for bit as the
    /// full render makes it; the EXR places them by its data window, and `merge` assembles
    /// the parts of crops (`--progressive --only`) that tile the frame. Not with
    /// --time-budget (its plan depends on the pixel count).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = crate::render::window::PixelWindow::parse, conflicts_with = "time_budget")]
    pub crop: Option<crate::render::window::PixelWindow>,
    /// Refuse a scene file that asks for something photonmap does not render (the
    /// `not rendered` notes: textures, ignored extensions, animations, …) instead of
    /// rendering without it.
    #[arg(long)]
    pub strict: bool,
    /// Units of the scene file's punctual lamps: candela and lux as `KHR_lights_punctual`
    /// states (divided by 683 lm/W, as Blender's exporter writes them), or W/sr and W/m²
    /// [default: the file's `extras.render.light_units`, else photometric].
    #[arg(long, value_enum)]
    pub light_units: Option<crate::scene::loader::LightUnits>,
    /// The camera to render through: its index in the scene's node order or its name
    /// [default: the first camera in node order; the report lists them all].
    #[arg(long, value_name = "NAME|INDEX")]
    pub camera: Option<crate::scene::loader::CameraChoice>,
    /// Image size [default: the file's `extras.render`, else 512 px on the long side at the
    /// camera's aspect ratio]. The vertical field of view is kept; the horizontal one
    /// follows the image.
    #[arg(long, value_name = "WxH", value_parser = parse_resolution, conflicts_with = "width")]
    pub resolution: Option<(u32, u32)>,
    /// Image width; the height follows the camera's aspect ratio.
    #[arg(long, value_name = "W")]
    pub width: Option<u32>,
    /// An equirectangular environment map (OpenEXR or Radiance `.hdr`, linear Rec.709)
    /// lighting the scene and seen by rays that leave it, in Blender's orientation
    /// [default: the file's `extras.render.environment`, else black].
    #[arg(long, value_name = "FILE", conflicts_with = "env_color")]
    pub env: Option<PathBuf>,
    /// A uniform sky of this radiance, W/(m² sr) (linear Rec.709), instead of a map.
    #[arg(long, value_name = "R,G,B", value_parser = parse_colour)]
    pub env_color: Option<[f32; 3]>,
    /// Multiplier of the environment's radiance.
    #[arg(long, default_value_t = 1.0)]
    pub env_strength: f32,
    /// Turn of the environment about +Y, degrees, counter-clockwise seen from above (minus
    /// the Z rotation of Blender's default Point-type Mapping node).
    #[arg(long, default_value_t = 0.0, value_name = "DEG")]
    pub env_rotation: f32,
    /// Whether camera rays that leave the scene see the environment (`off`: black, for
    /// compositing; mirrors and glass still show it).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub env_visible: String,
    /// With `--time-budget`: plan one pass instead of progressive passes.
    #[arg(long, requires = "time_budget", conflicts_with = "progressive")]
    pub single_pass: bool,
    /// `photonmap sweep` CSV to fit the error model the one-pass budget planner minimises.
    #[arg(long, value_name = "CSV", requires = "single_pass")]
    pub sweep_data: Option<PathBuf>,
    /// Seed of every random number (same seed, same image, any thread count).
    #[arg(long, default_value_t = RenderSettings::default().seed)]
    pub seed: u64,
    /// Worker threads [default: a Slurm task's cores (SLURM_CPUS_PER_TASK), else all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write a JSON report: stage times, photon counts, bytes per photon, settings, seed.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// No progress or summary (warnings still print).
    #[arg(short, long)]
    pub quiet: bool,
}

impl RenderArgs {
    /// The worker threads asked for: `--threads`, else inside a Slurm task the cores it was
    /// given (`SLURM_CPUS_PER_TASK`), else `None` (all cores).
    pub fn worker_threads(&self) -> Option<usize> {
        self.threads.or_else(|| {
            std::env::var("SLURM_CPUS_PER_TASK")
                .ok()
                .and_then(|v| v.trim().parse::<usize>().ok())
                .filter(|&n| n > 0)
        })
    }

    /// The render settings these arguments ask for.
    pub fn settings(&self) -> RenderSettings {
        let (d, scene) = (RenderSettings::default(), &self.scene_defaults);
        RenderSettings {
            method: self.method,
            global_photons: self.photons.or(scene.photons).unwrap_or(d.global_photons),
            caustic_photons: self
                .caustic_photons
                .or(scene.caustic_photons)
                .unwrap_or(d.caustic_photons),
            max_volume_photons: self.max_volume_photons,
            tile_samples: self.tile_samples,
            k_global: self.k.or(scene.k).unwrap_or(d.k_global),
            k_caustic: self.k_caustic.or(scene.k_caustic).unwrap_or(d.k_caustic),
            max_radius: self.max_radius.or(scene.max_radius).unwrap_or(d.max_radius),
            gather_rays: self.gather_rays,
            irradiance_stride: self.precompute_every,
            spp: self.spp,
            shadow_rays: self.shadow_rays,
            glossy_specular_roughness: self.glossy_specular_roughness,
            max_depth: self.max_depth,
            seed: self.seed,
            filter: self.filter,
            caustic_estimate: self.caustic_estimate,
            global_estimate: self.global_estimate,
            interaction: self.interaction,
            show: self.show,
            aov: self.aov,
            spectral_everywhere: self.spectral_everywhere,
            translucency: self.translucency,
            dipole_thickness: self.dipole_thickness,
            wavelengths: self.wavelength.map_or(
                crate::util::spectral::WavelengthSampling::Visible,
                crate::util::spectral::WavelengthSampling::Fixed,
            ),
            progressive: self
                .progressive
                .then_some(crate::progressive::schedule::Progressive {
                    // Under a time budget the budget decides how many passes run.
                    passes: if self.time_budget.is_some() {
                        crate::progressive::schedule::UNBOUNDED_PASSES
                    } else {
                        self.passes
                    },
                    only: self.only,
                    time_budget: self.time_budget,
                    alpha: self.alpha,
                    alpha_volume: self.alpha_volume,
                }),
            crop: self.crop,
            load: crate::scene::loader::LoadOptions {
                light_units: self.light_units,
                camera: self.camera.clone(),
                size: match (self.resolution, self.width) {
                    (Some((width, height)), _) => Some(ImageSize::Exact { width, height }),
                    (None, Some(w)) => Some(ImageSize::Width(w)),
                    (None, None) => None,
                },
                environment: {
                    use crate::scene::loader::options::{EnvironmentSource, EnvironmentSpec};
                    let source = match (&self.env, self.env_color) {
                        (Some(path), _) => Some(EnvironmentSource::File(path.clone())),
                        (None, Some(c)) => Some(EnvironmentSource::Colour(c)),
                        (None, None) => None,
                    };
                    source.map(|source| EnvironmentSpec {
                        source,
                        strength: self.env_strength,
                        rotation_degrees: self.env_rotation,
                        visible: self.env_visible == "on",
                    })
                },
            },
            ..RenderSettings::default()
        }
    }
}

/// `R,G,B`, three finite non-negative numbers.
fn parse_colour(s: &str) -> std::result::Result<[f32; 3], String> {
    let bad = || format!("{s}: expected R,G,B, e.g. 0.5,0.6,1.0 (non-negative)");
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse().map_err(|_| bad()))
        .collect::<std::result::Result<_, _>>()?;
    match v[..] {
        [r, g, b] if [r, g, b].iter().all(|c| c.is_finite() && *c >= 0.0) => Ok([r, g, b]),
        _ => Err(bad()),
    }
}

/// `W`x`H`, two positive pixel counts.
fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
    let bad = || format!("{s}: expected WxH, e.g. 384x216");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok((w, h))
}

/// The version of the reports' form: 2 writes named lists as objects keyed by name
/// (`docs/report.schema.json` describes it; 1 wrote arrays of pairs).
pub const REPORT_SCHEMA: u32 = 2;

/// Who wrote a report, when, and from what command: the head of every report.
#[derive(Serialize, Clone, Debug)]
pub struct Provenance {
    /// [`REPORT_SCHEMA`].
    pub schema: u32,
    /// "render" (a render or a part of one) or "merge".
    pub kind: &'static str,
    /// photonmap's version (Cargo.toml's).
    pub version: &'static str,
    /// The git revision the binary was built from (null outside a git checkout).
    pub git_revision: Option<&'static str>,
    /// The command line, as given.
    pub command_line: Vec<String>,
    /// When the report was written, RFC 3339, UTC.
    pub date: String,
    /// The machine's host name, if it has one.
    pub host: Option<String>,
}

/// `words` as one POSIX shell line: a word of anything but letters, digits and `_./=:,+-@%`
/// single-quoted, so the line pastes back into a shell as the same words.
fn shell_words(words: &[String]) -> String {
    let plain = |w: &str| {
        !w.is_empty()
            && w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_./=:,+-@%".contains(c))
    };
    words
        .iter()
        .map(|w| {
            if plain(w) {
                w.clone()
            } else {
                crate::app::farm::quote(w)
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

impl Provenance {
    /// Its part of an EXR header: `version`, `commandLine` and `gitRevision`.
    fn exr_text(&self) -> Vec<(String, String)> {
        let mut text = vec![
            ("version".to_string(), self.version.to_string()),
            ("commandLine".to_string(), shell_words(&self.command_line)),
        ];
        if let Some(r) = self.git_revision {
            text.push(("gitRevision".to_string(), r.to_string()));
        }
        text
    }

    /// The head of a report of `kind`, written now by this process.
    pub fn now(kind: &'static str) -> Self {
        let host = crate::util::report::host_name();
        Self {
            schema: REPORT_SCHEMA,
            kind,
            version: env!("CARGO_PKG_VERSION"),
            git_revision: option_env!("PHOTONMAP_GIT_REVISION"),
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
            host,
        }
    }
}

/// The `--report` JSON (its form: `docs/report.schema.json`).
#[derive(Serialize)]
pub struct Report {
    /// Who wrote it, when, from what command.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// Scene file, or "embedded:cornell-box".
    pub scene: String,
    /// Wall time of every stage: `{name: {"seconds": s}}`.
    #[serde(serialize_with = "crate::util::report::keyed::seconds")]
    pub stages: Vec<(String, f64)>,
    /// Wall time of the whole render including loading, s.
    pub total_seconds: f64,
    /// Counters of the photon passes and the effects that ran.
    pub stats: RenderStats,
    /// Each balanced map: `{name: {"photons": n, "bytes": n}}`.
    #[serde(serialize_with = "crate::util::report::keyed::maps")]
    pub maps: Vec<(String, usize, usize)>,
    /// Knobs used (the seed among them).
    pub settings: RenderSettings,
    /// Worker threads.
    pub threads: usize,
    /// Image size (a crop's window's).
    pub width: u32,
    /// Image size (a crop's window's).
    pub height: u32,
    /// A region render's window of the frame (`--crop`), else null.
    pub crop: Option<crate::render::window::PixelWindow>,
    /// Mean radiance of the image, W/(m² sr), RGB.
    pub mean_radiance: [f32; 3],
    /// What `--time-budget` chose, and why.
    pub budget: Option<crate::app::budget::BudgetPlan>,
    /// `--method path`: camera samples per pixel per second of the path-tracing stage.
    pub spp_per_second: Option<f64>,
    /// World position of the render-space origin (the camera), m.
    pub render_origin: [f64; 3],
    /// Camera samples dropped for a non-finite channel.
    pub non_finite_samples: u64,
    /// A progressive render's passes: each one's time and radii.
    pub progressive: Option<crate::progressive::schedule::ProgressiveReport>,
    /// What the scene file asks for that is not rendered (textures, roughness, …).
    pub scene_notes: Vec<String>,
    /// How the scene file was read: its lamps' units, every camera, the image's frame
    /// (absent for scenes built in Rust).
    pub scene_file: Option<crate::scene::loader::LoadedScene>,
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(mut args) => {
            if let Some(name) = args.scene_name.take() {
                let entry = crate::scenes::find(&name).ok_or_else(|| {
                    let names: Vec<&str> = crate::scenes::registry().iter().map(|e| e.name).collect();
                    Error::Settings(format!(
                        "--scene {name}: no such scene (photonmap scenes lists {})",
                        names.join(", ")
                    ))
                })?;
                args.scene = entry.path();
            }
            if let Some(path) = &args.scene {
                args.scene_defaults = crate::scene::loader::scene_defaults(path);
            }
            render(&args)
        }
        Command::Sweep(args) => crate::app::sweep::sweep(&args),
        Command::Merge(args) => merge(&args),
        Command::Farm(FarmCommand::Slurm(args)) => crate::app::farm::slurm(&args),
        Command::Farm(FarmCommand::Calibrate(args)) => crate::app::farm::calibrate(&args),
        Command::Farm(FarmCommand::Status { dir }) => {
            print!("{}", crate::app::farm::status(&dir)?);
            Ok(())
        }
        Command::Export(args) => {
            let entry = crate::scenes::find(&args.scene)
                .filter(|e| e.build.is_some())
                .ok_or_else(|| {
                    Error::Settings(format!("--scene {}: no scene with a Rust builder", args.scene))
                })?;
            let mut world = bevy_ecs::world::World::new();
            (entry.build.expect("filtered"))(&mut world);
            crate::scene::export::write_gltf(&mut world, &args.output, &entry.defaults)
        }
        Command::Scenes => {
            for e in crate::scenes::registry() {
                let source = e
                    .path()
                    .map_or("embedded (Rust builder)".to_string(), |p| p.display().to_string());
                println!("{:<16} {}\n{:<16} {source}", e.name, e.about, "");
            }
            Ok(())
        }
    }
}

/// The scene a render names in its report and EXR header: its file, or
/// "embedded:cornell-box".
fn scene_name(args: &RenderArgs) -> String {
    args.scene
        .as_ref()
        .map_or("embedded:cornell-box".to_string(), |p| p.display().to_string())
}

/// The text attributes of a render's EXR header: how it was made.
fn exr_attributes(args: &RenderArgs, settings: &RenderSettings) -> Vec<(String, String)> {
    let mut a = Provenance::now("render").exr_text();
    a.extend([
        ("scene".to_string(), scene_name(args)),
        ("seed".to_string(), settings.seed.to_string()),
        ("method".to_string(), settings.method.name().to_string()),
        ("spp".to_string(), settings.spp.to_string()),
    ]);
    // Under a time budget the passes are known once rendered: the write stage adds them.
    if let Some(prog) = settings
        .progressive
        .as_ref()
        .filter(|_| args.time_budget.is_none())
    {
        let passes = match prog.only {
            Some((i, j)) => format!("{i}..{j} of {}", prog.passes),
            None => prog.passes.to_string(),
        };
        a.push(("passes".to_string(), passes));
    }
    if let Some(b) = args.time_budget {
        a.push(("timeBudgetSeconds".to_string(), b.to_string()));
    }
    if let Some(w) = settings.crop {
        a.push(("crop".to_string(), w.to_arg()));
    }
    a
}

/// `photonmap render`.
pub fn render(args: &RenderArgs) -> Result<()> {
    let start = Instant::now();
    let mut settings = args.settings();
    settings.validate()?;
    if let Some(expected) = &args.scene_hash {
        let actual = crate::progressive::part::scene_hash(args.scene.as_deref())?;
        if actual != *expected {
            return Err(Error::Scene {
                path: args.scene.clone().unwrap_or_default(),
                reason: format!(
                    "its files hash to {actual}, not the {expected} asked for (--scene-hash): the scene changed since the farm copied it"
                ),
            });
        }
    }
    let overrides = EffectOverrides {
        force: args.force_effect.clone(),
        disable: args.disable_effect.clone(),
    };
    if let (true, Some(path)) = (args.strict, args.scene.as_deref()) {
        let notes =
            crate::scene::loader::load_gltf_with(path, &mut bevy_ecs::world::World::new(), &settings.load)?
                .notes;
        if !notes.is_empty() {
            return Err(Error::Scene {
                path: path.to_path_buf(),
                reason: format!("--strict: not rendered: {}", notes.join("; ")),
            });
        }
    }
    if let Some(seconds) = args.time_budget
        && !(seconds.is_finite() && seconds > 0.0)
    {
        return Err(Error::Settings(format!(
            "--time-budget {seconds}: must be a positive number of seconds"
        )));
    }
    // With --progressive the budget bounds the passes of the knobs given
    // (`Progressive::time_budget`); else the planner sizes progressive passes (the
    // default) or, with --single-pass or the oracle, one pass.
    let budget = match args.time_budget.filter(|_| !args.progressive) {
        Some(seconds) => {
            let model = match &args.sweep_data {
                Some(csv) => crate::app::budget::ErrorModel::from_sweep_csv(csv)?,
                None => crate::app::budget::ErrorModel::default(),
            };
            let plan = if args.single_pass || settings.method == Method::Path {
                crate::app::budget::plan(
                    args.scene.as_deref(),
                    &settings,
                    seconds,
                    model,
                    &overrides,
                    args.worker_threads(),
                )?
            } else {
                crate::app::budget::plan_progressive(
                    args.scene.as_deref(),
                    &settings,
                    seconds,
                    &overrides,
                    args.worker_threads(),
                )?
            };
            if !args.quiet {
                let s = &plan.settings;
                let passes = match &s.progressive {
                    Some(_) => "progressive passes of ",
                    None => "",
                };
                eprintln!(
                    "time budget {seconds} s: {passes}{} + {} photons, {} gather rays, {} spp (predicted {:.1} s after {:.1} s of calibration, relMSE {:.2e})",
                    s.global_photons,
                    s.caustic_photons,
                    s.gather_rays,
                    s.spp,
                    plan.predicted_seconds,
                    plan.calibration_seconds,
                    plan.predicted_relmse
                );
            }
            settings = plan.settings.clone();
            Some(plan)
        }
        None => None,
    };
    for p in std::iter::once(&args.output)
        .chain(args.png.as_ref())
        .chain(args.report.as_ref())
    {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(d) = dir.filter(|d| !d.is_dir()) {
            return Err(Error::output(
                p,
                format!(
                    "folder {} does not exist: create it or write elsewhere",
                    d.display()
                ),
            ));
        }
    }
    let png = args
        .png
        .clone()
        .unwrap_or_else(|| args.output.with_extension("png"));
    let world = render_scene(
        args.scene.as_deref(),
        &settings,
        overrides,
        OutputPaths {
            exr: Some(args.output.clone()),
            png: Some(png.clone()),
            view: args.view.view(),
            resume: args.resume,
            exr_attributes: exr_attributes(args, &settings),
        },
        Progress { enabled: !args.quiet },
        args.worker_threads(),
    )?;
    let total = start.elapsed().as_secs_f64();

    let film = world.resource::<Film>();
    let times = world.resource::<StageTimes>();
    let mut maps = Vec::new();
    if let Some(m) = world.get_resource::<PhotonMap<Global>>() {
        maps.push(("global".to_string(), m.len(), m.bytes()));
    }
    if let Some(m) = world.get_resource::<PhotonMap<Caustic>>() {
        maps.push(("caustic".to_string(), m.len(), m.bytes()));
    }
    if let Some(m) = world.get_resource::<PhotonMap<Volume>>() {
        maps.push(("volume".to_string(), m.len(), m.bytes()));
    }
    let mean = film.mean();
    // Samples a pixel per second of the oracle's render stage (every pass's samples).
    let passes = world
        .get_resource::<crate::progressive::schedule::ProgressiveReport>()
        .map_or(1, |r| r.passes.len().max(1));
    let spp_per_second = Some(crate::pipeline::schedule::render_seconds(times))
        .filter(|t| settings.method == Method::Path && *t > 0.0)
        .map(|t| (settings.spp as usize * passes) as f64 / t);
    let non_finite_samples = world.resource::<RenderStats>().non_finite_samples;
    let report = Report {
        provenance: Provenance::now("render"),
        scene: scene_name(args),
        stages: times.stages.clone(),
        total_seconds: total,
        stats: world.resource::<RenderStats>().clone(),
        maps,
        crop: settings.crop,
        settings,
        threads: args
            .worker_threads()
            .filter(|&t| t > 0)
            .unwrap_or_else(rayon::current_num_threads),
        width: film.width,
        height: film.height,
        mean_radiance: mean.to_array(),
        budget,
        spp_per_second,
        render_origin: world
            .get_resource::<crate::scene::components::RenderOrigin>()
            .map_or([0.0; 3], |o| o.0.to_array()),
        non_finite_samples,
        progressive: world
            .get_resource::<crate::progressive::schedule::ProgressiveReport>()
            .cloned(),
        scene_notes: world
            .get_resource::<crate::scene::loader::SceneNotes>()
            .map_or_else(Vec::new, |n| n.0.clone()),
        scene_file: world.get_resource::<crate::scene::loader::LoadedScene>().cloned(),
    };
    if !args.quiet {
        for (name, secs) in &report.stages {
            eprintln!("{name:>24} {secs:8.3} s");
        }
        for (name, n, bytes) in &report.maps {
            let per = *bytes as f64 / (*n).max(1) as f64;
            eprintln!(
                "{:>24} {n} photons, {bytes} B ({per:.2} B a photon)",
                format!("{name} map")
            );
        }
        for (name, why) in &report.stats.effects {
            eprintln!("{name:>24} {why}");
        }
        let g = report.stats.glossy;
        if g != crate::util::report::GlossyWork::default() {
            eprintln!(
                "{:>24} {} camera-path vertices, {} gather-ray bounces, {} photon bounces went on through glossy lobes",
                "glossy paths", g.camera_vertices, g.gather_bounces, g.photon_bounces
            );
        }
        if let Some(rate) = report.spp_per_second {
            eprintln!(
                "{:>24} {rate:.2} spp/s ({} spp)",
                "path tracing",
                report.settings.spp as usize * passes
            );
        }
        if let Some(f) = &report.scene_file {
            if f.lights > 0 {
                let units = match f.light_units {
                    crate::scene::loader::LightUnits::Photometric => "candela and lux / 683 lm/W",
                    crate::scene::loader::LightUnits::Radiometric => "W/sr and W/m²",
                };
                eprintln!("{:>24} {units} ({})", "lamps read in", f.light_units_from);
            }
            for c in &f.cameras {
                let mark = if c.chosen { " (rendered)" } else { "" };
                eprintln!(
                    "{:>24} {}: {} ({}){mark}",
                    "camera", c.index, c.name, c.projection
                );
            }
            let fov = f
                .frame
                .horizontal_fov_degrees
                .map_or(String::new(), |d| format!(", horizontal field {d:.2}°"));
            eprintln!(
                "{:>24} {}x{} ({}){fov}",
                "frame", f.frame.width, f.frame.height, f.frame.size_from
            );
            if let Some(note) = &f.frame.note {
                eprintln!("{:>24} {note}", "frame");
            }
            for d in &f.decisions {
                eprintln!("{:>24} {d}", "read as");
            }
        }
        eprintln!(
            "{:>24} {total:8.3} s -> {} and {}",
            "total",
            args.output.display(),
            png.display()
        );
    }
    // Warnings, with or without --quiet.
    for n in &report.scene_notes {
        eprintln!("{:>24} {n}", "not rendered");
    }
    if report.non_finite_samples > 0 {
        eprintln!(
            "{:>24} {} samples dropped for a NaN, infinite or negative value",
            "warning", report.non_finite_samples
        );
    }
    for (map, n) in report.stats.non_finite_photons.iter().filter(|(_, n)| *n > 0) {
        eprintln!(
            "{:>24} {n} {map} photons ended for a NaN, infinite or negative power",
            "warning"
        );
    }
    if let Some(v) = &report.stats.first_invalid {
        eprintln!("{:>24} first: {} {:?}, {:?}", "warning", v.kind, v.at, v.value);
        for step in &v.path {
            eprintln!("{:>24}   {step}", "");
        }
    }
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).map_err(|e| Error::output(path, e))?;
        std::fs::write(path, json).map_err(|e| Error::output(path, e))?;
    }
    Ok(())
}
