//! `photonmap farm slurm`: progressive passes as a Slurm job array, merged by a job that
//! depends on it. The scene is copied into the farm directory and every setting is fixed
//! at submit time and written into the batch scripts, but the pass count under a time
//! budget, which a calibration job on a compute node writes into `DIR/passes` before the
//! array starts (`afterok`). Each array task renders its share of the passes with `render
//! --progressive --passes N --only I..J --resume` to a part file written after every pass,
//! and the merge job (`afterany`, so it runs when every task has ended, failed or not)
//! checks that every part exists, naming the passes of those that do not, then runs
//! `photonmap merge`. The merged image's pixels are bit-identical to one `render
//! --progressive --passes N`'s (the files' headers differ: their command lines and
//! timings). `farm status DIR` reads the directory back.
//!
//! Retries: a task killed by a signal (SIGKILL 137, SIGTERM 143) exits with that status,
//! which the cluster's `RequeueExit` requeues (`scripts/slurm-local.sh` sets it); the
//! requeued task resumes at its first pass not in its part, and gives up, with status 1,
//! once `SLURM_RESTART_COUNT` reaches `--retries`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::error::{Error, Result};

/// Arguments of `photonmap farm slurm`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct SlurmArgs {
    /// The scene: a glTF file, or one of `photonmap scenes` by name.
    pub scene: String,
    /// The merged EXR (its PNG and a report summing the parts' stage times beside it).
    #[cfg_attr(feature = "cli", arg(short, long))]
    pub output: PathBuf,
    /// Progressive passes in all.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 16))]
    pub passes: u32,
    /// Array tasks the passes are split over (at most one per pass).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 4))]
    pub jobs: u32,
    /// Seconds each task may render: the pass count becomes jobs · ⌊(seconds − a task's
    /// start) / pass time⌋ (replaces --passes), timed by a calibration job on a compute node
    /// that the array waits for, or read from --calibration.
    #[cfg_attr(feature = "cli", arg(long))]
    pub time_budget: Option<f64>,
    /// With --time-budget: a previous run's `--report` (of this scene and settings on such
    /// a node) gives the pass time instead of a calibration job.
    #[cfg_attr(
        feature = "cli",
        arg(long, value_name = "REPORT.json", requires = "time_budget")
    )]
    pub calibration: Option<PathBuf>,
    /// Slurm partition (default: the cluster's default).
    #[cfg_attr(feature = "cli", arg(long))]
    pub partition: Option<String>,
    /// Cores each task asks for (`--cpus-per-task`); a task renders with that many threads.
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    pub cpus_per_task: Option<u32>,
    /// Memory each task asks for (`--mem`, Slurm's units: 8G, 500M); the merge asks the same
    /// (it holds every part's sums).
    #[cfg_attr(feature = "cli", arg(long, value_name = "SIZE"))]
    pub mem: Option<String>,
    /// Wall time each task asks for (`--time`, Slurm's forms: 90, 1:30:00, 2-00:00:00); the
    /// merge asks for 30 minutes.
    #[cfg_attr(feature = "cli", arg(long, value_name = "TIME"))]
    pub time: Option<String>,
    /// Account the jobs are charged to (`--account`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub account: Option<String>,
    /// Shared directory for the scripts, parts and logs [default: OUTPUT with `.farm`].
    #[cfg_attr(feature = "cli", arg(long))]
    pub dir: Option<PathBuf>,
    /// Retries of a failed task before it gives up.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 2))]
    pub retries: u32,
    /// Keep the parts an earlier submission left in the farm directory: each task resumes
    /// its part where it is of this render (same scene, settings and first pass) and starts
    /// over where not. Without it a submission starts afresh.
    #[cfg_attr(feature = "cli", arg(long))]
    pub resume: bool,
    /// Wait for the merge job and exit with its status.
    #[cfg_attr(feature = "cli", arg(long))]
    pub wait: bool,
    /// Print the batch scripts instead of submitting them.
    #[cfg_attr(feature = "cli", arg(long))]
    pub dry_run: bool,
    /// Render flags every task gets (after `--`), e.g. `-- --photons 100000 --spp 8`.
    #[cfg_attr(feature = "cli", arg(last = true))]
    pub render: Vec<String>,
}

/// A word for a POSIX shell, single-quoted.
pub(crate) fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).map_err(|e| Error::output(p, e))
}

/// Copies the scene into `to` for the tasks (a file with the buffers, images and map it
/// names; a project scene's file, or its Rust builder's export): nodes need neither the
/// submitting host's paths nor a source tree. The copy's glTF path.
fn stage_scene(scene: &str, to: &Path) -> Result<PathBuf> {
    let p = Path::new(scene);
    // The farm's own copy given again (a resubmission): it stays as it is.
    if let (Ok(file), Ok(dir)) = (std::fs::canonicalize(p), std::fs::canonicalize(to))
        && let Ok(rel) = file.strip_prefix(&dir)
    {
        // Under `to` as given (symlinks kept), as the first submission named it.
        return Ok(to.join(rel));
    }
    if to.exists() {
        std::fs::remove_dir_all(to).map_err(|e| Error::output(to, e))?;
    }
    if p.exists() {
        return crate::scene::loader::files::copy_scene(p, to);
    }
    let entry = crate::scenes::find(scene).ok_or_else(|| Error::Scene {
        path: p.to_path_buf(),
        reason: "neither a file nor one of `photonmap scenes`".into(),
    })?;
    // Its file where this binary was built, else its builder's export (an installed binary
    // has no source tree).
    match (entry.path().filter(|f| f.exists()), entry.build) {
        (Some(file), _) => crate::scene::loader::files::copy_scene(&file, to),
        (None, Some(build)) => {
            std::fs::create_dir_all(to).map_err(|e| Error::output(to, e))?;
            let mut world = bevy_ecs::world::World::new();
            build(&mut world);
            let path = to.join(format!("{}.gltf", entry.name));
            crate::scene::export::write_gltf(&mut world, &path, &entry.defaults)?;
            Ok(path)
        }
        (None, None) => Err(Error::Scene {
            path: entry.path().unwrap_or_default(),
            reason: format!(
                "scene {scene}'s file is not here (this binary was built elsewhere) and it has no Rust builder to export"
            ),
        }),
    }
}

/// Which job a batch script is for: the render tasks ask for what they were given, the
/// merge for one core (and the tasks' memory, and 30 minutes if they ask for a time).
#[derive(Clone, Copy, PartialEq)]
enum Job {
    Tasks,
    Merge,
}

/// The `#SBATCH` lines of the resources asked for: partition, account, cores, memory, time.
fn resource_lines(a: &SlurmArgs, job: Job) -> String {
    let mut lines = Vec::new();
    if let Some(p) = &a.partition {
        lines.push(format!("--partition={p}"));
    }
    if let Some(acc) = &a.account {
        lines.push(format!("--account={acc}"));
    }
    match job {
        Job::Tasks => {
            if let Some(n) = a.cpus_per_task {
                lines.push(format!("--cpus-per-task={n}"));
            }
            if let Some(t) = &a.time {
                lines.push(format!("--time={t}"));
            }
        }
        Job::Merge => {
            lines.push("--cpus-per-task=1".to_string());
            if a.time.is_some() {
                lines.push("--time=30".to_string());
            }
        }
    }
    if let Some(m) = &a.mem {
        lines.push(format!("--mem={m}"));
    }
    lines.iter().map(|l| format!("#SBATCH {l}\n")).collect()
}

/// The array job's script: task k renders passes [k·N/J, (k+1)·N/J), N read from
/// `DIR/passes` when it starts (written at submission, or by the calibration job).
fn task_script(render: &[String], dir: &Path, a: &SlurmArgs) -> String {
    let (d, resources) = (dir.display().to_string(), resource_lines(a, Job::Tasks));
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=photonmap-passes\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --output={d}/task-%a.log\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --requeue\n\
         {resources}\
         # photonmap farm slurm: N passes (in {dq}/passes) in {jobs} tasks; task k renders [k*N/{jobs}, (k+1)*N/{jobs}),\n\
         # resuming its part where a killed or requeued attempt left it.\n\
         k=$SLURM_ARRAY_TASK_ID\n\
         passes=$(cat {dq}/passes)\n\
         first=$(( k * passes / {jobs} )); end=$(( (k + 1) * passes / {jobs} ))\n\
         echo \"task $k: passes $first..$end of $passes, attempt $(( ${{SLURM_RESTART_COUNT:-0}} + 1 )) on $(hostname)\" >&2\n\
         {render} --progressive --passes \"$passes\" --only \"$first..$end\" --resume -o {dq}/part-$k.exr --report {dq}/part-$k.json --quiet\n\
         rc=$?\n\
         if [ $rc -ne 0 ] && [ \"${{SLURM_RESTART_COUNT:-0}}\" -ge {retries} ]; then\n\
         \x20   echo \"task $k: passes $first..$end failed (status $rc) after {retries} retries: giving up\" >&2\n\
         \x20   exit 1\n\
         fi\n\
         exit $rc\n",
        last = a.jobs - 1,
        jobs = a.jobs,
        retries = a.retries,
        dq = quote(&d),
        render = render.iter().map(|w| quote(w)).collect::<Vec<_>>().join(" "),
    )
}

/// The render flags that shape the merged preview (`--view`, `--exposure`, each with its
/// value), which the merge job gets too.
fn preview_flags(render: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut words = render.iter();
    while let Some(w) = words.next() {
        if ["--view", "--exposure"].contains(&w.as_str()) {
            out.push(w.clone());
            out.extend(words.next().cloned());
        } else if w.starts_with("--view=") || w.starts_with("--exposure=") {
            out.push(w.clone());
        }
    }
    out
}

/// The merge job's script: every part present, or the passes missing named; the merge
/// refuses parts of another scene than the one submitted (`hash`).
fn merge_script(exe: &str, dir: &Path, out: &Path, a: &SlurmArgs, hash: &str) -> String {
    let (d, resources) = (dir.display().to_string(), resource_lines(a, Job::Merge));
    let preview: String = preview_flags(&a.render)
        .iter()
        .map(|w| format!(" {}", quote(w)))
        .collect();
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=photonmap-merge\n\
         #SBATCH --output={d}/merge.log\n\
         {resources}\
         # photonmap farm slurm: runs after every task ended (afterany); merges the parts or names the passes missing.\n\
         if ! passes=$(cat {dq}/passes 2>/dev/null); then\n\
         \x20   echo \"photonmap farm: no pass count in {d}/passes: the calibration job failed (see {d}/calibrate.log)\" >&2\n\
         \x20   exit 1\n\
         fi\n\
         parts=(); missing=\"\"\n\
         for k in $(seq 0 {last}); do\n\
         \x20   f={dq}/part-$k.sums\n\
         \x20   if [ -f \"$f\" ]; then parts+=(\"$f\"); else missing=\"$missing $(( k * passes / {jobs} ))..$(( (k + 1) * passes / {jobs} ))\"; fi\n\
         done\n\
         if [ -n \"$missing\" ]; then\n\
         \x20   echo \"photonmap farm: passes$missing of $passes are missing (their tasks failed after their retries; see {d}/task-*.log)\" >&2\n\
         \x20   exit 1\n\
         fi\n\
         exec {exe} merge \"${{parts[@]}}\" -o {out} --report {report} --scene-hash {hash}{preview}\n",
        last = a.jobs - 1,
        jobs = a.jobs,
        dq = quote(&d),
        exe = quote(exe),
        out = quote(&out.display().to_string()),
        report = quote(&out.with_extension("json").display().to_string()),
    )
}

/// The calibration job's script: times one pass of the tasks' render on a compute node
/// with the tasks' resources and writes the pass count (`farm calibrate`); the array waits
/// for it (`afterok`).
fn calibration_script(exe: &str, render: &[String], dir: &Path, a: &SlurmArgs, budget: f64) -> String {
    let (d, resources) = (dir.display().to_string(), resource_lines(a, Job::Tasks));
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=photonmap-calibrate\n\
         #SBATCH --output={d}/calibrate.log\n\
         {resources}\
         # photonmap farm slurm: one pass timed where the work runs; writes {dq}/passes ({jobs} tasks of {budget} s).\n\
         exec {exe} farm calibrate {dq} --time-budget {budget} --jobs {jobs} -- {render}\n",
        jobs = a.jobs,
        dq = quote(&d),
        exe = quote(exe),
        render = render.iter().map(|w| quote(w)).collect::<Vec<_>>().join(" "),
    )
}

/// `sbatch --parsable` with `extra` arguments: the job id.
fn sbatch(script: &Path, extra: &[String]) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .map_err(|e| {
            Error::Farm(format!(
                "cannot run sbatch: {e} (is Slurm installed? scripts/slurm-local.sh up)"
            ))
        })?;
    if !out.status.success() {
        let hint = if std::env::var_os("SLURM_CONF").is_none() {
            " (SLURM_CONF is not set: `eval \"$(scripts/slurm-local.sh up)\"` sets it for the local cluster)"
        } else {
            ""
        };
        return Err(Error::Farm(format!(
            "sbatch {} failed: {}{hint}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let id = String::from_utf8_lossy(&out.stdout);
    Ok(id.trim().split(';').next().unwrap_or("").to_string())
}

/// A task's time: what it pays once (start, the scene's build, the pilot) and per pass, s.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PassTime {
    /// Seconds a task spends before its first pass.
    overhead: f64,
    /// Seconds a pass takes.
    per_pass: f64,
}

/// The pass time of a render's `--report`: its passes' mean (`progressive.passes[].seconds`;
/// a render that was not progressive counts as one pass), the rest of its total the
/// overhead.
fn pass_time(report: &Path) -> Result<PassTime> {
    let bad = |reason: String| Error::Scene {
        path: report.to_path_buf(),
        reason,
    };
    let text = std::fs::read(report).map_err(|e| bad(e.to_string()))?;
    let r: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| bad(format!("not a report: {e}")))?;
    let total = r["total_seconds"]
        .as_f64()
        .filter(|t| *t > 0.0)
        .ok_or_else(|| bad("no total_seconds: not a render's --report".into()))?;
    let passes: Vec<f64> = r["progressive"]["passes"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| p["seconds"].as_f64())
        .collect();
    if passes.is_empty() {
        return Ok(PassTime {
            overhead: 0.0,
            per_pass: total,
        });
    }
    let sum: f64 = passes.iter().sum();
    Ok(PassTime {
        overhead: (total - sum).max(0.0),
        per_pass: (sum / passes.len() as f64).max(1e-6),
    })
}

/// Times one pass of the tasks' render here: a one-pass render with a report, read by
/// [`pass_time`].
fn time_one_pass(render: &[String], dir: &Path) -> Result<PassTime> {
    let report = dir.join("calibration-render.json");
    let status = Command::new(&render[0])
        .args(&render[1..])
        .args(["--progressive", "--passes", "1", "-o"])
        .arg(dir.join("calibration.exr"))
        .arg("--report")
        .arg(&report)
        .arg("--quiet")
        .status()
        .map_err(|e| Error::Farm(format!("calibration pass: {e}")))?;
    if !status.success() {
        return Err(Error::Farm("the calibration pass failed".into()));
    }
    pass_time(&report)
}

/// The file in the farm directory holding the pass count the tasks and the merge read.
const PASSES_FILE: &str = "passes";

/// What a calibration chose, written to `DIR/calibration.json`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Calibration {
    /// Seconds a task spends once: its start, the scene's build and the pilot.
    pub overhead_seconds: f64,
    /// Seconds a pass takes.
    pub seconds_per_pass: f64,
    /// Each task's budget, s.
    pub time_budget: f64,
    /// Passes a task renders: ⌊(budget − overhead) / seconds per pass⌋, at least 1.
    pub passes_per_task: u32,
    /// Passes in all: tasks · passes per task.
    pub passes: u32,
    /// Where the time was measured: `calibration job on HOST` or the report it was read from.
    pub source: String,
}

/// The plan of `jobs` tasks of `budget` s each at pass time `t` (measured where `source`
/// says); refused if the passes would not fit a u32.
fn plan_passes(budget: f64, t: PassTime, jobs: u32, source: String) -> Result<Calibration> {
    let per_task = ((budget - t.overhead) / t.per_pass)
        .floor()
        .clamp(1.0, u32::MAX as f64) as u32;
    let passes = per_task.checked_mul(jobs).ok_or_else(|| {
        Error::Settings(format!(
            "--time-budget {budget}: {per_task} passes a task over {jobs} tasks is more passes than photonmap counts"
        ))
    })?;
    Ok(Calibration {
        overhead_seconds: t.overhead,
        seconds_per_pass: t.per_pass,
        time_budget: budget,
        passes_per_task: per_task,
        passes,
        source,
    })
}

/// Writes `plan` into `dir`: `calibration.json`, and the pass count the scripts read.
fn write_plan(dir: &Path, plan: &Calibration) -> Result<()> {
    let json = dir.join("calibration.json");
    std::fs::write(
        &json,
        serde_json::to_vec_pretty(plan).map_err(|e| Error::output(&json, e))?,
    )
    .map_err(|e| Error::output(&json, e))?;
    write_passes(dir, plan.passes)
}

/// Writes `DIR/passes` (through a temporary file: a task never reads half of it).
fn write_passes(dir: &Path, passes: u32) -> Result<()> {
    let (path, tmp) = (dir.join(PASSES_FILE), dir.join(".passes.tmp"));
    std::fs::write(&tmp, format!("{passes}\n")).map_err(|e| Error::output(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| Error::output(&path, e))
}

/// Arguments of `photonmap farm calibrate` (what the calibration job runs).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct CalibrateArgs {
    /// The farm directory: `passes` and `calibration.json` are written there.
    pub dir: PathBuf,
    /// Seconds each task may render.
    #[cfg_attr(feature = "cli", arg(long))]
    pub time_budget: f64,
    /// Array tasks.
    #[cfg_attr(feature = "cli", arg(long))]
    pub jobs: u32,
    /// The tasks' render command (after `--`), its binary first.
    #[cfg_attr(feature = "cli", arg(last = true, required = true))]
    pub render: Vec<String>,
}

/// `photonmap farm calibrate`: times one pass here and writes the plan.
pub fn calibrate(a: &CalibrateArgs) -> Result<()> {
    let t = time_one_pass(&a.render, &a.dir)?;
    let host = crate::util::report::host_name().unwrap_or_else(|| "?".into());
    let plan = plan_passes(a.time_budget, t, a.jobs, format!("calibration job on {host}"))?;
    write_plan(&a.dir, &plan)?;
    eprintln!(
        "farm: one pass took {:.2} s on {host} after {:.1} s of start: {} passes a task in {} s, {} in all",
        t.per_pass, t.overhead, plan.passes_per_task, a.time_budget, plan.passes
    );
    Ok(())
}

/// `photonmap farm slurm`.
pub fn slurm(a: &SlurmArgs) -> Result<()> {
    if a.jobs == 0 {
        return Err(Error::Settings("--jobs must be at least 1".into()));
    }
    let exe = std::env::current_exe().map_err(|e| Error::Farm(e.to_string()))?;
    let exe = exe.display().to_string();
    let out = absolute(&a.output)?;
    let dir = absolute(&a.dir.clone().unwrap_or_else(|| out.with_extension("farm")))?;
    // A directory whose jobs are still queued is theirs: its parts, logs and pass count.
    if let Ok(text) = std::fs::read(dir.join(JOBS_FILE))
        && let Ok(jobs) = serde_json::from_slice::<Jobs>(&text)
    {
        let mut ids = vec![jobs.array.as_str(), jobs.merge.as_str()];
        ids.extend(jobs.calibration.as_deref());
        let Some(queued) = queue_states(&ids) else {
            return Err(Error::Farm(format!(
                "{} holds a submission whose jobs squeue cannot tell ({}): is Slurm up? (SLURM_CONF; scripts/slurm-local.sh up)",
                dir.display(),
                ids.join(", ")
            )));
        };
        if !queued.is_empty() {
            let list: Vec<String> = queued.iter().map(|(i, s)| format!("{i} {s}")).collect();
            return Err(Error::Farm(format!(
                "{} holds jobs still queued ({}): wait for them, scancel them, or use another --dir",
                dir.display(),
                list.join(", ")
            )));
        }
    }
    // The scene travels with the job: copied into DIR/scene (a dry run copies it aside and
    // removes it), its hash checked by every task and the merge.
    let scene_dir = dir.join("scene");
    let staged = if a.dry_run {
        let aside = std::env::temp_dir().join(format!("photonmap-dry-run-{}", std::process::id()));
        // Staged aside and hashed, then removed whatever failed.
        let staged = stage_scene(&a.scene, &aside).and_then(|copy| {
            let hash = crate::progressive::part::scene_hash(Some(&copy))?;
            Ok((copy.file_name().map(PathBuf::from).unwrap_or_default(), hash))
        });
        let _ = std::fs::remove_dir_all(&aside);
        let (name, hash) = staged?;
        (scene_dir.join(name), hash)
    } else {
        std::fs::create_dir_all(&dir).map_err(|e| Error::output(&dir, e))?;
        let copy = stage_scene(&a.scene, &scene_dir)?;
        let hash = crate::progressive::part::scene_hash(Some(&copy))?;
        (copy, hash)
    };
    let (staged, hash) = staged;
    let mut render = vec![exe.clone(), "render".into(), staged.display().to_string()];
    render.extend(["--scene-hash".to_string(), hash.clone()]);
    render.extend(a.render.iter().cloned());
    // The pass count: given, read from a previous run's report, or chosen by a calibration
    // job on a compute node (never by rendering on the submitting host).
    if let Some(b) = a.time_budget.filter(|b| !(b.is_finite() && *b > 0.0)) {
        return Err(Error::Settings(format!(
            "--time-budget {b}: seconds must be a positive number"
        )));
    }
    // Resuming under a time budget keeps the pass count already chosen.
    let kept = std::fs::read_to_string(dir.join(PASSES_FILE))
        .ok()
        .and_then(|t| t.trim().parse::<u32>().ok())
        .filter(|_| a.resume && a.time_budget.is_some());
    let passes = match (a.time_budget, &a.calibration) {
        (None, _) => Some(a.passes),
        (Some(_), _) if kept.is_some() => {
            eprintln!(
                "farm: --resume: keeping the {} passes of {}/passes",
                kept.unwrap_or(0),
                dir.display()
            );
            kept
        }
        (Some(budget), Some(report)) => {
            let t = pass_time(report)?;
            let plan = plan_passes(budget, t, a.jobs, report.display().to_string())?;
            if !a.dry_run {
                write_plan(&dir, &plan)?;
            }
            eprintln!(
                "farm: a pass took {:.2} s after {:.1} s of start in {}: {} passes a task in {budget} s",
                t.per_pass,
                t.overhead,
                report.display(),
                plan.passes_per_task
            );
            Some(plan.passes)
        }
        (Some(_), None) => None,
    };
    if let Some(p) = passes
        && a.jobs > p
    {
        return Err(Error::Settings(format!(
            "--jobs {}: more tasks than the {p} passes (at most one task a pass)",
            a.jobs
        )));
    }
    let calibration = match (a.time_budget, passes) {
        (Some(budget), None) => Some(calibration_script(&exe, &render, &dir, a, budget)),
        _ => None,
    };
    let (tasks, merge) = (
        task_script(&render, &dir, a),
        merge_script(&exe, &dir, &out, a, &hash),
    );
    let path = |name: &str| dir.join(name);
    if a.dry_run {
        let mut chain = Vec::new();
        if let Some(script) = &calibration {
            println!("# {}\n{script}", path("calibrate.sbatch").display());
            chain.push("CAL=$(sbatch --parsable calibrate.sbatch)".to_string());
        }
        println!(
            "# {}\n{tasks}\n# {}\n{merge}",
            path("passes.sbatch").display(),
            path("merge.sbatch").display()
        );
        let after = if calibration.is_some() {
            " --dependency=afterok:$CAL --kill-on-invalid-dep=yes"
        } else {
            ""
        };
        chain.push(format!("ARRAY=$(sbatch --parsable{after} passes.sbatch)"));
        chain.push("sbatch --dependency=afterany:$ARRAY --kill-on-invalid-dep=yes merge.sbatch".to_string());
        let count = passes.map_or("written by the calibration job".to_string(), |p| format!("{p}"));
        println!(
            "# the job chain, in {}:\n#   {}\n# {}/passes: {count}\n# the scene, copied at submission to: {} (hash {hash})",
            dir.display(),
            chain.join("\n#   "),
            dir.display(),
            staged.display()
        );
        return Ok(());
    }
    // An earlier run's logs and plan go, and its parts unless --resume: then each task
    // resumes its own part where it is of this render (same scene, settings and first
    // pass) and starts over where not.
    let calibrated_here = a.time_budget.is_some() && (a.calibration.is_some() || kept.is_some());
    for e in std::fs::read_dir(&dir)
        .map_err(|e| Error::output(&dir, e))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().to_string();
        let stale = name.starts_with("task-") || name == "merge.log" || name == "calibrate.log";
        let stale = stale || (!a.resume && name.starts_with("part-"));
        let stale = stale || (!calibrated_here && (name == PASSES_FILE || name == "calibration.json"));
        if stale {
            std::fs::remove_file(e.path()).map_err(|err| Error::output(e.path(), err))?;
        }
    }
    if let Some(p) = passes {
        write_passes(&dir, p)?;
    }
    let write = |name: &str, text: &str| -> Result<PathBuf> {
        let p = path(name);
        std::fs::write(&p, text).map_err(|e| Error::output(&p, e))?;
        Ok(p)
    };
    let (task_path, merge_path) = (write("passes.sbatch", &tasks)?, write("merge.sbatch", &merge)?);
    let calibration_id = match &calibration {
        Some(script) => {
            let id = sbatch(&write("calibrate.sbatch", script)?, &[])?;
            eprintln!(
                "farm: calibration job {id}: one pass on a compute node picks the passes (log {}/calibrate.log)",
                dir.display()
            );
            Some(id)
        }
        None => None,
    };
    let after: Vec<String> = calibration_id
        .iter()
        .flat_map(|id| {
            [
                format!("--dependency=afterok:{id}"),
                "--kill-on-invalid-dep=yes".to_string(),
            ]
        })
        .collect();
    let array = sbatch(&task_path, &after)?;
    let count = passes.map_or("the calibrated passes".to_string(), |p| format!("{p} passes"));
    eprintln!(
        "farm: job array {array}: {count} in {} tasks (logs {}/task-*.log)",
        a.jobs,
        dir.display()
    );
    let merge_id = sbatch(
        &merge_path,
        &[
            format!("--dependency=afterany:{array}"),
            "--kill-on-invalid-dep=yes".to_string(),
        ],
    )?;
    let jobs = Jobs {
        calibration: calibration_id,
        array: array.clone(),
        merge: merge_id.clone(),
        tasks: a.jobs,
        output: out.clone(),
    };
    let jobs_path = dir.join(JOBS_FILE);
    std::fs::write(
        &jobs_path,
        serde_json::to_vec_pretty(&jobs).map_err(|e| Error::output(&jobs_path, e))?,
    )
    .map_err(|e| Error::output(&jobs_path, e))?;
    eprintln!(
        "farm: merge job {merge_id} -> {} (log {}/merge.log; `photonmap farm status {}`)",
        out.display(),
        dir.display(),
        dir.display()
    );
    if a.wait {
        wait_for(&merge_id, &dir.join("merge.log"))?;
    }
    Ok(())
}

/// The farm directory's record of a submission, for `farm status`.
const JOBS_FILE: &str = "jobs.json";

/// What `farm slurm` submitted: the job ids, the tasks, the output (the passes are in
/// `DIR/passes`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Jobs {
    /// The calibration job's id, if one picks the passes.
    pub calibration: Option<String>,
    /// The job array's id.
    pub array: String,
    /// The merge job's id.
    pub merge: String,
    /// Array tasks: task k renders passes [k·N/J, (k+1)·N/J).
    pub tasks: u32,
    /// The merged EXR.
    pub output: PathBuf,
}

/// Slurm's state of each job or array task of `ids` that it still knows (`squeue`), by id
/// (`ARRAY_TASK` for an array's tasks); `None` where squeue cannot run.
fn queue_states(ids: &[&str]) -> Option<Vec<(String, String)>> {
    let out = Command::new("squeue")
        .args(["-h", "-r", "-o", "%i %T %j", "-j", &ids.join(",")])
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    Some(parse_queue(&String::from_utf8_lossy(&out.stdout)))
}

/// `squeue -h -r -o "%i %T %j"`'s lines as (id, state), of photonmap's jobs alone (a job id
/// a restarted cluster gave again to another job is not ours).
fn parse_queue(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            let (id, state, name) = (w.next()?, w.next()?, w.next()?);
            name.starts_with("photonmap-")
                .then(|| (id.to_string(), state.to_string()))
        })
        .collect()
}

/// `photonmap farm status DIR`: per task, its passes done (from its part file), whether it
/// is running or waiting (from `squeue`), what is missing; then the merge.
pub fn status(dir: &Path) -> Result<String> {
    let jobs_path = dir.join(JOBS_FILE);
    let text = std::fs::read(&jobs_path).map_err(|e| {
        Error::scene(
            &jobs_path,
            format!("{e}: not a farm directory (`farm slurm` writes {JOBS_FILE} there when it submits)"),
        )
    })?;
    let jobs: Jobs = serde_json::from_slice(&text).map_err(|e| Error::scene(&jobs_path, e.to_string()))?;
    let mut ids = vec![jobs.array.as_str(), jobs.merge.as_str()];
    ids.extend(jobs.calibration.as_deref());
    let queue = queue_states(&ids);
    let unknown = queue.is_none();
    let queue = queue.unwrap_or_default();
    let state_of = |id: &str| queue.iter().find(|(i, _)| i == id).map(|(_, s)| s.as_str());
    let passes = std::fs::read_to_string(dir.join(PASSES_FILE))
        .ok()
        .and_then(|t| t.trim().parse::<u32>().ok());
    let mut out = format!(
        "farm {}: {} tasks (job array {}), merge job {} -> {}\n",
        dir.display(),
        jobs.tasks,
        jobs.array,
        jobs.merge,
        jobs.output.display()
    );
    if let Some(id) = &jobs.calibration {
        let state = match (state_of(id), passes) {
            (Some(s), _) => s.to_lowercase(),
            (None, Some(p)) => format!("done: {p} passes"),
            (None, None) if unknown => "unknown (squeue cannot run here)".to_string(),
            (None, None) => format!("ended without a pass count (see {}/calibrate.log)", dir.display()),
        };
        out.push_str(&format!("calibration job {id}: {state}\n"));
    }
    let Some(passes) = passes else {
        let calibrating = jobs
            .calibration
            .as_deref()
            .is_some_and(|id| state_of(id).is_some());
        out.push_str(match (&jobs.calibration, calibrating || unknown) {
            (Some(_), true) => "passes: not chosen yet (the tasks wait for the calibration)\n",
            (Some(_), false) => "passes: none chosen (the calibration failed, so the array was cancelled)\n",
            (None, _) => "passes: none in the farm directory (its passes file is gone)\n",
        });
        return Ok(out);
    };
    let mut done_all = 0;
    for k in 0..jobs.tasks {
        let (first, end) = (k * passes / jobs.tasks, (k + 1) * passes / jobs.tasks);
        let part = dir.join(format!("part-{k}.sums"));
        let done = crate::progressive::part::read_part_header(&part)
            .ok()
            .map(|h| h.passes)
            .filter(|p| p[0] == first)
            .map_or(first, |p| p[1].min(end));
        done_all += done - first;
        let queued = state_of(&format!("{}_{k}", jobs.array)).or_else(|| state_of(&jobs.array));
        let state = match (done == end, queued) {
            (true, _) => "done".to_string(),
            (false, Some(s)) => s.to_lowercase(),
            (false, None) if unknown => "not known (squeue cannot run here)".to_string(),
            (false, None) => "missing (not queued: failed or cancelled; see its log)".to_string(),
        };
        let done_text = if done > first {
            format!("{first}..{done} done")
        } else {
            "none done".to_string()
        };
        let missing = if done < end {
            format!(", {done}..{end} missing")
        } else {
            String::new()
        };
        out.push_str(&format!(
            "task {k} (job {}_{k}): passes {first}..{end}: {done_text}{missing}; {state}\n",
            jobs.array
        ));
    }
    // The merged image, if written since the submission.
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let merged = matches!((modified(&jobs.output), modified(&jobs_path)), (Some(o), Some(j)) if o >= j);
    let merge = match state_of(&jobs.merge) {
        Some(s) => s.to_lowercase(),
        None if merged => format!("done: {}", jobs.output.display()),
        None if unknown => "unknown (squeue cannot run here)".to_string(),
        None => format!(
            "ended without {} (see {}/merge.log)",
            jobs.output.display(),
            dir.display()
        ),
    };
    out.push_str(&format!(
        "passes done: {done_all} of {passes}; merge job {}: {merge}\n",
        jobs.merge
    ));
    Ok(out)
}

/// Waits for job `id` to end (polling `scontrol` 4 times a second: `sbatch --wait` backs
/// off to 30 s between polls); an error with its log's last lines unless it completed.
fn wait_for(id: &str, log: &Path) -> Result<()> {
    loop {
        let out = Command::new("scontrol")
            .args(["show", "job", "-o", id])
            .output()
            .map_err(|e| Error::Farm(format!("cannot run scontrol: {e}")))?;
        let text = String::from_utf8_lossy(&out.stdout);
        let state = text
            .split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("")
            .to_string();
        match state.as_str() {
            "COMPLETED" => return Ok(()),
            "" | "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING" | "REQUEUED" | "RESIZING"
            | "SUSPENDED" => {
                if state.is_empty() && !out.status.success() {
                    return Err(Error::Farm(format!("job {id} is unknown to scontrol")));
                }
                std::thread::sleep(std::time::Duration::from_millis(250));
            }
            other => {
                let tail = std::fs::read_to_string(log).unwrap_or_default();
                let last: Vec<&str> = tail.lines().rev().take(5).collect();
                let last: Vec<&str> = last.into_iter().rev().collect();
                return Err(Error::Farm(format!(
                    "merge job {id} ended {other}: {}",
                    last.join(" | ")
                )));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(passes: u32, jobs: u32) -> SlurmArgs {
        SlurmArgs {
            scene: "cornell-box".into(),
            output: "out.exr".into(),
            passes,
            jobs,
            time_budget: None,
            calibration: None,
            partition: Some("main".into()),
            cpus_per_task: None,
            mem: None,
            time: None,
            account: None,
            dir: None,
            retries: 2,
            resume: false,
            wait: false,
            dry_run: true,
            render: vec![],
        }
    }

    #[test]
    fn the_tasks_split_the_passes_into_disjoint_ranges_covering_all() {
        // The task script's own shell arithmetic, run by bash for every task.
        for jobs in 1..=5u32 {
            for passes in jobs..=11 {
                let script = task_script(&["photonmap".into()], Path::new("/tmp/d"), &args(passes, jobs));
                let line = script.lines().find(|l| l.starts_with("first=")).unwrap();
                let mut next = 0;
                for k in 0..jobs {
                    let out = Command::new("bash")
                        .arg("-c")
                        .arg(format!("k={k}; passes={passes}; {line}; echo $first $end"))
                        .output()
                        .unwrap();
                    let text = String::from_utf8(out.stdout).unwrap();
                    let v: Vec<u32> = text.split_whitespace().map(|w| w.parse().unwrap()).collect();
                    assert_eq!(
                        v[0], next,
                        "{passes} passes, {jobs} tasks: task {k} starts at {}",
                        v[0]
                    );
                    assert!(v[1] > v[0], "task {k} of {jobs} has no pass");
                    next = v[1];
                }
                assert_eq!(next, passes);
            }
        }
    }

    #[test]
    fn words_are_quoted_for_the_shell() {
        let script = task_script(
            &["/opt/my renders/photonmap".into(), "it's.gltf".into()],
            Path::new("/tmp/d"),
            &args(8, 4),
        );
        let out = Command::new("bash")
            .arg("-c")
            .arg(format!(
                "for w in {}; do echo \"[$w]\"; done",
                quote("/opt/my renders/photonmap") + " " + &quote("it's.gltf")
            ))
            .output()
            .unwrap();
        assert_eq!(
            String::from_utf8(out.stdout).unwrap(),
            "[/opt/my renders/photonmap]\n[it's.gltf]\n"
        );
        assert!(script.contains(&quote("it's.gltf")) && script.contains("#SBATCH --array=0-3"));
        assert!(script.contains("#SBATCH --partition=main") && script.contains("--only \"$first..$end\""));
    }

    #[test]
    fn the_merge_job_gets_the_previews_view() {
        let mut a = args(8, 4);
        a.render = ["--spp", "2", "--view", "agx", "--exposure=-1.5", "--photons", "9"]
            .map(String::from)
            .to_vec();
        let script = merge_script("photonmap", Path::new("/tmp/d"), Path::new("/tmp/o.exr"), &a, "h");
        let line = script.lines().last().unwrap();
        assert!(line.ends_with(" '--view' 'agx' '--exposure=-1.5'"), "{line}");
    }

    #[test]
    fn the_batch_scripts_carry_the_resources() {
        let mut a = args(8, 4);
        (a.cpus_per_task, a.mem, a.time, a.account) = (
            Some(4),
            Some("8G".into()),
            Some("2:00:00".into()),
            Some("render".into()),
        );
        let tasks = task_script(&["photonmap".into()], Path::new("/tmp/d"), &a);
        for line in [
            "#SBATCH --partition=main",
            "#SBATCH --account=render",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --time=2:00:00",
            "#SBATCH --mem=8G",
        ] {
            assert!(tasks.lines().any(|l| l == line), "no {line} in\n{tasks}");
        }
        let merge = merge_script("photonmap", Path::new("/tmp/d"), Path::new("/tmp/o.exr"), &a, "h");
        for line in [
            "#SBATCH --cpus-per-task=1",
            "#SBATCH --time=30",
            "#SBATCH --mem=8G",
            "#SBATCH --account=render",
        ] {
            assert!(merge.lines().any(|l| l == line), "no {line} in\n{merge}");
        }
    }

    #[test]
    fn a_time_budget_buys_the_passes_left_after_the_overhead() {
        let t = PassTime {
            overhead: 4.0,
            per_pass: 1.5,
        };
        let plan = plan_passes(20.0, t, 3, "test".into()).unwrap();
        assert_eq!((plan.passes_per_task, plan.passes), (10, 30));
        // A budget smaller than the overhead still renders one pass a task.
        assert_eq!(plan_passes(2.0, t, 3, "test".into()).unwrap().passes, 3);
        let huge = PassTime {
            overhead: 0.0,
            per_pass: 1e-6,
        };
        assert!(
            plan_passes(1e6, huge, 1000, "test".into()).is_err(),
            "passes past u32 are refused"
        );
        // A report's passes give the pass time; the rest of its total is the overhead.
        let dir = std::env::temp_dir().join(format!("photonmap-farm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("r.json");
        std::fs::write(
            &report,
            r#"{"total_seconds": 10.0, "progressive": {"passes": [{"seconds": 2.0}, {"seconds": 4.0}]}}"#,
        )
        .unwrap();
        assert_eq!(
            pass_time(&report).unwrap(),
            PassTime {
                overhead: 4.0,
                per_pass: 3.0
            }
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn status_lists_each_tasks_passes_done_and_missing() {
        use crate::progressive::part::{PartHeader, write_part};
        use crate::progressive::sums::PassSums;
        let dir = std::env::temp_dir().join(format!("photonmap-status-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let jobs = Jobs {
            calibration: None,
            array: "12".into(),
            merge: "13".into(),
            tasks: 2,
            output: dir.join("out.exr"),
        };
        std::fs::write(dir.join(JOBS_FILE), serde_json::to_vec(&jobs).unwrap()).unwrap();
        write_passes(&dir, 8).unwrap();
        let part = |k: u32, range: std::ops::Range<u32>| {
            let sums = PassSums::new(1, 1, false);
            let header = PartHeader::new(None, &serde_json::json!({}), range, &sums).unwrap();
            write_part(&dir.join(format!("part-{k}.sums")), &header, &sums).unwrap();
        };
        part(0, 0..4);
        part(1, 4..6);
        let text = status(&dir).unwrap();
        assert!(
            text.contains("task 0 (job 12_0): passes 0..4: 0..4 done; done"),
            "{text}"
        );
        assert!(
            text.contains("task 1 (job 12_1): passes 4..8: 4..6 done, 6..8 missing;"),
            "{text}"
        );
        assert!(text.contains("passes done: 6 of 8; merge job 13:"), "{text}");
        assert_eq!(
            parse_queue("12_1 RUNNING photonmap-passes\n13 PENDING photonmap-merge\n14 RUNNING bob\n"),
            [
                ("12_1".to_string(), "RUNNING".to_string()),
                ("13".to_string(), "PENDING".to_string())
            ]
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
