//! Running a dataset: the samples of the shard in parallel, each finished one written as
//! a part file (`parts/sample-NNNNNN.json`, atomically), so a killed run resumes with
//! the samples it lacks; then `dataset.parquet` and `manifest.json` assembled from the
//! parts in index order, so the same plan gives the same bytes whatever the order the
//! runs finished in.

use super::plan::{Plan, Sample};
use super::table::{write_parquet, Column, Table};
use crate::compile::CompileCache;
use crate::mesh_stiffness::StiffnessCache;
use crate::output::{FolderLock, LockError};
use crate::signal::{Noise, NoiseLevel};
use crate::simulate::SimOptions;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The indicators of each recorded signal, in column order (`signal.name`).
const INDICATORS: [&str; 10] = [
    "rms",
    "kurtosis",
    "peak_abs",
    "crest_factor",
    "fm_amplitude",
    "fm0",
    "fm4",
    "m6a",
    "na4",
    "ser",
];

/// Why a dataset could not be made; [`DatasetError::is_user_error`] picks the exit code.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The model does not load, or the plan names what it lacks.
    #[error("{0}")]
    Plan(String),
    /// The folder holds a dataset of another plan.
    #[error("{dir} holds a dataset of another plan or settings ({what}); use another folder")]
    Mismatch {
        /// The folder.
        dir: PathBuf,
        /// What differs.
        what: String,
    },
    /// Another process is writing the folder.
    #[error("{0}")]
    Locked(LockError),
    /// A file could not be written or read.
    #[error("{0}")]
    Io(String),
}

impl DatasetError {
    /// True for a problem in the model or the arguments (exit 1), false for a failed
    /// write (exit 3).
    pub fn is_user_error(&self) -> bool {
        !matches!(self, DatasetError::Io(_))
    }
}

/// Everything a dataset run needs besides its plan.
#[derive(Debug)]
pub struct DatasetOptions {
    /// The model file.
    pub model: PathBuf,
    /// The sampling plan.
    pub plan: Plan,
    /// The run settings (t_end is the record length).
    pub sim: SimOptions,
    /// The measurement noise level and band (each sample gets its own seed).
    pub noise: Option<(NoiseLevel, Option<(f64, f64)>)>,
    /// The outputs recorded; empty: the model's primary outputs, else its first.
    pub signals: Vec<String>,
    /// Shard K of N (1-based), or None for every sample.
    pub shard: Option<(usize, usize)>,
    /// Worker threads.
    pub jobs: usize,
    /// A run's size limit, bytes.
    pub size_limit: f64,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// What a finished dataset run did.
#[derive(Debug)]
pub struct DatasetReport {
    /// Samples in this shard.
    pub samples: usize,
    /// Samples run now (the others were already done).
    pub ran: usize,
    /// Samples whose run failed (kept as rows with status `failed`).
    pub failed: usize,
    /// The Parquet file written.
    pub path: PathBuf,
}

/// One finished sample, as its part file holds it (NaN as null).
#[derive(Debug, Serialize, Deserialize)]
struct Part {
    index: usize,
    case: Option<String>,
    values: Vec<f64>,
    status: String,
    error: String,
    indicators: Vec<Option<f64>>,
    signals: Vec<Vec<Option<f64>>>,
}

/// What the plan check learns from loading the model once.
struct Checked {
    /// The recorded outputs with their units.
    signals: Vec<(String, String)>,
    /// Each range's unit, from the model's parameter list.
    units: Vec<String>,
}

fn io(what: impl std::fmt::Display) -> DatasetError {
    DatasetError::Io(what.to_string())
}

/// Loads the model with the first sample's settings and fixes the recorded outputs.
fn check(opts: &DatasetOptions, cache: &StiffnessCache) -> Result<Checked, DatasetError> {
    let first = opts.plan.all().into_iter().next();
    let lo = load_options(opts, first.as_ref());
    let p = crate::pipeline::prepare_with(&opts.model, &lo, cache)
        .map_err(|e| DatasetError::Plan(e.to_string()))?;
    let outputs = &p.model.outputs;
    let names: Vec<&str> = if opts.signals.is_empty() {
        let primary: Vec<&str> = outputs
            .iter()
            .filter(|o| o.primary)
            .map(|o| o.name.as_str())
            .collect();
        if primary.is_empty() {
            outputs.iter().take(1).map(|o| o.name.as_str()).collect()
        } else {
            primary
        }
    } else {
        opts.signals.iter().map(String::as_str).collect()
    };
    let mut signals = Vec::new();
    for n in names {
        let o = outputs.iter().find(|o| o.name == n).ok_or_else(|| {
            DatasetError::Plan(format!("--signals: the model has no output `{n}`"))
        })?;
        signals.push((o.name.clone(), o.unit.clone()));
    }
    let units = opts
        .plan
        .ranges
        .iter()
        .map(|r| {
            p.model
                .parameters
                .iter()
                .find(|q| q.path == r.name)
                .map_or(String::new(), |q| q.unit.clone())
        })
        .collect();
    Ok(Checked { signals, units })
}

/// The load options of a sample: its case and its values as SI numbers.
fn load_options(opts: &DatasetOptions, s: Option<&Sample>) -> crate::lang::LoadOptions {
    crate::lang::LoadOptions {
        sets: s.map_or_else(Vec::new, |s| {
            opts.plan
                .ranges
                .iter()
                .zip(&s.values)
                .map(|(r, v)| (r.name.clone(), format!("{v:e}")))
                .collect()
        }),
        case: s.and_then(|s| s.case.clone()),
    }
}

/// The identity of a dataset folder: the plan, the settings and the recorded signals;
/// a resumed run must match it.
fn identity(opts: &DatasetOptions, checked: &Checked, model_hash: &str) -> serde_json::Value {
    serde_json::json!({
        "model_hash": model_hash,
        "plan": opts.plan,
        "shard": opts.shard.map(|(k, n)| format!("{k}/{n}")),
        "record": opts.sim.t_end,
        "rate": opts.sim.rate,
        "rtol": opts.sim.rtol,
        "atol": opts.sim.atol,
        "noise": opts.noise.map(|(level, band)| serde_json::json!({"level": level, "band": band})),
        "signals": checked.signals,
    })
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader (or a
/// resumed run) never sees half a file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| io(format!("{}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, path).map_err(|e| io(format!("{}: {e}", path.display())))
}

fn part_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("parts").join(format!("sample-{index:06}.json"))
}

/// Runs one sample and summarises it as a part.
fn run_sample(
    opts: &DatasetOptions,
    checked: &Checked,
    (cache, compiled): (&StiffnessCache, &CompileCache),
    s: &Sample,
) -> Part {
    let noise = opts.noise.map(|(level, band)| Noise {
        level,
        band,
        seed: s.noise_seed,
    });
    let lo = load_options(opts, Some(s));
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::pipeline::prepare_with(&opts.model, &lo, cache).and_then(|p| {
            crate::pipeline::execute_cached(
                p,
                &opts.sim,
                opts.size_limit,
                noise.as_ref(),
                compiled,
                |_| {},
            )
        })
    }));
    let mut part = Part {
        index: s.index,
        case: s.case.clone(),
        values: s.values.clone(),
        status: "failed".into(),
        error: String::new(),
        indicators: vec![None; INDICATORS.len() * checked.signals.len()],
        signals: vec![Vec::new(); checked.signals.len()],
    };
    let run = match run {
        Err(_) => {
            part.error = "internal error: the run panicked".into();
            return part;
        }
        Ok(Err(e)) => {
            part.error = e.to_string();
            return part;
        }
        Ok(Ok(r)) => r,
    };
    let finite = |v: f64| v.is_finite().then_some(v);
    for (j, (name, _)) in checked.signals.iter().enumerate() {
        let Some(k) = run.result.outputs.iter().position(|o| &o.0 == name) else {
            continue;
        };
        part.signals[j] = run.result.columns[k].iter().map(|&v| finite(v)).collect();
        let o = &run.summary.outputs[k];
        let c = o.stages.first().map(|st| st.condition);
        let nan = f64::NAN;
        let vals = [
            o.indicators.rms,
            o.indicators.kurtosis,
            o.indicators.peak_abs,
            o.indicators.crest_factor,
            o.fm_amplitude,
            c.map_or(nan, |c| c.fm0),
            c.map_or(nan, |c| c.fm4),
            c.map_or(nan, |c| c.m6a),
            c.map_or(nan, |c| c.na4),
            c.map_or(nan, |c| c.ser),
        ];
        for (i, v) in vals.into_iter().enumerate() {
            part.indicators[j * INDICATORS.len() + i] = finite(v);
        }
    }
    match (&run.result.error, &run.nonfinite) {
        (Some(e), _) => part.error = e.to_string(),
        (None, Some(n)) => part.error = n.to_string(),
        (None, None) => part.status = "ok".into(),
    }
    part
}

/// The samples of the shard.
fn shard_samples(plan: &Plan, shard: Option<(usize, usize)>) -> Vec<Sample> {
    plan.all()
        .into_iter()
        .filter(|s| shard.is_none_or(|(k, n)| s.index % n == k - 1))
        .collect()
}

/// Makes (or resumes) the dataset in `dir`: see the module docs.
pub fn run_dataset(opts: &DatasetOptions, dir: &Path) -> Result<DatasetReport, DatasetError> {
    std::fs::create_dir_all(dir.join("parts"))
        .map_err(|e| io(format!("{}: {e}", dir.display())))?;
    let _lock = FolderLock::acquire(dir, "gearc dataset").map_err(|e| match e {
        e @ LockError::Held { .. } => DatasetError::Locked(e),
        e => io(e),
    })?;
    let cache = StiffnessCache::new();
    let compiled = CompileCache::new();
    let checked = check(opts, &cache)?;
    let model_bytes =
        std::fs::read(&opts.model).map_err(|e| io(format!("{}: {e}", opts.model.display())))?;
    let model_hash = super::fnv_hex(&model_bytes);
    let id = identity(opts, &checked, &model_hash);
    let plan_path = dir.join("plan.json");
    if let Ok(text) = std::fs::read_to_string(&plan_path) {
        let old: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        if old != id {
            let what = [
                "model_hash",
                "plan",
                "shard",
                "record",
                "rate",
                "rtol",
                "atol",
                "noise",
                "signals",
            ]
            .into_iter()
            .filter(|k| old.get(k) != id.get(k))
            .collect::<Vec<_>>()
            .join(", ");
            return Err(DatasetError::Mismatch {
                dir: dir.to_path_buf(),
                what,
            });
        }
    } else {
        let text = serde_json::to_string_pretty(&id).map_err(io)?;
        write_atomic(&plan_path, text.as_bytes())?;
    }
    let samples = shard_samples(&opts.plan, opts.shard);
    let pending: Vec<&Sample> = samples
        .iter()
        .filter(|s| !part_path(dir, s.index).exists())
        .collect();
    let bar = progress_bar(opts.progress, pending.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .map_err(io)?;
    let written: Result<(), DatasetError> = pool.install(|| {
        pending.par_iter().try_for_each(|s| {
            let part = run_sample(opts, &checked, (&cache, &compiled), s);
            let text = serde_json::to_vec(&part).map_err(io)?;
            write_atomic(&part_path(dir, s.index), &text)?;
            if let Some(b) = &bar {
                b.inc(1);
            }
            Ok(())
        })
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    written?;
    let parts = samples
        .iter()
        .map(|s| {
            let p = part_path(dir, s.index);
            let text = std::fs::read(&p).map_err(|e| io(format!("{}: {e}", p.display())))?;
            serde_json::from_slice::<Part>(&text).map_err(|e| io(format!("{}: {e}", p.display())))
        })
        .collect::<Result<Vec<Part>, DatasetError>>()?;
    let failed = parts.iter().filter(|p| p.status != "ok").count();
    let table = assemble(opts, &checked, &parts);
    let path = dir.join("dataset.parquet");
    let bytes = write_parquet(&table).map_err(io)?;
    write_atomic(&path, &bytes)?;
    let manifest = manifest(opts, &checked, &model_hash, &table, parts.len(), failed);
    let text = serde_json::to_string_pretty(&manifest).map_err(io)?;
    write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
    Ok(DatasetReport {
        samples: samples.len(),
        ran: pending.len(),
        failed,
        path,
    })
}

fn progress_bar(show: bool, n: usize) -> Option<ProgressBar> {
    if !show {
        return None;
    }
    let pb = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template("{spinner} dataset [{bar:40}] {pos}/{len} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    Some(pb)
}

/// The table of the parts: labels (sample, case, the varied parameters), status,
/// indicators, then the signals as lists.
fn assemble(opts: &DatasetOptions, checked: &Checked, parts: &[Part]) -> Table {
    let nan = |v: &Option<f64>| v.unwrap_or(f64::NAN);
    let mut columns = vec![
        Column::index("sample", parts.iter().map(|p| p.index as u64).collect()),
        Column::text(
            "case",
            parts
                .iter()
                .map(|p| p.case.clone().unwrap_or_default())
                .collect(),
        ),
        Column::text("status", parts.iter().map(|p| p.status.clone()).collect()),
        Column::text("error", parts.iter().map(|p| p.error.clone()).collect()),
    ];
    for (i, (r, unit)) in opts.plan.ranges.iter().zip(&checked.units).enumerate() {
        columns.push(Column::number(
            &r.name,
            unit,
            parts.iter().map(|p| p.values[i]).collect(),
        ));
    }
    for (j, (name, unit)) in checked.signals.iter().enumerate() {
        for (i, ind) in INDICATORS.iter().enumerate() {
            let unit = match *ind {
                "rms" | "peak_abs" | "fm_amplitude" => unit.as_str(),
                _ => "1",
            };
            let k = j * INDICATORS.len() + i;
            columns.push(Column::number(
                &format!("{name}.{ind}"),
                unit,
                parts.iter().map(|p| nan(&p.indicators[k])).collect(),
            ));
        }
    }
    for (j, (name, unit)) in checked.signals.iter().enumerate() {
        columns.push(Column::list(
            name,
            unit,
            parts
                .iter()
                .map(|p| p.signals[j].iter().map(nan).collect())
                .collect(),
        ));
    }
    Table { columns }
}

/// `manifest.json`: what the file holds and how to make it again.
fn manifest(
    opts: &DatasetOptions,
    checked: &Checked,
    model_hash: &str,
    table: &Table,
    rows: usize,
    failed: usize,
) -> serde_json::Value {
    let model_name = opts
        .model
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let samples_per_record = (opts.sim.t_end * opts.sim.rate).round() as u64 + 1;
    serde_json::json!({
        "gearc_version": env!("CARGO_PKG_VERSION"),
        "model": model_name,
        "model_hash_fnv1a64": model_hash,
        "sampling": opts.plan,
        "seed": opts.plan.seed,
        "noise_seeds": "per sample, derived from the master seed and the sample index",
        "shard": opts.shard.map(|(k, n)| format!("{k}/{n}")),
        "settings": {
            "record_s": opts.sim.t_end,
            "rate_hz": opts.sim.rate,
            "rtol": opts.sim.rtol,
            "atol": opts.sim.atol,
        },
        "noise": opts.noise.map(|(level, band)| serde_json::json!({"level": level, "band_hz": band})),
        "signals": checked.signals.iter().map(|(n, u)| serde_json::json!({
            "name": n,
            "unit": u,
            "rate_hz": opts.sim.rate,
            "samples_per_record": samples_per_record,
        })).collect::<Vec<_>>(),
        "columns": table.columns.iter().map(|c| serde_json::json!({"name": c.name, "unit": c.unit})).collect::<Vec<_>>(),
        "rows": rows,
        "failed": failed,
    })
}
