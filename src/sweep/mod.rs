//! Parameter sweeps: a grid of cases and parameter values, run in parallel, resumable,
//! shardable.
//!
//! Each run has a canonical key (`case=8;crack=0.25`). Finished runs are appended to
//! `results.csv` one row at a time (see [`crate::output::ResultsTable`]: a row is on disk
//! before the next starts, and a killed sweep leaves at most one partial line, which is
//! discarded on resume). Re-running the same sweep skips every key already finished
//! (status ok); a failing run is recorded with its error, the sweep goes on, and a re-run
//! tries it again.

use crate::lang::LoadOptions;
use crate::output::{ResultsTable, Row, Value};
use crate::simulate::SimOptions;
use rayon::prelude::*;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One swept parameter and its values (as text, so units pass through to `--set`).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Parameter path (`crack`, `sun_bearing.clearance`).
    pub name: String,
    /// Its values, in order.
    pub values: Vec<String>,
}

/// Formats a grid value without floating-point noise from the stepping.
fn tidy(v: f64) -> String {
    let r = format!("{:.12e}", v);
    let x: f64 = r.parse().unwrap_or(v);
    format!("{x}")
}

/// Parses `name=start:step:stop` (inclusive, numbers) or `name=v1,v2,...` (any values).
pub fn parse_axis(spec: &str) -> Result<Axis, String> {
    let (name, rest) = spec.split_once('=').ok_or_else(|| {
        format!("--param expects NAME=START:STEP:STOP or NAME=V1,V2,..., got `{spec}`")
    })?;
    let name = name.trim().to_string();
    if name.is_empty() {
        return Err(format!("--param `{spec}` has no parameter name"));
    }
    let rest = rest.trim();
    let values = if rest.contains(':') {
        let parts: Vec<&str> = rest.split(':').collect();
        if parts.len() != 3 {
            return Err(format!(
                "--param {name}: a range is START:STEP:STOP, got `{rest}`"
            ));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("--param {name}: `{s}` is not a number"))
        };
        let (a, h, b) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if h <= 0.0 || b < a {
            return Err(format!(
                "--param {name}: need STEP > 0 and STOP >= START, got {a}:{h}:{b}"
            ));
        }
        let n = ((b - a) / h + 1e-9).floor() as usize + 1;
        if n > 1_000_000 {
            return Err(format!("--param {name}: {n} values is too many"));
        }
        (0..n).map(|i| tidy(a + i as f64 * h)).collect()
    } else {
        rest.split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
    };
    if values.is_empty() {
        return Err(format!("--param {name} has no values"));
    }
    Ok(Axis { name, values })
}

/// Parses `1..8`, `1,3,8` or a single case name.
pub fn parse_cases(spec: &str) -> Result<Vec<String>, String> {
    if let Some((a, b)) = spec.split_once("..") {
        let a: i64 = a
            .trim()
            .parse()
            .map_err(|_| format!("--cases: `{a}` is not a number"))?;
        let b: i64 = b
            .trim()
            .parse()
            .map_err(|_| format!("--cases: `{b}` is not a number"))?;
        if b < a {
            return Err(format!("--cases {spec}: the range is empty"));
        }
        return Ok((a..=b).map(|c| c.to_string()).collect());
    }
    let v: Vec<String> = spec
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if v.is_empty() {
        return Err("--cases is empty".into());
    }
    Ok(v)
}

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Case, if cases are swept.
    pub case: Option<String>,
    /// Parameter values, in axis order.
    pub sets: Vec<(String, String)>,
}

impl RunSpec {
    /// The canonical key: `case=8;crack=0.25`.
    pub fn key(&self) -> String {
        let mut parts = Vec::new();
        if let Some(c) = &self.case {
            parts.push(format!("case={c}"));
        }
        for (k, v) in &self.sets {
            parts.push(format!("{k}={v}"));
        }
        parts.join(";")
    }
}

/// The full grid: cases (outermost) x axis 1 x axis 2 ...
pub fn grid(cases: &[Option<String>], axes: &[Axis]) -> Vec<RunSpec> {
    let mut out = Vec::new();
    for case in cases {
        let mut combos: Vec<Vec<(String, String)>> = vec![vec![]];
        for ax in axes {
            let mut next = Vec::new();
            for c in &combos {
                for v in &ax.values {
                    let mut c2 = c.clone();
                    c2.push((ax.name.clone(), v.clone()));
                    next.push(c2);
                }
            }
            combos = next;
        }
        for sets in combos {
            out.push(RunSpec {
                case: case.clone(),
                sets,
            });
        }
    }
    out
}

/// Parses `K/N` (1-based K).
pub fn parse_shard(spec: &str) -> Result<(usize, usize), String> {
    let (k, n) = spec
        .split_once('/')
        .ok_or_else(|| format!("--shard expects K/N (e.g. 2/8), got `{spec}`"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("--shard: `{k}` is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard: `{n}` is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {spec}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// The runs of shard K of N: every N-th run of the grid, starting at K - 1.
pub fn shard(runs: Vec<RunSpec>, k: usize, n: usize) -> Vec<RunSpec> {
    runs.into_iter()
        .enumerate()
        .filter(|(i, _)| i % n == k - 1)
        .map(|(_, r)| r)
        .collect()
}

/// Settings of a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Simulation settings shared by every run.
    pub sim: SimOptions,
    /// Outputs whose indicators go into the table (empty: all).
    pub outputs: Vec<String>,
    /// Write each run's time series to `series/<key>.arrow`.
    pub keep_series: bool,
    /// Worker threads (0: all cores).
    pub jobs: usize,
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

const INDICATORS: [&str; 4] = ["rms", "kurtosis", "peak", "fm_amp"];

/// The run settings every row records, so a table says how it was made and a resumed
/// sweep cannot mix settings.
const SETTINGS: [&str; 4] = ["rtol", "atol", "t_end", "rate"];

fn settings_of(sim: &SimOptions) -> [f64; 4] {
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

/// The outputs of a model (names): from the first run's settings, or, when that run's
/// settings are themselves broken (it will be recorded as failed), from the model as
/// written.
pub fn model_outputs(path: &Path, first: &RunSpec) -> Result<Vec<String>, String> {
    let names = |lo: &LoadOptions| {
        crate::lang::load(path, lo)
            .map(|l| {
                l.model
                    .outputs
                    .iter()
                    .map(|o| o.name.clone())
                    .collect::<Vec<_>>()
            })
            .map_err(|f| crate::lang::render(&f.diagnostics, &f.sources))
    };
    let lo = LoadOptions {
        sets: first.sets.clone(),
        case: first.case.clone(),
    };
    names(&lo).or_else(|_| names(&LoadOptions::default()))
}

/// Runs one grid point and turns it into a table row.
fn run_one(
    path: &Path,
    spec: &RunSpec,
    axes: &[Axis],
    outputs: &[String],
    opts: &SweepOptions,
    dir: &Path,
) -> (Row, bool) {
    let mut row = Row::new();
    row.insert("key".into(), Value::Text(spec.key()));
    row.insert(
        "case".into(),
        Value::Text(spec.case.clone().unwrap_or_default()),
    );
    for (ax, (_, v)) in axes.iter().zip(&spec.sets) {
        row.insert(ax.name.clone(), Value::Text(v.clone()));
    }
    for (name, v) in SETTINGS.iter().zip(settings_of(&opts.sim)) {
        row.insert(name.to_string(), Value::Number(v));
    }
    let lo = LoadOptions {
        sets: spec.sets.clone(),
        case: spec.case.clone(),
    };
    let started = std::time::Instant::now();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::pipeline::run(path, &lo, &opts.sim, |_| {})
    }));
    let (status, error) = match run {
        Err(_) => ("failed", "internal error: the run panicked".to_string()),
        Ok(Err(e)) => ("failed", e.to_string()),
        Ok(Ok(r)) => {
            row.insert(
                "steps".into(),
                Value::Number(r.summary.stats.solver.steps as f64),
            );
            for o in &r.summary.outputs {
                if !outputs.contains(&o.name) {
                    continue;
                }
                let vals = [
                    o.indicators.rms,
                    o.indicators.kurtosis,
                    o.indicators.peak,
                    o.fm_amplitude,
                ];
                for (ind, v) in INDICATORS.iter().zip(vals) {
                    row.insert(format!("{}.{ind}", o.name), Value::Number(v));
                }
            }
            let mut err = r.summary.error.clone().unwrap_or_default();
            if opts.keep_series {
                let series = dir.join("series");
                let res = std::fs::create_dir_all(&series)
                    .map_err(|e| e.to_string())
                    .and_then(|_| {
                        let mut cols =
                            vec![crate::output::Column::new("time", "s", r.result.t.clone())];
                        for ((n, u), v) in r.result.outputs.iter().zip(&r.result.columns) {
                            cols.push(crate::output::Column::new(n.clone(), u.clone(), v.clone()));
                        }
                        crate::output::write_arrow_ipc(
                            series.join(format!("{}.arrow", file_key(&spec.key()))),
                            &cols,
                        )
                        .map_err(|e| e.to_string())
                    });
                if let Err(e) = res {
                    err = format!(
                        "{err}{}series not written: {e}",
                        if err.is_empty() { "" } else { "; " }
                    );
                }
            }
            if r.result.error.is_some() {
                ("failed", err)
            } else {
                ("ok", err)
            }
        }
    };
    row.insert(
        "wall_time".into(),
        Value::Number(started.elapsed().as_secs_f64()),
    );
    row.insert("status".into(), Value::Text(status.into()));
    // Diagnostics span lines; the table is one row per line.
    let one_line: String = error.lines().map(str::trim).collect::<Vec<_>>().join(" | ");
    row.insert("error".into(), Value::Text(one_line));
    (row, status == "ok")
}

/// Runs the sweep into `dir/results.csv`, skipping finished keys; `progress(done, total)`
/// is called after each run.
pub fn run_sweep(
    path: &Path,
    runs: &[RunSpec],
    axes: &[Axis],
    opts: &SweepOptions,
    dir: &Path,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<SweepReport, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let Some(first) = runs.first() else {
        return Ok(SweepReport::default());
    };
    let all_outputs = model_outputs(path, first)?;
    let outputs: Vec<String> = if opts.outputs.is_empty() {
        all_outputs
    } else {
        for o in &opts.outputs {
            if !all_outputs.contains(o) {
                return Err(format!(
                    "the model has no output `{o}`; it has: {}",
                    all_outputs.join(", ")
                ));
            }
        }
        opts.outputs.clone()
    };
    let cols = columns(axes, &outputs);
    let table = ResultsTable::open(dir.join("results.csv"), &cols).map_err(|e| {
        format!(
            "{}: {e} (a results table from a different sweep? use another -o folder)",
            dir.join("results.csv").display()
        )
    })?;
    // A table continues only under the settings it was started with.
    let want = settings_of(&opts.sim);
    for r in table.rows() {
        let had: Vec<Option<f64>> = SETTINGS
            .iter()
            .map(|s| match r.get(*s) {
                Some(Value::Number(v)) => Some(*v),
                _ => None,
            })
            .collect();
        if had.iter().zip(want).any(|(h, w)| *h != Some(w)) {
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
            let want: Vec<Option<f64>> = want.iter().copied().map(Some).collect();
            return Err(format!(
                "{} holds runs made with {}; this sweep asks for {}: continue it with the same \
                 settings (--rtol, --atol, --t-end, --rate), or write to another -o folder",
                dir.join("results.csv").display(),
                show(&had),
                show(&want)
            ));
        }
    }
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
    let pending: Vec<&RunSpec> = runs.iter().filter(|r| !done.contains(&r.key())).collect();
    let mut report = SweepReport {
        total: runs.len(),
        skipped: runs.len() - pending.len(),
        ..Default::default()
    };
    let table = Mutex::new(table);
    let counter = Mutex::new((report.skipped, 0usize, 0usize, None::<String>));
    progress(report.skipped, runs.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .map_err(|e| format!("cannot start worker threads: {e}"))?;
    pool.install(|| {
        pending.par_iter().for_each(|spec| {
            let (row, ok) = run_one(path, spec, axes, &outputs, opts, dir);
            let write = table.lock().map(|mut t| t.append(row));
            let mut c = counter.lock().unwrap_or_else(|p| p.into_inner());
            c.0 += 1;
            if ok {
                c.1 += 1;
            } else {
                c.2 += 1;
            }
            match write {
                Ok(Err(e)) => c.3 = Some(e.to_string()),
                Err(_) => c.3 = Some("the results table lock was poisoned".into()),
                Ok(Ok(())) => {}
            }
            progress(c.0, runs.len());
        });
    });
    let c = counter.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = c.3 {
        return Err(format!("writing results.csv: {e}"));
    }
    report.completed = c.1;
    report.failed = c.2;
    Ok(report)
}

/// Joins several results tables (shards) into one, keeping the first row of each key;
/// every input must have the same columns.
pub fn merge_tables(inputs: &[PathBuf], output: &Path) -> Result<(usize, usize), String> {
    let mut columns: Option<Vec<String>> = None;
    let mut rows: Vec<Row> = Vec::new();
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut dups = 0;
    for p in inputs {
        let header = std::fs::read_to_string(p)
            .map_err(|e| format!("{}: {e}", p.display()))?
            .lines()
            .next()
            .map(|l| {
                l.split(',')
                    .map(|s| s.trim_matches('"').to_string())
                    .collect::<Vec<_>>()
            })
            .ok_or_else(|| format!("{}: empty file", p.display()))?;
        let t = ResultsTable::open(p, &header).map_err(|e| format!("{}: {e}", p.display()))?;
        match &columns {
            None => columns = Some(t.columns().to_vec()),
            Some(c) if c.as_slice() != t.columns() => {
                return Err(format!(
                    "{} has different columns from {}; only shards of one sweep can be merged",
                    p.display(),
                    inputs[0].display()
                ))
            }
            _ => {}
        }
        for r in t.rows() {
            let key = match r.get("key") {
                Some(Value::Text(k)) => k.clone(),
                _ => continue,
            };
            let ok = matches!(r.get("status"), Some(Value::Text(s)) if s == "ok");
            match seen.get(&key) {
                None => {
                    seen.insert(key, rows.len());
                    rows.push(r.clone());
                }
                Some(&i) => {
                    // Prefer a key's ok row over a failed one.
                    let kept_ok =
                        matches!(rows[i].get("status"), Some(Value::Text(s)) if s == "ok");
                    if ok && !kept_ok {
                        rows[i] = r.clone();
                    }
                    dups += 1;
                }
            }
        }
    }
    let columns = columns.ok_or("no input tables")?;
    if output.exists() {
        return Err(format!(
            "{} exists; merge writes a new table",
            output.display()
        ));
    }
    let mut out = ResultsTable::open(output, &columns).map_err(|e| e.to_string())?;
    let n = rows.len();
    for r in rows {
        out.append(r).map_err(|e| e.to_string())?;
    }
    Ok((n, dups))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_ranges_lists_cases_and_shards() {
        let a = parse_axis("crack=0:0.005:0.5").unwrap();
        assert_eq!(a.values.len(), 101);
        assert_eq!(a.values[1], "0.005");
        assert_eq!(a.values[100], "0.5");
        assert_eq!(a.values[3], "0.015");
        let b = parse_axis("sun_bearing.clearance=0 mm, 0.08 mm").unwrap();
        assert_eq!(b.values, vec!["0 mm", "0.08 mm"]);
        assert!(parse_axis("crack").is_err());
        assert!(parse_axis("crack=1:0:2").is_err());
        assert_eq!(parse_cases("1..8").unwrap().len(), 8);
        assert_eq!(parse_cases("1,3").unwrap(), vec!["1", "3"]);
        assert_eq!(parse_shard("2/8").unwrap(), (2, 8));
        assert!(parse_shard("9/8").is_err());
    }

    #[test]
    fn grid_and_shards_partition_the_runs() {
        let axes = vec![
            parse_axis("crack=0,0.5").unwrap(),
            parse_axis("k=1,2,3").unwrap(),
        ];
        let cases = vec![Some("1".to_string()), Some("8".to_string())];
        let g = grid(&cases, &axes);
        assert_eq!(g.len(), 12);
        assert_eq!(g[0].key(), "case=1;crack=0;k=1");
        let mut keys: Vec<String> = (1..=3)
            .flat_map(|k| shard(g.clone(), k, 3))
            .map(|r| r.key())
            .collect();
        keys.sort();
        let mut all: Vec<String> = g.iter().map(|r| r.key()).collect();
        all.sort();
        assert_eq!(keys, all);
    }
}
