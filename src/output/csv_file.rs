//! Time series as CSV: header `name [unit]`, one row per sample.

use std::fs::File;
use std::path::Path;

use super::{
    check_columns, check_names, format_f64, io_error, write_atomically, Column, OutputError,
};

/// Writes `columns` (equal lengths, distinct names) to `path` as CSV with header fields
/// `name [unit]` and values in their shortest exact decimal form (see [`read_csv`]).
pub fn write_csv(path: impl AsRef<Path>, columns: &[Column]) -> Result<(), OutputError> {
    let path = path.as_ref();
    check_columns(columns)?;
    let header: Vec<(&str, &str)> = columns
        .iter()
        .map(|c| (c.name.as_str(), c.unit.as_str()))
        .collect();
    write_csv_rows(path, &header, std::iter::once(Ok(columns)))
}

/// [`write_csv`] for columns that come in chunks of rows (`header`: each column's name
/// and unit): the same bytes as [`write_csv`] of the chunks joined, without holding
/// them all (a run streamed to disk).
pub fn write_csv_chunks(
    path: impl AsRef<Path>,
    header: &[(String, String)],
    chunks: impl Iterator<Item = Result<Vec<Column>, OutputError>>,
) -> Result<(), OutputError> {
    let header: Vec<(&str, &str)> = header
        .iter()
        .map(|(n, u)| (n.as_str(), u.as_str()))
        .collect();
    check_names(header.iter().map(|(n, _)| *n))?;
    write_csv_rows(path.as_ref(), &header, chunks)
}

/// The CSV writer of [`write_csv`] and [`write_csv_chunks`]: the header, then every
/// chunk's rows.
fn write_csv_rows<C: AsRef<[Column]>>(
    path: &Path,
    header: &[(&str, &str)],
    chunks: impl Iterator<Item = Result<C, OutputError>>,
) -> Result<(), OutputError> {
    write_atomically(path, |file, tmp| {
        let csv_error = |source| OutputError::Csv {
            path: tmp.to_path_buf(),
            source,
        };
        let mut w = csv::Writer::from_writer(file);
        w.write_record(header.iter().map(|(name, unit)| format!("{name} [{unit}]")))
            .map_err(csv_error)?;
        let mut record = Vec::with_capacity(header.len());
        for chunk in chunks {
            let chunk = chunk?;
            let columns = chunk.as_ref();
            let rows = check_columns(columns)?;
            if columns.len() != header.len() {
                return Err(OutputError::Format {
                    path: tmp.to_path_buf(),
                    message: format!(
                        "a chunk of {} columns under a header of {}",
                        columns.len(),
                        header.len()
                    ),
                });
            }
            for i in 0..rows {
                record.clear();
                record.extend(columns.iter().map(|c| format_f64(c.values[i])));
                w.write_record(&record).map_err(csv_error)?;
            }
        }
        w.into_inner().map_err(|e| io_error(tmp)(e.into_error()))
    })
}

/// Reads a CSV file written by [`write_csv`] back into columns: each header field
/// `name [unit]` gives name and unit (a field without a trailing `[...]` is a name with an
/// empty unit); every value must parse as an `f64`.
pub fn read_csv(path: impl AsRef<Path>) -> Result<Vec<Column>, OutputError> {
    let path = path.as_ref();
    let csv_error = |source| OutputError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io_error(path))?;
    let mut r = csv::Reader::from_reader(file);
    let mut columns: Vec<Column> = r
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(
            |h| match h.strip_suffix(']').and_then(|h| h.rsplit_once(" [")) {
                Some((name, unit)) => Column::new(name, unit, Vec::new()),
                None => Column::new(h, "", Vec::new()),
            },
        )
        .collect();
    for (line, record) in r.records().enumerate() {
        let record = record.map_err(csv_error)?;
        for (column, field) in columns.iter_mut().zip(record.iter()) {
            let v = field.parse().map_err(|_| OutputError::Format {
                path: path.to_path_buf(),
                message: format!(
                    "data row {}: '{field}' in column '{}' is not a number",
                    line + 1,
                    column.name
                ),
            })?;
            column.values.push(v);
        }
    }
    Ok(columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rejects_unequal_columns_and_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.csv");
        let columns = [
            Column::new("a", "m", vec![1.0]),
            Column::new("b", "m", vec![]),
        ];
        assert!(matches!(
            write_csv(&path, &columns),
            Err(OutputError::LengthMismatch { .. })
        ));
        assert!(!path.exists());
    }

    #[test]
    fn csv_in_chunks_is_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let values = |k: f64| (0..2500).map(|i| (i as f64 * k).sin()).collect::<Vec<_>>();
        let whole = [
            Column::new("time", "s", values(1e-3)),
            Column::new("x", "m", values(0.37)),
        ];
        let header: Vec<(String, String)> = whole
            .iter()
            .map(|c| (c.name.clone(), c.unit.clone()))
            .collect();
        let chunks = (0..2500).step_by(1000).map(|r0| {
            let r1 = (r0 + 1000).min(2500);
            Ok(whole
                .iter()
                .map(|c| Column::new(c.name.clone(), c.unit.clone(), c.values[r0..r1].to_vec()))
                .collect())
        });
        write_csv(dir.path().join("a.csv"), &whole).unwrap();
        write_csv_chunks(dir.path().join("b.csv"), &header, chunks).unwrap();
        let read = |n: &str| std::fs::read(dir.path().join(n)).unwrap();
        assert!(read("a.csv") == read("b.csv"));
        let none = std::iter::empty();
        write_csv_chunks(dir.path().join("c.csv"), &header, none).unwrap();
        assert_eq!(read("c.csv"), b"time [s],x [m]\n");
    }

    #[test]
    fn csv_reports_non_numbers() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("text.csv");
        std::fs::write(&path, "a [m],b\n1,x\n").unwrap();
        assert!(matches!(read_csv(&path), Err(OutputError::Format { .. })));
    }
}
