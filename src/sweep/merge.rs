//! `gearc merge`: the shards' tables joined into one, after checking that they are the
//! shards of one sweep: every row complete and every numeric cell a number, one set of
//! columns and settings, one grid, every shard present and every run of each shard's
//! slice in its table (from each table's `sweep.json`; `--partial` lets a merge of
//! unfinished shards through with a warning). The merged folder gets the same files as
//! a sweep's, through [`write_companions`]: `results.csv`, `sweep.json`,
//! `results.arrow` and `trends/` (and whatever format is added there).

use super::record::SweepRecord;
use super::report::write_companions;
use super::run::{INDICATORS, SETTINGS};
use super::{shard_size, SweepError};
use crate::output::{FolderLock, ResultsTable, Row, Value};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// What a merge did.
#[derive(Clone, Debug, Default)]
pub struct MergeReport {
    /// Runs in the merged table.
    pub runs: usize,
    /// Rows dropped because their key was already merged.
    pub duplicates: usize,
    /// Things the user should know that do not stop the merge.
    pub warnings: Vec<String>,
}

/// Whether a column holds numbers only.
fn numeric_column(c: &str) -> bool {
    SETTINGS.contains(&c)
        || c == "steps"
        || c == "wall_time"
        || c.rsplit_once('.')
            .is_some_and(|(_, ind)| INDICATORS.contains(&ind))
}

/// Reads one input strictly and checks its cells.
fn read_input(p: &Path) -> Result<(Vec<String>, Vec<Row>), SweepError> {
    if let Some(kind) = crate::pipeline::special_file_kind(p) {
        return Err(SweepError::BadInput(format!(
            "{}: is {kind}, not a results table",
            p.display()
        )));
    }
    let (columns, rows) = ResultsTable::read(p).map_err(|e| SweepError::BadInput(e.to_string()))?;
    for (i, r) in rows.iter().enumerate() {
        for (c, v) in r {
            if let (true, Value::Text(t)) = (numeric_column(c), v) {
                return Err(SweepError::BadInput(format!(
                    "{}: line {}: column `{c}` holds `{t}`, which is not a number",
                    p.display(),
                    i + 2
                )));
            }
        }
        if !matches!(r.get("status"), Some(Value::Text(s)) if s == "ok" || s == "failed") {
            return Err(SweepError::BadInput(format!(
                "{}: line {}: the status is neither ok nor failed",
                p.display(),
                i + 2
            )));
        }
    }
    Ok((columns, rows))
}

fn settings_text(r: &Row) -> String {
    SETTINGS
        .iter()
        .map(|s| match r.get(*s) {
            Some(Value::Number(v)) => format!("{s} {v:e}"),
            _ => format!("{s} unknown"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks the inputs' records: one grid, one N, every shard present. Returns the first
/// record (the merged table's units and trends), or `None` with a warning when no input
/// has one.
fn check_records(
    inputs: &[PathBuf],
    keys: &[BTreeSet<String>],
    partial: bool,
    warnings: &mut Vec<String>,
) -> Result<Option<SweepRecord>, SweepError> {
    let dir = |p: &PathBuf| p.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut records = Vec::new();
    for p in inputs {
        records.push(SweepRecord::read(&dir(p)).map_err(SweepError::BadInput)?);
    }
    let Some(first) = records.iter().flatten().next().cloned() else {
        warnings.push(
            "no input has a sweep.json (tables from an older gearc): shards and grids are \
             not checked"
                .into(),
        );
        return Ok(None);
    };
    let mut seen = BTreeSet::new();
    for (p, r) in inputs.iter().zip(&records) {
        let Some(r) = r else {
            return Err(SweepError::Incompatible(format!(
                "{} has no sweep.json beside it, but {} has: merge tables of one gearc sweep",
                p.display(),
                inputs[0].display()
            )));
        };
        if r.settings != first.settings {
            let show = |r: &SweepRecord| {
                r.settings
                    .iter()
                    .map(|(k, v)| format!("{k} {v:e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(SweepError::Incompatible(format!(
                "{} was run with {}, {} with {}: only shards of one sweep can be merged",
                p.display(),
                show(r),
                inputs[0].display(),
                show(&first)
            )));
        }
        if r.grid_hash != first.grid_hash || r.shard.map(|s| s[1]) != first.shard.map(|s| s[1]) {
            return Err(SweepError::Incompatible(format!(
                "{} is {}, but {} is {}: only shards of one sweep can be merged",
                p.display(),
                r.describe(),
                inputs[0].display(),
                first.describe()
            )));
        }
        if let Some([k, _]) = r.shard {
            seen.insert(k);
        }
    }
    if let Some([_, n]) = first.shard {
        let missing: Vec<String> = (1..=n)
            .filter(|k| !seen.contains(k))
            .map(|k| format!("{k}/{n}"))
            .collect();
        if !missing.is_empty() {
            return Err(SweepError::Incompatible(format!(
                "shard {} of the {}-run grid missing: run it (gearc sweep ... --shard K/N) \
                 and give its results.csv too",
                missing.join(", "),
                first.grid_runs
            )));
        }
    }
    check_complete(inputs, &records, keys, &first, partial, warnings)?;
    Ok(Some(first))
}

/// Refuses shards whose tables lack runs of their slice (an array task cancelled or
/// timed out part-way), unless `partial`, when it is a warning.
fn check_complete(
    inputs: &[PathBuf],
    records: &[Option<SweepRecord>],
    keys: &[BTreeSet<String>],
    first: &SweepRecord,
    partial: bool,
    warnings: &mut Vec<String>,
) -> Result<(), SweepError> {
    let n = first.shard.map_or(1, |[_, n]| n);
    let mut short = Vec::new();
    for k in 1..=n {
        let mut have: BTreeSet<&String> = BTreeSet::new();
        let mut tables = Vec::new();
        for ((p, r), ks) in inputs.iter().zip(records).zip(keys) {
            if r.as_ref().and_then(|r| r.shard).map_or(1, |[k, _]| k) == k {
                have.extend(ks);
                tables.push(p.display().to_string());
            }
        }
        let want = shard_size(first.grid_runs, k, n);
        if have.len() < want {
            let what = if n > 1 {
                format!("shard {k}/{n}")
            } else {
                "the sweep".to_string()
            };
            short.push(format!(
                "{what} has {} of its {want} runs ({})",
                have.len(),
                tables.join(", ")
            ));
        }
    }
    if short.is_empty() {
        return Ok(());
    }
    let text = short.join("; ");
    if partial {
        warnings.push(format!("merged without the runs still missing: {text}"));
        return Ok(());
    }
    Err(SweepError::Incompatible(format!(
        "{text}: run it again into its folder (finished runs are skipped; `gearc sweep \
         --status` lists what is left), or merge what there is with --partial"
    )))
}

/// Joins the shards' tables into `output` (a new `results.csv`, its folder created),
/// keeping each key's ok row (else its first row); `partial` merges shards that lack
/// runs, with a warning, instead of refusing them.
pub fn merge_tables(
    inputs: &[PathBuf],
    output: &Path,
    partial: bool,
) -> Result<MergeReport, SweepError> {
    if inputs.is_empty() {
        return Err(SweepError::Argument(
            "give the shards' results.csv files to merge".into(),
        ));
    }
    let mut report = MergeReport::default();
    let mut columns: Option<Vec<String>> = None;
    let mut rows: Vec<Row> = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut settings: Option<(String, PathBuf)> = None;
    let mut keys: Vec<BTreeSet<String>> = Vec::new();
    for p in inputs {
        let (cols, table) = read_input(p)?;
        let mut mine = BTreeSet::new();
        match &columns {
            None => columns = Some(cols),
            Some(c) if *c != cols => {
                return Err(SweepError::Incompatible(format!(
                    "{} has different columns from {}; only shards of one sweep can be merged",
                    p.display(),
                    inputs[0].display()
                )))
            }
            _ => {}
        }
        for r in table {
            let s = settings_text(&r);
            match &settings {
                None => settings = Some((s, p.clone())),
                Some((first, at)) if *first != s => {
                    return Err(SweepError::Incompatible(format!(
                        "{} holds runs made with {s}, {} with {first}: a table holds one \
                         set of settings",
                        p.display(),
                        at.display()
                    )))
                }
                _ => {}
            }
            let Some(Value::Text(key)) = r.get("key").cloned() else {
                return Err(SweepError::BadInput(format!(
                    "{}: a row has no key",
                    p.display()
                )));
            };
            let ok = matches!(r.get("status"), Some(Value::Text(s)) if s == "ok");
            mine.insert(key.clone());
            match seen.get(&key) {
                None => {
                    seen.insert(key, rows.len());
                    rows.push(r);
                }
                Some(&i) => {
                    let kept_ok =
                        matches!(rows[i].get("status"), Some(Value::Text(s)) if s == "ok");
                    if ok && !kept_ok {
                        rows[i] = r;
                    }
                    report.duplicates += 1;
                }
            }
        }
        keys.push(mine);
    }
    let record = check_records(inputs, &keys, partial, &mut report.warnings)?;
    let failed = rows
        .iter()
        .filter(|r| !matches!(r.get("status"), Some(Value::Text(s)) if s == "ok"))
        .count();
    if failed > 0 {
        report.warnings.push(format!(
            "{failed} runs failed (status failed, with their error in the table); re-run \
             their shards to try them again"
        ));
    }
    let columns = columns.unwrap_or_default();
    if output.exists() {
        return Err(SweepError::Argument(format!(
            "{} exists; merge writes a new table",
            output.display()
        )));
    }
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|source| SweepError::CreateDir {
        path: dir.clone(),
        source,
    })?;
    let _lock = FolderLock::acquire(&dir, "gearc merge")?;
    let write_err = |source| SweepError::Write {
        path: output.to_path_buf(),
        source,
    };
    let mut out = ResultsTable::open(output, &columns).map_err(write_err)?;
    report.runs = rows.len();
    for r in &rows {
        out.append(r.clone()).map_err(write_err)?;
    }
    if let Some(mut record) = record {
        record.shard = None;
        if output.file_name().is_some_and(|n| n == "results.csv") {
            record.write(&dir).map_err(|e| SweepError::Write {
                path: dir.join(super::record::RECORD_FILE),
                source: crate::output::OutputError::Io {
                    path: dir.join(super::record::RECORD_FILE),
                    source: e,
                },
            })?;
        }
        if let Err(e) = write_companions(&dir, &columns, &rows, &record) {
            report.warnings.push(e.to_string());
        }
    }
    Ok(report)
}
