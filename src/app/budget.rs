//! `--time-budget`: pick photon counts, gather rays and samples per pixel so a render fits
//! a wall-clock budget with the lowest predicted error.
//!
//! * **Cost model**, fitted to stage times measured on this machine and scene: two quick
//!   calibration renders at 1/8 resolution (1 spp, with and without final gathering) give
//!   seconds per photon `c_p`, per camera sample `c_s` and per gather ray `c_g`:
//!   `T = c_p N + pixels spp (c_s + c_g g)`.
//! * **Error model** `relMSE = a / spp + b / (spp g) + c / N`, fitted by relative least
//!   squares to a `photonmap sweep` CSV (`--sweep-data`), or the constants fitted to the
//!   project's cornell-diffuse sweep when none is given.
//!
//! The default plan ([`plan_progressive`]) renders progressive passes until the budget is
//! spent, each pass sized by the cost model. The one-pass plan (`--single-pass`, [`plan`])
//! minimises the predicted relMSE over N in {1, 2, 4} x 10^5 and g in {4, 8, 16, 32, 64},
//! with spp as large as the remaining budget allows.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::pipeline::schedule::{photon_pass_seconds, render_seconds, total_seconds};
use crate::pipeline::settings::{Method, RenderSettings};
use crate::render::film::OutputPaths;
use crate::scene::effects::EffectOverrides;
use crate::util::error::{Error, Result};
use crate::util::report::{Progress, StageTimes};

/// relMSE = a / spp + b / (spp g) + c / N.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ErrorModel {
    /// Camera-sample noise coefficient.
    pub a: f64,
    /// Final-gather noise coefficient.
    pub b: f64,
    /// Photon-count coefficient.
    pub c: f64,
}

impl Default for ErrorModel {
    /// Fitted to the cornell-diffuse measurements at 256x256 (spp 64 with 4, 8 and 16
    /// gather rays; photons 5e4 to 8e5).
    fn default() -> Self {
        Self {
            a: 0.019,
            b: 0.126,
            c: 8.7,
        }
    }
}

impl ErrorModel {
    /// No model: the plans that predict no error (the oracle's, progressive passes').
    pub const NONE: ErrorModel = ErrorModel {
        a: 0.0,
        b: 0.0,
        c: 0.0,
    };

    /// Predicted relMSE.
    pub fn predict(&self, spp: f64, gather: f64, photons: f64) -> f64 {
        self.a / spp + self.b / (spp * gather.max(1.0)) + self.c / photons.max(1.0)
    }

    /// Relative least-squares fit to rows (spp, gather rays, global photons, relMSE); the
    /// coefficients are clamped to be non-negative.
    pub fn fit(rows: &[(f64, f64, f64, f64)]) -> Option<Self> {
        let mut ata = [[0.0f64; 3]; 3];
        let mut atb = [0.0f64; 3];
        for &(spp, g, n, e) in rows {
            if e <= 0.0 {
                continue;
            }
            let f = [1.0 / spp, 1.0 / (spp * g.max(1.0)), 1.0 / n.max(1.0)].map(|x| x / e);
            for i in 0..3 {
                for j in 0..3 {
                    ata[i][j] += f[i] * f[j];
                }
                atb[i] += f[i];
            }
        }
        let x = solve3(ata, atb)?;
        Some(Self {
            a: x[0].max(0.0),
            b: x[1].max(0.0),
            c: x[2].max(0.0),
        })
    }

    /// Fits the model to a `photonmap sweep` CSV.
    pub fn from_sweep_csv(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::scene(path, e.to_string()))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| *h == name)
                .ok_or_else(|| Error::scene(path, format!("no column {name}")))
        };
        let (ispp, ig, ip, ie) = (col("spp")?, col("gather_rays")?, col("photons")?, col("relmse")?);
        // Rows of the path-tracing oracle (a `method` column, from `sweep --method`) do not
        // follow the photon mapper's error model.
        let imethod = col("method").ok();
        let rows: Vec<(f64, f64, f64, f64)> = lines
            .filter_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                if imethod.is_some_and(|i| f.get(i) != Some(&"photon")) {
                    return None;
                }
                let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
                Some((num(ispp)?, num(ig)?, num(ip)?, num(ie)?))
            })
            .collect();
        Self::fit(&rows).ok_or_else(|| Error::scene(path, "too few rows to fit the error model"))
    }
}

/// Gaussian elimination with partial pivoting for a 3x3 system.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for c in 0..3 {
        let p = (c..3).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            let pivot = a[c];
            for (x, p) in a[r].iter_mut().zip(pivot).skip(c) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for c in (0..3).rev() {
        x[c] = (b[c] - (c + 1..3).map(|k| a[c][k] * x[k]).sum::<f64>()) / a[c][c];
    }
    Some(x)
}

/// Measured costs of the scene on this machine.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CostModel {
    /// Seconds per emitted photon (emission, tracing, map builds), both maps together.
    pub per_photon: f64,
    /// Seconds per camera sample without final gathering.
    pub per_sample: f64,
    /// Seconds per final-gather ray.
    pub per_gather_ray: f64,
    /// Seconds that do not scale (BVH, effects, file writing).
    pub fixed: f64,
}

impl CostModel {
    /// Predicted wall time of a render with `pixels` pixels, s.
    pub fn predict(&self, s: &RenderSettings, pixels: f64) -> f64 {
        let photons = (s.global_photons + s.caustic_photons) as f64;
        self.fixed
            + self.per_photon * photons
            + pixels * s.spp as f64 * (self.per_sample + self.per_gather_ray * s.gather_rays as f64)
    }
}

/// The choice made for a budget, for the report.
#[derive(Clone, Debug, Serialize)]
pub struct BudgetPlan {
    /// The budget, s.
    pub budget_seconds: f64,
    /// Time spent calibrating, s (part of the budget).
    pub calibration_seconds: f64,
    /// Measured costs.
    pub cost: CostModel,
    /// Error model used.
    pub error_model: ErrorModel,
    /// Predicted render time of the chosen settings, s.
    pub predicted_seconds: f64,
    /// Predicted relMSE of the chosen settings.
    pub predicted_relmse: f64,
    /// The chosen knobs.
    pub settings: RenderSettings,
}

/// Calibrates on `scene` and plans settings for `budget` seconds, starting from `base`.
pub fn plan(
    scene: Option<&Path>,
    base: &RenderSettings,
    budget: f64,
    model: ErrorModel,
    overrides: &EffectOverrides,
    threads: Option<usize>,
) -> Result<BudgetPlan> {
    if base.method == Method::Path {
        return plan_path(scene, base, budget, overrides, threads);
    }
    let (cost, calibration_seconds, pixels) = calibrate(scene, base, overrides, threads)?;
    let remaining = (budget - calibration_seconds).max(0.0);
    let mut best: Option<(f64, f64, RenderSettings)> = None;
    for n in [100_000u32, 200_000, 400_000] {
        for g in [4u32, 8, 16, 32, 64] {
            let mut s = RenderSettings {
                global_photons: n,
                caustic_photons: n * 5 / 2,
                gather_rays: g,
                spp: 1,
                ..base.clone()
            };
            let per_spp = pixels * (cost.per_sample + cost.per_gather_ray * g as f64);
            let left =
                remaining - cost.fixed - cost.per_photon * (s.global_photons + s.caustic_photons) as f64;
            if left < per_spp {
                continue;
            }
            s.spp = ((left / per_spp).floor() as u32).clamp(1, 4096);
            let e = model.predict(s.spp as f64, g as f64, n as f64);
            if best.as_ref().is_none_or(|b| e < b.0) {
                best = Some((e, cost.predict(&s, pixels), s));
            }
        }
    }
    let (predicted_relmse, predicted_seconds, settings) = best.unwrap_or_else(|| {
        // The budget cannot fit even one sample at the smallest settings: do the minimum.
        let s = RenderSettings {
            global_photons: 100_000,
            caustic_photons: 250_000,
            gather_rays: 4,
            spp: 1,
            ..base.clone()
        };
        (model.predict(1.0, 4.0, 1e5), cost.predict(&s, pixels), s)
    });
    Ok(BudgetPlan {
        budget_seconds: budget,
        calibration_seconds,
        cost,
        error_model: model,
        predicted_seconds,
        predicted_relmse,
        settings,
    })
}

/// Measures the scene's costs on this machine: two renders at 1/8 resolution (1 spp, 16
/// and 0 gather rays) with `base`'s photons. Returns the costs, the seconds the
/// calibration took and the full image's pixel count.
fn calibrate(
    scene: Option<&Path>,
    base: &RenderSettings,
    overrides: &EffectOverrides,
    threads: Option<usize>,
) -> Result<(CostModel, f64, f64)> {
    let start = Instant::now();
    let run = |gather_rays: u32| -> Result<(StageTimes, f64)> {
        let s = RenderSettings {
            spp: 1,
            gather_rays,
            progressive: None,
            ..base.clone()
        };
        let mut world = crate::pipeline::driver::load_scene(scene, &base.load)?;
        let (w, h) = crate::pipeline::driver::camera_size(&mut world);
        crate::pipeline::driver::set_camera_size(&mut world, (w / 8).max(8), (h / 8).max(8));
        let px = ((w / 8).max(8) * (h / 8).max(8)) as f64;
        let world = crate::pipeline::driver::render_world(
            world,
            None,
            &s,
            overrides.clone(),
            OutputPaths::default(),
            Progress::default(),
            threads,
        )?;
        Ok((world.resource::<StageTimes>().clone(), px))
    };
    let (with_gather, px_small) = run(16)?;
    let (without, _) = run(0)?;
    let photons = (base.global_photons + base.caustic_photons).max(1) as f64;
    let render = render_seconds;
    let per_sample = render(&without) / px_small;
    let per_gather_ray = ((render(&with_gather) - render(&without)) / (px_small * 16.0)).max(0.0);
    let per_photon = photon_pass_seconds(&with_gather).min(photon_pass_seconds(&without)) / photons;
    let fixed = total_seconds(&with_gather) - photon_pass_seconds(&with_gather) - render(&with_gather);
    let cost = CostModel {
        per_photon,
        per_sample,
        per_gather_ray,
        fixed: fixed.max(0.0),
    };
    let pixels = {
        let mut world = crate::pipeline::driver::load_scene(scene, &base.load)?;
        let (w, h) = crate::pipeline::driver::camera_size(&mut world);
        (w * h) as f64
    };
    Ok((cost, start.elapsed().as_secs_f64(), pixels))
}

/// Camera samples a pixel per progressive pass under a budget: few, so even a short
/// budget holds many passes (measured on cornell-spheres at 30 to 240 s).
pub const PASS_SPP: u32 = 4;

/// Final-gather rays per camera sample in a progressive pass under a budget: more samples
/// with fewer rays each lowered the error at 60 s against 16 rays (cornell-diffuse
/// 1.65e-4 to 1.48e-4, cornell-fog 9.1e-4 to 8.5e-4, cornell-spheres unchanged at 4.4e-4).
pub const PASS_GATHER_RAYS: u32 = 4;

/// Passes a progressive budget plans for at least: the error falls with the pass count, so
/// a pass larger than 1/8 of the budget is shrunk.
pub const MIN_PASSES: f64 = 8.0;

/// The default plan under `--time-budget`: progressive passes ([`crate::progressive`]),
/// as many as the budget holds. A pass has [`PASS_SPP`] samples a pixel with
/// [`PASS_GATHER_RAYS`] gather rays each and `base`'s photons, unless the calibrated cost
/// model predicts it longer than the budget left after calibration over [`MIN_PASSES`]:
/// then its photons and samples shrink by that factor (samples to at least 1, photons to
/// at least 1/16). The passes stop once the budget left after calibration is spent;
/// settings are fixed before the first, so the passes could as well be split over
/// machines. Nothing is predicted of the error (0).
pub fn plan_progressive(
    scene: Option<&Path>,
    base: &RenderSettings,
    budget: f64,
    overrides: &EffectOverrides,
    threads: Option<usize>,
) -> Result<BudgetPlan> {
    let (cost, calibration_seconds, pixels) = calibrate(scene, base, overrides, threads)?;
    let left = (budget - calibration_seconds).max(0.0);
    let mut s = RenderSettings {
        spp: PASS_SPP,
        gather_rays: PASS_GATHER_RAYS,
        progressive: None,
        ..base.clone()
    };
    let pass = cost.predict(&s, pixels) - cost.fixed;
    let scale = (left / MIN_PASSES / pass.max(1e-9)).min(1.0);
    if scale < 1.0 {
        let shrink = |n: u32| ((n as f64 * scale.max(1.0 / 16.0)).round() as u32).max(1);
        s.global_photons = shrink(s.global_photons);
        s.caustic_photons = shrink(s.caustic_photons);
        s.spp = ((PASS_SPP as f64 * scale).round() as u32).max(1);
    }
    Ok(passes_until_spent(
        s,
        base,
        (budget, calibration_seconds, left),
        cost,
    ))
}

/// The plan of progressive passes of `s` that run until `left` of the `budget` seconds is
/// spent (`calibration` seconds went before), `base`'s other progressive knobs kept: the
/// passes stop within half a pass of it, and nothing is predicted of the error.
fn passes_until_spent(
    mut s: RenderSettings,
    base: &RenderSettings,
    (budget, calibration_seconds, left): (f64, f64, f64),
    cost: CostModel,
) -> BudgetPlan {
    s.progressive = Some(crate::progressive::schedule::Progressive {
        passes: crate::progressive::schedule::UNBOUNDED_PASSES,
        time_budget: Some(left),
        ..base.progressive.clone().unwrap_or_default()
    });
    BudgetPlan {
        budget_seconds: budget,
        calibration_seconds,
        predicted_seconds: calibration_seconds + left,
        cost,
        error_model: ErrorModel::NONE,
        predicted_relmse: 0.0,
        settings: s,
    }
}

/// Oracle passes a budget is split into, about: small passes, so the last one ends near
/// the budget (the passes stop within half a pass of it).
pub const PATH_PASSES: f64 = 64.0;

/// The plan for `--method path`: the oracle's only cost is its samples, so one calibration
/// render at 1/8 resolution (4 spp) sizes a pass of about 1/[`PATH_PASSES`] of the budget
/// left (at least 1 spp), and progressive passes of that many samples, each with its own
/// seed, run until the budget is spent: the clock, not the calibration's prediction,
/// decides when the render ends. Their mean is the image (relMSE falls as 1/spp; no error
/// model is fitted, the prediction is left at 0).
fn plan_path(
    scene: Option<&Path>,
    base: &RenderSettings,
    budget: f64,
    overrides: &EffectOverrides,
    threads: Option<usize>,
) -> Result<BudgetPlan> {
    let start = Instant::now();
    let mut world = crate::pipeline::driver::load_scene(scene, &base.load)?;
    let (w, h) = crate::pipeline::driver::camera_size(&mut world);
    let (sw, sh) = ((w / 8).max(8), (h / 8).max(8));
    crate::pipeline::driver::set_camera_size(&mut world, sw, sh);
    let calib = RenderSettings {
        spp: 4,
        progressive: None,
        ..base.clone()
    };
    let world = crate::pipeline::driver::render_world(
        world,
        None,
        &calib,
        overrides.clone(),
        OutputPaths::default(),
        Progress::default(),
        threads,
    )?;
    let times = world.resource::<StageTimes>();
    let per_sample = render_seconds(times) / (sw * sh * 4) as f64;
    let fixed = (total_seconds(times) - render_seconds(times)).max(0.0);
    let calibration_seconds = start.elapsed().as_secs_f64();
    let pixels = (w * h) as f64;
    // The passes' clock starts before the scene is built: that is inside the budget left.
    let left = (budget - calibration_seconds).max(0.0);
    let pass = left / PATH_PASSES;
    let spp = ((pass / (per_sample * pixels).max(1e-12)).floor() as u32).clamp(1, 1 << 16);
    let cost = CostModel {
        per_photon: 0.0,
        per_sample,
        per_gather_ray: 0.0,
        fixed,
    };
    let s = RenderSettings { spp, ..base.clone() };
    Ok(passes_until_spent(
        s,
        base,
        (budget, calibration_seconds, left),
        cost,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_model_fit_recovers_its_coefficients() {
        let truth = ErrorModel {
            a: 0.02,
            b: 0.1,
            c: 5.0,
        };
        let mut rows = Vec::new();
        for spp in [4.0, 16.0, 64.0] {
            for g in [4.0, 16.0] {
                for n in [5e4, 2e5] {
                    rows.push((spp, g, n, truth.predict(spp, g, n)));
                }
            }
        }
        let fit = ErrorModel::fit(&rows).unwrap();
        assert!((fit.a / truth.a - 1.0).abs() < 1e-6 && (fit.b / truth.b - 1.0).abs() < 1e-6);
        assert!((fit.c / truth.c - 1.0).abs() < 1e-6);
    }

    /// The render stage's cost model, `pixels · spp · (c_s + c_g g)`, against the render
    /// times measured by `photonmap sweep` (`docs/sweeps/*.csv`, 256x256, independent of
    /// this code): fitted to two rows that differ in both knobs (g = 4 at 32 spp, g = 16 at
    /// 128 spp), it must predict every other row that varies only spp or g (64 gather rays,
    /// 8 spp, and the repeated defaults). Bound: the CSVs repeat the default settings in
    /// every parameter group, and those repeats' spread is the timing noise of one row; 3
    /// relative standard deviations of them (about 21% on cornell-diffuse, 36% on
    /// cornell-spheres, whose repeats vary more).
    #[test]
    fn render_cost_is_linear_in_samples_and_gather_rays_as_measured() {
        for scene in ["cornell-diffuse", "cornell-spheres"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("docs/sweeps/{scene}.csv"));
            let text = std::fs::read_to_string(&path).expect("sweep CSV");
            let mut lines = text.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
            let (ip, ik, ig, is, it) = (
                col("photons"),
                col("k"),
                col("gather_rays"),
                col("spp"),
                // The render stage's seconds (`render_image_s` in sweeps before it was
                // split into systems).
                header
                    .iter()
                    .position(|h| *h == "render_stage_s" || *h == "render_image_s")
                    .unwrap(),
            );
            // (photons, k, gather rays, spp, render seconds)
            let rows: Vec<[f64; 5]> = lines
                .map(|l| {
                    let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect();
                    [f[ip], f[ik], f[ig], f[is], f[it]]
                })
                .collect();
            let defaults: Vec<f64> = rows
                .iter()
                .filter(|r| r[..4] == [200_000.0, 50.0, 16.0, 32.0])
                .map(|r| r[4])
                .collect();
            assert!(defaults.len() >= 3, "{scene}: {defaults:?}");
            let mean = defaults.iter().sum::<f64>() / defaults.len() as f64;
            let var = defaults.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (defaults.len() - 1) as f64;
            let tolerance = 3.0 * var.sqrt() / mean;
            let at = |g: f64, spp: f64| rows.iter().find(|r| r[..4] == [200_000.0, 50.0, g, spp]).unwrap()[4];
            let pixels = 256.0 * 256.0;
            // Seconds a camera sample at 4 and at 16 gather rays: c_s + 4 c_g, c_s + 16 c_g.
            let (a, b) = (
                at(4.0, 32.0) / (pixels * 32.0),
                at(16.0, 128.0) / (pixels * 128.0),
            );
            let per_gather_ray = (b - a) / 12.0;
            let cost = CostModel {
                per_photon: 0.0,
                per_sample: a - 4.0 * per_gather_ray,
                per_gather_ray,
                fixed: 0.0,
            };
            let mut checked = 0;
            for r in rows
                .iter()
                .filter(|r| r[..2] == [200_000.0, 50.0] && r[2..4] != [4.0, 32.0] && r[2..4] != [16.0, 128.0])
            {
                let s = RenderSettings {
                    gather_rays: r[2] as u32,
                    spp: r[3] as u32,
                    global_photons: 0,
                    caustic_photons: 0,
                    ..Default::default()
                };
                let predicted = cost.predict(&s, pixels);
                let rel = predicted / r[4] - 1.0;
                assert!(
                    rel.abs() < tolerance,
                    "{scene}, g {} spp {}: predicted {predicted:.2} s, measured {:.2} s ({:+.0}%, noise bound {:.0}%)",
                    r[2],
                    r[3],
                    r[4],
                    rel * 100.0,
                    tolerance * 100.0
                );
                checked += 1;
            }
            assert!(checked >= 4, "{scene}: {checked} rows");
        }
    }
}
