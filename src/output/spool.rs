//! A run's samples on disk while it runs, for a run too large to hold in memory (issue
//! 21): a file of little-endian `f64`s, column-major, with room reserved for every
//! sample the run can produce. Rows arrive one at a time and are buffered per column;
//! afterwards one column at a time can be read (for the indicators and plots), written
//! back (measurement noise) and read as chunks of rows (to write the output files), so
//! memory holds one column, never the whole run. The file is removed when the spool is
//! dropped.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::{io_error, Column, OutputError};

/// Rows buffered per column before they are written (64 KiB per column).
const BUFFER_ROWS: usize = 8192;

/// Bytes of one value in the file.
const VALUE_BYTES: usize = 8;

/// Bytes a chunk of rows read back holds, over all columns (about 16 MiB).
const CHUNK_BYTES: usize = 16 << 20;

/// A column-major file of samples: time first, then one column per output.
#[derive(Debug)]
pub struct SampleSpool {
    file: File,
    path: PathBuf,
    columns: Vec<(String, String)>,
    capacity: usize,
    rows: usize,
    flushed: usize,
    buffers: Vec<Vec<f64>>,
    error: Option<OutputError>,
}

impl SampleSpool {
    /// Creates the file at `path` for `columns` (name and unit; time first) with room
    /// for `capacity` rows (a sparse file: unwritten room takes no disk).
    pub fn create(
        path: &Path,
        columns: Vec<(String, String)>,
        capacity: usize,
    ) -> Result<SampleSpool, OutputError> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io_error(path))?;
        let spool = SampleSpool {
            file,
            path: path.to_path_buf(),
            buffers: vec![Vec::with_capacity(BUFFER_ROWS.min(capacity)); columns.len()],
            columns,
            capacity,
            rows: 0,
            flushed: 0,
            error: None,
        };
        let len = (spool.capacity * spool.columns.len() * VALUE_BYTES) as u64;
        spool.file.set_len(len).map_err(io_error(path))?;
        Ok(spool)
    }

    /// The columns' names and units, time first.
    pub fn columns(&self) -> &[(String, String)] {
        &self.columns
    }

    /// Rows appended so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Appends one row (`values`, one per column); false once a write has failed, the
    /// error kept for [`SampleSpool::finish`], so the caller can stop producing rows.
    pub fn push(&mut self, values: &[f64]) -> bool {
        if self.error.is_some() {
            return false;
        }
        if self.rows == self.capacity || values.len() != self.columns.len() {
            self.error = Some(OutputError::Format {
                path: self.path.clone(),
                message: format!(
                    "row {} of {} values does not fit a spool of {} rows x {} columns",
                    self.rows + 1,
                    values.len(),
                    self.capacity,
                    self.columns.len()
                ),
            });
            return false;
        }
        for (b, v) in self.buffers.iter_mut().zip(values) {
            b.push(*v);
        }
        self.rows += 1;
        if self.rows - self.flushed == BUFFER_ROWS {
            if let Err(e) = self.flush() {
                self.error = Some(e);
                return false;
            }
        }
        true
    }

    /// Writes the buffered rows and returns the first error of the run's appends.
    pub fn finish(&mut self) -> Result<(), OutputError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.flush()
    }

    fn offset(&self, column: usize, row: usize) -> u64 {
        ((column * self.capacity + row) * VALUE_BYTES) as u64
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        for j in 0..self.buffers.len() {
            let bytes: Vec<u8> = self.buffers[j]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect();
            self.write_at(self.offset(j, self.flushed), &bytes)?;
            self.buffers[j].clear();
        }
        self.flushed = self.rows;
        Ok(())
    }

    fn write_at(&self, offset: u64, bytes: &[u8]) -> Result<(), OutputError> {
        let mut f = &self.file;
        f.seek(SeekFrom::Start(offset))
            .and_then(|_| f.write_all(bytes))
            .map_err(io_error(&self.path))
    }

    fn read_at(
        &self,
        column: usize,
        rows: std::ops::Range<usize>,
    ) -> Result<Vec<f64>, OutputError> {
        let mut bytes = vec![0u8; rows.len() * VALUE_BYTES];
        let mut f = &self.file;
        f.seek(SeekFrom::Start(self.offset(column, rows.start)))
            .and_then(|_| f.read_exact(&mut bytes))
            .map_err(io_error(&self.path))?;
        Ok(bytes
            .chunks_exact(VALUE_BYTES)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; VALUE_BYTES])))
            .collect())
    }

    /// Every value of column `column` (0 is time), after [`SampleSpool::finish`].
    pub fn read_column(&self, column: usize) -> Result<Vec<f64>, OutputError> {
        self.read_at(column, 0..self.flushed)
    }

    /// The value of column `column` at `row`.
    pub fn value(&self, column: usize, row: usize) -> Result<f64, OutputError> {
        Ok(self.read_at(column, row..row + 1)?[0])
    }

    /// Replaces column `column` by `values` (as many as there are rows).
    pub fn write_column(&mut self, column: usize, values: &[f64]) -> Result<(), OutputError> {
        let rows = values.len().min(self.flushed);
        let bytes: Vec<u8> = values[..rows]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        self.write_at(self.offset(column, 0), &bytes)
    }

    /// Rows read back per chunk: about 16 MiB over all columns.
    pub fn chunk_rows(&self) -> usize {
        (CHUNK_BYTES / (VALUE_BYTES * self.columns.len().max(1))).max(1024)
    }

    /// The rows as chunks of columns (name, unit, and [`SampleSpool::chunk_rows`] values
    /// each), in order, for the output files.
    pub fn chunks(&self) -> impl Iterator<Item = Result<Vec<Column>, OutputError>> + '_ {
        let step = self.chunk_rows();
        (0..self.flushed).step_by(step).map(move |r0| {
            let r1 = (r0 + step).min(self.flushed);
            self.columns
                .iter()
                .enumerate()
                .map(|(j, (name, unit))| {
                    Ok(Column::new(
                        name.clone(),
                        unit.clone(),
                        self.read_at(j, r0..r1)?,
                    ))
                })
                .collect()
        })
    }

    /// Removes the file now (also done, silently, on drop).
    pub fn remove(self) -> Result<(), OutputError> {
        // Drop then finds no file, which it ignores.
        std::fs::remove_file(&self.path).map_err(io_error(&self.path))
    }
}

impl Drop for SampleSpool {
    fn drop(&mut self) {
        // Best effort: after `remove`, or when the folder is gone, there is nothing to do.
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_in_columns_out_and_the_file_removed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("samples");
        let cols = vec![("time".into(), "s".into()), ("x".into(), "m".into())];
        let n = 3 * BUFFER_ROWS + 5;
        let mut s = SampleSpool::create(&path, cols, n + 10).unwrap();
        for i in 0..n {
            assert!(s.push(&[i as f64, -(i as f64) / 3.0]));
        }
        s.finish().unwrap();
        assert_eq!(s.rows(), n);
        let x = s.read_column(1).unwrap();
        assert_eq!(x.len(), n);
        assert_eq!(x[n - 1].to_bits(), (-((n - 1) as f64) / 3.0).to_bits());
        assert_eq!(s.value(0, 7).unwrap(), 7.0);
        s.write_column(1, &vec![2.0; n]).unwrap();
        let mut rows = 0;
        for chunk in s.chunks() {
            let chunk = chunk.unwrap();
            assert_eq!(chunk[0].name, "time");
            assert!(chunk[1].values.iter().all(|v| *v == 2.0));
            assert_eq!(chunk[0].values[0], rows as f64);
            rows += chunk[0].values.len();
        }
        assert_eq!(rows, n);
        drop(s);
        assert!(!path.exists());
    }

    #[test]
    fn a_row_past_the_room_reserved_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let mut s =
            SampleSpool::create(&dir.path().join("s"), vec![("t".into(), "s".into())], 2).unwrap();
        assert!(s.push(&[0.0]) && s.push(&[1.0]));
        assert!(!s.push(&[2.0]));
        assert!(s.finish().is_err());
    }
}
