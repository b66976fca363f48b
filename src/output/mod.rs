//! Writers for time series and tables: CSV, Arrow IPC and Parquet.
//!
//! * [`write_csv`] / [`read_csv`] and [`write_arrow_ipc`] / [`read_arrow_ipc`]: whole
//!   time series as named, unit-carrying [`Column`]s. Values round-trip exactly through both
//!   formats (CSV uses the shortest decimal form that parses back to the same `f64`). Each
//!   writer produces its file under a temporary name and renames it into place, so a file at
//!   `path` is always complete. [`write_series_parquet`] writes the same fields as Parquet.
//! * [`ResultsTable`]: the append-only results table of a sweep, one row per run, safe to
//!   resume after the process is killed; [`write_table_arrow`] and
//!   [`write_table_parquet`] write its typed rows as Arrow IPC and Parquet.
//! * [`Staging`]: a run's files written as a set, moved into place when complete.
//! * [`SampleSpool`]: a run's samples on disk while it runs, when they are too many to
//!   hold in memory; the `*_chunks` writers write the files from it a chunk at a time.
//! * [`FolderLock`]: a folder held by one writer at a time.

mod arrow_file;
mod csv_file;
pub mod json;
mod lock;
mod parquet_file;
mod results;
mod spool;
mod staging;
mod table_arrow;

use std::fs::File;
use std::path::{Path, PathBuf};

pub use arrow_file::{
    read_arrow_ipc, write_arrow_ipc, write_arrow_ipc_chunks, write_series_parquet,
    write_series_parquet_chunks,
};
pub use csv_file::{read_csv, write_csv, write_csv_chunks};
pub use lock::{lock_holder, FolderLock, LockError, LOCK_FILE};
pub use results::{ResultsTable, Row, Value};
pub use spool::SampleSpool;
pub use staging::{Staging, StagingError, SUMMARY};
pub use table_arrow::{write_table_arrow, write_table_parquet, TEXT_COLUMNS};

/// Field-metadata key holding a column's unit, in Arrow IPC and Parquet files alike.
pub const UNIT_KEY: &str = "unit";

/// One named column of numbers with its unit, e.g. `x_signal` in `m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// Unit of the values (`"1"` or `"-"` for dimensionless quantities, by convention).
    pub unit: String,
    /// The values, one per row.
    pub values: Vec<f64>,
}

impl Column {
    /// A column from its parts.
    pub fn new(name: impl Into<String>, unit: impl Into<String>, values: Vec<f64>) -> Column {
        Column {
            name: name.into(),
            unit: unit.into(),
            values,
        }
    }
}

/// Why a file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An I/O operation on `path` failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The CSV reader or writer failed on `path`.
    #[error("CSV error in {path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: csv::Error,
    },
    /// The Arrow IPC reader or writer failed on `path`.
    #[error("Arrow IPC error in {path}: {source}")]
    Arrow {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: arrow_schema::ArrowError,
    },
    /// The Parquet writer failed on `path`.
    #[error("Parquet error in {path}: {source}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: parquet::errors::ParquetError,
    },
    /// A file was readable but its content is not what this module writes.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Nothing to write: no columns.
    #[error("no columns given")]
    NoColumns,
    /// Two columns share a name.
    #[error("duplicate column name '{0}'")]
    DuplicateColumn(String),
    /// Columns differ in length.
    #[error("column '{name}' has {len} values but '{first}' has {expected}")]
    LengthMismatch {
        /// The offending column.
        name: String,
        /// Its length.
        len: usize,
        /// The first column.
        first: String,
        /// The first column's length.
        expected: usize,
    },
    /// A results row names a column the table does not have.
    #[error("results row has unknown column '{0}'")]
    UnknownColumn(String),
    /// A column name or text value contains a line break, which a row-per-line file cannot
    /// hold.
    #[error("{0:?} contains a line break")]
    LineBreak(String),
    /// An existing results file has a different header from the one asked for.
    #[error("{path} has columns {found:?}, expected {expected:?}")]
    HeaderMismatch {
        /// The file.
        path: PathBuf,
        /// Its header.
        found: Vec<String>,
        /// The columns asked for.
        expected: Vec<String>,
    },
}

/// `Io` error constructor for `path`.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Checks that there are columns, their names are distinct and their lengths equal;
/// returns the number of rows.
fn check_columns(columns: &[Column]) -> Result<usize, OutputError> {
    let first = columns.first().ok_or(OutputError::NoColumns)?;
    check_names(columns.iter().map(|c| c.name.as_str()))?;
    for c in columns {
        if c.values.len() != first.values.len() {
            return Err(OutputError::LengthMismatch {
                name: c.name.clone(),
                len: c.values.len(),
                first: first.name.clone(),
                expected: first.values.len(),
            });
        }
    }
    Ok(first.values.len())
}

/// Checks that column names are distinct and free of line breaks.
fn check_names<'a>(names: impl Iterator<Item = &'a str>) -> Result<(), OutputError> {
    let mut seen = std::collections::HashSet::new();
    for name in names {
        if name.contains(['\n', '\r']) {
            return Err(OutputError::LineBreak(name.to_string()));
        }
        if !seen.insert(name) {
            return Err(OutputError::DuplicateColumn(name.to_string()));
        }
    }
    Ok(())
}

/// The shortest decimal text that parses back to exactly `v` (`NaN`, `inf` and `-inf` for
/// the non-finite values): plain notation for moderate magnitudes, scientific otherwise.
fn format_f64(v: f64) -> String {
    let magnitude = v.abs();
    if magnitude == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&magnitude) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Creates `path` through `write` on a temporary sibling file, synced and renamed into place,
/// so `path` never holds a partly written file.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(File, &Path) -> Result<File, OutputError>,
) -> Result<(), OutputError> {
    let mut name = path.file_name().unwrap_or_default().to_owned();
    name.push(".partial");
    let tmp = path.with_file_name(name);
    let result = File::create(&tmp)
        .map_err(io_error(&tmp))
        .and_then(|file| write(file, &tmp))
        .and_then(|file| file.sync_all().map_err(io_error(&tmp)))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(io_error(path)));
    if result.is_err() {
        // Best effort: the error that matters is the one returned.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formatted_values_round_trip_exactly() {
        let values = [
            0.1,
            1.0 / 3.0,
            -2.5e-7,
            1e-300,
            5e-324,
            f64::MAX,
            123456789.123,
            1e16,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in values {
            let s = format_f64(v);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} -> {s}");
        }
        assert!(format_f64(f64::NAN).parse::<f64>().unwrap().is_nan());
        assert_eq!(format_f64(1e-300), "1e-300");
        assert_eq!(format_f64(0.25), "0.25");
    }

    #[test]
    fn column_checks() {
        assert!(matches!(check_columns(&[]), Err(OutputError::NoColumns)));
        let a = Column::new("a", "m", vec![1.0, 2.0]);
        let b = Column::new("b", "m", vec![1.0]);
        assert!(matches!(
            check_columns(&[a.clone(), b]),
            Err(OutputError::LengthMismatch {
                len: 1,
                expected: 2,
                ..
            })
        ));
        assert!(matches!(
            check_columns(&[a.clone(), a.clone()]),
            Err(OutputError::DuplicateColumn(_))
        ));
        assert_eq!(check_columns(&[a]).unwrap(), 2);
    }

    fn sample() -> Vec<Column> {
        vec![
            Column::new("t", "s", vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]),
            Column::new(
                "x_signal",
                "m",
                vec![6.3e-6, -1e-300, f64::NAN, f64::INFINITY],
            ),
            Column::new("k_sp", "N/m", vec![4.123456789e8, 0.1, -0.0, 5e-324]),
        ]
    }

    fn same(a: &[Column], b: &[Column]) {
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(b) {
            assert_eq!((&a.name, &a.unit), (&b.name, &b.unit));
            let bits = |c: &Column| -> Vec<u64> {
                c.values
                    .iter()
                    .map(|v| if v.is_nan() { u64::MAX } else { v.to_bits() })
                    .collect()
            };
            assert_eq!(bits(a), bits(b), "column {}", a.name);
        }
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let columns = sample();
        write_csv(&path, &columns).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("t [s],x_signal [m],k_sp [N/m]\n"),
            "{text}"
        );
        same(&read_csv(&path).unwrap(), &columns);
        assert!(!dir.path().join("series.csv.partial").exists());
    }

    #[test]
    fn arrow_round_trip_is_exact_and_keeps_units() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.arrow");
        let columns = sample();
        write_arrow_ipc(&path, &columns).unwrap();
        same(&read_arrow_ipc(&path).unwrap(), &columns);
    }

    #[test]
    fn parquet_series_keeps_values_and_units() {
        use arrow_array::{Array, Float64Array, RecordBatchReader};
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.parquet");
        let columns = sample();
        write_series_parquet(&path, &columns).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
            .unwrap()
            .build()
            .unwrap();
        let schema = r.schema();
        let batch = r.into_iter().next().unwrap().unwrap();
        let back: Vec<Column> = schema
            .fields()
            .iter()
            .zip(batch.columns())
            .map(|(f, a)| {
                let a = a.as_any().downcast_ref::<Float64Array>().unwrap();
                Column::new(f.name(), &f.metadata()[UNIT_KEY], a.values().to_vec())
            })
            .collect();
        assert!(!schema.field(0).is_nullable());
        same(&back, &columns);
    }
}
