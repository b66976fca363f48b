//! `gearc dataset`: the same seed gives a byte-identical dataset; a killed run resumes to
//! the same file; shards together hold exactly the whole; a locked folder or another
//! plan in the same folder is refused.

use arrow_array::{Array, Float64Array, ListArray, RecordBatch, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn gearc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearc"))
}

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/spur_pair.gear")
}

fn args(out: &Path, samples: usize, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "dataset",
        model().to_str().unwrap(),
        "--samples",
        &samples.to_string(),
        "--vary",
        "torque=50N*m:150N*m",
        "--record",
        "0.05s",
        "--rate",
        "5kHz",
        "--signals",
        "deflection,pinion_x",
        "--noise",
        "20dB",
        "--seed",
        "11",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn run(a: &[String]) -> Output {
    let o = gearc().args(a).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn batch(dir: &Path) -> RecordBatch {
    let f = std::fs::File::open(dir.join("dataset.parquet")).unwrap();
    let mut r = ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    r.next().unwrap().unwrap()
}

/// Each row as (sample, torque bits, deflection record bits).
fn rows(b: &RecordBatch) -> Vec<(u64, u64, Vec<u64>)> {
    let sample = b
        .column_by_name("sample")
        .unwrap()
        .as_any()
        .downcast_ref::<UInt64Array>()
        .unwrap();
    let torque = b
        .column_by_name("torque")
        .unwrap()
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap();
    let sig = b
        .column_by_name("deflection")
        .unwrap()
        .as_any()
        .downcast_ref::<ListArray>()
        .unwrap();
    (0..b.num_rows())
        .map(|i| {
            let v = sig.value(i);
            let v = v.as_any().downcast_ref::<Float64Array>().unwrap();
            (
                sample.value(i),
                torque.value(i).to_bits(),
                v.values().iter().map(|x| x.to_bits()).collect(),
            )
        })
        .collect()
}

#[test]
fn same_seed_same_bytes_and_a_resumed_run_gives_the_same_file() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    run(&args(&a, 6, &[]));
    run(&args(&b, 6, &["--jobs", "1"]));
    let bytes = std::fs::read(a.join("dataset.parquet")).unwrap();
    assert_eq!(bytes, std::fs::read(b.join("dataset.parquet")).unwrap());
    assert_eq!(
        std::fs::read(a.join("manifest.json")).unwrap(),
        std::fs::read(b.join("manifest.json")).unwrap()
    );
    let t = batch(&a);
    assert_eq!(t.num_rows(), 6);
    let r = rows(&t);
    // 0.05 s at 5 kHz: 251 samples per record; torques inside the range.
    assert!(r.iter().all(|(_, _, s)| s.len() == 251));
    for (_, bits, _) in &r {
        let torque = f64::from_bits(*bits);
        assert!((50.0..=150.0).contains(&torque), "{torque}");
    }
    // Another seed gives another dataset.
    let other = tmp.path().join("other");
    let mut o = args(&other, 6, &[]);
    let seed = o.iter().position(|x| x == "11").unwrap();
    o[seed] = "12".into();
    run(&o);
    assert_ne!(bytes, std::fs::read(other.join("dataset.parquet")).unwrap());

    // Killed after its first samples (SIGKILL), then run again: the same file.
    let mut child = gearc()
        .args(args(&c, 6, &["--jobs", "1"]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let parts = c.join("parts");
    let started = Instant::now();
    loop {
        let n = std::fs::read_dir(&parts)
            .map(|d| {
                d.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json"))
                })
                .count()
            })
            .unwrap_or(0);
        if n >= 2 || started.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Whether or not the kill came before the end, a partial run leaves no table.
    let killed_early = !c.join("dataset.parquet").exists();
    let _ = std::fs::remove_file(parts.join("sample-000005.json"));
    let _ = std::fs::remove_file(c.join("dataset.parquet"));
    run(&args(&c, 6, &["--jobs", "1"]));
    assert_eq!(bytes, std::fs::read(c.join("dataset.parquet")).unwrap());
    println!("killed before the table was written: {killed_early}");
}

#[test]
fn shards_together_are_the_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    run(&args(&whole, 5, &["--sampling", "random"]));
    let mut union = Vec::new();
    for k in 1..=2 {
        let d = tmp.path().join(format!("shard{k}"));
        run(&args(
            &d,
            5,
            &["--sampling", "random", "--shard", &format!("{k}/2")],
        ));
        union.extend(rows(&batch(&d)));
    }
    union.sort();
    let mut all = rows(&batch(&whole));
    all.sort();
    assert_eq!(union.len(), 5);
    assert_eq!(union, all);
}

#[test]
fn another_plan_in_the_same_folder_and_a_locked_folder_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    run(&args(&d, 2, &[]));
    let o = gearc().args(args(&d, 3, &[])).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("another plan") && err.contains("plan"),
        "{err}"
    );
    let _lock = gearc::output::FolderLock::acquire(&d, "a test").unwrap();
    let o = gearc().args(args(&d, 2, &[])).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("in use by"), "{err}");
}
