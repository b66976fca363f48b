//! Time series as Arrow IPC files (the "Feather v2" format read by pandas, polars, R)
//! and Parquet files: one non-nullable Float64 field per column, its unit in the field
//! metadata under `unit`.

use std::collections::HashMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch};
use arrow_ipc::reader::FileReader;
use arrow_schema::{DataType, Field, Schema, SchemaRef};

use super::parquet_file::{write_ipc, write_ipc_batches, write_parquet, write_parquet_batches};
use super::{check_columns, check_names, io_error, Column, OutputError, UNIT_KEY};

/// The schema of a time series: one non-nullable Float64 field per column (`header`:
/// name and unit), named after it, with metadata `{"unit": <unit>}`.
fn series_schema<'a>(header: impl Iterator<Item = (&'a str, &'a str)>) -> SchemaRef {
    Arc::new(Schema::new(
        header
            .map(|(name, unit)| {
                Field::new(name, DataType::Float64, false)
                    .with_metadata(HashMap::from([(UNIT_KEY.to_string(), unit.to_string())]))
            })
            .collect::<Vec<_>>(),
    ))
}

/// The record batch of a time series, of [`series_schema`]; shared by the Arrow IPC and
/// Parquet files (`path`, the file it is for, names it in an error).
pub(super) fn series_batch(path: &Path, columns: &[Column]) -> Result<RecordBatch, OutputError> {
    check_columns(columns)?;
    let schema = series_schema(columns.iter().map(|c| (c.name.as_str(), c.unit.as_str())));
    batch_of(path, schema, columns)
}

fn batch_of(
    path: &Path,
    schema: SchemaRef,
    columns: &[Column],
) -> Result<RecordBatch, OutputError> {
    let arrays: Vec<ArrayRef> = columns
        .iter()
        .map(|c| Arc::new(Float64Array::from(c.values.clone())) as ArrayRef)
        .collect();
    RecordBatch::try_new(schema, arrays).map_err(|source| OutputError::Arrow {
        path: path.to_path_buf(),
        source,
    })
}

/// The schema of `header` (names checked), for a series written in chunks.
fn header_schema(header: &[(String, String)]) -> Result<SchemaRef, OutputError> {
    check_names(header.iter().map(|(n, _)| n.as_str()))?;
    Ok(series_schema(
        header.iter().map(|(n, u)| (n.as_str(), u.as_str())),
    ))
}

/// One chunk of columns as a record batch of `schema`.
fn chunk_batch(
    path: &Path,
    schema: &SchemaRef,
    chunk: Result<Vec<Column>, OutputError>,
) -> Result<RecordBatch, OutputError> {
    let chunk = chunk?;
    check_columns(&chunk)?;
    batch_of(path, schema.clone(), &chunk)
}

/// [`write_arrow_ipc`] for columns that come in chunks of rows (`header`: each column's
/// name and unit), one record batch per chunk, without holding them all.
pub fn write_arrow_ipc_chunks(
    path: impl AsRef<Path>,
    header: &[(String, String)],
    chunks: impl Iterator<Item = Result<Vec<Column>, OutputError>>,
) -> Result<(), OutputError> {
    let path = path.as_ref();
    let schema = header_schema(header)?;
    let batches = chunks.map(|c| chunk_batch(path, &schema, c));
    write_ipc_batches(path, &schema, batches)
}

/// [`write_series_parquet`] for columns that come in chunks of rows, one row group per
/// chunk of at most `row_group` rows, without holding them all.
pub fn write_series_parquet_chunks(
    path: impl AsRef<Path>,
    header: &[(String, String)],
    chunks: impl Iterator<Item = Result<Vec<Column>, OutputError>>,
    row_group: usize,
) -> Result<(), OutputError> {
    let path = path.as_ref();
    let schema = header_schema(header)?;
    let batches = chunks.map(|c| chunk_batch(path, &schema, c));
    write_parquet_batches(path, &schema, batches, Some(row_group))
}

/// Writes `columns` (equal lengths, distinct names) to `path` as an Arrow IPC file: one
/// record batch of non-nullable Float64 fields named after the columns, each with metadata
/// `{"unit": <unit>}`.
pub fn write_arrow_ipc(path: impl AsRef<Path>, columns: &[Column]) -> Result<(), OutputError> {
    let path = path.as_ref();
    write_ipc(path, &series_batch(path, columns)?)
}

/// Writes `columns` to `path` as a Parquet file with the same fields, types and unit
/// metadata as [`write_arrow_ipc`]'s.
pub fn write_series_parquet(path: impl AsRef<Path>, columns: &[Column]) -> Result<(), OutputError> {
    let path = path.as_ref();
    write_parquet(path, &series_batch(path, columns)?)
}

/// Reads an Arrow IPC file of Float64 fields (e.g. one written by [`write_arrow_ipc`]) back
/// into columns, the unit taken from each field's `unit` metadata (empty if absent) and
/// nulls read as NaN. A field of any other type is an error.
pub fn read_arrow_ipc(path: impl AsRef<Path>) -> Result<Vec<Column>, OutputError> {
    let path = path.as_ref();
    let arrow_error = |source| OutputError::Arrow {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io_error(path))?;
    let reader = FileReader::try_new_buffered(file, None).map_err(arrow_error)?;
    let mut columns: Vec<Column> = reader
        .schema()
        .fields()
        .iter()
        .map(|f| {
            let unit = f.metadata().get(UNIT_KEY).cloned().unwrap_or_default();
            Column::new(f.name().clone(), unit, Vec::new())
        })
        .collect();
    for batch in reader {
        let batch = batch.map_err(arrow_error)?;
        for (column, array) in columns.iter_mut().zip(batch.columns()) {
            let values = array
                .as_any()
                .downcast_ref::<Float64Array>()
                .ok_or_else(|| OutputError::Format {
                    path: path.to_path_buf(),
                    message: format!(
                        "column '{}' is {}, not Float64",
                        column.name,
                        array.data_type()
                    ),
                })?;
            column
                .values
                .extend(values.iter().map(|v| v.unwrap_or(f64::NAN)));
        }
    }
    Ok(columns)
}
