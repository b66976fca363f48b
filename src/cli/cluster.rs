//! `gearc cluster slurm`: checks a sweep as `gearc sweep` would, then writes its Slurm
//! job scripts (see [`crate::cluster::script`]) into `<out>/slurm/` and prints the two
//! `sbatch` lines that submit them.

use super::sweep::{fail, plan_of, GridArgs};
use super::{emit_then, Outcome};
use crate::cluster::script::{
    check_cpus, check_job_path, check_time, job_scripts, shell_quote, JobSpec,
};
use crate::sweep::SweepError;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Arguments of `gearc cluster`.
#[derive(Args, Debug)]
pub struct ClusterArgs {
    /// The scheduler.
    #[command(subcommand)]
    scheduler: Scheduler,
}

/// The schedulers gearc writes job scripts for.
#[derive(Subcommand, Debug)]
enum Scheduler {
    /// Write a Slurm array job for a sweep (one shard per task) and its dependent merge.
    Slurm(SlurmArgs),
}

/// Arguments of `gearc cluster slurm`: the sweep, as for `gearc sweep`, and the jobs.
#[derive(Args, Debug)]
struct SlurmArgs {
    /// The model file (.gear).
    model: PathBuf,
    #[command(flatten)]
    grid: GridArgs,
    /// Array tasks, one shard each (default: one per run, at most 16).
    #[arg(long)]
    tasks: Option<usize>,
    /// CPUs per task: each shard's worker threads.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Each task's time limit (Slurm's form: `MM`, `HH:MM:SS`, `D-HH:MM:SS`).
    #[arg(long, default_value = "01:00:00")]
    time: String,
    /// The merge job's time limit.
    #[arg(long, default_value = "00:15:00")]
    merge_time: String,
    /// The partition (default: the cluster's).
    #[arg(long)]
    partition: Option<String>,
    /// The array job's name (default: `gearc-<model>`).
    #[arg(long)]
    job_name: Option<String>,
    /// The most CPUs a node offers, when `sinfo` cannot be asked (default: asked of
    /// `sinfo`; unchecked when it gives no answer).
    #[arg(long)]
    node_cpus: Option<usize>,
    /// The gearc binary the jobs run, as seen from the nodes (default: this one).
    #[arg(long)]
    gearc: Option<PathBuf>,
    /// The sweep's folder: shard-K/, merged/, logs/ and slurm/ (the scripts).
    #[arg(short = 'o', long)]
    out: PathBuf,
}

/// Runs `gearc cluster ...`.
pub fn run(a: &ClusterArgs) -> Outcome {
    match &a.scheduler {
        Scheduler::Slurm(s) => slurm(s),
    }
}

/// The most CPUs any node (of `partition`) offers, from `sinfo`; `None` when it is not
/// installed, fails or takes more than a few seconds.
fn sinfo_cpus(partition: Option<&str>) -> Option<usize> {
    let mut cmd = std::process::Command::new("sinfo");
    cmd.args(["-h", "-o", "%c"]);
    if let Some(p) = partition {
        cmd.args(["-p", p]);
    }
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .ok()?;
    let started = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if started.elapsed() < Duration::from_secs(5) => {
                std::thread::sleep(Duration::from_millis(50));
            }
            _ => {
                // Best effort: a hung sinfo is left unanswered.
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    }
    let out = child.wait_with_output().ok()?;
    if !out.status.success() {
        return None;
    }
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            let digits: String = l.trim().chars().take_while(char::is_ascii_digit).collect();
            digits.parse::<usize>().ok()
        })
        .max()
}

/// An absolute form of `p` (against the current folder), without `.` parts.
fn absolute(p: &Path) -> Result<PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// The job spec of the command line, checked.
fn job_spec(a: &SlurmArgs, grid_runs: usize) -> Result<JobSpec, String> {
    check_time(&a.time)?;
    check_time(&a.merge_time).map_err(|e| e.replace("--time", "--merge-time"))?;
    let tasks = a.tasks.unwrap_or(grid_runs.min(16));
    if tasks == 0 || tasks > grid_runs {
        return Err(format!(
            "--tasks {tasks}: the grid has {grid_runs} runs; give 1 to {grid_runs} tasks"
        ));
    }
    let offered = a.node_cpus.or_else(|| sinfo_cpus(a.partition.as_deref()));
    eprintln!("{}", check_cpus(a.cpus_per_task, offered)?);
    let gearc = match &a.gearc {
        Some(g) => absolute(g)?,
        None => std::env::current_exe().map_err(|e| format!("cannot find this gearc: {e}"))?,
    };
    let submit_dir = std::env::current_dir().map_err(|e| format!("the current folder: {e}"))?;
    let out = absolute(&a.out)?;
    check_job_path("the submit folder", &submit_dir)?;
    check_job_path("the output folder", &out)?;
    let model =
        std::fs::canonicalize(&a.model).map_err(|e| format!("{}: {e}", a.model.display()))?;
    let stem = a
        .model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let job_name = a
        .job_name
        .clone()
        .unwrap_or_else(|| format!("gearc-{stem}"));
    if job_name.is_empty()
        || !job_name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
    {
        return Err(format!(
            "--job-name `{job_name}`: use letters, digits, `_`, `-` and `.` only"
        ));
    }
    let mut sweep_args = vec![model.to_string_lossy().into_owned()];
    sweep_args.extend(a.grid.to_args());
    Ok(JobSpec {
        job_name,
        tasks,
        grid_runs,
        cpus_per_task: a.cpus_per_task,
        time: a.time.clone(),
        merge_time: a.merge_time.clone(),
        partition: a.partition.clone(),
        gearc,
        submit_dir,
        out,
        sweep_args,
    })
}

/// Writes the scripts and the log folder.
fn write_scripts(spec: &JobSpec) -> Result<(), SweepError> {
    let scripts = job_scripts(spec);
    for dir in [spec.out.join("slurm"), spec.log_dir()] {
        std::fs::create_dir_all(&dir).map_err(|source| SweepError::CreateDir {
            path: dir.clone(),
            source,
        })?;
    }
    for (path, text) in [
        (spec.sweep_script(), &scripts.sweep),
        (spec.merge_script(), &scripts.merge),
        (spec.submit_script(), &scripts.submit),
    ] {
        write_executable(&path, text).map_err(|source| SweepError::Write {
            path: path.clone(),
            source: crate::output::OutputError::Io {
                path: path.clone(),
                source,
            },
        })?;
    }
    Ok(())
}

/// Writes `text` to `path` (through a temporary file), executable by its owner.
fn write_executable(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, text)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(0o755))?;
    }
    std::fs::rename(&tmp, path)
}

fn slurm(a: &SlurmArgs) -> Outcome {
    let plan = match plan_of(&a.model, &a.grid, None) {
        Ok(p) => p,
        Err(e) => return fail(&e),
    };
    let spec = match job_spec(a, plan.grid_runs) {
        Ok(s) => s,
        Err(e) => return fail(&SweepError::Argument(e)),
    };
    if let Err(e) = write_scripts(&spec) {
        return fail(&e);
    }
    let [submit, then] = spec.sbatch_lines();
    let text = format!(
        "{runs} runs in {n} array tasks (at most {per} runs each); wrote\n  {}\n  {}\n  {}\n\
         submit both (or run `bash {}`):\n  {submit}\n  {then}\nthe merged table: {}\n",
        spec.sweep_script().display(),
        spec.merge_script().display(),
        spec.submit_script().display(),
        shell_quote(spec.submit_script()),
        spec.merged_table().display(),
        runs = spec.grid_runs,
        n = spec.tasks,
        per = spec.grid_runs.div_ceil(spec.tasks),
    );
    emit_then(&text, Outcome::Success)
}
