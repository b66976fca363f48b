//! The runs of a checked [`Plan`], in parallel (rayon), appended one whole row at a time
//! to `results.csv` in a locked folder; finished keys are skipped, so a re-run resumes.

use super::record::SweepRecord;
use super::{Axis, Plan, RunSpec, SweepError};
use crate::output::{FolderLock, ResultsTable, Row, Value};
use rayon::prelude::*;
use std::collections::{BTreeMap, HashSet};
use std::path::Path;
use std::sync::Mutex;

/// How a sweep runs (what it runs is the [`Plan`]).
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Write each run's time series to `series/<key>.arrow`.
    pub keep_series: bool,
    /// Worker threads (already capped, see [`crate::pipeline::worker_count`]).
    pub jobs: usize,
    /// Record a run with a NaN or infinite output sample as ok (with a warning in its
    /// `error` cell) instead of failed.
    pub allow_nonfinite: bool,
    /// The size limit of one run, bytes.
    pub size_limit: f64,
}

/// What a sweep did.
#[derive(Clone, Debug, Default)]
pub struct SweepReport {
    /// Runs in this sweep (after sharding).
    pub total: usize,
    /// Runs skipped because the table already had them.
    pub skipped: usize,
    /// Runs completed now.
    pub completed: usize,
    /// Runs that failed (recorded with their error).
    pub failed: usize,
}

/// A finished sweep: what it did, and its whole table, typed, as it is on disk.
#[derive(Clone, Debug)]
pub struct Finished {
    /// The counts.
    pub report: SweepReport,
    /// The table's columns.
    pub columns: Vec<String>,
    /// Every row of the table (earlier sweeps' and this one's).
    pub rows: Vec<Row>,
    /// What the table is part of (as written to `sweep.json`).
    pub record: SweepRecord,
}

/// The indicators recorded per output: the signal's own (RMS, kurtosis, peak, the
/// f_m line) and the gear condition indicators of its first stage, from the
/// time-synchronous average (`signal::condition`; NaN when the record holds no whole
/// revolution of the stage's frame).
pub const INDICATORS: [&str; 9] = [
    "rms", "kurtosis", "peak", "fm_amp", "fm0", "fm4", "m6a", "na4", "ser",
];

/// The indicators that are ratios (unit 1) rather than in the output's unit.
const RATIOS: [&str; 6] = ["kurtosis", "fm0", "fm4", "m6a", "na4", "ser"];

/// The run settings every row records, so a table says how it was made and a resumed
/// sweep cannot mix settings.
pub const SETTINGS: [&str; 4] = ["rtol", "atol", "t_end", "rate"];

fn settings_of(sim: &crate::simulate::SimOptions) -> [f64; 4] {
    [sim.rtol, sim.atol, sim.t_end, sim.rate]
}

/// The table columns for a sweep: key, case, parameters, run settings, status, error,
/// counters, then `<output>.<indicator>` for each output.
pub fn columns(axes: &[Axis], outputs: &[String]) -> Vec<String> {
    let mut c = vec!["key".to_string(), "case".to_string()];
    c.extend(axes.iter().map(|a| a.name.clone()));
    c.extend(SETTINGS.iter().map(|s| s.to_string()));
    c.extend(
        ["status", "error", "steps", "wall_time"]
            .iter()
            .map(|s| s.to_string()),
    );
    for o in outputs {
        for ind in INDICATORS {
            c.push(format!("{o}.{ind}"));
        }
    }
    c
}

/// The unit of each column of a plan's table (empty for text, counts and parameters
/// given as text).
fn units(plan: &Plan) -> BTreeMap<String, String> {
    let mut u: BTreeMap<String, String> = plan.axis_units.iter().cloned().collect();
    for (c, unit) in [
        ("rtol", "1"),
        ("atol", ""),
        ("t_end", "s"),
        ("rate", "Hz"),
        ("steps", "1"),
        ("wall_time", "s"),
    ] {
        u.insert(c.to_string(), unit.to_string());
    }
    for (name, unit) in &plan.outputs {
        for ind in INDICATORS {
            let unit = if RATIOS.contains(&ind) {
                "1"
            } else {
                unit.as_str()
            };
            u.insert(format!("{name}.{ind}"), unit.to_string());
        }
    }
    u
}

/// The record a plan's table is part of.
pub fn record_of(plan: &Plan) -> SweepRecord {
    SweepRecord {
        version: 1,
        model: plan.model.display().to_string(),
        grid_runs: plan.grid_runs,
        grid_hash: plan.grid_hash.clone(),
        shard: plan.shard.map(|(k, n)| [k, n]),
        settings: SETTINGS
            .iter()
            .zip(settings_of(&plan.sim))
            .map(|(n, v)| (n.to_string(), v))
            .collect(),
        units: units(plan),
        trend_axis: plan.axes.first().map(|a| a.name.clone()),
        trend_outputs: plan.trend_outputs.clone(),
        case_docs: plan.case_docs.clone(),
        default_case: plan.default_case.clone(),
    }
}

fn file_key(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '=' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A parameter cell: a number when the value is a plain number, else its text.
fn parameter_cell(v: &str) -> Value {
    v.trim()
        .parse::<f64>()
        .map_or_else(|_| Value::Text(v.to_string()), Value::Number)
}

/// Writes a run's series to `dir/series/<key>.arrow`.
fn write_series(dir: &Path, key: &str, r: &crate::simulate::SimResult) -> Result<(), String> {
    let series = dir.join("series");
    std::fs::create_dir_all(&series).map_err(|e| e.to_string())?;
    let mut cols = vec![crate::output::Column::new("time", "s", r.t.clone())];
    for ((n, u), v) in r.outputs.iter().zip(&r.columns) {
        cols.push(crate::output::Column::new(n.clone(), u.clone(), v.clone()));
    }
    crate::output::write_arrow_ipc(series.join(format!("{}.arrow", file_key(key))), &cols)
        .map_err(|e| e.to_string())
}

/// Runs one grid point and turns it into a table row; true when it is ok. None when
/// the run was interrupted (Ctrl-C): it is not finished, so nothing is recorded and the
/// next sweep runs it.
fn run_one(plan: &Plan, spec: &RunSpec, opts: &SweepOptions, dir: &Path) -> Option<(Row, bool)> {
    let mut row = Row::new();
    row.insert("key".into(), Value::Text(spec.key()));
    row.insert(
        "case".into(),
        Value::Text(spec.case.clone().unwrap_or_default()),
    );
    for (ax, (_, v)) in plan.axes.iter().zip(&spec.sets) {
        row.insert(ax.name.clone(), parameter_cell(v));
    }
    for (name, v) in SETTINGS.iter().zip(settings_of(&plan.sim)) {
        row.insert(name.to_string(), Value::Number(v));
    }
    let lo = crate::lang::LoadOptions {
        sets: spec.sets.clone(),
        case: spec.case.clone(),
    };
    let started = std::time::Instant::now();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::pipeline::prepare_with(&plan.model, &lo, &plan.stiffness).and_then(|p| {
            crate::pipeline::execute_cached(
                p,
                &plan.sim,
                opts.size_limit,
                None,
                &plan.compiled,
                |_| {},
            )
        })
    }));
    let mut notes: Vec<String> = Vec::new();
    let ok = match run {
        Err(_) => {
            notes.push("internal error: the run panicked".into());
            false
        }
        Ok(Err(e)) => {
            notes.push(e.to_string());
            false
        }
        Ok(Ok(r)) => {
            if let Some(crate::simulate::SimError::Interrupted { .. }) = r.result.error {
                return None;
            }
            row.insert(
                "steps".into(),
                Value::Number(r.summary.stats.solver.steps as f64),
            );
            for o in &r.summary.outputs {
                if !plan.outputs.iter().any(|(n, _)| n == &o.name) {
                    continue;
                }
                let gear = o.stages.first().map(|st| st.condition);
                let of = |f: fn(&crate::signal::condition::GearIndicators) -> f64| {
                    gear.as_ref().map_or(f64::NAN, f)
                };
                let vals = [
                    o.indicators.rms,
                    o.indicators.kurtosis,
                    o.indicators.peak,
                    o.fm_amplitude,
                    of(|g| g.fm0),
                    of(|g| g.fm4),
                    of(|g| g.m6a),
                    of(|g| g.na4),
                    of(|g| g.ser),
                ];
                for (ind, v) in INDICATORS.iter().zip(vals) {
                    row.insert(format!("{}.{ind}", o.name), Value::Number(v));
                }
            }
            notes.extend(r.summary.error.clone());
            let mut ok = r.result.error.is_none();
            if let Some(n) = &r.nonfinite {
                if opts.allow_nonfinite {
                    notes.push(format!("warning: {n}"));
                } else {
                    notes.push(format!("{n} (--allow-nonfinite records such runs as ok)"));
                    ok = false;
                }
            }
            if opts.keep_series {
                if let Err(e) = write_series(dir, &spec.key(), &r.result) {
                    notes.push(format!("series not written: {e}"));
                }
            }
            ok
        }
    };
    row.insert(
        "wall_time".into(),
        Value::Number(started.elapsed().as_secs_f64()),
    );
    row.insert(
        "status".into(),
        Value::Text(if ok { "ok" } else { "failed" }.into()),
    );
    // Diagnostics span lines; the table is one row per line.
    let one_line: String = notes
        .join("; ")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" | ");
    row.insert("error".into(), Value::Text(one_line));
    Some((row, ok))
}

/// Refuses a table made with other settings than `plan`'s.
fn check_settings(table: &ResultsTable, plan: &Plan, path: &Path) -> Result<(), SweepError> {
    let want = settings_of(&plan.sim);
    let show = |v: &[Option<f64>]| {
        SETTINGS
            .iter()
            .zip(v)
            .map(|(n, v)| match v {
                Some(v) => format!("{n} {v:e}"),
                None => format!("{n} unknown"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    for r in table.rows() {
        let had: Vec<Option<f64>> = SETTINGS
            .iter()
            .map(|s| match r.get(*s) {
                Some(Value::Number(v)) => Some(*v),
                _ => None,
            })
            .collect();
        if had.iter().zip(want).any(|(h, w)| *h != Some(w)) {
            let want: Vec<Option<f64>> = want.iter().copied().map(Some).collect();
            return Err(SweepError::SettingsMismatch {
                path: path.to_path_buf(),
                had: show(&had),
                want: show(&want),
            });
        }
    }
    Ok(())
}

/// Refuses a folder that holds another shard (or a shard of another grid).
fn check_record(dir: &Path, record: &SweepRecord) -> Result<(), SweepError> {
    let old = SweepRecord::read(dir).map_err(SweepError::BadInput)?;
    if let Some(old) = old {
        let same_grid = old.grid_hash == record.grid_hash;
        if old.shard != record.shard || (record.shard.is_some() && !same_grid) {
            return Err(SweepError::ShardMismatch {
                path: dir.to_path_buf(),
                had: old.describe(),
                want: record.describe(),
            });
        }
    }
    Ok(())
}

/// Whether the plan's interrupt flag (Ctrl-C) is set.
pub fn interrupted(plan: &Plan) -> bool {
    plan.sim
        .interrupt
        .as_ref()
        .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
}

/// Runs the plan into `dir/results.csv`, skipping finished keys; `progress(done, total)`
/// is called after each run. The folder is locked for the duration. Once the plan's
/// interrupt flag is set no run starts, and the runs it stops are not recorded.
pub fn run_sweep(
    plan: &Plan,
    opts: &SweepOptions,
    dir: &Path,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Finished, SweepError> {
    std::fs::create_dir_all(dir).map_err(|source| SweepError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let _lock = FolderLock::acquire(dir, "gearc sweep")?;
    let record = record_of(plan);
    check_record(dir, &record)?;
    let names: Vec<String> = plan.outputs.iter().map(|(n, _)| n.clone()).collect();
    let cols = columns(&plan.axes, &names);
    let path = dir.join("results.csv");
    let table = ResultsTable::open(&path, &cols).map_err(|source| SweepError::Table {
        path: path.clone(),
        source,
    })?;
    check_settings(&table, plan, &path)?;
    record.write(dir).map_err(|e| SweepError::Write {
        path: dir.join(super::record::RECORD_FILE),
        source: crate::output::OutputError::Io {
            path: dir.join(super::record::RECORD_FILE),
            source: e,
        },
    })?;
    // Finished = recorded with status ok; a failed run is tried again on a re-run (its
    // new row follows the old one, and readers take a key's ok row).
    let done: HashSet<String> = table
        .rows()
        .iter()
        .filter(|r| matches!(r.get("status"), Some(Value::Text(s)) if s == "ok"))
        .filter_map(|r| match r.get("key") {
            Some(Value::Text(k)) => Some(k.clone()),
            _ => None,
        })
        .collect();
    let pending: Vec<&RunSpec> = plan
        .runs
        .iter()
        .filter(|r| !done.contains(&r.key()))
        .collect();
    let total = plan.runs.len();
    let skipped = total - pending.len();
    let table = Mutex::new(table);
    // (done, ok, failed, first write error)
    let counter = Mutex::new((skipped, 0usize, 0usize, None::<crate::output::OutputError>));
    progress(skipped, total);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()?;
    pool.install(|| {
        pending.par_iter().for_each(|spec| {
            if counter.lock().map(|c| c.3.is_some()).unwrap_or(true) {
                return; // a write failed: stop starting runs
            }
            if interrupted(plan) {
                return; // Ctrl-C: stop starting runs
            }
            let Some((row, ok)) = run_one(plan, spec, opts, dir) else {
                return;
            };
            let write = table.lock().map(|mut t| t.append(row));
            let mut c = counter.lock().unwrap_or_else(|p| p.into_inner());
            c.0 += 1;
            if ok {
                c.1 += 1;
            } else {
                c.2 += 1;
            }
            match write {
                Ok(Err(e)) => c.3 = c.3.take().or(Some(e)),
                Err(_) => {
                    c.3 = c.3.take().or(Some(crate::output::OutputError::Format {
                        path: path.clone(),
                        message: "the results table lock was poisoned".into(),
                    }))
                }
                Ok(Ok(())) => {}
            }
            progress(c.0, total);
        });
    });
    let c = counter.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(source) = c.3 {
        return Err(SweepError::Write { path, source });
    }
    let table = table.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok(Finished {
        report: SweepReport {
            total,
            skipped,
            completed: c.1,
            failed: c.2,
        },
        columns: table.columns().to_vec(),
        rows: table.rows().to_vec(),
        record,
    })
}
