//! The dataset's table as Parquet: typed columns (an index, text, numbers, and lists of
//! numbers for the signals), each number column's unit in its field metadata, Snappy
//! compression.

use arrow_array::builder::{Float64Builder, ListBuilder};
use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::sync::Arc;

/// A column's values.
pub enum Values {
    /// Whole numbers (the sample index).
    Index(Vec<u64>),
    /// Text (case, status, error).
    Text(Vec<String>),
    /// Numbers.
    Number(Vec<f64>),
    /// One list of numbers per row (a recorded signal).
    List(Vec<Vec<f64>>),
}

/// One named column with its unit.
pub struct Column {
    /// Its name.
    pub name: String,
    /// Its unit (empty for text).
    pub unit: String,
    /// Its values.
    pub values: Values,
}

impl Column {
    /// An index column.
    pub fn index(name: &str, v: Vec<u64>) -> Column {
        Column {
            name: name.into(),
            unit: String::new(),
            values: Values::Index(v),
        }
    }

    /// A text column.
    pub fn text(name: &str, v: Vec<String>) -> Column {
        Column {
            name: name.into(),
            unit: String::new(),
            values: Values::Text(v),
        }
    }

    /// A number column in `unit`.
    pub fn number(name: &str, unit: &str, v: Vec<f64>) -> Column {
        Column {
            name: name.into(),
            unit: unit.into(),
            values: Values::Number(v),
        }
    }

    /// A list column (one signal record per row) in `unit`.
    pub fn list(name: &str, unit: &str, v: Vec<Vec<f64>>) -> Column {
        Column {
            name: name.into(),
            unit: unit.into(),
            values: Values::List(v),
        }
    }
}

/// A table of equally long columns.
pub struct Table {
    /// Its columns, in order.
    pub columns: Vec<Column>,
}

/// The table as the bytes of a Parquet file.
pub fn write_parquet(t: &Table) -> Result<Vec<u8>, String> {
    let mut fields = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    for c in &t.columns {
        let (dtype, array): (DataType, ArrayRef) = match &c.values {
            Values::Index(v) => (DataType::UInt64, Arc::new(UInt64Array::from(v.clone()))),
            Values::Text(v) => (DataType::Utf8, Arc::new(StringArray::from(v.clone()))),
            Values::Number(v) => (DataType::Float64, Arc::new(Float64Array::from(v.clone()))),
            Values::List(rows) => {
                let mut b = ListBuilder::new(Float64Builder::new());
                for r in rows {
                    b.values().append_slice(r);
                    b.append(true);
                }
                let a = b.finish();
                (a.data_type().clone(), Arc::new(a))
            }
        };
        let mut meta = HashMap::new();
        if !c.unit.is_empty() {
            meta.insert("unit".to_string(), c.unit.clone());
        }
        fields.push(Field::new(&c.name, dtype, false).with_metadata(meta));
        arrays.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| e.to_string())?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut out = Vec::new();
    let mut w = ArrowWriter::try_new(&mut out, schema, Some(props)).map_err(|e| e.to_string())?;
    w.write(&batch).map_err(|e| e.to_string())?;
    w.close().map_err(|e| e.to_string())?;
    Ok(out)
}
