//! The `gearc` binary end to end: exit codes, files written, messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn gearc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearc"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn help_works_for_every_subcommand() {
    assert_eq!(gearc(&["--help"]).status.code(), Some(0));
    for sub in [
        "check",
        "equations",
        "simulate",
        "stiffness",
        "sweep",
        "merge",
        "regress",
    ] {
        let o = gearc(&[sub, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{sub}: {}", text(&o.stderr));
        assert!(text(&o.stdout).contains("Usage"), "{sub}");
    }
    let o = gearc(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn check_passes_on_every_shipped_file() {
    for dir in ["models", "examples", "stdlib"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "gear") {
                continue;
            }
            let o = gearc(&["check", p.to_str().unwrap()]);
            assert_eq!(
                o.status.code(),
                Some(0),
                "{}: {}",
                p.display(),
                text(&o.stderr)
            );
        }
    }
    let o = gearc(&["check", "models/uofa_stage2.gear", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["bodies"].as_array().unwrap().len(), 7);
}

#[test]
fn bad_input_gives_a_located_message_and_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.gear");
    std::fs::write(&bad, "param m = 2 kg\nbody b(mass = m, dofs = [x]\n").unwrap();
    let o = gearc(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("bad.gear:2:"), "{err}");
    assert!(err.contains('^') || err.contains('─'), "{err}");

    let o = gearc(&["simulate", "no/such/model.gear"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("no such file"),
        "{}",
        text(&o.stderr)
    );

    let o = gearc(&["simulate", "examples/spur_pair.gear", "--set", "torque"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("NAME=VALUE"));

    let o = gearc(&["simulate", "examples/spur_pair.gear", "--t-end", "soon"]);
    assert_eq!(o.status.code(), Some(1));

    let o = gearc(&["check", "models/uofa_stage2.gear", "--case", "9"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn simulate_writes_series_summary_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = gearc(&[
        "simulate",
        "examples/spur_pair.gear",
        "--t-end",
        "0.05s",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("kurtosis") && stdout.contains("steps"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("outputs.csv")).unwrap();
    assert!(
        csv.starts_with("time [s],deflection [m],force [N]"),
        "{}",
        &csv[..80]
    );
    assert_eq!(csv.lines().count(), 1 + 1001);
    let cols = gearc::output::read_arrow_ipc(out.join("outputs.arrow")).unwrap();
    assert_eq!(cols[1].name, "deflection");
    assert_eq!(cols[1].unit, "m");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!((s["mesh_frequency"].as_f64().unwrap() - 380.0).abs() < 1e-6);
    assert!(s["outputs"][0]["indicators"]["rms"].as_f64().unwrap() > 0.0);
    assert!(s["stats"]["solver"]["steps"].as_i64().unwrap() > 0);
    assert!(s["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["path"] == "torque"));
    for f in ["deflection_time", "deflection_spectrum"] {
        for ext in ["png", "svg"] {
            let p = out.join("plots").join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }
}

#[test]
fn solver_failure_names_the_flag_and_time_and_keeps_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fail");
    // An absurd bearing stiffness makes CVODE give up at rtol 1e-6 / atol 1e-9. At the
    // default tolerances (1e-4 / 1e-7) the stiff mode's displacement (1e-19 m) is far
    // below atol and the run completes, so the tight pair is given explicitly.
    let o = gearc(&[
        "simulate",
        "examples/spur_pair.gear",
        "--set",
        "pinion_bearing.stiffness=1e22",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-9",
        "--t-end",
        "0.05s",
        "--no-plots",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("CV_TOO_MUCH_WORK"), "{err}");
    assert!(err.contains("at t = "), "{err}");
    let rows = std::fs::read_to_string(out.join("outputs.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(rows > 2 && rows < 1001, "{rows} rows");
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(s.contains("CV_TOO_MUCH_WORK"));
}

#[test]
fn stiffness_writes_one_named_column_per_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let out: &Path = &dir.path().join("k");
    let o = gearc(&[
        "stiffness",
        "models/uofa_stage2.gear",
        "--t-end",
        "0.5s",
        "--rate",
        "2kHz",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let csv = std::fs::read_to_string(out.join("stiffness.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("sun_planet[1] [N/m]"), "{header}");
    assert!(header.contains("ring_planet[4] [N/m]"), "{header}");
    assert!(out.join("stiffness.png").exists() && out.join("stiffness.svg").exists());
    let o = gearc(&[
        "stiffness",
        "models/uofa_stage2.gear",
        "--mesh",
        "sun_planet[9]",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
}
