//! Record batches as files: Arrow IPC (the "Feather v2" format) and Parquet (snappy
//! compressed, the Arrow schema stored in the file so field metadata such as `unit`
//! reads back in pyarrow, pandas and polars). The time series and the results table
//! build their batch once ([`super::arrow_file::series_batch`],
//! [`super::table_arrow::table_batch`]) and write it in both formats, so the two files
//! never differ in columns, types or units.

use std::fs::File;
use std::path::Path;

use arrow_array::RecordBatch;
use arrow_ipc::writer::FileWriter;
use arrow_schema::SchemaRef;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;

use super::{io_error, write_atomically, OutputError};

/// Writes `batch` to `path` as an Arrow IPC file, atomically.
pub(super) fn write_ipc(path: &Path, batch: &RecordBatch) -> Result<(), OutputError> {
    write_ipc_batches(path, &batch.schema(), std::iter::once(Ok(batch.clone())))
}

/// Writes `batches` (of `schema`) to `path` as one Arrow IPC file, atomically.
pub(super) fn write_ipc_batches(
    path: &Path,
    schema: &SchemaRef,
    batches: impl Iterator<Item = Result<RecordBatch, OutputError>>,
) -> Result<(), OutputError> {
    write_atomically(path, |file, tmp| {
        let arrow_error = |source| OutputError::Arrow {
            path: tmp.to_path_buf(),
            source,
        };
        let mut w = FileWriter::try_new_buffered(file, schema).map_err(arrow_error)?;
        for batch in batches {
            w.write(&batch?).map_err(arrow_error)?;
        }
        w.into_inner()
            .map_err(arrow_error)?
            .into_inner()
            .map_err(|e| io_error(tmp)(e.into_error()))
    })
}

/// Writes `batch` to `path` as a Parquet file (snappy), atomically.
pub(super) fn write_parquet(path: &Path, batch: &RecordBatch) -> Result<(), OutputError> {
    write_parquet_batches(
        path,
        &batch.schema(),
        std::iter::once(Ok(batch.clone())),
        None,
    )
}

/// Writes `batches` (of `schema`) to `path` as one Parquet file (snappy), atomically;
/// `row_group` caps the rows of a row group (what the writer holds before it writes),
/// else the writer's default.
pub(super) fn write_parquet_batches(
    path: &Path,
    schema: &SchemaRef,
    batches: impl Iterator<Item = Result<RecordBatch, OutputError>>,
    row_group: Option<usize>,
) -> Result<(), OutputError> {
    write_atomically(path, |file, tmp| {
        let parquet_error = |source| OutputError::Parquet {
            path: tmp.to_path_buf(),
            source,
        };
        let mut props = WriterProperties::builder().set_compression(Compression::SNAPPY);
        if let Some(rows) = row_group {
            props = props.set_max_row_group_size(rows);
        }
        let mut w: ArrowWriter<File> =
            ArrowWriter::try_new(file, schema.clone(), Some(props.build()))
                .map_err(parquet_error)?;
        for batch in batches {
            w.write(&batch?).map_err(parquet_error)?;
        }
        w.into_inner().map_err(parquet_error)
    })
}
