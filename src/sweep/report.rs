//! The files written beside a results table, from its typed rows in memory (never by
//! reading `results.csv` back): `results.arrow` and `results.parquet` (every column,
//! typed, with units: the same record batch in both) and
//! `trends/` (RMS, kurtosis and f_m amplitude of each trend output against the trend
//! axis, one line per case, over the ok runs).

use super::record::SweepRecord;
use crate::output::{Row, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Why the companion files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// `results.arrow` or `results.parquet`.
    #[error(transparent)]
    Arrow(#[from] crate::output::OutputError),
    /// A trend plot or its folder.
    #[error("trend plots: {0}")]
    Trends(String),
}

fn number(v: Option<&Value>) -> Option<f64> {
    match v? {
        Value::Number(x) => Some(*x),
        Value::Text(_) => None,
    }
}

fn is_ok(r: &Row) -> bool {
    matches!(r.get("status"), Some(Value::Text(s)) if s == "ok")
}

/// The rows to report: for each key its ok row if it has one, else its last row, in
/// the order keys first appear.
pub fn latest_rows(rows: &[Row]) -> Vec<Row> {
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    let mut out: Vec<Row> = Vec::new();
    for r in rows {
        let key = match r.get("key") {
            Some(Value::Text(k)) => k.clone(),
            Some(Value::Number(k)) => k.to_string(),
            None => continue,
        };
        match index.get(&key) {
            None => {
                index.insert(key, out.len());
                out.push(r.clone());
            }
            Some(&i) if !is_ok(&out[i]) => out[i] = r.clone(),
            Some(_) => {}
        }
    }
    out
}

/// Writes `results.arrow`, `results.parquet` and `trends/` into `dir`.
pub fn write_companions(
    dir: &Path,
    columns: &[String],
    rows: &[Row],
    record: &SweepRecord,
) -> Result<(), ReportError> {
    let rows = latest_rows(rows);
    if !rows.is_empty() {
        let unit = |c: &str| record.units.get(c).cloned().unwrap_or_default();
        crate::output::write_table_arrow(dir.join("results.arrow"), columns, unit, &rows)?;
        crate::output::write_table_parquet(dir.join("results.parquet"), columns, unit, &rows)?;
    }
    let Some(axis) = &record.trend_axis else {
        return Ok(());
    };
    for signal in &record.trend_outputs {
        write_trends(dir, axis, signal, &rows, record).map_err(ReportError::Trends)?;
    }
    Ok(())
}

/// The trend titles' context: the model file's name and the run settings.
fn trend_context(record: &SweepRecord) -> String {
    let model = Path::new(&record.model).file_stem().map_or_else(
        || record.model.clone(),
        |s| s.to_string_lossy().into_owned(),
    );
    let setting = |k: &str| record.settings.get(k).copied().unwrap_or(f64::NAN);
    format!(
        "{model}, {} s at {} Hz, rtol {}",
        setting("t_end"),
        setting("rate"),
        setting("rtol")
    )
}

fn write_trends(
    dir: &Path,
    axis: &str,
    signal: &str,
    rows: &[Row],
    record: &SweepRecord,
) -> Result<(), String> {
    let case_label = |c: &str| match record.case_docs.get(c) {
        Some(doc) => format!("case {c} ({doc})"),
        None => format!("case {c}"),
    };
    let trends = dir.join("trends");
    for (ind, label) in [
        ("rms", "RMS"),
        ("kurtosis", "kurtosis"),
        ("fm_amp", "f_m amplitude"),
        ("fm4", "FM4"),
        ("na4", "NA4"),
        ("ser", "SER"),
    ] {
        let col = format!("{signal}.{ind}");
        let mut lines: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for r in rows.iter().filter(|r| is_ok(r)) {
            let (Some(x), Some(y)) = (number(r.get(axis)), number(r.get(&col))) else {
                continue;
            };
            if !y.is_finite() {
                continue;
            }
            let case = match r.get("case") {
                Some(Value::Text(c)) if !c.is_empty() => case_label(c),
                Some(Value::Number(c)) => case_label(&c.to_string()),
                _ => match &record.default_case {
                    Some(c) => format!("default {}", case_label(c)),
                    None => "runs".to_string(),
                },
            };
            lines.entry(case).or_default().push((x, y));
        }
        if lines.is_empty() {
            continue;
        }
        std::fs::create_dir_all(&trends).map_err(|e| format!("{}: {e}", trends.display()))?;
        let lines: Vec<(String, Vec<(f64, f64)>)> = lines.into_iter().collect();
        crate::plot::plot_trends(
            &trends.join(format!("{signal}_{ind}")),
            &format!(
                "{signal}: {label} against {axis}, {}",
                trend_context(record)
            ),
            axis,
            &lines,
            &match record.units.get(&col).map(String::as_str) {
                Some(u) if !u.is_empty() && u != "1" => format!("{label} [{u}]"),
                _ => label.to_string(),
            },
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}
