//! The append-only results table of a parameter sweep, safe to resume after a crash.
//!
//! One CSV file, a header line of column names, then one line per finished run. Each row is
//! formatted in memory and written with a single `write_all`, then flushed and
//! `sync_data`-ed before [`ResultsTable::append`] returns. So a row reported as appended is
//! on disk, and a process killed at any moment (kill -9, power loss) leaves at most one
//! partial line, at the end: [`ResultsTable::open`] ignores and truncates it, so the sweep
//! resumes by re-running that one case. Line breaks are rejected in text values and column
//! names, so "one row = one line" holds. A write that fails part-way (a full disk) is
//! undone by truncating the file back to its last complete row, so appends are whole rows
//! or nothing. One process writes a given file at a time (see [`super::FolderLock`]).
//! [`ResultsTable::read`] reads a finished table strictly, for `gearc merge`: there a
//! truncated last line is an error, not an interruption to resume from.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::{check_names, format_f64, io_error, OutputError};

/// One cell of a results row.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum Value {
    /// A number, written in its shortest exact decimal form.
    Number(f64),
    /// Text (a case name, a status). On reload, text that parses as a number comes back as
    /// [`Value::Number`].
    Text(String),
}

impl From<f64> for Value {
    fn from(v: f64) -> Value {
        Value::Number(v)
    }
}

impl From<&str> for Value {
    fn from(s: &str) -> Value {
        Value::Text(s.to_string())
    }
}

impl From<String> for Value {
    fn from(s: String) -> Value {
        Value::Text(s)
    }
}

/// One results row: column name to value. Columns absent from a row are written empty, and
/// empty cells are absent from reloaded rows (so an empty text value reloads as absent).
pub type Row = BTreeMap<String, Value>;

/// An append-only CSV results table (see the module docs for the crash-safety guarantee).
#[derive(Debug)]
pub struct ResultsTable {
    path: PathBuf,
    columns: Vec<String>,
    rows: Vec<Row>,
    file: File,
    /// The file's length after its last complete line.
    len: u64,
}

impl ResultsTable {
    /// Opens the table at `path` with the given columns, creating it (with its header) if it
    /// does not exist or holds no complete line. An existing table must have exactly these
    /// columns, in this order; its rows are loaded (see [`ResultsTable::rows`]) and a trailing
    /// partial line, left by an interrupted append, is discarded from the file.
    pub fn open<S: AsRef<str>>(
        path: impl AsRef<Path>,
        columns: &[S],
    ) -> Result<ResultsTable, OutputError> {
        let path = path.as_ref().to_path_buf();
        let columns: Vec<String> = columns.iter().map(|c| c.as_ref().to_string()).collect();
        if columns.is_empty() {
            return Err(OutputError::NoColumns);
        }
        check_names(columns.iter().map(String::as_str))?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_error(&path))?;
        let mut content = Vec::new();
        file.read_to_end(&mut content).map_err(io_error(&path))?;
        let complete = content
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        if complete < content.len() {
            file.set_len(complete as u64).map_err(io_error(&path))?;
            file.sync_data().map_err(io_error(&path))?;
        }
        file.seek(SeekFrom::End(0)).map_err(io_error(&path))?;
        let mut table = ResultsTable {
            path,
            columns,
            rows: Vec::new(),
            file,
            len: complete as u64,
        };
        if complete == 0 {
            let header = table.columns.clone();
            table.write_line(&header)?;
        } else {
            table.load(&content[..complete])?;
        }
        Ok(table)
    }

    /// Reads a finished table strictly: its header gives the columns; every line must be
    /// complete and have one field per column. Opens the file read-only.
    pub fn read(path: impl AsRef<Path>) -> Result<(Vec<String>, Vec<Row>), OutputError> {
        let path = path.as_ref();
        let content = std::fs::read(path).map_err(io_error(path))?;
        if content.is_empty() {
            return Err(OutputError::Format {
                path: path.to_path_buf(),
                message: "the file is empty".into(),
            });
        }
        if content.last() != Some(&b'\n') {
            let line = content.iter().filter(|&&b| b == b'\n').count() + 1;
            return Err(OutputError::Format {
                path: path.to_path_buf(),
                message: format!(
                    "line {line} is incomplete (a truncated row: the sweep writing it was \
                     interrupted; re-run that sweep to finish it)"
                ),
            });
        }
        parse(path, &content)
    }

    /// Reads a table that may still be written or was interrupted, read-only: its
    /// complete rows, and whether a partial last line (a run being appended, or one
    /// killed mid-write, redone on resume) was left out. For `gearc sweep --status`.
    pub fn read_complete_rows(
        path: impl AsRef<Path>,
    ) -> Result<(Vec<String>, Vec<Row>, bool), OutputError> {
        let path = path.as_ref();
        let content = std::fs::read(path).map_err(io_error(path))?;
        let complete = content
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        let partial = complete < content.len();
        if complete == 0 {
            return Ok((Vec::new(), Vec::new(), partial));
        }
        let (columns, rows) = parse(path, &content[..complete])?;
        Ok((columns, rows, partial))
    }

    /// The column names, in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The rows so far: those loaded by [`ResultsTable::open`], then those appended.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// Appends `row` durably: on `Ok` it is on disk. Every key must be a column; text must
    /// not contain line breaks.
    pub fn append(&mut self, row: Row) -> Result<(), OutputError> {
        if let Some(key) = row.keys().find(|k| !self.columns.contains(k)) {
            return Err(OutputError::UnknownColumn(key.clone()));
        }
        let fields = self
            .columns
            .iter()
            .map(|c| match row.get(c) {
                None => Ok(String::new()),
                Some(Value::Number(v)) => Ok(format_f64(*v)),
                Some(Value::Text(s)) if s.contains(['\n', '\r']) => {
                    Err(OutputError::LineBreak(s.clone()))
                }
                Some(Value::Text(s)) => Ok(s.clone()),
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.write_line(&fields)?;
        self.rows.push(row);
        Ok(())
    }

    /// Writes one CSV record as one line with a single `write_all`, then flushes and syncs.
    fn write_line(&mut self, fields: &[String]) -> Result<(), OutputError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(fields).map_err(|source| OutputError::Csv {
            path: self.path.clone(),
            source,
        })?;
        let line = w
            .into_inner()
            .map_err(|e| io_error(&self.path)(e.into_error()))?;
        let written = self
            .file
            .write_all(&line)
            .and_then(|()| self.file.flush())
            .and_then(|()| self.file.sync_data());
        if let Err(e) = written {
            // Undo a partial line (ENOSPC, EFBIG part-way): best effort, the write error
            // is the one to report, and a line left over is dropped on the next open.
            let _ = self.file.set_len(self.len);
            let _ = self.file.seek(SeekFrom::Start(self.len));
            return Err(io_error(&self.path)(e));
        }
        self.len += line.len() as u64;
        Ok(())
    }

    /// Parses the complete lines of an existing file: the header, then the rows.
    fn load(&mut self, content: &[u8]) -> Result<(), OutputError> {
        let (found, rows) = parse(&self.path, content)?;
        if found != self.columns {
            return Err(OutputError::HeaderMismatch {
                path: self.path.clone(),
                found,
                expected: self.columns.clone(),
            });
        }
        self.rows = rows;
        Ok(())
    }
}

/// Parses complete lines of a table: the header, then the rows (each with one field per
/// column; a cell that parses as a number is a [`Value::Number`]).
fn parse(path: &Path, content: &[u8]) -> Result<(Vec<String>, Vec<Row>), OutputError> {
    let csv_error = |source| OutputError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::Reader::from_reader(content);
    let columns: Vec<String> = r
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for record in r.records() {
        let record = record.map_err(csv_error)?;
        let row: Row = columns
            .iter()
            .zip(record.iter())
            .filter(|(_, field)| !field.is_empty())
            .map(|(c, field)| {
                let value = field
                    .parse()
                    .map_or_else(|_| Value::Text(field.to_string()), Value::Number);
                (c.clone(), value)
            })
            .collect();
        rows.push(row);
    }
    Ok((columns, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLUMNS: [&str; 4] = ["case", "crack", "rms", "note"];

    fn row(case: &str, crack: f64, rms: f64) -> Row {
        Row::from([
            ("case".to_string(), Value::from(case)),
            ("crack".to_string(), Value::from(crack)),
            ("rms".to_string(), Value::from(rms)),
        ])
    }

    #[test]
    fn appended_rows_reload() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        assert!(t.rows().is_empty());
        t.append(row("Case 1", 0.0, 6.3e-6)).unwrap();
        let mut r = row("Case 8, \"all\"", 0.5, 1.0 / 3.0);
        r.insert("note".into(), "diverged".into());
        t.append(r.clone()).unwrap();
        drop(t);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("case,crack,rms,note\n"));
        assert_eq!(text.lines().count(), 3);
        let t = ResultsTable::open(&path, &COLUMNS).unwrap();
        assert_eq!(t.rows(), &[row("Case 1", 0.0, 6.3e-6), r]);
        assert_eq!(t.columns(), &COLUMNS);
    }

    #[test]
    fn trailing_partial_line_is_ignored_and_removed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        t.append(row("Case 1", 0.0, 1.0)).unwrap();
        drop(t);
        // What a kill during the second append could leave.
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"Case 2,0.25,1.2").unwrap();
        drop(f);
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        assert_eq!(t.rows(), &[row("Case 1", 0.0, 1.0)]);
        t.append(row("Case 2", 0.25, 1.25)).unwrap();
        drop(t);
        let t = ResultsTable::open(&path, &COLUMNS).unwrap();
        assert_eq!(
            t.rows(),
            &[row("Case 1", 0.0, 1.0), row("Case 2", 0.25, 1.25)]
        );
    }

    #[test]
    fn strict_reading_refuses_truncated_and_ragged_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        t.append(row("Case 1", 0.0, 1.0)).unwrap();
        drop(t);
        let (columns, rows) = ResultsTable::read(&path).unwrap();
        assert_eq!((columns.len(), rows.len()), (4, 1));
        let full = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{full}Case 2,0.25,1.2")).unwrap();
        let e = ResultsTable::read(&path).unwrap_err().to_string();
        assert!(e.contains("line 3 is incomplete"), "{e}");
        std::fs::write(&path, format!("{full}Case 2,0.25\n")).unwrap();
        assert!(ResultsTable::read(&path).is_err());
    }

    #[test]
    fn complete_rows_are_read_without_the_partial_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        t.append(row("Case 1", 0.0, 1.0)).unwrap();
        drop(t);
        let full = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{full}Case 2,0.25,1.2")).unwrap();
        let (columns, rows, partial) = ResultsTable::read_complete_rows(&path).unwrap();
        assert_eq!((columns.len(), rows.len(), partial), (4, 1, true));
        assert_eq!(
            std::fs::read_to_string(&path).unwrap().len(),
            full.len() + 15
        );
    }

    #[test]
    fn partial_header_is_rewritten() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        std::fs::write(&path, "case,cra").unwrap();
        let t = ResultsTable::open(&path, &COLUMNS).unwrap();
        assert!(t.rows().is_empty());
        drop(t);
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "case,crack,rms,note\n"
        );
    }

    #[test]
    fn mismatched_header_unknown_column_and_line_breaks_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.csv");
        let mut t = ResultsTable::open(&path, &COLUMNS).unwrap();
        let mut bad = row("Case 1", 0.0, 1.0);
        bad.insert("kurtosis".into(), 3.0.into());
        assert!(matches!(t.append(bad), Err(OutputError::UnknownColumn(_))));
        assert!(matches!(
            t.append(row("two\nlines", 0.0, 1.0)),
            Err(OutputError::LineBreak(_))
        ));
        assert!(t.rows().is_empty());
        drop(t);
        assert!(matches!(
            ResultsTable::open(&path, &["case", "rms"]),
            Err(OutputError::HeaderMismatch { .. })
        ));
        assert!(matches!(
            ResultsTable::open(dir.path().join("x.csv"), &["a", "a"]),
            Err(OutputError::DuplicateColumn(_))
        ));
    }
}
