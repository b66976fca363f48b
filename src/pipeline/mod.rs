//! The front half of the pipeline for one model file: load (parse + elaborate), then
//! assemble the equations; and [`execute`], the rest of one run (estimate, compile,
//! integrate, summarise), shared by simulate, sweep and regress. Each stage's error keeps
//! what the user needs to see: located diagnostics for the language, a located message
//! for assembly, the estimate for a run too large to start.

pub mod budget;
pub mod settings;
pub mod streamed;

use crate::assemble::{assemble, EquationSystem};
use crate::lang::{self, Diagnostic, LoadOptions, Sources};
use crate::model::InstanceModel;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use budget::{Estimate, TooLarge, DEFAULT_SIZE_LIMIT, DEFAULT_STREAM_ABOVE};
pub use settings::{RunSettings, SettingsError};
pub use streamed::{execute_streamed, streams};

/// A model loaded and assembled.
pub struct Prepared {
    /// The elaborated instance model.
    pub model: InstanceModel,
    /// Its equations.
    pub system: EquationSystem,
    /// Warnings from elaboration, rendered.
    pub warnings: String,
    /// Seconds spent loading (parse, elaborate, stiffness tables).
    pub load_time: f64,
    /// Seconds spent assembling the equations.
    pub assemble_time: f64,
}

/// Why a model could not be prepared or run.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The path is not a regular file (a directory, a FIFO, a device): reading it could
    /// block forever or never end.
    #[error("error: {path}: is {kind}, not a model file; give the path of a .gear file\n")]
    NotAFile {
        /// The path given.
        path: PathBuf,
        /// What it is (`a directory`, `a FIFO`, ...).
        kind: &'static str,
    },
    /// The language rejected the model; the diagnostics, rendered, and the first error.
    #[error("{0}")]
    Load(Box<Rendered>),
    /// Assembly rejected the model; the located message, rendered, and as values.
    #[error("{0}")]
    Assemble(Box<Rendered>),
    /// A run setting outside the sane range.
    #[error("error: {0}\n")]
    Settings(#[from] SettingsError),
    /// The run would need more memory or disk than allowed.
    #[error("error: {0}\n")]
    TooLarge(#[from] TooLarge),
    /// The samples of a run streamed to disk could not be written or read back.
    #[error("error: the samples streamed to disk: {0}\n")]
    Spool(#[from] crate::output::OutputError),
}

/// Diagnostics rendered for people, with the first error as plain values for tools.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The rendered text (ariadne, no colour).
    pub text: String,
    /// The first error's code, message and place.
    pub first: Option<crate::lang::Located>,
}

impl Rendered {
    /// Renders `diags` against `sources`.
    pub fn new(diags: &[Diagnostic], sources: &Sources) -> Rendered {
        Rendered {
            text: lang::render(diags, sources),
            first: crate::lang::Located::first_error(diags, sources),
        }
    }
}

impl std::fmt::Display for Rendered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

impl PipelineError {
    /// The error as plain values: the model's first diagnostic (with its place), else a
    /// code for the kind of failure (`E0006` for a path that is not a file, `settings`,
    /// `too-large`) and the message.
    pub fn located(&self) -> crate::lang::Located {
        let plain = |code: &str| crate::lang::Located {
            code: code.to_string(),
            message: self
                .to_string()
                .trim()
                .trim_start_matches("error: ")
                .to_string(),
            file: None,
            line: None,
            column: None,
        };
        match self {
            PipelineError::Load(r) | PipelineError::Assemble(r) => {
                r.first.clone().unwrap_or_else(|| plain("model"))
            }
            PipelineError::NotAFile { path, .. } => crate::lang::Located {
                file: Some(path.display().to_string()),
                ..plain(crate::lang::diag::codes::CANNOT_READ)
            },
            PipelineError::Settings(_) => plain("settings"),
            PipelineError::TooLarge(_) => plain("too-large"),
            PipelineError::Spool(_) => plain("output"),
        }
    }
}

/// What a path is, when it is not a regular file; `None` for a regular file or a path
/// that cannot be read (the language reports that with its own message).
pub fn special_file_kind(path: &Path) -> Option<&'static str> {
    let ft = std::fs::metadata(path).ok()?.file_type();
    if ft.is_file() {
        return None;
    }
    if ft.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if ft.is_char_device() {
            return Some("a character device");
        }
        if ft.is_block_device() {
            return Some("a block device");
        }
        if ft.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// The located diagnostic of an assembly error, with its code.
pub fn assemble_diagnostic(e: &crate::assemble::AssembleError) -> Diagnostic {
    Diagnostic::error(e.code(), e.message.clone()).at(&e.span, "declared here")
}

fn render_assemble_error(e: &crate::assemble::AssembleError, sources: &Sources) -> Box<Rendered> {
    Box::new(Rendered::new(&[assemble_diagnostic(e)], sources))
}

/// Loads and assembles a model file (a regular file: FIFOs and devices are refused
/// before anything reads them), computing its stiffness tables afresh.
pub fn prepare(path: &Path, opts: &LoadOptions) -> Result<Prepared, PipelineError> {
    prepare_with(path, opts, &crate::mesh_stiffness::StiffnessCache::new())
}

/// [`prepare`] with the caller's stiffness cache: the runs of a sweep or a regression
/// share one, so that only the tables a parameter changes are computed again.
pub fn prepare_with(
    path: &Path,
    opts: &LoadOptions,
    cache: &crate::mesh_stiffness::StiffnessCache,
) -> Result<Prepared, PipelineError> {
    if let Some(kind) = special_file_kind(path) {
        return Err(PipelineError::NotAFile {
            path: path.to_path_buf(),
            kind,
        });
    }
    let t0 = Instant::now();
    let loaded = lang::load_with(path, opts, cache)
        .map_err(|f| PipelineError::Load(Box::new(Rendered::new(&f.diagnostics, &f.sources))))?;
    let load_time = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let system = assemble(&loaded.model)
        .map_err(|e| PipelineError::Assemble(render_assemble_error(&e, &loaded.sources)))?;
    Ok(Prepared {
        warnings: lang::render(&loaded.warnings, &loaded.sources),
        model: loaded.model,
        system,
        load_time,
        assemble_time: t1.elapsed().as_secs_f64(),
    })
}

/// The first sample of an output that is NaN or infinite.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite {
    /// The output's name.
    pub output: String,
    /// The time of its first non-finite sample, s.
    pub time: f64,
    /// The value there (NaN, inf or -inf).
    pub value: f64,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "output `{}` is {} from t = {} s on (a square root of a negative number or a \
             division by zero in its expression?)",
            self.output, self.value, self.time
        )
    }
}

/// The earliest non-finite sample over all outputs of a result (ties: the first output).
pub fn first_nonfinite(r: &crate::simulate::SimResult) -> Option<NonFinite> {
    let mut best: Option<(usize, usize)> = None;
    for (j, col) in r.columns.iter().enumerate() {
        if let Some(i) = col.iter().position(|v| !v.is_finite()) {
            if best.is_none_or(|(bi, _)| i < bi) {
                best = Some((i, j));
            }
        }
    }
    let (i, j) = best?;
    Some(NonFinite {
        output: r.outputs[j].0.clone(),
        time: r.t.get(i).copied().unwrap_or(f64::NAN),
        value: r.columns[j][i],
    })
}

/// One complete run of a model file: load, assemble, compile, integrate, summarise.
pub struct Run {
    /// The elaborated model.
    pub model: InstanceModel,
    /// The sampled outputs and how the integration went.
    pub result: crate::simulate::SimResult,
    /// The summary written to `summary.json`.
    pub summary: crate::analysis::Summary,
    /// The first NaN or infinite output sample, if any.
    pub nonfinite: Option<NonFinite>,
    /// The samples, when they were streamed to disk ([`streamed::execute_streamed`]):
    /// then `result.t` and `result.columns` are empty.
    pub spool: Option<crate::output::SampleSpool>,
}

/// Runs a model file with fully resolved options and the default size limit;
/// `progress` receives the fraction done. See [`execute`].
pub fn run(
    path: &Path,
    load: &LoadOptions,
    sim: &crate::simulate::SimOptions,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    execute(prepare(path, load)?, sim, DEFAULT_SIZE_LIMIT, progress)
}

/// Runs a prepared model: refuses it when its [`Estimate`] exceeds `size_limit` bytes,
/// else compiles, integrates and summarises it. A failed integration still returns a
/// [`Run`] (with `result.error` set and the output up to the failure).
pub fn execute(
    p: Prepared,
    sim: &crate::simulate::SimOptions,
    size_limit: f64,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    execute_with_noise(p, sim, size_limit, None, progress)
}

/// [`execute`], then measurement `noise` added to every sampled output before the
/// summary (the integration never sees it), as a sensor would record them.
pub fn execute_with_noise(
    p: Prepared,
    sim: &crate::simulate::SimOptions,
    size_limit: f64,
    noise: Option<&crate::signal::Noise>,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    execute_inner(p, sim, size_limit, noise, None, progress)
}

/// [`execute_with_noise`] taking the compiled model from `cache` when an earlier run
/// compiled the same equations (a sweep's or a regression's points that change only
/// tables, such as the crack level): the same code with this run's tables, so the
/// results are those of a fresh compile, bit for bit.
pub fn execute_cached(
    p: Prepared,
    sim: &crate::simulate::SimOptions,
    size_limit: f64,
    noise: Option<&crate::signal::Noise>,
    cache: &crate::compile::CompileCache,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    execute_inner(p, sim, size_limit, noise, Some(cache), progress)
}

fn execute_inner(
    p: Prepared,
    sim: &crate::simulate::SimOptions,
    size_limit: f64,
    noise: Option<&crate::signal::Noise>,
    cache: Option<&crate::compile::CompileCache>,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    Estimate::of_run(&p.system, sim).check(size_limit)?;
    let started = Started::new(p, sim, cache);
    let mut result =
        crate::simulate::simulate(&started.compiled, &started.breakpoints, sim, progress);
    if let Some(noise) = noise {
        noise.apply(&mut result.columns, sim.rate);
    }
    let outputs = crate::analysis::summarize_outputs(&result, sim.rate, &started.meshes, 30);
    let summary = started.summary(sim, noise, outputs, &result);
    Ok(Run {
        nonfinite: first_nonfinite(&result),
        model: started.model,
        result,
        summary,
        spool: None,
    })
}

/// A run compiled and ready to integrate: what [`execute_with_noise`] and
/// [`streamed::execute_streamed`] share before and after the integration.
struct Started {
    model: InstanceModel,
    compiled: crate::compile::CompiledModel,
    breakpoints: Vec<f64>,
    meshes: Vec<crate::analysis::MeshFrequencies>,
    mesh_freqs: Vec<f64>,
    compile_time: f64,
}

impl Started {
    /// Compiles `p` (or takes its compiled equations from `cache`) and finds its stop
    /// times up to `sim.t_end`.
    fn new(
        p: Prepared,
        sim: &crate::simulate::SimOptions,
        cache: Option<&crate::compile::CompileCache>,
    ) -> Started {
        let t0 = Instant::now();
        let mesh_freqs = crate::analysis::distinct_frequencies(
            p.system.mesh_kinematics.iter().map(|k| k.frequency),
        );
        let meshes = crate::analysis::mesh_frequencies(&p.model, &p.system.mesh_kinematics);
        let breakpoints = p.system.breakpoints(sim.t_end);
        let compiled = match cache {
            Some(cache) => cache.compile(p.system, sim.backend).0,
            None => crate::compile::CompiledModel::with_backend(p.system, sim.backend),
        };
        Started {
            model: p.model,
            compiled,
            breakpoints,
            meshes,
            mesh_freqs,
            compile_time: t0.elapsed().as_secs_f64(),
        }
    }

    /// The run's summary, from its outputs' summaries and how the integration went.
    fn summary(
        &self,
        sim: &crate::simulate::SimOptions,
        noise: Option<&crate::signal::Noise>,
        outputs: Vec<crate::analysis::OutputSummary>,
        result: &crate::simulate::SimResult,
    ) -> crate::analysis::Summary {
        crate::analysis::Summary {
            model: self.model.name.clone(),
            case: self.model.case.clone(),
            parameters: self.model.parameters.clone(),
            t_end: sim.t_end,
            rate: sim.rate,
            rtol: sim.rtol,
            atol: sim.atol,
            init: format!("{:?}", sim.init).to_lowercase(),
            noise: noise.copied(),
            mesh_frequency: self.mesh_freqs.first().copied(),
            mesh_frequencies: self.mesh_freqs.clone(),
            outputs,
            meshes: self.meshes.clone(),
            stats: result.stats.clone(),
            compile_time: self.compile_time,
            backend: self.compiled.backend(),
            error: result.error.as_ref().map(|e| e.to_string()),
        }
    }
}

/// The worker count to use for `requested` threads (0: one per core): at most the
/// machine's cores unless `force`, with a warning when capped.
pub fn worker_count(requested: usize, force: bool) -> (usize, Option<String>) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if requested == 0 {
        (cores, None)
    } else if requested > cores && !force {
        (
            cores,
            Some(format!(
                "--jobs {requested} is more than this machine's {cores} cores; using {cores} \
                 (--force-jobs keeps {requested})"
            )),
        )
    } else {
        (requested, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(special_file_kind(dir.path()), Some("a directory"));
        let f = dir.path().join("m.gear");
        std::fs::write(&f, "").unwrap();
        assert_eq!(special_file_kind(&f), None);
        assert_eq!(special_file_kind(&dir.path().join("missing")), None);
        #[cfg(unix)]
        assert_eq!(
            special_file_kind(Path::new("/dev/null")),
            Some("a character device")
        );
    }

    #[test]
    fn jobs_are_capped_at_the_cores_unless_forced() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(worker_count(0, false), (cores, None));
        let (n, warn) = worker_count(100_000, false);
        assert_eq!(n, cores);
        assert!(warn.unwrap().contains("--force-jobs"));
        assert_eq!(worker_count(cores + 1, true), (cores + 1, None));
    }

    #[test]
    fn the_first_nonfinite_sample_is_found() {
        let r = crate::simulate::SimResult {
            t: vec![0.0, 0.1, 0.2],
            columns: vec![vec![1.0, 2.0, f64::NAN], vec![0.0, f64::INFINITY, 1.0]],
            outputs: vec![("a".into(), "m".into()), ("b".into(), "m".into())],
            stats: Default::default(),
            initial_state: vec![],
            error: None,
        };
        let n = first_nonfinite(&r).unwrap();
        assert_eq!((n.output.as_str(), n.time), ("b", 0.1));
        assert!(n.to_string().contains("`b`"));
    }
}
