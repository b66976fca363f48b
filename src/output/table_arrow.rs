//! A results table (typed rows in memory) as an Arrow IPC or Parquet file, both from one
//! record batch ([`table_batch`]): every column kept; `key`, `case` and `error` as
//! nullable Utf8 (an empty error is null), `status` as a category (dictionary-encoded
//! Utf8: pandas reads it as `category`), any other column of numbers as nullable
//! Float64 and any other as Utf8 (a parameter given with a unit); each field with its
//! unit in the metadata.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow_array::types::Int32Type;
use arrow_array::{ArrayRef, DictionaryArray, Float64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};

use super::parquet_file::{write_ipc, write_parquet};
use super::{check_names, format_f64, OutputError, Row, Value, UNIT_KEY};

/// The columns of a results table that hold text whatever their cells look like (a
/// case named `1` stays the text `"1"`).
pub const TEXT_COLUMNS: [&str; 4] = ["key", "case", "status", "error"];

/// The column held as a category.
const CATEGORY_COLUMN: &str = "status";

/// A cell as text: numbers in their shortest exact form.
fn text_of(v: Option<&Value>) -> Option<String> {
    match v? {
        Value::Number(x) => Some(format_f64(*x)),
        Value::Text(s) => Some(s.clone()),
    }
}

/// One column's type and values.
fn column_array(name: &str, cells: &[Option<&Value>]) -> (DataType, ArrayRef) {
    let numeric = cells
        .iter()
        .all(|v| matches!(v, None | Some(Value::Number(_))));
    if name == CATEGORY_COLUMN {
        let values: DictionaryArray<Int32Type> = cells
            .iter()
            .map(|v| text_of(*v))
            .collect::<Vec<_>>()
            .iter()
            .map(Option::as_deref)
            .collect();
        let data_type = DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8));
        (data_type, Arc::new(values))
    } else if TEXT_COLUMNS.contains(&name) || !numeric {
        let values: Vec<Option<String>> = cells
            .iter()
            .map(|v| text_of(*v).filter(|s| !(name == "error" && s.is_empty())))
            .collect();
        (DataType::Utf8, Arc::new(StringArray::from(values)))
    } else {
        let values: Vec<Option<f64>> = cells
            .iter()
            .map(|v| match v {
                Some(Value::Number(x)) => Some(*x),
                _ => None,
            })
            .collect();
        (DataType::Float64, Arc::new(Float64Array::from(values)))
    }
}

/// The record batch of `rows` (cells keyed by the names in `columns`), `unit` giving
/// each column's unit (empty when it has none); `path`, the file it is for, names it in
/// an error.
pub(super) fn table_batch(
    path: &Path,
    columns: &[String],
    unit: impl Fn(&str) -> String,
    rows: &[Row],
) -> Result<RecordBatch, OutputError> {
    check_names(columns.iter().map(String::as_str))?;
    if columns.is_empty() {
        return Err(OutputError::NoColumns);
    }
    let mut fields = Vec::with_capacity(columns.len());
    let mut arrays: Vec<ArrayRef> = Vec::with_capacity(columns.len());
    for c in columns {
        let cells: Vec<Option<&Value>> = rows.iter().map(|r| r.get(c)).collect();
        let (data_type, array) = column_array(c, &cells);
        fields.push(
            Field::new(c.clone(), data_type, true)
                .with_metadata(HashMap::from([(UNIT_KEY.to_string(), unit(c))])),
        );
        arrays.push(array);
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|source| {
        OutputError::Arrow {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Writes `rows` (cells keyed by the names in `columns`) to `path` as one Arrow IPC
/// record batch; `unit` gives each column's unit (empty when it has none).
pub fn write_table_arrow(
    path: impl AsRef<Path>,
    columns: &[String],
    unit: impl Fn(&str) -> String,
    rows: &[Row],
) -> Result<(), OutputError> {
    let path = path.as_ref();
    write_ipc(path, &table_batch(path, columns, unit, rows)?)
}

/// Writes `rows` to `path` as a Parquet file with the same fields, types and unit
/// metadata as [`write_table_arrow`]'s.
pub fn write_table_parquet(
    path: impl AsRef<Path>,
    columns: &[String],
    unit: impl Fn(&str) -> String,
    rows: &[Row],
) -> Result<(), OutputError> {
    let path = path.as_ref();
    write_parquet(path, &table_batch(path, columns, unit, rows)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{Array, RecordBatchReader};
    use arrow_ipc::reader::FileReader;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    fn columns() -> Vec<String> {
        ["key", "case", "crack", "status", "error", "x.rms"]
            .map(String::from)
            .to_vec()
    }

    /// Two rows as `merge` reads them back from CSV: the case `1` parsed as a number,
    /// one run failed.
    fn rows() -> Vec<Row> {
        vec![
            Row::from([
                ("key".to_string(), Value::from("case=1,crack=0")),
                ("case".to_string(), Value::from(1.0)),
                ("crack".to_string(), Value::from(0.0)),
                ("status".to_string(), Value::from("ok")),
                ("error".to_string(), Value::from("")),
                ("x.rms".to_string(), Value::from(1.5e-6)),
            ]),
            Row::from([
                ("key".to_string(), Value::from("case=1,crack=0.5")),
                ("case".to_string(), Value::from(1.0)),
                ("crack".to_string(), Value::from(0.5)),
                ("status".to_string(), Value::from("failed")),
                ("error".to_string(), Value::from("the integration failed")),
            ]),
        ]
    }

    fn unit(c: &str) -> String {
        if c == "x.rms" {
            "m".into()
        } else {
            String::new()
        }
    }

    /// The checks shared by both formats.
    fn check(schema: &Schema, batch: &RecordBatch) {
        let names: Vec<&String> = schema.fields().iter().map(|f| f.name()).collect();
        assert_eq!(names, columns().iter().collect::<Vec<_>>());
        let types: Vec<&DataType> = schema.fields().iter().map(|f| f.data_type()).collect();
        let category = DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8));
        assert_eq!(
            types,
            [
                &DataType::Utf8,
                &DataType::Utf8,
                &DataType::Float64,
                &category,
                &DataType::Utf8,
                &DataType::Float64
            ]
        );
        assert_eq!(schema.field(5).metadata()["unit"], "m");
        assert_eq!(schema.field(2).metadata()["unit"], "");
        let text = |i: usize| {
            batch
                .column(i)
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap()
                .clone()
        };
        assert_eq!(text(0).value(1), "case=1,crack=0.5");
        assert_eq!(text(1).value(0), "1");
        assert!(text(4).is_null(0), "an empty error is null");
        assert_eq!(text(4).value(1), "the integration failed");
        let status = batch
            .column(3)
            .as_any()
            .downcast_ref::<DictionaryArray<Int32Type>>()
            .unwrap();
        let names = status
            .values()
            .as_any()
            .downcast_ref::<StringArray>()
            .unwrap();
        let status: Vec<&str> = status
            .keys()
            .iter()
            .map(|k| names.value(k.unwrap() as usize))
            .collect();
        assert_eq!(status, ["ok", "failed"]);
        assert!(batch.column(5).is_null(1));
    }

    #[test]
    fn arrow_keeps_every_column_typed_with_its_unit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.arrow");
        write_table_arrow(&path, &columns(), unit, &rows()).unwrap();
        let r = FileReader::try_new(std::fs::File::open(&path).unwrap(), None).unwrap();
        let schema = r.schema();
        let batch = r.into_iter().next().unwrap().unwrap();
        check(&schema, &batch);
    }

    #[test]
    fn parquet_has_the_same_columns_types_and_units() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.parquet");
        write_table_parquet(&path, &columns(), unit, &rows()).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let r = ParquetRecordBatchReaderBuilder::try_new(file)
            .unwrap()
            .build()
            .unwrap();
        let schema = r.schema();
        let batch = r.into_iter().next().unwrap().unwrap();
        check(&schema, &batch);
    }
}
