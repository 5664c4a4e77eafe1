//! `photonmap sweep`: what accuracy costs in time. Renders variations of the knobs (one at
//! a time around the defaults, or every combination with `--grid`), scores each against a
//! reference EXR, and writes `DIR/sweep.csv` (one row per render: knobs, seconds per stage,
//! total seconds, relMSE, RMSE, luminance ratio) and `DIR/sweep.png` (relMSE against
//! seconds, log-log, one curve per swept knob, the Pareto front marked); for the knobs
//! `passes` and `time-budget`, also `DIR/rate-KNOB.png`: relMSE minus the reference's noise
//! floor against seconds, log-log, with the fitted line and its slope.

use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;

use crate::pipeline::driver::render_scene;
use crate::pipeline::settings::{Method, RenderSettings};
use crate::render::film::{Film, OutputPaths};
use crate::scene::effects::EffectOverrides;
use crate::util::error::{Error, Result};
use crate::util::report::{Progress, StageTimes};

/// Arguments of `photonmap sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct SweepArgs {
    /// glTF scene to render.
    pub scene: PathBuf,
    /// Ground-truth EXR of the same size.
    #[arg(long = "ref")]
    pub reference: PathBuf,
    /// A knob and its values, e.g. `photons=1e4,1e5,1e6` (repeatable). Knobs: photons,
    /// caustic-photons, k, k-caustic, gather-rays, spp, max-radius, precompute-every,
    /// march-steps, shadow-rays, passes (progressive), time-budget (seconds, planned as
    /// `render --time-budget` plans them). Without any: photons, k, gather-rays and spp.
    #[arg(long = "param", value_name = "NAME=V1,V2,...")]
    pub params: Vec<String>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Every combination instead of one knob at a time around the defaults.
    #[arg(long)]
    pub grid: bool,
    /// Methods to sweep, e.g. `photon,path`: each renders the whole plan, so the plot
    /// compares photon mapping and the path-tracing oracle at equal time (the oracle only
    /// reads spp; sweep it with `--param spp=...`).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "photon")]
    pub method: Vec<Method>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No per-render lines.
    #[arg(short, long)]
    pub quiet: bool,
}

/// One knob and the values to try.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// CLI name of the knob.
    pub name: String,
    /// Values, in the order given.
    pub values: Vec<f64>,
}

/// Parses `name=v1,v2,...`.
pub fn parse_param(s: &str) -> Result<Param> {
    let (name, values) = s
        .split_once('=')
        .ok_or_else(|| Error::Settings(format!("--param {s}: expected NAME=V1,V2")))?;
    let values = values
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|e| Error::Settings(format!("--param {s}: {v}: {e}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let p = Param {
        name: name.trim().to_string(),
        values,
    };
    apply(&mut RenderSettings::default(), &p.name, p.values[0])?;
    Ok(p)
}

/// Sets knob `name` of `settings` to `v`.
pub fn apply(settings: &mut RenderSettings, name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::Settings(format!(
            "{name} = {v}: must be a non-negative number"
        )));
    }
    let u = v.round() as u32;
    match name {
        "photons" => settings.global_photons = u,
        "caustic-photons" => settings.caustic_photons = u,
        "k" => settings.k_global = u,
        "k-caustic" => settings.k_caustic = u,
        "gather-rays" => settings.gather_rays = u,
        "spp" => settings.spp = u,
        "max-radius" => settings.max_radius = v as f32,
        "precompute-every" => settings.irradiance_stride = u,
        "march-steps" => settings.march_steps = u,
        "shadow-rays" => settings.shadow_rays = u,
        // Progressive passes (each with the base settings' photons and spp).
        "passes" => {
            let p = settings.progressive.get_or_insert_with(Default::default);
            p.passes = u.max(1);
        }
        // A time budget, planned as `photonmap render --time-budget` plans it.
        "time-budget" => {
            let p = settings.progressive.get_or_insert_with(Default::default);
            p.time_budget = Some(v.max(1e-3));
        }
        _ => return Err(Error::Settings(format!("unknown sweep knob '{name}'"))),
    }
    Ok(())
}

/// One render of the sweep.
#[derive(Clone, Debug)]
pub struct SweepRow {
    /// The knob this row varies ("grid" for a combination).
    pub param: String,
    /// The knobs of this render.
    pub settings: RenderSettings,
    /// Wall time of every stage, then of the render stage's parts (`gather.*`), s.
    pub stages: Vec<(String, f64)>,
    /// Wall time of the whole render, s.
    pub total: f64,
    /// relMSE against the reference.
    pub relmse: f64,
    /// RMSE against the reference.
    pub rmse: f64,
    /// Mean luminance over the reference's: a bias indicator.
    pub lum_ratio: f64,
}

/// The settings of every render: one knob at a time, or the full grid.
pub fn plan(params: &[Param], grid: bool) -> Result<Vec<(String, RenderSettings)>> {
    let mut out = Vec::new();
    if grid {
        let mut combos = vec![RenderSettings::default()];
        for p in params {
            let mut next = Vec::new();
            for s in &combos {
                for &v in &p.values {
                    let mut s = s.clone();
                    apply(&mut s, &p.name, v)?;
                    next.push(s);
                }
            }
            combos = next;
        }
        out.extend(combos.into_iter().map(|s| ("grid".to_string(), s)));
    } else {
        for p in params {
            for &v in &p.values {
                let mut s = RenderSettings::default();
                apply(&mut s, &p.name, v)?;
                out.push((p.name.clone(), s));
            }
        }
    }
    Ok(out)
}

/// Runs `photonmap sweep`.
pub fn sweep(args: &SweepArgs) -> Result<()> {
    let params: Vec<Param> = if args.params.is_empty() {
        [
            "photons=5e4,2e5,8e5",
            "k=20,50,100",
            "gather-rays=4,16,64",
            "spp=8,32,128",
        ]
        .iter()
        .map(|s| parse_param(s))
        .collect::<Result<_>>()?
    } else {
        args.params
            .iter()
            .map(|s| parse_param(s))
            .collect::<Result<_>>()?
    };
    let reference = Film::read_exr(&args.reference)?;
    std::fs::create_dir_all(&args.output).map_err(|e| Error::output(&args.output, e))?;
    let mut runs = Vec::new();
    for &method in &args.method {
        for (param, settings) in plan(&params, args.grid)? {
            // Knobs the oracle does not read give it nothing to sweep.
            if method == Method::Path && !matches!(param.as_str(), "spp" | "grid") {
                continue;
            }
            let param = match method {
                Method::Photon => param,
                Method::Path => format!("path:{param}"),
            };
            runs.push((param, RenderSettings { method, ..settings }));
        }
    }
    let mut rows = Vec::new();
    for (i, (param, mut settings)) in runs.into_iter().enumerate() {
        let start = Instant::now();
        if param == "time-budget" {
            let budget = settings
                .progressive
                .as_ref()
                .and_then(|p| p.time_budget)
                .unwrap_or(1.0);
            let base = RenderSettings {
                progressive: None,
                ..settings.clone()
            };
            settings = crate::app::budget::plan_progressive(
                Some(&args.scene),
                &base,
                budget,
                &EffectOverrides::default(),
                args.threads,
            )?
            .settings;
        }
        let world = render_scene(
            Some(&args.scene),
            &settings,
            EffectOverrides::default(),
            OutputPaths::default(),
            Progress { enabled: false },
            args.threads,
        )?;
        let total = start.elapsed().as_secs_f64();
        // A budget's row records the passes it rendered.
        if let (Some(p), Some(r)) = (
            settings.progressive.as_mut(),
            world.get_resource::<crate::progressive::schedule::ProgressiveReport>(),
        ) {
            p.passes = r.passes.len() as u32;
        }
        let film = world.resource::<Film>();
        let (relmse, rmse) = film.error_against(&reference).ok_or_else(|| {
            Error::Settings(format!(
                "render is {}x{} but {} is {}x{}",
                film.width,
                film.height,
                args.reference.display(),
                reference.width,
                reference.height
            ))
        })?;
        let lum = |f: &Film| crate::util::math::luminance(f.mean()) as f64;
        let row = SweepRow {
            param,
            stages: {
                // Every stage, and the render stage (set `Render`) as `render_stage`.
                let times = world.resource::<StageTimes>();
                let render = (
                    "render_stage".to_string(),
                    crate::pipeline::schedule::render_seconds(times),
                );
                times.stages.iter().cloned().chain([render]).collect()
            },
            settings,
            total,
            relmse,
            rmse,
            lum_ratio: lum(film) / lum(&reference).max(1e-30),
        };
        if !args.quiet {
            eprintln!(
                "[{}] {} = {}: {:.2} s, relMSE {:.5}",
                i + 1,
                row.param,
                knob_value(&row),
                row.total,
                row.relmse
            );
        }
        rows.push(row);
        write_csv(&args.output.join("sweep.csv"), &rows)?;
    }
    // The rate the error falls at over progressive passes, above the reference's own
    // noise floor (`relmse_ref_estimate` in the reference's JSON, if there is one).
    let floor = std::fs::read_to_string(args.reference.with_extension("json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["relmse_ref_estimate"].as_f64())
        .unwrap_or(0.0);
    let png = args.output.join("sweep.png");
    plot(&png, &rows, &args.scene.display().to_string())?;
    if !args.quiet {
        eprintln!(
            "wrote {} and {}",
            args.output.join("sweep.csv").display(),
            png.display()
        );
    }
    for knob in ["passes", "time-budget"] {
        let rate: Vec<&SweepRow> = rows.iter().filter(|r| r.param == knob).collect();
        if let Some((slope, _)) = fitted_line(&rate, floor) {
            let png = args.output.join(format!("rate-{knob}.png"));
            plot_rate(&png, &rate, floor, &args.scene.display().to_string(), knob)?;
            eprintln!(
                "{knob}: log-log slope of (relMSE - {floor:.1e}) against seconds: {slope:.3} over {} renders; wrote {}",
                rate.len(),
                png.display()
            );
        }
    }
    Ok(())
}

/// Draws relMSE − `floor` against seconds (log-log) for `rows` (one knob's renders), with
/// the least-squares line through them and its slope in the caption.
pub fn plot_rate(path: &Path, rows: &[&SweepRow], floor: f64, title: &str, knob: &str) -> Result<()> {
    let Some((slope, intercept)) = fitted_line(rows, floor) else {
        return Ok(());
    };
    let err = |e: &dyn std::fmt::Display| Error::output(path, e.to_string());
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.relmse > floor && r.total > 0.0)
        .map(|r| (r.total, r.relmse - floor))
        .collect();
    let (t0, t1) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (e0, e1) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let line = |t: f64| (intercept + slope * t.ln()).exp();
    draw_png(path, |root| {
        let name = Path::new(title)
            .file_stem()
            .map_or(title.to_string(), |s| s.to_string_lossy().to_string());
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{name}: error above the reference's floor ({floor:.1e}), slope {slope:.2}"),
                ("sans-serif", 24),
            )
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(
                // Ticks at the renders' own times: a log axis over less than a decade
                // would otherwise label only its powers of ten.
                (t0 * 0.8..t1 * 1.25)
                    .log_scale()
                    .with_key_points(pts.iter().map(|p| p.0).collect()),
                (e0.min(line(t1)) * 0.8..e1.max(line(t0)) * 1.25).log_scale(),
            )
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(format!("seconds (wall, whole render), by {knob}"))
            .y_desc("relMSE − reference floor")
            .x_labels(10)
            .y_labels(10)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .draw()
            .map_err(|e| err(&e))?;
        let color = Palette99::pick(0).to_rgba();
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))
            .map_err(|e| err(&e))?
            .label(format!("renders ({knob})"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        let fit: Vec<(f64, f64)> = (0..=32)
            .map(|j| {
                let t = t0 * (t1 / t0).powf(j as f64 / 32.0);
                (t, line(t))
            })
            .collect();
        chart
            .draw_series(LineSeries::new(fit, BLACK.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(format!("least-squares fit: slope {slope:.3}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        draw_legend(&mut chart, path)
    })
}

/// Least-squares line log(relMSE − `floor`) = intercept + slope · log(seconds) over `rows`
/// (at least two, each above the floor): (slope, intercept).
pub fn fitted_line(rows: &[&SweepRow], floor: f64) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.relmse > floor && r.total > 0.0)
        .map(|r| (r.total.ln(), (r.relmse - floor).ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| {
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
        (slope, my - slope * mx)
    })
}

/// The value of the knob a row varies, for labels.
fn knob_value(row: &SweepRow) -> String {
    let s = &row.settings;
    match row.param.as_str() {
        "photons" => s.global_photons.to_string(),
        "caustic-photons" => s.caustic_photons.to_string(),
        "k" => s.k_global.to_string(),
        "k-caustic" => s.k_caustic.to_string(),
        "gather-rays" => s.gather_rays.to_string(),
        "spp" | "path:spp" => s.spp.to_string(),
        "max-radius" => s.max_radius.to_string(),
        "precompute-every" => s.irradiance_stride.to_string(),
        "march-steps" => s.march_steps.to_string(),
        "shadow-rays" => s.shadow_rays.to_string(),
        "passes" => s.progressive.as_ref().map_or(1, |p| p.passes).to_string(),
        "time-budget" => s
            .progressive
            .as_ref()
            .and_then(|p| p.time_budget)
            .map_or("-".into(), |b| format!("{b:.0}")),
        _ => "combination".to_string(),
    }
}

/// Writes the CSV (rewritten after every render, so an interrupted sweep keeps its rows).
pub fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<()> {
    let mut stage_names: Vec<String> = Vec::new();
    for r in rows {
        for (n, _) in &r.stages {
            if !stage_names.contains(n) {
                stage_names.push(n.clone());
            }
        }
    }
    let mut out = String::from(
        "param,method,photons,caustic_photons,k,k_caustic,gather_rays,spp,max_radius,precompute_every,passes",
    );
    for n in &stage_names {
        // A stage's name may hold ", " (`trace_photon_bounces<Global, MaxPower>`).
        out.push_str(&format!(",{}_s", n.replace(", ", ";")));
    }
    out.push_str(",total_s,relmse,rmse,lum_ratio\n");
    for r in rows {
        let s = &r.settings;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.param,
            s.method.name(),
            s.global_photons,
            s.caustic_photons,
            s.k_global,
            s.k_caustic,
            s.gather_rays,
            s.spp,
            s.max_radius,
            s.irradiance_stride,
            s.progressive.as_ref().map_or(1, |p| p.passes)
        ));
        for n in &stage_names {
            let t = r.stages.iter().find(|(m, _)| m == n).map_or(0.0, |(_, t)| *t);
            out.push_str(&format!(",{t:.4}"));
        }
        out.push_str(&format!(
            ",{:.4},{:.6e},{:.6e},{:.5}\n",
            r.total, r.relmse, r.rmse, r.lum_ratio
        ));
    }
    std::fs::write(path, out).map_err(|e| Error::output(path, e))
}

/// Indices of the rows on the Pareto front (no other row is both faster and more accurate),
/// in order of time.
pub fn pareto_front(rows: &[SweepRow]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| rows[a].total.total_cmp(&rows[b].total));
    let mut best = f64::INFINITY;
    order
        .into_iter()
        .filter(|&i| {
            let keep = rows[i].relmse < best;
            best = best.min(rows[i].relmse);
            keep
        })
        .collect()
}

/// Finds a TrueType font for the plot's labels (`PHOTONMAP_FONT`, then common locations).
fn load_font() -> Result<&'static [u8]> {
    let mut candidates: Vec<PathBuf> = std::env::var_os("PHOTONMAP_FONT")
        .map(PathBuf::from)
        .into_iter()
        .collect();
    candidates.extend(
        [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/System/Library/Fonts/Supplemental/Arial.ttf",
            "C:\\Windows\\Fonts\\arial.ttf",
        ]
        .map(PathBuf::from),
    );
    for c in candidates {
        if let Ok(bytes) = std::fs::read(&c) {
            return Ok(Box::leak(bytes.into_boxed_slice()));
        }
    }
    Err(Error::Other(
        "no TrueType font found for the plot labels: set PHOTONMAP_FONT=/path/to/font.ttf".into(),
    ))
}

/// Draws a 900 x 600 PNG at `path` with `draw` (on a white area, the sans-serif font
/// registered), through a temporary file renamed over `path`.
fn draw_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    let font = load_font()?;
    plotters::style::register_font("sans-serif", FontStyle::Normal, font).map_err(|_| {
        Error::Other("the plot's font is not a TrueType font: set PHOTONMAP_FONT=/path/to/font.ttf".into())
    })?;
    let err = |e: &dyn std::fmt::Display| Error::output(path, e.to_string());
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        draw(&root)?;
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::output(path, e))
}

/// The series' legend in the upper right corner of `chart`.
fn draw_legend<'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    path: &Path,
) -> Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| Error::output(path, e.to_string()))
}

/// Draws relMSE against seconds (log-log), one curve per knob, the Pareto front in black.
pub fn plot(path: &Path, rows: &[SweepRow], title: &str) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let err = |e: &dyn std::fmt::Display| Error::output(path, e.to_string());
    let (t0, t1) = rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.total), b.max(r.total))
    });
    let (e0, e1) = rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.relmse), b.max(r.relmse))
    });
    draw_png(path, |root| {
        let name = Path::new(title)
            .file_stem()
            .map_or(title.to_string(), |s| s.to_string_lossy().to_string());
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{name}: error against time"), ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(
                (t0 * 0.8..t1 * 1.25).log_scale(),
                (e0 * 0.8..e1 * 1.25).log_scale(),
            )
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("seconds (wall, whole render)")
            .y_desc("relMSE against the reference")
            .x_labels(10)
            .y_labels(10)
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .draw()
            .map_err(|e| err(&e))?;
        let mut knobs: Vec<&str> = Vec::new();
        for r in rows {
            if !knobs.contains(&r.param.as_str()) {
                knobs.push(&r.param);
            }
        }
        for (c, knob) in knobs.iter().enumerate() {
            let color = Palette99::pick(c).to_rgba();
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.param == *knob)
                .map(|r| (r.total, r.relmse))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(knob.to_string())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| err(&e))?;
        }
        let front: Vec<(f64, f64)> = pareto_front(rows)
            .into_iter()
            .map(|i| (rows[i].total, rows[i].relmse))
            .collect();
        chart
            .draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(1)))
            .map_err(|e| err(&e))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .draw_series(front.iter().map(|&p| Circle::new(p, 7, BLACK.stroke_width(2))))
            .map_err(|e| err(&e))?;
        draw_legend(&mut chart, path)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_and_plan_one_at_a_time_or_as_a_grid() {
        let p = [
            parse_param("photons=1e4,1e5").unwrap(),
            parse_param("spp=4,8,16").unwrap(),
        ];
        assert_eq!(p[0].values, vec![1e4, 1e5]);
        assert_eq!(plan(&p, false).unwrap().len(), 5);
        let grid = plan(&p, true).unwrap();
        assert_eq!(grid.len(), 6);
        assert_eq!((grid[5].1.global_photons, grid[5].1.spp), (100_000, 16));
        assert!(
            parse_param("bogus=1").is_err() && parse_param("spp").is_err() && parse_param("spp=x").is_err()
        );
    }

    #[test]
    fn pareto_front_keeps_only_undominated_rows() {
        let row = |t: f64, e: f64| SweepRow {
            param: "spp".into(),
            settings: RenderSettings::default(),
            stages: vec![],
            total: t,
            relmse: e,
            rmse: 0.0,
            lum_ratio: 1.0,
        };
        let rows = [
            row(1.0, 0.1),
            row(2.0, 0.2),
            row(3.0, 0.05),
            row(4.0, 0.06),
            row(5.0, 0.01),
        ];
        assert_eq!(pareto_front(&rows), vec![0, 2, 4]);
    }

    #[test]
    fn fitted_line_recovers_a_power_law_above_the_floor() {
        let row = |t: f64, e: f64| SweepRow {
            param: "passes".into(),
            settings: RenderSettings::default(),
            stages: vec![],
            total: t,
            relmse: e,
            rmse: 0.0,
            lum_ratio: 1.0,
        };
        let floor = 1e-4;
        let rows: Vec<SweepRow> = [10.0f64, 20.0, 40.0, 80.0]
            .iter()
            .map(|&t| row(t, floor + 0.01 * t.powf(-0.7)))
            .collect();
        let refs: Vec<&SweepRow> = rows.iter().collect();
        let (slope, intercept) = fitted_line(&refs, floor).expect("four rows");
        assert!((slope + 0.7).abs() < 1e-9, "{slope}");
        assert!((intercept - 0.01f64.ln()).abs() < 1e-9, "{intercept}");
        assert!(fitted_line(&refs[..1], floor).is_none());
        // The rate plot draws them (a PNG that the image crate reads back).
        let png = std::env::temp_dir().join(format!("photonmap-rate-{}.png", std::process::id()));
        plot_rate(&png, &refs, floor, "scene.gltf", "passes").expect("plot");
        let img = image::open(&png).expect("a PNG");
        assert_eq!((img.width(), img.height()), (900, 600));
        std::fs::remove_file(&png).ok();
    }
}
