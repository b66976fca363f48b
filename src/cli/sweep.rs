//! `gearc sweep` (a parameter grid run in parallel into a resumable results table, with
//! trend plots; `--status` for where a sharded sweep stands) and `gearc merge` (join the
//! tables of a sharded sweep): the command line's side; the work is in [`crate::sweep`].

use super::json::{plain, Reporter};
use super::simulate::SettingsArgs;
use super::{emit_then, quantity, Outcome};
use crate::cluster::slurm::{is_slurm_spec, resolve_shard, slurm_jobs};
use crate::lang::Located;
use crate::pipeline::{worker_count, DEFAULT_SIZE_LIMIT};
use crate::simulate::SimOptions;
use crate::sweep::plan::SweepRequest;
use crate::sweep::report::write_companions;
use crate::sweep::status::sweep_status;
use crate::sweep::{
    merge_tables, parse_axis, parse_cases, parse_shard, plan, run_sweep, ErrorKind, Plan,
    SweepError, SweepOptions,
};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The grid of a sweep and how each run is made, shared by `gearc sweep` and
/// `gearc cluster slurm` (which writes them into its job script).
#[derive(Args, Debug)]
pub struct GridArgs {
    /// A swept parameter: `crack=0:0.005:0.5` (inclusive range) or `crack=0,0.25,0.5`;
    /// repeat for a grid.
    #[arg(long = "param", value_name = "NAME=RANGE")]
    params: Vec<String>,
    /// Cases to sweep: `1..8`, `1,3,8` (default: the model's default case only).
    #[arg(long)]
    cases: Option<String>,
    /// Fixed overrides applied to every run.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    sets: Vec<String>,
    /// Outputs whose indicators go into the table (default: all), comma-separated.
    #[arg(long)]
    outputs: Option<String>,
    /// Also keep each run's time series (`series/<key>.arrow`).
    #[arg(long)]
    keep_series: bool,
    #[command(flatten)]
    settings: SettingsArgs,
}

impl GridArgs {
    /// The arguments again, as given, for a job script that runs the same sweep.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Vec::new();
        for p in &self.params {
            a.extend(["--param".to_string(), p.clone()]);
        }
        if let Some(c) = &self.cases {
            a.extend(["--cases".to_string(), c.clone()]);
        }
        for s in &self.sets {
            a.extend(["--set".to_string(), s.clone()]);
        }
        if let Some(o) = &self.outputs {
            a.extend(["--outputs".to_string(), o.clone()]);
        }
        if self.keep_series {
            a.push("--keep-series".into());
        }
        a.extend(self.settings.to_args());
        a
    }
}

/// Arguments of `gearc sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The model file (.gear).
    #[arg(required_unless_present = "status")]
    model: Option<PathBuf>,
    #[command(flatten)]
    grid: GridArgs,
    /// Run only slice K of N (`--shard 2/8`), for cluster job arrays; `--shard slurm/N`
    /// takes K from SLURM_ARRAY_TASK_ID (task IDs 1 to N; `slurm/0-M` for an array
    /// numbered from 0; bare `slurm` takes N from the array's declared range).
    #[arg(long)]
    shard: Option<String>,
    /// Worker threads (default: SLURM_CPUS_PER_TASK under Slurm, else all cores; at
    /// most the cores unless --force-jobs).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Use --jobs as given even past the machine's cores.
    #[arg(long)]
    force_jobs: bool,
    /// Output folder (results.csv, sweep.json, results.arrow, trends/).
    #[arg(short = 'o', long, required_unless_present = "status")]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Print the sweep's counts as a `gearc/1` JSON document on stdout (docs/json.md);
    /// errors too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Say which shards and runs of the sweep in these folders (one per shard) are
    /// done, failed or missing, and what to run again; exit 0 when every run is ok,
    /// 2 when some are not, 1 when the folders are not of one sweep.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["model", "out", "shard"])]
    status: Vec<PathBuf>,
}

/// Arguments of `gearc merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' results tables (`results.csv` files).
    inputs: Vec<PathBuf>,
    /// The merged table to write (must not exist; its folder is created).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Merge shards that lack runs of their slice (a warning names them) instead of
    /// refusing them.
    #[arg(long)]
    partial: bool,
    /// Print the merge's counts as a `gearc/1` JSON document on stdout (docs/json.md);
    /// errors too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// The exit code of a sweep error.
fn outcome_of(e: &SweepError) -> Outcome {
    match e.kind() {
        ErrorKind::User => Outcome::UserError,
        ErrorKind::Output => Outcome::OutputFailed,
        ErrorKind::Internal => Outcome::Failure,
    }
}

/// Prints a sweep error and returns its exit code.
pub(super) fn fail(e: &SweepError) -> Outcome {
    fail_with(e, Reporter { json: false })
}

/// A sweep error as plain values: the model's diagnostic, else the kind of failure.
fn located(e: &SweepError) -> Located {
    match e {
        SweepError::Model(p) => p.located(),
        _ => plain(
            match e.kind() {
                ErrorKind::User => "arguments",
                ErrorKind::Output => "output",
                ErrorKind::Internal => "internal",
            },
            e.to_string().trim().trim_start_matches("error: "),
        ),
    }
}

/// Reports a sweep error (with `--json`, also as a document) and returns its exit code.
fn fail_with(e: &SweepError, report: Reporter) -> Outcome {
    let text = e.to_string();
    let text = if text.starts_with("error:") || text.contains('\n') {
        text
    } else {
        format!("error: {text}\n")
    };
    report.fail(&located(e), &text, outcome_of(e))
}

/// A sweep's command line (model, grid, shard) as a checked [`Plan`].
pub(super) fn plan_of(
    model: &Path,
    a: &GridArgs,
    shard: Option<(usize, usize)>,
) -> Result<Plan, SweepError> {
    let axes = a
        .params
        .iter()
        .map(|p| {
            quantity::param_axis(p)
                .map_err(SweepError::Argument)
                .and_then(|p| parse_axis(&p))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut fixed = Vec::new();
    for s in &a.sets {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                fixed.push((k.trim().to_string(), v.trim().to_string()))
            }
            _ => {
                return Err(SweepError::Argument(format!(
                    "--set expects NAME=VALUE, got `{s}`"
                )))
            }
        }
    }
    let cases: Vec<Option<String>> = match &a.cases {
        Some(c) => parse_cases(c)?.into_iter().map(Some).collect(),
        None => vec![None],
    };
    let settings = a.settings.run_settings().map_err(SweepError::Argument)?;
    let outputs = super::name_list(a.outputs.as_deref());
    plan(&SweepRequest {
        model,
        cases: &cases,
        axes: &axes,
        fixed: &fixed,
        shard,
        settings: &settings,
        base: &SimOptions::default(),
        outputs: &outputs,
        size_limit: a.settings.size_limit().map_err(SweepError::Argument)?,
    })
}

/// `gearc sweep`'s grid arguments alone, for [`sweep_with_args`].
#[derive(clap::Parser, Debug)]
#[command(name = "sweep", no_binary_name = true)]
struct LibraryGrid {
    #[command(flatten)]
    grid: GridArgs,
}

/// A sweep for a library caller (the Python package), made exactly as `gearc sweep`
/// makes it: `args` are its grid and settings arguments (`--param crack=0:0.1:0.5`,
/// `--cases 1,3`, `--set`, `--outputs`, `--keep-series`, `--t-end`, ...), parsed by the
/// same definitions; the runs go into `out` with `jobs` workers (0: one per core) and
/// the companion files are written as `gearc sweep` writes them. `interrupt`, when set,
/// ends the unfinished runs (not recorded, so a later sweep runs them).
pub fn sweep_with_args(
    model: &Path,
    args: &[String],
    out: &Path,
    jobs: usize,
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
) -> Result<crate::sweep::run::Finished, SweepError> {
    use clap::Parser;
    let parsed = LibraryGrid::try_parse_from(args)
        .map_err(|e| SweepError::Argument(e.to_string().trim().to_string()))?;
    let mut plan = plan_of(model, &parsed.grid, None)?;
    plan.sim.interrupt = interrupt;
    let (jobs, _) = worker_count(jobs, false);
    let opts = SweepOptions {
        keep_series: parsed.grid.keep_series,
        jobs,
        allow_nonfinite: parsed.grid.settings.allow_nonfinite(),
        size_limit: parsed
            .grid
            .settings
            .size_limit()
            .unwrap_or(DEFAULT_SIZE_LIMIT),
    };
    let finished = run_sweep(&plan, &opts, out, |_, _| {})?;
    // As for `gearc sweep`: the table is the result; its companions are a convenience.
    if let Err(e) = write_companions(out, &finished.columns, &finished.rows, &finished.record) {
        eprintln!("warning: {e}");
    }
    Ok(finished)
}

/// The shard `--shard` asks for: `K/N`, or from the Slurm array task's environment.
fn shard_of(spec: Option<&str>) -> Result<Option<(usize, usize)>, SweepError> {
    match spec {
        None => Ok(None),
        Some(s) if is_slurm_spec(s) => {
            let sh = resolve_shard(s, &|k| std::env::var(k).ok()).map_err(SweepError::Argument)?;
            eprintln!("shard {}/{} (from {})", sh.k, sh.n, sh.origin);
            Ok(Some((sh.k, sh.n)))
        }
        Some(s) => parse_shard(s).map(Some),
    }
}

/// Runs `gearc sweep --status`: exit 0 when every run is ok, 2 when some are not.
fn status(dirs: &[PathBuf]) -> Outcome {
    match sweep_status(dirs) {
        Ok(st) => emit_then(
            &st.render(),
            if st.complete() {
                Outcome::Success
            } else {
                Outcome::Failure
            },
        ),
        Err(e) => fail(&e),
    }
}

/// Runs `gearc sweep`.
pub fn run(a: &SweepArgs) -> Outcome {
    if !a.status.is_empty() {
        return status(&a.status);
    }
    let (Some(model), Some(out)) = (&a.model, &a.out) else {
        eprintln!("error: gearc sweep needs a model and -o (or --status DIR...)");
        return Outcome::UserError;
    };
    let report = Reporter { json: a.json };
    // Installed first, so that Ctrl-C while the plan is checked stops cleanly too.
    let stop = super::interrupt::flag();
    let mut plan = match shard_of(a.shard.as_deref()).and_then(|sh| plan_of(model, &a.grid, sh)) {
        Ok(p) => p,
        Err(e) => return fail_with(&e, report),
    };
    plan.sim.interrupt = Some(stop);
    let requested = if a.jobs == 0 {
        slurm_jobs(&|k| std::env::var(k).ok()).unwrap_or(0)
    } else {
        a.jobs
    };
    let (jobs, warning) = worker_count(requested, a.force_jobs);
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    let opts = SweepOptions {
        keep_series: a.grid.keep_series,
        jobs,
        allow_nonfinite: a.grid.settings.allow_nonfinite(),
        size_limit: a.grid.settings.size_limit().unwrap_or(DEFAULT_SIZE_LIMIT),
    };
    let pb = if a.quiet || !std::io::stderr().is_terminal() {
        None
    } else {
        let pb = ProgressBar::with_draw_target(
            Some(plan.runs.len() as u64),
            ProgressDrawTarget::stderr(),
        );
        pb.set_style(
            ProgressStyle::with_template(
                "sweep [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(pb)
    };
    let started = std::time::Instant::now();
    let finished = run_sweep(&plan, &opts, out, |done, _| {
        if let Some(pb) = &pb {
            pb.set_position(done as u64);
        }
    });
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let finished = match finished {
        Ok(f) => f,
        Err(e) => return fail_with(&e, report),
    };
    let wall = started.elapsed().as_secs_f64();
    if crate::sweep::run::interrupted(&plan) {
        // The table has whole rows only; its companions are left for the run that
        // finishes it.
        let message = format!(
            "interrupted: {} runs done now, {} already in the table; re-run the same command \
             to finish the sweep in {}",
            finished.report.completed + finished.report.failed,
            finished.report.skipped,
            out.display()
        );
        return report.fail_plain("interrupted", &message, Outcome::Interrupted);
    }
    if let Err(e) = write_companions(out, &finished.columns, &finished.rows, &finished.record) {
        eprintln!("warning: {e}");
    }
    let counts = &finished.report;
    let outcome = if counts.failed > 0 {
        eprintln!("some runs failed: see the `status` and `error` columns of results.csv");
        Outcome::Failure
    } else {
        Outcome::Success
    };
    if a.json {
        let files: Vec<&str> = [
            "results.csv",
            "results.arrow",
            "results.parquet",
            "sweep.json",
        ]
        .into_iter()
        .filter(|f| out.join(f).exists())
        .collect();
        let fields = serde_json::json!({
            "out": out.display().to_string(),
            "total": counts.total,
            "completed": counts.completed,
            "skipped": counts.skipped,
            "failed": counts.failed,
            "wall_time": wall,
            "files": files,
            "columns": finished.columns,
            "units": finished.record.units,
        });
        return Reporter::success("sweep", fields, outcome);
    }
    let text = format!(
        "{} runs: {} done now, {} already in the table, {} failed; {:.1} s wall; results in {}\n",
        counts.total,
        counts.completed,
        counts.skipped,
        counts.failed,
        wall,
        out.join("results.csv").display()
    );
    emit_then(&text, outcome)
}

/// Runs `gearc merge`.
pub fn merge(a: &MergeArgs) -> Outcome {
    match merge_tables(&a.inputs, &a.out, a.partial) {
        Ok(r) => {
            for w in &r.warnings {
                eprintln!("warning: {w}");
            }
            if a.json {
                let fields = serde_json::json!({
                    "out": a.out.display().to_string(),
                    "runs": r.runs,
                    "duplicates": r.duplicates,
                    "warnings": r.warnings,
                });
                return Reporter::success("merge", fields, Outcome::Success);
            }
            emit_then(
                &format!(
                    "{} runs merged into {} ({} duplicate keys dropped)\n",
                    r.runs,
                    a.out.display(),
                    r.duplicates
                ),
                Outcome::Success,
            )
        }
        Err(e) => fail_with(&e, Reporter { json: a.json }),
    }
}
