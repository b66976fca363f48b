//! `gearc simulate`: compile a model, integrate it, and write its outputs (CSV, Arrow
//! IPC and Parquet), `summary.json` and plots; print a short summary.

use super::json::{plain, Reporter};
use super::run_plots::{file_stem, plot_output, title_context, PlotArgs, PlotOptions};
use super::{emit, interrupt, quantity, ModelArgs, Outcome};
use crate::analysis::Summary;
use crate::compile::Backend;
use crate::output::{
    write_arrow_ipc, write_arrow_ipc_chunks, write_csv, write_csv_chunks, write_series_parquet,
    write_series_parquet_chunks, Column, FolderLock, LockError, SampleSpool, Staging, SUMMARY,
};
use crate::pipeline::RunSettings;
use crate::signal::{Noise, NoiseLevel};
use crate::simulate::{Init, LinearSolver, SimOptions, SimResult};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Initial-state choice on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum InitArg {
    /// Static equilibrium under the loads with mean mesh stiffness (default).
    Equilibrium,
    /// Everything at zero.
    Zero,
}

/// Newton linear solver on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum LinearSolverArg {
    /// n x n LU using the second-order structure (default), stored dense for small
    /// models and sparse for large ones (from 40 coordinates, at most 35 % non-zero);
    /// the 2n x 2n dense LU where the structure does not apply (auxiliary states,
    /// --fd-jacobian).
    Structured,
    /// The structured solver with dense n x n LU, whatever the size.
    StructuredDense,
    /// The structured solver with sparse n x n LU over the Jacobian's pattern, whatever
    /// the size.
    StructuredSparse,
    /// 2n x 2n dense LU.
    Dense,
}

/// How the equations are evaluated, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum BackendArg {
    /// Machine code generated when the model is compiled (default).
    Native,
    /// The register-tape interpreter: about 2x slower evaluations, the reference the
    /// native code is tested against.
    Interpreter,
}

/// Measurement noise on the command line (`--noise 20dB --noise-seed 1`), added to every
/// output after the run: the dynamics never see it.
#[derive(Args, Debug, Clone)]
pub struct NoiseArgs {
    /// Gaussian noise on every output: a signal-to-noise ratio (`20dB`: the output's
    /// standard deviation over the noise RMS) or an absolute RMS in each output's SI unit
    /// (`1e-3`).
    #[arg(long)]
    noise: Option<String>,
    /// Limit the noise to a band, `LOW:HIGH` (e.g. `100Hz:5kHz`); default white.
    #[arg(long, requires = "noise")]
    noise_band: Option<String>,
    /// Seed of the noise generator; the same seed gives the same samples.
    #[arg(long, default_value_t = 0, requires = "noise")]
    noise_seed: u64,
}

impl NoiseArgs {
    /// The noise asked for, parsed; None without `--noise`.
    pub fn noise(&self) -> Result<Option<Noise>, String> {
        let Some(text) = &self.noise else {
            return Ok(None);
        };
        let t = text.trim();
        let level = match t.strip_suffix("dB") {
            Some(db) => match db.trim().parse::<f64>() {
                Ok(d) if d.is_finite() => NoiseLevel::SnrDb(d),
                _ => return Err(format!("--noise: expected a ratio such as 20dB, got `{text}`")),
            },
            None => match t.parse::<f64>() {
                Ok(r) if r.is_finite() && r >= 0.0 => NoiseLevel::Rms(r),
                _ => {
                    return Err(format!(
                        "--noise: expected a ratio such as 20dB or an RMS level such as 1e-3, got `{text}`"
                    ))
                }
            },
        };
        let band = match &self.noise_band {
            None => None,
            Some(b) => {
                let (low, high) = b.split_once(':').ok_or_else(|| {
                    format!("--noise-band: expected LOW:HIGH such as 100Hz:5kHz, got `{b}`")
                })?;
                let low = if low.trim().trim_end_matches("Hz").trim() == "0" {
                    0.0
                } else {
                    quantity::frequency(low).map_err(|e| format!("--noise-band: {e}"))?
                };
                let high = quantity::frequency(high).map_err(|e| format!("--noise-band: {e}"))?;
                if high <= low {
                    return Err(format!("--noise-band: the band {b} is empty"));
                }
                Some((low, high))
            }
        };
        Ok(Some(Noise {
            level,
            band,
            seed: self.noise_seed,
        }))
    }
}

/// `--size-limit`'s default, as typed.
const SIZE_LIMIT_ARG: &str = "4GiB";

/// `--stream-above`'s default, as typed ([`crate::pipeline::DEFAULT_STREAM_ABOVE`]).
const STREAM_ABOVE_ARG: &str = "256MiB";

/// The solver settings on the command line, shared by `simulate`, `sweep` and
/// `regress`: each one given wins over the model's `simulation(...)` block, which wins
/// over gearc's defaults (see [`crate::pipeline::settings`]).
#[derive(Args, Debug, Clone)]
pub struct SolverArgs {
    /// End time (e.g. `3s`, `500ms`); default: the model's `simulation(t_end)`, else 3 s.
    #[arg(long)]
    t_end: Option<String>,
    /// Output sample rate (e.g. `10kHz`); default: the model's, else 10 kHz.
    #[arg(long)]
    rate: Option<String>,
    /// Relative tolerance, at most 1e-2; default: the model's, else 1e-4 (see
    /// docs/simulate.md).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance (m, rad and their rates); default: the model's, else 1e-7.
    #[arg(long)]
    atol: Option<f64>,
    /// Most solver steps between two output samples before giving up (CV_TOO_MUCH_WORK);
    /// default 200000.
    #[arg(long)]
    max_steps: Option<i64>,
}

impl SolverArgs {
    /// The settings stated, parsed (units on times and rates).
    pub fn run_settings(&self) -> Result<RunSettings, String> {
        Ok(RunSettings {
            t_end: self.t_end.as_deref().map(quantity::time).transpose()?,
            rate: self.rate.as_deref().map(quantity::frequency).transpose()?,
            rtol: self.rtol,
            atol: self.atol,
            max_steps: self.max_steps,
        })
    }

    /// The settings given, as command-line arguments (`["--rtol", "1e-6"]`), for a
    /// job script that runs the same sweep elsewhere.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in [
            ("t-end", self.t_end.clone()),
            ("rate", self.rate.clone()),
            ("rtol", self.rtol.map(|x| x.to_string())),
            ("atol", self.atol.map(|x| x.to_string())),
            ("max-steps", self.max_steps.map(|x| x.to_string())),
        ] {
            if let Some(v) = v {
                out.push(format!("--{name}"));
                out.push(v);
            }
        }
        out
    }

    /// The settings given, as command-line flags (` --rtol 1e-6`), for the command a
    /// report says reproduces it.
    pub fn flags(&self) -> String {
        self.to_args()
            .chunks(2)
            .map(|pair| format!(" {}", pair.join(" ")))
            .collect()
    }
}

/// The run settings on the command line of `simulate` and `sweep`: the solver's, and
/// the limits on what a run may cost and produce.
#[derive(Args, Debug, Clone)]
pub struct SettingsArgs {
    #[command(flatten)]
    solver: SolverArgs,
    /// Largest estimated memory, and output size, a run may need (e.g. `16GiB`): a run
    /// past it is refused before it starts, with its estimate.
    #[arg(long, default_value = SIZE_LIMIT_ARG)]
    size_limit: String,
    /// Keep a run whose output has a NaN or infinite sample as a success (a warning);
    /// by default it is an error (exit 2), with the output written.
    #[arg(long)]
    allow_nonfinite: bool,
}

impl SettingsArgs {
    /// The solver settings stated, parsed (units on times and rates).
    pub fn run_settings(&self) -> Result<RunSettings, String> {
        self.solver.run_settings()
    }

    /// The settings as command-line arguments again (those stated), for a job script
    /// that runs the same sweep elsewhere.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = self.solver.to_args();
        if self.size_limit != SIZE_LIMIT_ARG {
            a.extend(["--size-limit".to_string(), self.size_limit.clone()]);
        }
        if self.allow_nonfinite {
            a.push("--allow-nonfinite".into());
        }
        a
    }

    /// The size limit, bytes.
    pub fn size_limit(&self) -> Result<f64, String> {
        quantity::bytes(&self.size_limit).map_err(|e| format!("--size-limit: {e}"))
    }

    /// Whether a non-finite output sample is allowed.
    pub fn allow_nonfinite(&self) -> bool {
        self.allow_nonfinite
    }
}

/// Arguments of `gearc simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    settings: SettingsArgs,
    /// Initial state.
    #[arg(long, value_enum, default_value = "equilibrium")]
    init: InitArg,
    /// Use CVODE's finite-difference Jacobian instead of the symbolic one.
    #[arg(long)]
    fd_jacobian: bool,
    /// Run on when the response grows without bound (by default the run stops with
    /// exit 2 and says how fast and where it grows, keeping the output up to there).
    #[arg(long)]
    allow_growth: bool,
    /// Newton linear solver.
    #[arg(long, value_enum, default_value = "structured")]
    linear_solver: LinearSolverArg,
    /// How the equations are evaluated.
    #[arg(long, value_enum, default_value = "native")]
    backend: BackendArg,
    #[command(flatten)]
    noise: NoiseArgs,
    #[command(flatten)]
    plots: PlotArgs,
    /// Output folder; default: `out/<model>` (plus `-case<N>`).
    #[arg(short = 'o', long)]
    out: Option<PathBuf>,
    /// Sample memory above which the samples are written to disk as the run produces
    /// them instead of held (e.g. `1GiB`); the files are the same either way.
    #[arg(long, default_value = STREAM_ABOVE_ARG)]
    stream_above: String,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    /// No progress bar and no summary on stdout.
    #[arg(short, long)]
    quiet: bool,
    /// Print the run as a `gearc/1` JSON document on stdout instead of the summary
    /// (docs/json.md); errors too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Default output folder for a model path and case.
pub fn default_out_dir(model: &Path, case: Option<&str>) -> PathBuf {
    let stem = model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    let name = match case {
        Some(c) => format!("{stem}-case{}", file_stem(c)),
        None => stem,
    };
    Path::new("out").join(name)
}

/// Writes the time series of a result to `outputs.csv`, `outputs.arrow` and
/// `outputs.parquet`.
pub fn write_series(dir: &Path, r: &SimResult) -> Result<(), String> {
    let mut cols = vec![Column::new("time", "s", r.t.clone())];
    for ((name, unit), v) in r.outputs.iter().zip(&r.columns) {
        cols.push(Column::new(name.clone(), unit.clone(), v.clone()));
    }
    write_csv(dir.join("outputs.csv"), &cols).map_err(|e| e.to_string())?;
    write_arrow_ipc(dir.join("outputs.arrow"), &cols).map_err(|e| e.to_string())?;
    write_series_parquet(dir.join("outputs.parquet"), &cols).map_err(|e| e.to_string())?;
    Ok(())
}

/// [`write_series`] for samples streamed to disk: the same files, written a chunk of
/// rows at a time from the spool (the CSV byte for byte the same).
fn write_spooled_series(dir: &Path, spool: &SampleSpool) -> Result<(), String> {
    let header = spool.columns();
    write_csv_chunks(dir.join("outputs.csv"), header, spool.chunks()).map_err(|e| e.to_string())?;
    write_arrow_ipc_chunks(dir.join("outputs.arrow"), header, spool.chunks())
        .map_err(|e| e.to_string())?;
    write_series_parquet_chunks(
        dir.join("outputs.parquet"),
        header,
        spool.chunks(),
        spool.chunk_rows(),
    )
    .map_err(|e| e.to_string())
}

/// Every output's plots into `dir/plots`, the samples from memory or, for a streamed
/// run, one output at a time from its spool.
fn write_plots(dir: &Path, run: &crate::pipeline::Run, opts: &PlotOptions) -> Result<(), String> {
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| format!("{}: {e}", plots.display()))?;
    let (r, summary) = (&run.result, &run.summary);
    let outputs = r.outputs.iter().zip(&summary.outputs).enumerate();
    match &run.spool {
        None => {
            for (j, (o, s)) in outputs {
                plot_output(&plots, o, &r.t, &r.columns[j], s, summary.rate, opts)?;
            }
        }
        Some(spool) => {
            let t = spool.read_column(0).map_err(|e| e.to_string())?;
            for (j, (o, s)) in outputs {
                let x = spool.read_column(j + 1).map_err(|e| e.to_string())?;
                plot_output(&plots, o, &t, &x, s, summary.rate, opts)?;
            }
        }
    }
    Ok(())
}

/// Samples the run kept (in memory or streamed).
fn sample_rows(run: &crate::pipeline::Run) -> usize {
    run.spool
        .as_ref()
        .map_or(run.result.t.len(), SampleSpool::rows)
}

/// The time of the run's last sample, s (0 when it has none).
fn last_time(run: &crate::pipeline::Run) -> f64 {
    match &run.spool {
        None => run.result.t.last().copied(),
        Some(s) => s.rows().checked_sub(1).and_then(|i| s.value(0, i).ok()),
    }
    .unwrap_or(0.0)
}

fn progress_bar(quiet: bool) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template("{spinner} simulating [{bar:40}] {percent:>3}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    Some(pb)
}

/// The files a run writes, which a new run replaces as a set.
const RUN_FILES: [&str; 5] = [
    "outputs.csv",
    "outputs.arrow",
    "outputs.parquet",
    "plots",
    SUMMARY,
];

/// Everything but the run settings, from the command line.
fn base_options(a: &SimulateArgs) -> SimOptions {
    SimOptions {
        init: match a.init {
            InitArg::Equilibrium => Init::Equilibrium,
            InitArg::Zero => Init::Zero,
        },
        analytic_jacobian: !a.fd_jacobian,
        runaway_guard: !a.allow_growth,
        linear_solver: match a.linear_solver {
            LinearSolverArg::Structured => LinearSolver::Structured,
            LinearSolverArg::StructuredDense => LinearSolver::StructuredDense,
            LinearSolverArg::StructuredSparse => LinearSolver::StructuredSparse,
            LinearSolverArg::Dense => LinearSolver::Dense,
        },
        backend: match a.backend {
            BackendArg::Native => Backend::Native,
            BackendArg::Interpreter => Backend::Interpreter,
        },
        ..SimOptions::default()
    }
}

/// The content of `summary.json` but its `files` list: the run's summary and its first
/// non-finite sample (null when none); the Python package's `Run.summary`.
pub fn summary_value(run: &crate::pipeline::Run) -> Result<serde_json::Value, String> {
    let mut value = serde_json::to_value(&run.summary).map_err(|e| format!("summary.json: {e}"))?;
    if let Some(obj) = value.as_object_mut() {
        obj.insert(
            "nonfinite".into(),
            serde_json::json!(run.nonfinite.as_ref().map(|n| n.to_string())),
        );
    }
    Ok(value)
}

/// Writes the set of files into the staging folder, `summary.json` last (listing the
/// files beside it); the first failure is returned.
fn write_set(
    dir: &Path,
    run: &crate::pipeline::Run,
    plots: Option<&PlotOptions>,
) -> Result<(), String> {
    match &run.spool {
        None => write_series(dir, &run.result)?,
        Some(spool) => write_spooled_series(dir, spool)?,
    }
    let mut files = vec!["outputs.csv", "outputs.arrow", "outputs.parquet"];
    if let Some(plots) = plots.filter(|_| sample_rows(run) > 1) {
        match write_plots(dir, run, plots) {
            Ok(()) => files.push("plots"),
            Err(e) => {
                // The numbers matter more than their pictures: the set goes on without.
                eprintln!("warning: no plots: {e}");
                let _ = std::fs::remove_dir_all(dir.join("plots"));
            }
        }
    }
    let mut value = summary_value(run)?;
    if let Some(obj) = value.as_object_mut() {
        obj.insert("files".into(), serde_json::json!(files));
    }
    let text = serde_json::to_string_pretty(&value).map_err(|e| format!("summary.json: {e}"))?;
    std::fs::write(dir.join(SUMMARY), text).map_err(|e| format!("summary.json: {e}"))
}

/// Locks the output folder (one writer at a time: a second run into it is refused, not
/// interleaved) and opens a staging folder in it; the failure is reported and returned.
fn lock_and_stage(out_dir: &Path, report: Reporter) -> Result<(FolderLock, Staging), Outcome> {
    let fail = |m: String| {
        report.fail_plain(
            "output",
            &format!("cannot write the outputs: {m}"),
            Outcome::OutputFailed,
        )
    };
    std::fs::create_dir_all(out_dir)
        .map_err(|e| fail(format!("cannot create {}: {e}", out_dir.display())))?;
    let lock = match FolderLock::acquire(out_dir, "gearc simulate") {
        Ok(l) => l,
        Err(e @ LockError::Held { .. }) => {
            return Err(report.fail_plain("locked", &e.to_string(), Outcome::UserError));
        }
        Err(e) => return Err(fail(e.to_string())),
    };
    let staging = Staging::new(out_dir).map_err(|e| fail(e.to_string()))?;
    Ok((lock, staging))
}

/// Loads the model and resolves its settings and measurement noise; the failure is
/// reported.
fn prepare_run(
    a: &SimulateArgs,
    report: Reporter,
) -> Result<(crate::pipeline::Prepared, SimOptions, f64, Option<Noise>), Outcome> {
    let (opts, settings, limit, noise) = match (
        a.model.load_options(),
        a.settings.run_settings(),
        a.settings.size_limit(),
        a.noise.noise(),
    ) {
        (Ok(o), Ok(s), Ok(l), Ok(n)) => (o, s, l, n),
        (Err(e), _, _, _) | (_, Err(e), _, _) | (_, _, Err(e), _) | (_, _, _, Err(e)) => {
            return Err(report.fail_plain("arguments", &e, Outcome::UserError))
        }
    };
    // The model is loaded once: its simulation block and case come with it.
    let prepared =
        crate::pipeline::prepare(&a.model.model, &opts).map_err(|e| report.fail_pipeline(&e))?;
    if !prepared.warnings.is_empty() {
        eprint!("{}", prepared.warnings);
    }
    let sim = settings
        .resolve(&prepared.model.simulation, &base_options(a))
        .map_err(|e| report.fail_plain("settings", &e.to_string(), Outcome::UserError))?;
    Ok((prepared, sim, limit, noise))
}

/// Runs `gearc simulate`.
pub fn run(a: &SimulateArgs) -> Outcome {
    let report = Reporter { json: a.json };
    // Installed first, so that Ctrl-C while the model loads stops the run cleanly too.
    let stop = interrupt::flag();
    let (prepared, mut sim, limit, noise) = match prepare_run(a, report) {
        Ok(p) => p,
        Err(o) => return o,
    };
    let stream_above = match quantity::bytes(&a.stream_above) {
        Ok(b) => b,
        Err(e) => {
            let m = format!("--stream-above: {e}");
            return report.fail_plain("arguments", &m, Outcome::UserError);
        }
    };
    sim.interrupt = Some(stop.clone());
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&a.model.model, prepared.model.case.as_deref()));
    let context = title_context(
        &prepared.model.name,
        prepared.model.case_label().as_deref(),
        &a.model.sets,
    );
    let plot_options = match a.plots.resolve(context) {
        Ok(o) => o,
        Err(e) => return report.fail_plain("arguments", &e, Outcome::UserError),
    };
    let streamed = crate::pipeline::streams(&prepared, &sim, stream_above);
    if streamed {
        // Refused before the folder is touched, as a run held in memory would be.
        let estimate = crate::pipeline::Estimate::of_run(&prepared.system, &sim).streamed();
        if let Err(e) = estimate.check(limit) {
            return report.fail_pipeline(&e.into());
        }
    }
    // A streamed run writes its samples into the staging folder as they come: the
    // folder is locked and staged before it starts.
    let mut staged = None;
    if streamed {
        match lock_and_stage(&out_dir, report) {
            Ok(pair) => staged = Some(pair),
            Err(o) => return o,
        }
    }
    let pb = progress_bar(a.quiet);
    let started = Instant::now();
    let progress = |f: f64| {
        if let Some(pb) = &pb {
            if started.elapsed() > Duration::from_secs(1) {
                pb.set_position((f * 1000.0) as u64);
            }
        }
    };
    let executed = match &staged {
        Some((_, staging)) => crate::pipeline::execute_streamed(
            prepared,
            &sim,
            limit,
            noise.as_ref(),
            &staging.path().join(SPOOL_FILE),
            progress,
        ),
        None => {
            crate::pipeline::execute_with_noise(prepared, &sim, limit, noise.as_ref(), progress)
        }
    };
    let mut run = match executed {
        Ok(r) => r,
        Err(e @ crate::pipeline::PipelineError::Spool(_)) => {
            let text = format!(
                "{e}  {} is left as it was before this run\n",
                out_dir.display()
            );
            return report.fail(&e.located(), &text, Outcome::OutputFailed);
        }
        Err(e) => return report.fail_pipeline(&e),
    };
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    if interrupt::requested(&stop) {
        return interrupted(report, last_time(&run), &out_dir);
    }
    let (_lock, staging) = match staged {
        Some(pair) => pair,
        None => match lock_and_stage(&out_dir, report) {
            Ok(pair) => pair,
            Err(o) => return o,
        },
    };
    let t_last = last_time(&run);
    let written =
        write_set(staging.path(), &run, (!a.no_plots).then_some(&plot_options)).and_then(|()| {
            // The spool is not part of the set: removed before the set moves into place.
            run.spool
                .take()
                .map_or(Ok(()), SampleSpool::remove)
                .map_err(|e| e.to_string())
        });
    if written.is_ok() && interrupt::requested(&stop) {
        // Ctrl-C while the files were written: the staged set is dropped, not moved.
        return interrupted(report, t_last, &out_dir);
    }
    let written = written.and_then(|()| staging.commit(&RUN_FILES).map_err(|e| e.to_string()));
    if let Err(e) = written {
        let text = format!(
            "error: writing the outputs: {e}\n  {} is left as it was before this run\n",
            out_dir.display()
        );
        return report.fail(&plain("output", e), &text, Outcome::OutputFailed);
    }
    finish(a, report, &run, t_last, &out_dir)
}

/// The name of a streamed run's samples in its staging folder (removed before the set
/// moves into place).
const SPOOL_FILE: &str = ".samples.f64";

/// Reports a run stopped by Ctrl-C: nothing of it was moved into the folder.
fn interrupted(report: Reporter, t: f64, out_dir: &Path) -> Outcome {
    let message = format!(
        "interrupted at t = {t:.6} s: nothing written, {} is left as it was",
        out_dir.display()
    );
    report.fail_plain("interrupted", &message, Outcome::Interrupted)
}

/// The end of a run that wrote its files: the summary (text or JSON), then the run's
/// own failure (the solver, a non-finite sample) if any.
fn finish(
    a: &SimulateArgs,
    report: Reporter,
    run: &crate::pipeline::Run,
    t_last: f64,
    out_dir: &Path,
) -> Outcome {
    if !a.quiet && !a.json {
        if let Err(o) = emit(&summary_text(&run.summary, &run.model, out_dir)) {
            return o;
        }
    }
    if let Some(e) = &run.result.error {
        let text = format!(
            "error: {e}\n  the output up to t = {t_last:.6} s is in {}\n",
            out_dir.display()
        );
        return report.fail(&plain("simulation", e.to_string()), &text, Outcome::Failure);
    }
    if let Some(n) = &run.nonfinite {
        if a.settings.allow_nonfinite() {
            eprintln!("warning: {n}");
        } else {
            let text = format!(
                "error: {n}\n  the output is in {}; --allow-nonfinite accepts such a run\n",
                out_dir.display()
            );
            return report.fail(&plain("nonfinite", n.to_string()), &text, Outcome::Failure);
        }
    }
    if !a.json {
        return Outcome::Success;
    }
    match summary_value(run) {
        Ok(summary) => Reporter::success(
            "simulate",
            serde_json::json!({
                "out": out_dir.display().to_string(),
                "files": RUN_FILES
                    .iter()
                    .filter(|f| out_dir.join(f).exists())
                    .collect::<Vec<_>>(),
                "summary": summary,
            }),
            Outcome::Success,
        ),
        Err(e) => report.fail_plain("internal", &e, Outcome::Failure),
    }
}

/// The short summary printed after a run: the model's primary outputs (else its first
/// six) with their indicators, and the solver's counters.
/// Names joined with commas, the middle of a long list elided (`a, b, ..., z (8)`).
fn name_list(names: &[String]) -> String {
    if names.len() <= 4 {
        return names.join(", ");
    }
    format!(
        "{}, {}, ..., {} ({} meshes)",
        names[0],
        names[1],
        names[names.len() - 1],
        names.len()
    )
}

fn summary_text(s: &Summary, model: &crate::model::InstanceModel, dir: &Path) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{}{}: {} s at {} Hz, rtol {:e}, {} start",
        s.model,
        s.case
            .as_deref()
            .map(|c| format!(" (case {c})"))
            .unwrap_or_default(),
        s.t_end,
        s.rate,
        s.rtol,
        s.init
    );
    for stage in crate::analysis::stages(&s.meshes) {
        let names: Vec<String> = stage.iter().map(|m| m.name.clone()).collect();
        let _ = writeln!(
            t,
            "mesh frequency f_m = {:.4} Hz: {}",
            stage[0].frequency,
            name_list(&names)
        );
    }
    let primary: Vec<&str> = model
        .outputs
        .iter()
        .filter(|o| o.primary)
        .map(|o| o.name.as_str())
        .collect();
    let preferred: Vec<_> = s
        .outputs
        .iter()
        .filter(|o| primary.contains(&o.name.as_str()))
        .collect();
    let shown: Vec<_> = if preferred.is_empty() {
        s.outputs.iter().take(6).collect()
    } else {
        preferred
    };
    let _ = writeln!(
        t,
        "{:<16} {:>12} {:>10} {:>12} {:>12}",
        "output", "RMS", "kurtosis", "f_m amp", "peak"
    );
    for o in shown {
        let _ = writeln!(
            t,
            "{:<16} {:>12.4e} {:>10.3} {:>12.4e} {:>12.4e}  {}",
            o.name,
            o.indicators.rms,
            o.indicators.kurtosis,
            o.fm_amplitude,
            o.indicators.peak,
            o.unit
        );
    }
    let st = &s.stats;
    let _ = writeln!(
        t,
        "{} steps ({}), {} RHS and {} Jacobian evaluations, {} contact events, {} stop times; integration {:.2} s (compile {:.3} s)",
        st.solver.steps,
        st.method,
        st.solver.rhs_evals,
        st.solver.jac_evals,
        st.contact_events,
        st.stop_times,
        st.wall_time,
        s.compile_time
    );
    let _ = writeln!(t, "results in {}", dir.display());
    t
}

#[cfg(test)]
mod tests {
    use crate::simulate::{DEFAULT_ATOL, DEFAULT_RTOL};
    use clap::CommandFactory;

    #[test]
    fn the_typed_defaults_are_the_pipeline_limits() {
        use super::{quantity, SIZE_LIMIT_ARG, STREAM_ABOVE_ARG};
        use crate::pipeline::{DEFAULT_SIZE_LIMIT, DEFAULT_STREAM_ABOVE};
        assert_eq!(quantity::bytes(SIZE_LIMIT_ARG), Ok(DEFAULT_SIZE_LIMIT));
        assert_eq!(quantity::bytes(STREAM_ABOVE_ARG), Ok(DEFAULT_STREAM_ABOVE));
    }

    #[test]
    fn help_states_the_default_tolerances() {
        let mut cli = super::super::Cli::command();
        let help = cli
            .find_subcommand_mut("simulate")
            .expect("simulate subcommand")
            .render_help()
            .to_string();
        let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
        for v in [DEFAULT_RTOL, DEFAULT_ATOL] {
            assert!(help.contains(&format!("else {v:e}")), "{help}");
        }
    }
}
