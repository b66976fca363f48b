//! A sweep killed halfway (SIGKILL) and re-run gives the same results table as an
//! uninterrupted sweep; a failing run is recorded and does not stop the others; shards
//! merge into the whole.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn gearc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearc"))
}

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/spur_pair.gear")
}

fn sweep_args(out: &Path) -> Vec<String> {
    [
        "sweep",
        model().to_str().unwrap(),
        "--param",
        "torque=10:10:160",
        "--t-end",
        "0.15s",
        "--rate",
        "5kHz",
        "--jobs",
        "2",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The table as key -> row text without the wall time (which differs run to run).
fn table(path: &Path) -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_time").unwrap();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            let key = cells[0].to_string();
            let rest: Vec<&str> = cells
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, c)| *c)
                .collect();
            (key, rest.join(","))
        })
        .collect()
}

fn rows(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn killed_sweep_resumes_to_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let st = gearc().args(sweep_args(&whole)).status().unwrap();
    assert!(st.success());
    let expected = table(&whole.join("results.csv"));
    assert_eq!(expected.len(), 16);

    let resumed = dir.path().join("resumed");
    let mut child = gearc()
        .args(sweep_args(&resumed))
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let csv = resumed.join("results.csv");
    let t0 = Instant::now();
    while rows(&csv) < 4 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let partial = rows(&csv);
    assert!((4..16).contains(&partial), "killed after {partial} rows");

    let out = gearc().args(sweep_args(&resumed)).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("already in the table"), "{stdout}");
    assert_eq!(table(&csv), expected);
}

#[test]
fn a_failing_run_is_recorded_and_the_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    // A negative clearance is rejected by the language: those two runs fail with a
    // located message, recorded in the table, and the other two complete.
    let o = gearc()
        .args([
            "sweep",
            model().to_str().unwrap(),
            "--param",
            "torque=50,100",
            "--param",
            "pinion_bearing.clearance=0,-1",
            "--t-end",
            "0.05s",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let t = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(t.lines().count(), 5, "{t}");
    assert_eq!(t.matches(",ok,").count(), 2, "{t}");
    assert_eq!(t.matches(",failed,").count(), 2, "{t}");
    assert!(t.contains("clearance"), "{t}");
}

#[test]
fn shards_merge_into_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Vec::new();
    for k in 1..=3 {
        let out = dir.path().join(format!("shard{k}"));
        let mut args = sweep_args(&out);
        args.push("--shard".into());
        args.push(format!("{k}/3"));
        assert!(gearc().args(&args).status().unwrap().success());
        parts.push(out.join("results.csv"));
    }
    let merged = dir.path().join("merged.csv");
    let mut m = gearc();
    m.arg("merge");
    for p in &parts {
        m.arg(p);
    }
    assert!(m.arg("-o").arg(&merged).status().unwrap().success());
    let whole = dir.path().join("whole");
    assert!(gearc().args(sweep_args(&whole)).status().unwrap().success());
    assert_eq!(table(&merged), table(&whole.join("results.csv")));
}

#[test]
fn a_table_is_continued_only_with_its_own_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let args = |rtol: &str| {
        let mut a = sweep_args(&out);
        a[3] = "torque=10,20".into();
        a.extend(["--rtol".into(), rtol.into()]);
        a
    };
    assert!(gearc().args(args("1e-5")).status().unwrap().success());
    let before = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = before.lines().next().unwrap().split(',').collect();
    let rtol = header.iter().position(|h| *h == "rtol").unwrap();
    let first: Vec<&str> = before.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first[rtol].parse::<f64>().unwrap(), 1e-5);
    let o = gearc().args(args("1e-6")).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("rtol 1e-5") && err.contains("rtol 1e-6"),
        "{err}"
    );
    let after = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(before, after, "the table is left as it was");
}

#[test]
fn a_sweep_without_cases_names_the_default_case_in_its_legends() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let thesis = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/uofa_stage2.gear");
    let status = gearc()
        .args(["sweep", thesis.to_str().unwrap(), "--param", "crack=0,0.5"])
        .args(["--t-end", "0.02s", "--outputs", "x_signal", "-q", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let svg = std::fs::read_to_string(out.join("trends/x_signal_rms.svg")).unwrap();
    assert!(
        svg.contains("default case 1 (no clearance)"),
        "the legend names the default case"
    );
    assert!(!svg.contains(">runs<"));
}
