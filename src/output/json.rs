//! The one versioned JSON schema of gearc's `--json` output and of the Python package
//! (docs/json.md): every document is an object whose `schema` field is [`SCHEMA`], of
//! plain values only (numbers in SI units, strings, lists, objects; never a Rust enum
//! shape), and an error is `{"schema": "gearc/1", "error": {code, message, file, line,
//! column}}`.

use serde_json::{json, Map, Value};

/// The schema's name and version, in every document's `schema` field.
pub const SCHEMA: &str = "gearc/1";

/// The document of `command` (`check`, `simulate`, ...): `fields` (an object) with
/// `schema` and `command` added.
pub fn document(command: &str, fields: Value) -> Value {
    let mut map = match fields {
        Value::Object(m) => m,
        other => {
            let mut m = Map::new();
            m.insert("value".into(), other);
            m
        }
    };
    map.insert("schema".into(), json!(SCHEMA));
    map.insert("command".into(), json!(command));
    Value::Object(map)
}

/// The error document: `code` (a diagnostic code such as `E0101`, or a word for the
/// kind of failure), `message`, and `file`, `line`, `column` (null when unknown).
pub fn error_document(
    code: &str,
    message: &str,
    file: Option<&str>,
    line: Option<usize>,
    column: Option<usize>,
) -> Value {
    json!({
        "schema": SCHEMA,
        "error": {
            "code": code,
            "message": message,
            "file": file,
            "line": line,
            "column": column,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documents_carry_the_schema_and_command() {
        let d = document("check", json!({"model": "m"}));
        assert_eq!(d["schema"], SCHEMA);
        assert_eq!(d["command"], "check");
        assert_eq!(d["model"], "m");
        let e = error_document("E0101", "unknown", Some("m.gear"), Some(3), None);
        assert_eq!(e["error"]["line"], 3);
        assert!(e["error"]["column"].is_null());
    }
}
