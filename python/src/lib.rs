//! The extension module `gearc._gearc`: gearc's library called from Python.
//!
//! Each function takes plain values (paths, strings, numbers) and returns plain values
//! (`gearc/1` JSON text, columns as little-endian float64 bytes); the pure-Python
//! package `gearc` turns them into dicts, NumPy arrays and DataFrames. A model that the
//! language or assembly rejects raises `gearc.ModelError` with its code, message, file,
//! line and column. Long work runs on a worker thread with the GIL released while this
//! thread polls Python's signal handlers: Ctrl-C sets the run's interrupt flag (the
//! solver stops between two steps) and raises `KeyboardInterrupt` once it has stopped.

// PyO3 0.22's `#[pyfunction]` expansion converts each `PyResult`'s error into itself,
// which clippy reports at every function's return type.
#![allow(clippy::useless_conversion)]

use gearc::lang::{LoadOptions, Located};
use gearc::pipeline::{PipelineError, RunSettings, DEFAULT_SIZE_LIMIT};
use gearc::simulate::{Init, SimOptions};
use gearc::sweep::{ErrorKind, SweepError};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// How often the waiting thread looks for a signal (Ctrl-C), while the worker runs.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// An instance of the Python class `gearc.<class>(code, message, file, line, column)`,
/// as an exception to raise.
fn located_error(py: Python<'_>, class: &str, l: &Located) -> PyErr {
    let made = py
        .import_bound("gearc")
        .and_then(|m| m.getattr(class))
        .and_then(|c| {
            c.call1((
                l.code.clone(),
                l.message.clone(),
                l.file.clone(),
                l.line,
                l.column,
            ))
        });
    match made {
        Ok(v) => PyErr::from_value_bound(v),
        Err(e) => e,
    }
}

/// A pipeline error as `gearc.ModelError` (a rejected model, a path that is not a file)
/// or `ValueError` (a setting out of range, a run too large).
fn pipeline_error(py: Python<'_>, e: &PipelineError) -> PyErr {
    match e {
        PipelineError::Settings(_) | PipelineError::TooLarge(_) => {
            PyValueError::new_err(e.located().message)
        }
        _ => located_error(py, "ModelError", &e.located()),
    }
}

/// Runs `work` on a worker thread with the GIL released, polling for signals; a signal
/// handler's exception (KeyboardInterrupt for Ctrl-C) sets the flag `work` was given
/// and is raised once `work` has returned.
fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Arc<AtomicBool>) -> T + Send,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let worker_flag = flag.clone();
    let (joined, signal) = py.allow_threads(move || {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel::<()>();
            let handle = scope.spawn(move || {
                let value = work(worker_flag);
                let _ = done.send(());
                value
            });
            let mut signal = None;
            while let Err(mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(SIGNAL_POLL) {
                if signal.is_none() {
                    if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                        flag.store(true, Ordering::Relaxed);
                        signal = Some(e);
                    }
                }
            }
            (handle.join(), signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    joined.map_err(|_| PyRuntimeError::new_err("gearc stopped on an internal error (a panic)"))
}

/// The load options of a call.
fn load_options(case: Option<String>, sets: Vec<(String, String)>) -> LoadOptions {
    LoadOptions { sets, case }
}

/// The model as a `gearc/1` `check` document (JSON text), and its warnings rendered.
#[pyfunction]
#[pyo3(signature = (path, case=None, sets=Vec::new()))]
fn describe(
    py: Python<'_>,
    path: PathBuf,
    case: Option<String>,
    sets: Vec<(String, String)>,
) -> PyResult<(String, String)> {
    let opts = load_options(case, sets);
    let prepared = interruptible(py, move |_| gearc::pipeline::prepare(&path, &opts))?
        .map_err(|e| pipeline_error(py, &e))?;
    let doc = gearc::lang::describe_value(&prepared.model);
    Ok((doc.to_string(), prepared.warnings))
}

/// One column of a run: name, unit and values as little-endian float64 bytes.
type ColumnBytes = (String, String, Py<PyBytes>);

/// What `simulate` returns: the summary (JSON text), the columns (time first), the
/// run's error if it failed part-way, and the model's warnings rendered.
type SimulateResult = (String, Vec<ColumnBytes>, Option<String>, String);

/// Simulates a model as `gearc simulate` does (the same settings resolution: each
/// argument given over the model's `simulation(...)` block over gearc's defaults).
#[pyfunction]
#[pyo3(signature = (path, case=None, sets=Vec::new(), t_end=None, rate=None, rtol=None, atol=None, init="equilibrium"))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    path: PathBuf,
    case: Option<String>,
    sets: Vec<(String, String)>,
    t_end: Option<f64>,
    rate: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    init: &str,
) -> PyResult<SimulateResult> {
    let init = match init {
        "equilibrium" => Init::Equilibrium,
        "zero" => Init::Zero,
        other => {
            return Err(PyValueError::new_err(format!(
                "init must be \"equilibrium\" or \"zero\", not {other:?}"
            )))
        }
    };
    let opts = load_options(case, sets);
    let settings = RunSettings {
        t_end,
        rate,
        rtol,
        atol,
        max_steps: None,
    };
    let outcome = interruptible(py, move |flag| {
        let prepared = gearc::pipeline::prepare(&path, &opts)?;
        let warnings = prepared.warnings.clone();
        let base = SimOptions {
            init,
            interrupt: Some(flag),
            ..SimOptions::default()
        };
        let sim = settings.resolve(&prepared.model.simulation, &base)?;
        gearc::pipeline::execute(prepared, &sim, DEFAULT_SIZE_LIMIT, |_| {})
            .map(|run| (run, warnings))
    })?;
    let (run, warnings) = outcome.map_err(|e: PipelineError| pipeline_error(py, &e))?;
    let summary = gearc::cli::summary_value(&run).map_err(PyRuntimeError::new_err)?;
    let bytes = |v: &[f64]| -> Py<PyBytes> {
        let raw: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        PyBytes::new_bound(py, &raw).unbind()
    };
    let mut columns = vec![("time".to_string(), "s".to_string(), bytes(&run.result.t))];
    for ((name, unit), values) in run.result.outputs.iter().zip(&run.result.columns) {
        columns.push((name.clone(), unit.clone(), bytes(values)));
    }
    let error = run.result.error.as_ref().map(|e| e.to_string());
    Ok((summary.to_string(), columns, error, warnings))
}

/// Loads a model and compiles it for linear analysis (with its probes).
fn linear_model(
    py: Python<'_>,
    path: PathBuf,
    opts: LoadOptions,
) -> PyResult<gearc::linear::LinearModel> {
    let built = interruptible(py, move |_| {
        let loaded = gearc::lang::load(&path, &opts).map_err(|f| {
            Located::first_error(&f.diagnostics, &f.sources).unwrap_or(Located {
                code: "model".into(),
                message: "the model did not load".into(),
                file: None,
                line: None,
                column: None,
            })
        })?;
        let sources = loaded.sources;
        gearc::linear::prepare::build(loaded.model)
            .map_err(|e| Located::of(&gearc::pipeline::assemble_diagnostic(&e), &sources))
    })?;
    built.map_err(|l| located_error(py, "ModelError", &l))
}

/// The natural modes as `gearc modes --json` prints them (JSON text).
#[pyfunction]
#[pyo3(signature = (path, case=None, sets=Vec::new()))]
fn modes(
    py: Python<'_>,
    path: PathBuf,
    case: Option<String>,
    sets: Vec<(String, String)>,
) -> PyResult<String> {
    let lm = linear_model(py, path, load_options(case, sets))?;
    let doc = interruptible(py, move |_| {
        let lin = gearc::linear::linearise(&lm.compiled)?;
        let analysis = gearc::linear::modal_analysis(&lm, &lin);
        Ok::<_, String>(gearc::cli::modes_json(&lin, &analysis))
    })?
    .map_err(PyRuntimeError::new_err)?;
    Ok(doc.to_string())
}

/// The Floquet stability as `gearc stability --json` prints it (JSON text).
#[pyfunction]
#[pyo3(signature = (path, case=None, sets=Vec::new()))]
fn stability(
    py: Python<'_>,
    path: PathBuf,
    case: Option<String>,
    sets: Vec<(String, String)>,
) -> PyResult<String> {
    let lm = linear_model(py, path, load_options(case, sets))?;
    let Some(period) = lm.period.clone() else {
        return Err(PyValueError::new_err(
            "no mesh stiffness varies in time: the system is time-invariant; use modes() \
             (its damped eigenvalues decide stability)",
        ));
    };
    let doc = interruptible(py, move |_| {
        let lin = gearc::linear::linearise(&lm.compiled)?;
        let f = gearc::linear::floquet::floquet(&lm.compiled, &lin, &period, &lm.breakpoints)?;
        Ok::<_, String>(gearc::cli::stability_json(&f))
    })?
    .map_err(PyRuntimeError::new_err)?;
    Ok(doc.to_string())
}

/// Runs a sweep as `gearc sweep MODEL ARGS -o OUT --jobs JOBS` does, into `out`
/// (resumable: finished runs are skipped); returns its counts as JSON text.
#[pyfunction]
#[pyo3(signature = (path, args, out, jobs=0))]
fn sweep(
    py: Python<'_>,
    path: PathBuf,
    args: Vec<String>,
    out: PathBuf,
    jobs: usize,
) -> PyResult<String> {
    let finished = interruptible(py, move |flag| {
        gearc::cli::sweep_with_args(&path, &args, &out, jobs, Some(flag))
    })?
    .map_err(|e: SweepError| match (&e, e.kind()) {
        (SweepError::Model(p), _) => pipeline_error(py, p),
        (_, ErrorKind::User) => PyValueError::new_err(e.to_string()),
        (_, ErrorKind::Output) => PyOSError::new_err(e.to_string()),
        (_, ErrorKind::Internal) => PyRuntimeError::new_err(e.to_string()),
    })?;
    let r = &finished.report;
    Ok(serde_json::json!({
        "schema": gearc::output::json::SCHEMA,
        "command": "sweep",
        "total": r.total,
        "skipped": r.skipped,
        "completed": r.completed,
        "failed": r.failed,
        "columns": finished.columns,
        "units": finished.record.units,
    })
    .to_string())
}

/// The schema name of every JSON document (`gearc/1`).
#[pyfunction]
fn schema() -> &'static str {
    gearc::output::json::SCHEMA
}

/// The extension module.
#[pymodule]
fn _gearc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(schema, m)?)?;
    Ok(())
}
