//! Hostile inputs and faults (issue 21, issue 12's broken pipe), each against the real
//! binary: a second writer, runs too large to start, tolerances without meaning, NaN
//! outputs, special files, closed and full stdout, a size-limited disk, sweep argument
//! errors, and merges of broken or mismatched tables. docs/reliability.md lists them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gearc"));
    c.current_dir(root());
    c
}

fn gearc(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn spur() -> String {
    root()
        .join("examples/spur_pair.gear")
        .to_string_lossy()
        .into_owned()
}

/// The spur pair with its `simulation(...)` line replaced by `sim` and `extra` appended.
fn spur_variant(dir: &Path, name: &str, sim: &str, extra: &str) -> PathBuf {
    let base = std::fs::read_to_string(spur()).unwrap();
    let body: Vec<&str> = base
        .lines()
        .filter(|l| !l.starts_with("simulation("))
        .collect();
    let p = dir.join(name);
    std::fs::write(&p, format!("{}\n{sim}\n{extra}\n", body.join("\n"))).unwrap();
    p
}

fn sweep_args<'a>(model: &'a str, out: &'a str, values: &'a str) -> Vec<&'a str> {
    vec![
        "sweep", model, "--param", values, "--t-end", "0.05s", "--rate", "5kHz", "-q", "-o", out,
    ]
}

#[test]
fn a_second_sweep_into_a_busy_folder_is_refused_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = out.to_str().unwrap();
    let spur = spur();
    let mut first = bin()
        .args(sweep_args(&spur, o, "torque=1:1:100"))
        .args(["--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lock = out.join(".gearc.lock");
    let t0 = Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |s| s.is_empty())
        && t0.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = gearc(&sweep_args(&spur, o, "torque=10:10:200"));
    let still_running = first.try_wait().unwrap().is_none();
    let status = first.wait().unwrap();
    assert!(status.success());
    assert!(
        still_running,
        "the first sweep ended before the second started"
    );
    assert_eq!(second.status.code(), Some(1), "{}", text(&second.stderr));
    let err = text(&second.stderr);
    assert!(
        err.contains("in use by gearc sweep (process") && err.contains(&first.id().to_string()),
        "{err}"
    );
    // The first sweep's table is whole: one complete row per run.
    let (cols, rows) = gearc::output::ResultsTable::read(out.join("results.csv")).unwrap();
    assert_eq!(rows.len(), 100);
    // Every cell but the empty case and error is there.
    assert!(rows.iter().all(|r| r.len() == cols.len() - 2), "{rows:?}");
}

#[test]
fn runs_too_large_to_start_are_refused_with_the_estimate_and_the_flag() {
    for args in [
        vec!["simulate", "models/uofa_stage2.gear", "--t-end", "1e9s"],
        vec!["simulate", "models/uofa_stage2.gear", "--rate", "1e12Hz"],
        vec!["stiffness", "models/uofa_stage2.gear", "--t-end", "1e9s"],
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut args = args.clone();
        let out = dir.path().join("o");
        args.extend(["-o", out.to_str().unwrap()]);
        let t0 = Instant::now();
        let o = gearc(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("--size-limit") && err.contains("iB"), "{err}");
        assert!(t0.elapsed() < Duration::from_secs(60), "{args:?} took long");
        assert!(!out.join("summary.json").exists());
    }
    let dir = tempfile::tempdir().unwrap();
    let o = gearc(&[
        "simulate",
        &spur(),
        "--set",
        "pinion_speed=1e12 rpm",
        "-o",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("breakpoints"));
}

#[test]
fn tolerances_without_meaning_are_refused() {
    for (flag, value) in [
        ("--rtol", "1"),
        ("--rtol", "0.5"),
        ("--rtol", "0"),
        ("--rtol", "-1e-6"),
        ("--atol", "0"),
        ("--max-steps", "0"),
    ] {
        let arg = format!("{flag}={value}");
        let o = gearc(&["simulate", &spur(), &arg, "--t-end", "0.01s"]);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}");
        let err = text(&o.stderr);
        assert!(
            err.contains(&flag[2..].replace('-', "_")) || err.contains(flag),
            "{err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let loose = spur_variant(dir.path(), "loose.gear", "simulation(rtol = 0.1)", "");
    let o = gearc(&["simulate", loose.to_str().unwrap(), "--t-end", "0.01s"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("simulation(...)"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn settings_come_from_the_command_line_then_the_model_then_the_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let m = spur_variant(
        dir.path(),
        "short.gear",
        "simulation(t_end = 0.02 s, rate = 4 kHz)",
        "",
    );
    let m = m.to_str().unwrap();
    let out = dir.path().join("sim");
    let o = gearc(&[
        "simulate",
        m,
        "--t-end",
        "0.01s",
        "--no-plots",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["t_end"].as_f64(), Some(0.01));
    assert_eq!(s["rate"].as_f64(), Some(4000.0));
    let defaults = gearc::simulate::SimOptions::default();
    assert_eq!(s["rtol"].as_f64(), Some(defaults.rtol));
    // The sweep reads the model's block too (it used to run 3 s at 10 kHz).
    let sw = dir.path().join("sweep");
    let o = gearc(&[
        "sweep",
        m,
        "--param",
        "torque=50,100",
        "-q",
        "-o",
        sw.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (_, rows) = gearc::output::ResultsTable::read(sw.join("results.csv")).unwrap();
    for r in &rows {
        assert_eq!(r["t_end"], gearc::output::Value::Number(0.02));
        assert_eq!(r["rate"], gearc::output::Value::Number(4000.0));
    }
}

#[test]
fn a_nonfinite_output_is_an_error_naming_it_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let m = spur_variant(
        dir.path(),
        "nan.gear",
        "simulation(t_end = 0.01 s)",
        "output bad = sqrt(-1 - x(pinion) / (1 m))",
    );
    let out = dir.path().join("o");
    let args = [
        "simulate",
        m.to_str().unwrap(),
        "--no-plots",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ];
    let o = gearc(&args);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`bad`") && err.contains("t = 0 s"), "{err}");
    assert!(out.join("outputs.csv").exists());
    let mut allowed = args.to_vec();
    allowed.push("--allow-nonfinite");
    let o = gearc(&allowed);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("warning: output `bad`"));
}

#[test]
fn fifos_devices_and_folders_are_refused_as_models_and_tables() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("model.gear");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let mut paths = vec![("/dev/zero".to_string(), "character device")];
    paths.push((dir.path().to_string_lossy().into_owned(), "directory"));
    if made.is_ok_and(|s| s.success()) {
        paths.push((fifo.to_string_lossy().into_owned(), "FIFO"));
    }
    for (p, kind) in &paths {
        for args in [
            vec!["check", p.as_str()],
            vec!["simulate", p.as_str()],
            vec!["sweep", p.as_str(), "--param", "x=1", "-o", "unused"],
            vec!["merge", p.as_str(), "-o", "unused/results.csv"],
        ] {
            let t0 = Instant::now();
            let o = gearc(&args);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {}", text(&o.stderr));
            assert!(
                text(&o.stderr).contains(kind),
                "{args:?}: {}",
                text(&o.stderr)
            );
            assert!(t0.elapsed() < Duration::from_secs(10), "{args:?}");
        }
    }
    assert!(!root().join("unused").exists());
}

#[test]
fn a_closed_or_full_stdout_ends_with_a_message_and_exit_3() {
    // The reader is gone before gearc starts, like `| head -1` after its line (closing
    // it after the spawn would race with a fast child's write).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = bin()
        .args(["check", "models/uofa_stage2.gear", "--json"])
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("broken pipe") && !err.contains("panicked"),
        "{err}"
    );

    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let o = bin()
            .args(["check", &spur()])
            .stdout(full)
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(
            err.contains("writing to stdout") && !err.contains("panicked"),
            "{err}"
        );
    }
}

/// Runs `gearc args` under bash with files limited to `kib` KiB (SIGXFSZ ignored, so a
/// write past the limit fails with EFBIG like one on a full disk); `None` without bash.
fn with_file_limit(kib: u32, args: &[&str]) -> Option<Output> {
    let script = format!("trap '' XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\"");
    Command::new("bash")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_gearc"))
        .args(args)
        .current_dir(root())
        .output()
        .ok()
}

#[test]
fn a_full_disk_leaves_the_old_outputs_whole_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    let args = [
        "simulate",
        &spur(),
        "--t-end",
        "0.02s",
        "--no-plots",
        "-q",
        "-o",
        o,
    ];
    let first = gearc(&args);
    assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let csv_before = std::fs::read(out.join("outputs.csv")).unwrap();
    // A longer run's outputs.csv does not fit in 16 KiB.
    let mut longer = args.to_vec();
    longer[3] = "0.2s";
    let Some(o) = with_file_limit(16, &longer) else {
        return;
    };
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("left as it was"), "{err}");
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    assert_eq!(std::fs::read(out.join("outputs.csv")).unwrap(), csv_before);
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains("staging")), "{names:?}");

    // Streamed, the samples themselves do not fit: the same exit, the same old set.
    longer.extend(["--stream-above", "1KiB"]);
    let o = with_file_limit(16, &longer).unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("streamed to disk") && err.contains("left as it was"),
        "{err}"
    );
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    assert_eq!(std::fs::read(out.join("outputs.csv")).unwrap(), csv_before);
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

#[test]
fn a_sweep_on_a_full_disk_keeps_whole_rows_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let spur = spur();
    let args = sweep_args(&spur, out.to_str().unwrap(), "torque=10:10:200");
    let Some(o) = with_file_limit(2, &args) else {
        return;
    };
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("results.csv"), "{err}");
    let (_, rows) = gearc::output::ResultsTable::read(out.join("results.csv")).unwrap();
    assert!(!rows.is_empty() && rows.len() < 20, "{} rows", rows.len());
    // With room again, the sweep resumes and completes.
    let o = gearc(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (_, rows) = gearc::output::ResultsTable::read(out.join("results.csv")).unwrap();
    assert_eq!(rows.len(), 20);
}

#[test]
fn sweep_argument_errors_exit_1_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = out.to_str().unwrap();
    let uofa = "models/uofa_stage2.gear";
    for (args, expect) in [
        (vec!["sweep", uofa, "--param", "crak=0.5", "-o", o], "E0112"),
        (
            vec![
                "sweep",
                uofa,
                "--param",
                "crack=0.5",
                "--cases",
                "99",
                "-o",
                o,
            ],
            "E0111",
        ),
        (
            vec!["sweep", uofa, "--param", "crack=0,NaN", "-o", o],
            "NaN",
        ),
        (
            vec![
                "sweep",
                uofa,
                "--param",
                "crack=0.5",
                "--rtol",
                "0.5",
                "-o",
                o,
            ],
            "rtol",
        ),
        (
            vec![
                "sweep",
                uofa,
                "--param",
                "crack=0.5",
                "--outputs",
                "nope",
                "-o",
                o,
            ],
            "no output `nope`",
        ),
        (
            vec![
                "sweep",
                uofa,
                "--param",
                "crack=0:1:2000",
                "--param",
                "sun_bearing.clearance=0:1:2000",
                "-o",
                o,
            ],
            "the grid has 4004001 runs",
        ),
    ] {
        let r = gearc(&args);
        assert_eq!(r.status.code(), Some(1), "{args:?}: {}", text(&r.stderr));
        assert!(
            text(&r.stderr).contains(expect),
            "{args:?}: {}",
            text(&r.stderr)
        );
        assert!(!out.join("results.csv").exists(), "{args:?} wrote a table");
    }
    let r = gearc(&[
        "sweep",
        &spur(),
        "--param",
        "torque=10",
        "--t-end",
        "0.01s",
        "--jobs",
        "100000",
        "-q",
        "-o",
        o,
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(text(&r.stderr).contains("--force-jobs"));
}

/// Runs a 2-shard sweep of 4 runs into `dir/shard1`, `dir/shard2`; returns the tables.
fn two_shards(dir: &Path, rtol2: &str) -> Vec<PathBuf> {
    let spur = spur();
    (1..=2)
        .map(|k| {
            let out = dir.join(format!("shard{k}"));
            let shard = format!("{k}/2");
            let rtol = if k == 2 { rtol2 } else { "1e-4" };
            let mut args = sweep_args(&spur, out.to_str().unwrap(), "torque=10:10:40");
            args.extend(["--shard", &shard, "--rtol", rtol]);
            let o = gearc(&args);
            assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
            out.join("results.csv")
        })
        .collect()
}

#[test]
fn merge_validates_rows_shards_and_settings_and_writes_what_sweep_writes() {
    let dir = tempfile::tempdir().unwrap();
    let parts = two_shards(dir.path(), "1e-4");
    let p: Vec<&str> = parts.iter().map(|p| p.to_str().unwrap()).collect();
    let merged = dir.path().join("new/folder/results.csv");
    let m = merged.to_str().unwrap();
    let o = gearc(&["merge", p[0], p[1], "-o", m]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (_, rows) = gearc::output::ResultsTable::read(&merged).unwrap();
    assert_eq!(rows.len(), 4);
    let folder = merged.parent().unwrap();
    assert!(folder.join("results.arrow").exists() && folder.join("sweep.json").exists());
    assert!(folder.join("trends").is_dir());
    // The Parquet copy, as `sweep` writes it: every row, the keys as text.
    let file = std::fs::File::open(folder.join("results.parquet")).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
    assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 4);
    let schema = batches[0].schema();
    assert_eq!(
        schema.field_with_name("key").unwrap().data_type(),
        &arrow_schema::DataType::Utf8
    );

    // A missing shard.
    let o = gearc(&[
        "merge",
        p[0],
        "-o",
        dir.path().join("m1.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("shard 2/2"), "{}", text(&o.stderr));

    // A corrupt value, then a truncated row.
    let good = std::fs::read_to_string(&parts[1]).unwrap();
    let bad = dir.path().join("bad/results.csv");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    std::fs::copy(
        parts[1].with_file_name("sweep.json"),
        bad.with_file_name("sweep.json"),
    )
    .unwrap();
    let header = good.lines().next().unwrap();
    let rms = header.split(',').position(|c| c.ends_with(".rms")).unwrap();
    let mut line: Vec<String> = good
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    line[rms] = "1.23xyz".into();
    std::fs::write(&bad, format!("{header}\n{}\n", line.join(","))).unwrap();
    let o = gearc(&[
        "merge",
        p[0],
        bad.to_str().unwrap(),
        "-o",
        dir.path().join("m2.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("1.23xyz"), "{}", text(&o.stderr));
    std::fs::write(&bad, &good[..good.len() - 5]).unwrap();
    let o = gearc(&[
        "merge",
        p[0],
        bad.to_str().unwrap(),
        "-o",
        dir.path().join("m3.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("incomplete"),
        "{}",
        text(&o.stderr)
    );

    // Shards run with different settings.
    let other = tempfile::tempdir().unwrap();
    let mixed = two_shards(other.path(), "1e-5");
    let o = gearc(&[
        "merge",
        mixed[0].to_str().unwrap(),
        mixed[1].to_str().unwrap(),
        "-o",
        other.path().join("m.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("rtol 1e-5"), "{}", text(&o.stderr));
}

#[test]
fn a_shard_folder_is_not_continued_as_another_shard() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let spur = spur();
    let mut args = sweep_args(&spur, out.to_str().unwrap(), "torque=10:10:40");
    args.extend(["--shard", "1/2"]);
    assert_eq!(gearc(&args).status.code(), Some(0));
    let n = args.len();
    args[n - 1] = "2/2";
    let o = gearc(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("shard 1/2"), "{}", text(&o.stderr));
}

#[test]
fn the_model_declares_its_primary_outputs() {
    let o = gearc(&["check", "models/uofa_stage2.gear", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let primary: Vec<&str> = v["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["primary"] == true)
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(primary, ["x_signal", "y_signal"]);
}

/// Every value of every column of an Arrow IPC file, as bits (NaN as one pattern).
fn arrow_bits(path: &Path) -> Vec<(String, String, Vec<u64>)> {
    gearc::output::read_arrow_ipc(path)
        .unwrap()
        .into_iter()
        .map(|c| {
            let bits = c
                .values
                .iter()
                .map(|v| if v.is_nan() { u64::MAX } else { v.to_bits() })
                .collect();
            (c.name, c.unit, bits)
        })
        .collect()
}

/// Every value of a Parquet series file, as bits, column by column.
fn parquet_bits(path: &Path) -> Vec<(String, Vec<u64>)> {
    use arrow_array::{Array, Float64Array};
    let file = std::fs::File::open(path).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let mut out: Vec<(String, Vec<u64>)> = Vec::new();
    for batch in reader {
        let batch = batch.unwrap();
        for (j, (f, a)) in batch
            .schema()
            .fields()
            .iter()
            .zip(batch.columns())
            .enumerate()
        {
            if out.len() <= j {
                out.push((f.name().clone(), Vec::new()));
            }
            let a = a.as_any().downcast_ref::<Float64Array>().unwrap();
            out[j].1.extend(a.values().iter().map(|v| v.to_bits()));
        }
    }
    out
}

/// Entries under `dir` (recursively) that a finished or stopped run must not leave:
/// staging folders, `.partial` files, a samples spool.
fn leftovers(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(".gearc-staging-")
            || name.ends_with(".partial")
            || name.ends_with(".f64")
        {
            found.push(e.path());
        } else if e.path().is_dir() {
            found.extend(leftovers(&e.path()));
        }
    }
    found
}

#[test]
fn a_run_streamed_to_disk_writes_the_same_files_as_one_held_in_memory() {
    let dir = tempfile::tempdir().unwrap();
    let spur = spur();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "simulate",
            &spur,
            "--t-end",
            "0.15s",
            "--noise",
            "20dB",
            "--noise-seed",
            "7",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = gearc(&args);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        out
    };
    let held = run("held", &[]);
    // 3,001 rows of 4 columns: past 1 KiB (chunks of rows: `output::spool::tests`).
    let streamed = run("streamed", &["--stream-above", "1KiB"]);
    let csv = |d: &Path| std::fs::read(d.join("outputs.csv")).unwrap();
    assert_eq!(csv(&held).len(), csv(&streamed).len());
    assert!(csv(&held) == csv(&streamed), "outputs.csv differs");
    assert_eq!(
        arrow_bits(&held.join("outputs.arrow")),
        arrow_bits(&streamed.join("outputs.arrow"))
    );
    let pq = parquet_bits(&held.join("outputs.parquet"));
    assert_eq!(pq[0].1.len(), 3001);
    assert_eq!(pq, parquet_bits(&streamed.join("outputs.parquet")));
    // The summary's indicators, spectra and noise, computed from the spool, are the same.
    let summary = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&held), summary(&streamed));
    for key in ["outputs", "nonfinite", "noise", "files", "error", "meshes"] {
        assert_eq!(a[key], b[key], "summary.json's {key}");
    }
    assert!(a["outputs"][0]["indicators"]["rms"].as_f64().unwrap() > 0.0);
    let plots = |d: &Path| {
        let mut p: Vec<String> = std::fs::read_dir(d.join("plots"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        p.sort();
        p
    };
    assert_eq!(plots(&held), plots(&streamed));
    assert!(
        leftovers(&streamed).is_empty(),
        "{:?}",
        leftovers(&streamed)
    );
}

/// Sends SIGINT to a child, as Ctrl-C in its terminal would.
fn interrupt(child: &std::process::Child) {
    let s = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

/// Waits for a child at most `limit`, killing it past that (a test failure).
fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("the interrupted run did not stop within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Rows of `outputs.csv` in `dir`, and the number summary.json's settings call for.
fn rows_and_expected(dir: &Path) -> (usize, usize) {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let expected = (s["t_end"].as_f64().unwrap() * s["rate"].as_f64().unwrap()).round() as usize;
    let rows = std::fs::read_to_string(dir.join("outputs.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    (rows, expected + 1)
}

#[test]
fn ctrl_c_during_a_rerun_leaves_the_old_set_whole_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    let spur = spur();
    let first = gearc(&[
        "simulate",
        &spur,
        "--t-end",
        "0.05s",
        "-q",
        "--no-plots",
        "-o",
        o,
    ]);
    assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
    let names = [
        "outputs.csv",
        "outputs.arrow",
        "outputs.parquet",
        "summary.json",
    ];
    let old: Vec<Vec<u8>> = names
        .iter()
        .map(|n| std::fs::read(out.join(n)).unwrap())
        .collect();
    let mut stopped = 0;
    // Ctrl-C while the model loads, while it integrates (held and streamed), and late.
    for (delay, stream) in [
        (150, false),
        (400, true),
        (700, false),
        (1200, true),
        (2000, false),
    ] {
        let mut args = vec![
            "simulate",
            &spur,
            "--t-end",
            "20s",
            "-q",
            "--no-plots",
            "-o",
            o,
        ];
        if stream {
            args.extend(["--stream-above", "1KiB"]);
        }
        let mut child = bin()
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay));
        interrupt(&child);
        let status = wait_at_most(&mut child, Duration::from_secs(10));
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(
            leftovers(&out).is_empty(),
            "after {delay} ms: {:?}",
            leftovers(&out)
        );
        match status.code() {
            Some(130) => {
                stopped += 1;
                assert!(err.contains("interrupted at t = "), "{err}");
                assert!(err.contains("left as it was"), "{err}");
                for (n, bytes) in names.iter().zip(&old) {
                    assert!(
                        std::fs::read(out.join(n)).unwrap() == *bytes,
                        "{n} changed by a run interrupted after {delay} ms"
                    );
                }
            }
            // Finished before the signal (a fast machine): a whole new set.
            Some(0) => {
                let (rows, expected) = rows_and_expected(&out);
                assert_eq!(rows, expected, "after {delay} ms");
            }
            other => panic!("after {delay} ms: exit {other:?}: {err}"),
        }
    }
    assert!(
        stopped >= 4,
        "only {stopped} of 5 runs were stopped by Ctrl-C"
    );
    // The old set is still one set: its summary describes its files.
    let (rows, expected) = rows_and_expected(&out);
    assert_eq!(rows, expected);
}

/// A sweep's table as key -> every cell but the wall time, of its ok rows.
fn ok_rows(dir: &Path) -> std::collections::BTreeMap<String, gearc::output::Row> {
    let (_, rows) = gearc::output::ResultsTable::read(dir.join("results.csv")).unwrap();
    rows.into_iter()
        .filter(|r| r.get("status") == Some(&gearc::output::Value::Text("ok".into())))
        .map(|mut r| {
            r.remove("wall_time");
            let key = match r.get("key") {
                Some(gearc::output::Value::Text(k)) => k.clone(),
                other => panic!("key {other:?}"),
            };
            (key, r)
        })
        .collect()
}

#[test]
fn ctrl_c_in_a_sweep_keeps_whole_rows_and_a_resume_matches_an_uninterrupted_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let spur = spur();
    let args = |out: &Path| -> Vec<String> {
        [
            "sweep",
            &spur,
            "--param",
            "torque=10:10:120",
            "--t-end",
            "0.4s",
            "--rate",
            "5kHz",
            "--jobs",
            "2",
            "-q",
            "-o",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_string_lossy().into_owned()])
        .collect()
    };
    let reference = dir.path().join("reference");
    let o = bin().args(args(&reference)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let want = ok_rows(&reference);
    assert_eq!(want.len(), 12);

    let out = dir.path().join("interrupted");
    let mut stopped = 0;
    for delay in [300, 700, 1100] {
        let mut child = bin()
            .args(args(&out))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay));
        interrupt(&child);
        let status = wait_at_most(&mut child, Duration::from_secs(10));
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(
            matches!(status.code(), Some(130) | Some(0)),
            "{status:?}: {err}"
        );
        if status.code() == Some(130) {
            stopped += 1;
            assert!(err.contains("re-run the same command"), "{err}");
        }
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
        // Whole rows only (a strict read), and no run recorded as failed by the signal.
        if out.join("results.csv").exists() {
            let (_, rows) = gearc::output::ResultsTable::read(out.join("results.csv")).unwrap();
            assert!(
                rows.iter()
                    .all(|r| r.get("status") == Some(&gearc::output::Value::Text("ok".into()))),
                "{rows:?}"
            );
        }
    }
    assert!(
        stopped >= 2,
        "only {stopped} of 3 sweeps were stopped by Ctrl-C"
    );
    let o = bin().args(args(&out)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(ok_rows(&out), want);
    let (_, rows) = gearc::output::ResultsTable::read(out.join("results.csv")).unwrap();
    assert_eq!(rows.len(), 12, "a run recorded twice");
}
