//! `photonmap farm slurm`: progressive passes as a Slurm job array, merged by a job that
//! depends on it. Every setting is fixed at submit time and written into the batch
//! scripts; each array task renders its share of the passes with `render --progressive
//! --passes N --only I..J` to a part file in a shared directory, and the merge job
//! (`afterany`, so it runs when every task has ended, failed or not) checks that every
//! part exists, naming the passes of those that do not, then runs `photonmap merge`.
//! The merged image's pixels are bit-identical to one `render --progressive --passes N`'s
//! (the files' headers differ: their command lines and timings).
//!
//! Retries: a task killed by a signal (SIGKILL 137, SIGTERM 143) exits with that status,
//! which the cluster's `RequeueExit` requeues (`scripts/slurm-local.sh` sets it); the
//! task gives up, with status 1, once `SLURM_RESTART_COUNT` reaches `--retries`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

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
    /// Seconds each task may render: one pass is timed here, at submit time, and the pass
    /// count becomes jobs · ⌊seconds / pass time⌋ (replaces --passes).
    #[cfg_attr(feature = "cli", arg(long))]
    pub time_budget: Option<f64>,
    /// Slurm partition (default: the cluster's default).
    #[cfg_attr(feature = "cli", arg(long))]
    pub partition: Option<String>,
    /// Shared directory for the scripts, parts and logs [default: OUTPUT with `.farm`].
    #[cfg_attr(feature = "cli", arg(long))]
    pub dir: Option<PathBuf>,
    /// Retries of a failed task before it gives up.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = 2))]
    pub retries: u32,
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
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).map_err(|e| Error::output(p, e))
}

/// The scene as `render` arguments: a file's absolute path, or `--scene NAME`.
fn scene_args(scene: &str) -> Result<Vec<String>> {
    let p = Path::new(scene);
    if p.exists() {
        let full = std::fs::canonicalize(p).map_err(|e| Error::scene(p, e.to_string()))?;
        return Ok(vec![full.display().to_string()]);
    }
    match crate::scenes::find(scene) {
        Some(_) => Ok(vec!["--scene".into(), scene.into()]),
        None => Err(Error::Scene {
            path: p.to_path_buf(),
            reason: "neither a file nor one of `photonmap scenes`".into(),
        }),
    }
}

/// The `#SBATCH --partition` line, if a partition is asked for.
fn partition_line(a: &SlurmArgs) -> String {
    a.partition
        .as_ref()
        .map_or(String::new(), |p| format!("#SBATCH --partition={p}\n"))
}

/// The array job's script: task k renders passes [k·N/J, (k+1)·N/J).
fn task_script(render: &[String], dir: &Path, a: &SlurmArgs, passes: u32) -> String {
    let (d, partition) = (dir.display().to_string(), partition_line(a));
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=photonmap-passes\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --output={d}/task-%a.log\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --requeue\n\
         {partition}\
         # photonmap farm slurm: {passes} passes in {jobs} tasks; task k renders [k*{passes}/{jobs}, (k+1)*{passes}/{jobs}).\n\
         k=$SLURM_ARRAY_TASK_ID\n\
         first=$(( k * {passes} / {jobs} )); end=$(( (k + 1) * {passes} / {jobs} ))\n\
         echo \"task $k: passes $first..$end, attempt $(( ${{SLURM_RESTART_COUNT:-0}} + 1 )) on $(hostname)\" >&2\n\
         {render} --progressive --passes {passes} --only \"$first..$end\" -o {dq}/part-$k.exr --report {dq}/part-$k.json --quiet\n\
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

/// The merge job's script: every part present, or the passes missing named.
fn merge_script(exe: &str, dir: &Path, out: &Path, a: &SlurmArgs, passes: u32) -> String {
    let (d, partition) = (dir.display().to_string(), partition_line(a));
    let preview: String = preview_flags(&a.render)
        .iter()
        .map(|w| format!(" {}", quote(w)))
        .collect();
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=photonmap-merge\n\
         #SBATCH --output={d}/merge.log\n\
         {partition}\
         # photonmap farm slurm: runs after every task ended (afterany); merges the parts or names the passes missing.\n\
         parts=(); missing=\"\"\n\
         for k in $(seq 0 {last}); do\n\
         \x20   f={dq}/part-$k.sums\n\
         \x20   if [ -f \"$f\" ]; then parts+=(\"$f\"); else missing=\"$missing $(( k * {passes} / {jobs} ))..$(( (k + 1) * {passes} / {jobs} ))\"; fi\n\
         done\n\
         if [ -n \"$missing\" ]; then\n\
         \x20   echo \"photonmap farm: passes$missing of {passes} are missing (their tasks failed after their retries; see {d}/task-*.log)\" >&2\n\
         \x20   exit 1\n\
         fi\n\
         exec {exe} merge \"${{parts[@]}}\" -o {out} --report {report}{preview}\n",
        last = a.jobs - 1,
        jobs = a.jobs,
        dq = quote(&d),
        exe = quote(exe),
        out = quote(&out.display().to_string()),
        report = quote(&out.with_extension("json").display().to_string()),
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

/// Times one pass of the tasks' render, s (for `--time-budget`).
fn time_one_pass(render: &[String], dir: &Path) -> Result<f64> {
    let start = Instant::now();
    let status = Command::new(&render[0])
        .args(&render[1..])
        .args(["--progressive", "--passes", "1", "-o"])
        .arg(dir.join("calibration.exr"))
        .arg("--quiet")
        .status()
        .map_err(|e| Error::Farm(format!("calibration pass: {e}")))?;
    if !status.success() {
        return Err(Error::Farm("the calibration pass failed".into()));
    }
    Ok(start.elapsed().as_secs_f64())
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
    std::fs::create_dir_all(&dir).map_err(|e| Error::output(&dir, e))?;
    let mut render = vec![exe.clone(), "render".into()];
    render.extend(scene_args(&a.scene)?);
    render.extend(a.render.iter().cloned());
    let passes = match a.time_budget {
        Some(s) => {
            let t = time_one_pass(&render, &dir)?;
            let per_task = (s / t).floor().max(1.0) as u32;
            eprintln!("farm: one pass took {t:.1} s: {per_task} passes a task in {s} s");
            per_task * a.jobs
        }
        None => a.passes,
    };
    if a.jobs > passes {
        return Err(Error::Settings(format!(
            "--jobs {}: more tasks than the {passes} passes (at most one task a pass)",
            a.jobs
        )));
    }
    let (tasks, merge) = (
        task_script(&render, &dir, a, passes),
        merge_script(&exe, &dir, &out, a, passes),
    );
    if a.dry_run {
        println!(
            "# {}\n{tasks}\n# {}\n{merge}",
            dir.join("passes.sbatch").display(),
            dir.join("merge.sbatch").display()
        );
        return Ok(());
    }
    // A part left by an earlier run would be merged as this one's.
    for e in std::fs::read_dir(&dir)
        .map_err(|e| Error::output(&dir, e))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with("part-") || name.starts_with("task-") || name == "merge.log" {
            std::fs::remove_file(e.path()).map_err(|err| Error::output(e.path(), err))?;
        }
    }
    let (task_path, merge_path) = (dir.join("passes.sbatch"), dir.join("merge.sbatch"));
    std::fs::write(&task_path, &tasks).map_err(|e| Error::output(&task_path, e))?;
    std::fs::write(&merge_path, &merge).map_err(|e| Error::output(&merge_path, e))?;
    let array = sbatch(&task_path, &[])?;
    eprintln!(
        "farm: job array {array}: {passes} passes in {} tasks (logs {}/task-*.log)",
        a.jobs,
        dir.display()
    );
    let merge_id = sbatch(&merge_path, &[format!("--dependency=afterany:{array}")])?;
    eprintln!(
        "farm: merge job {merge_id} -> {} (log {}/merge.log)",
        out.display(),
        dir.display()
    );
    if a.wait {
        wait_for(&merge_id, &dir.join("merge.log"))?;
    }
    Ok(())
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
            partition: Some("main".into()),
            dir: None,
            retries: 2,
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
                let script = task_script(
                    &["photonmap".into()],
                    Path::new("/tmp/d"),
                    &args(passes, jobs),
                    passes,
                );
                let line = script.lines().find(|l| l.starts_with("first=")).unwrap();
                let mut next = 0;
                for k in 0..jobs {
                    let out = Command::new("bash")
                        .arg("-c")
                        .arg(format!("k={k}; {line}; echo $first $end"))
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
            8,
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
        let script = merge_script("photonmap", Path::new("/tmp/d"), Path::new("/tmp/o.exr"), &a, 8);
        let line = script.lines().last().unwrap();
        assert!(line.ends_with(" '--view' 'agx' '--exposure=-1.5'"), "{line}");
    }
}
