//! `--json` end to end (docs/json.md): every document has the `gearc/1` schema and plain
//! values; failures are error documents on stdout with code, message, file, line and
//! column, and the documented exit code. Also: the Parquet files beside the Arrow ones,
//! and a binary that finds the standard library with no checkout beside it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn gearc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearc"))
        .args(args)
        .current_dir(root())
        .env_remove("GEARC_STDLIB")
        .output()
        .unwrap()
}

/// The one JSON document on stdout, with its schema checked.
fn document(o: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("stdout is not one JSON document ({e}): {text}"));
    assert_eq!(v["schema"], "gearc/1", "{text}");
    v
}

/// Whether any object in `v` has a key that starts with an upper-case letter (a Rust
/// enum variant such as `Const`).
fn has_enum_shape(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Object(m) => m
            .iter()
            .any(|(k, v)| k.starts_with(|c: char| c.is_ascii_uppercase()) || has_enum_shape(v)),
        serde_json::Value::Array(a) => a.iter().any(has_enum_shape),
        _ => false,
    }
}

#[test]
fn check_json_is_plain_values_of_the_schema() {
    let o = gearc(&["check", "models/uofa_stage2.gear", "--json", "--case", "3"]);
    assert_eq!(o.status.code(), Some(0));
    let v = document(&o);
    assert_eq!(v["command"], "check");
    assert_eq!(v["case"], "3");
    assert_eq!(v["cases"].as_array().unwrap().len(), 8);
    assert_eq!(v["bodies"].as_array().unwrap().len(), 7);
    assert!(!has_enum_shape(&v), "{v}");
    assert_eq!(v["frames"][0]["speed"]["kind"], "constant");
    assert_eq!(v["frames"][0]["speed"]["value"], 0.0);
    let body = &v["bodies"][0];
    assert!(
        body["frame"].is_string() && body["dofs"].is_array(),
        "{body}"
    );
    let crack = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "crack")
        .unwrap();
    assert_eq!(crack["unit"], "1");
    let mesh = &v["meshes"][0];
    assert!(mesh["gear_a"].is_string() && mesh["stiffness"]["mean"].as_f64().unwrap() > 1e7);
}

#[test]
fn model_errors_are_json_documents_with_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.gear");
    std::fs::write(
        &bad,
        "param m = 2 kg\nbody b(mass = m, inertia = q, dofs = [x])\n",
    )
    .unwrap();
    for command in ["check", "simulate", "stiffness"] {
        let o = gearc(&[command, bad.to_str().unwrap(), "--json"]);
        assert_eq!(o.status.code(), Some(1), "{command}");
        let v = document(&o);
        let e = &v["error"];
        assert_eq!(e["code"], "E0101", "{command}: {v}");
        assert!(e["file"].as_str().unwrap().ends_with("bad.gear"), "{v}");
        assert_eq!(e["line"], 2);
        assert_eq!(e["column"], 28, "{v}");
        assert!(e["message"].as_str().unwrap().contains('q'), "{v}");
        // The human message still goes to stderr.
        assert!(String::from_utf8_lossy(&o.stderr).contains("bad.gear:2:"));
    }
}

#[test]
fn other_failures_are_json_documents_with_their_kind() {
    let o = gearc(&[
        "simulate",
        "models/uofa_stage2.gear",
        "--rtol",
        "0.5",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(document(&o)["error"]["code"], "settings");
    let o = gearc(&["check", "no_such_model.gear", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v = document(&o);
    assert_eq!(v["error"]["code"], "E0006", "{v}");
    let o = gearc(&[
        "sweep",
        "models/uofa_stage2.gear",
        "--param",
        "no_such_parameter=0,1",
        "-o",
        "target/json-never-written",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(document(&o)["error"]["code"], "E0112");
    let o = gearc(&[
        "regress",
        "models/uofa_stage2.gear",
        "--against",
        "no_such_reference.toml",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(document(&o)["error"]["code"], "reference");
}

/// The fields, their types' names and units of a Parquet file.
fn parquet_fields(path: &Path) -> Vec<(String, String, String)> {
    let file = std::fs::File::open(path).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    reader
        .schema()
        .fields()
        .iter()
        .map(|f| {
            let unit = f.metadata().get("unit").cloned().unwrap_or_default();
            (f.name().clone(), f.data_type().to_string(), unit)
        })
        .collect()
}

#[test]
fn simulate_json_and_its_parquet_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = gearc(&[
        "simulate",
        "models/uofa_stage2.gear",
        "--t-end",
        "0.005",
        "--no-plots",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = document(&o);
    assert_eq!(v["command"], "simulate");
    let files: Vec<&str> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(files.contains(&"outputs.parquet"), "{files:?}");
    let summary = &v["summary"];
    assert_eq!(summary["t_end"], 0.005);
    assert!(summary["error"].is_null());
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outputs"], on_disk["outputs"]);
    let arrow = gearc::output::read_arrow_ipc(out.join("outputs.arrow")).unwrap();
    let parquet = parquet_fields(&out.join("outputs.parquet"));
    assert_eq!(parquet.len(), arrow.len());
    for (c, (name, ty, unit)) in arrow.iter().zip(&parquet) {
        assert_eq!((&c.name, &c.unit, ty.as_str()), (name, unit, "Float64"));
        assert!(!unit.is_empty(), "{name}");
    }
}

#[test]
fn sweep_and_merge_json_and_the_typed_results_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = gearc(&[
        "sweep",
        "models/uofa_stage2.gear",
        "--param",
        "crack=0,0.5",
        "--t-end",
        "0.005",
        "--outputs",
        "x_signal",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = document(&o);
    assert_eq!(
        (v["total"].as_u64(), v["failed"].as_u64()),
        (Some(2), Some(0))
    );
    assert_eq!(v["units"]["x_signal.rms"], "m");
    let fields = parquet_fields(&out.join("results.parquet"));
    let field = |n: &str| fields.iter().find(|f| f.0 == n).cloned().unwrap();
    assert_eq!(field("key").1, "Utf8");
    assert_eq!(field("case").1, "Utf8");
    assert_eq!(field("error").1, "Utf8");
    assert_eq!(field("status").1, "Dictionary(Int32, Utf8)");
    assert_eq!(
        field("crack"),
        ("crack".into(), "Float64".into(), "1".into())
    );
    assert_eq!(field("x_signal.rms").2, "m");
    assert_eq!(field("t_end").2, "s");
    let merged = dir.path().join("merged").join("results.csv");
    let o = gearc(&[
        "merge",
        out.join("results.csv").to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = document(&o);
    assert_eq!(
        (v["command"].as_str(), v["runs"].as_u64()),
        (Some("merge"), Some(2))
    );
    // The merged table reads its cells back from CSV (case `` and numbers as text):
    // its typed files have the sweep's types.
    let merged_fields = parquet_fields(&merged.with_file_name("results.parquet"));
    assert_eq!(merged_fields, fields);
}

#[test]
fn stiffness_json_lists_the_tables() {
    let dir = tempfile::tempdir().unwrap();
    let o = gearc(&[
        "stiffness",
        "models/uofa_stage2.gear",
        "--t-end",
        "0.01",
        "--json",
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    let v = document(&o);
    let meshes = v["meshes"].as_array().unwrap();
    let model = document(&gearc(&["check", "models/uofa_stage2.gear", "--json"]));
    assert_eq!(meshes.len(), model["meshes"].as_array().unwrap().len());
    assert!(meshes
        .iter()
        .all(|m| m["unit"] == "N/m" && m["max"].as_f64() > m["min"].as_f64()));
}

#[test]
fn a_moved_binary_still_finds_the_standard_library() {
    // The binary and a model that imports "planetary.gear" and "gears.gear", copied
    // where no checkout and no stdlib folder is, as after `cargo install` and a move.
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("gearc");
    std::fs::copy(env!("CARGO_BIN_EXE_gearc"), &bin).unwrap();
    std::fs::copy(
        root().join("examples/stage1.gear"),
        dir.path().join("m.gear"),
    )
    .unwrap();
    let o = Command::new(&bin)
        .args(["check", "m.gear", "--json", "--no-statics"])
        .current_dir(dir.path())
        .env_remove("GEARC_STDLIB")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = document(&o);
    let files: Vec<&str> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(
        files.iter().any(|f| f.ends_with("planetary.gear")),
        "{files:?}"
    );
}
