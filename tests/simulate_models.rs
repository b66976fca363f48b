//! End-to-end: every shipped model simulates, and the thesis model behaves as a linear,
//! converged system should (Case 1 has no clearance, so the response is linear in the
//! input torque; output rate and tolerance must not change the indicators).

use gearc::compile::CompiledModel;
use gearc::lang::LoadOptions;
use gearc::pipeline::prepare;
use gearc::signal::rms;
use gearc::simulate::{simulate, Init, SimOptions, SimResult};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(path: &Path, sets: &[(&str, &str)], case: Option<&str>, opts: &SimOptions) -> SimResult {
    let lo = LoadOptions {
        sets: sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        case: case.map(String::from),
    };
    let p = prepare(path, &lo).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let bps = p.system.breakpoints(opts.t_end);
    let cm = CompiledModel::new(p.system);
    simulate(&cm, &bps, opts, |_| {})
}

fn column<'a>(r: &'a SimResult, name: &str) -> &'a [f64] {
    let i = r
        .outputs
        .iter()
        .position(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no output {name}"));
    &r.columns[i]
}

#[test]
fn every_model_and_example_simulates() {
    let mut files = Vec::new();
    for dir in ["models", "examples"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "gear") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 5, "{files:?}");
    let opts = SimOptions {
        t_end: 0.02,
        rate: 5000.0,
        ..Default::default()
    };
    for f in files {
        let r = run(&f, &[], None, &opts);
        assert!(r.error.is_none(), "{}: {:?}", f.display(), r.error);
        assert_eq!(r.t.len(), 101, "{}", f.display());
        for (c, (name, _)) in r.columns.iter().zip(&r.outputs) {
            assert!(c.iter().all(|v| v.is_finite()), "{}: {name}", f.display());
        }
    }
}

fn thesis() -> PathBuf {
    root().join("models/uofa_stage2.gear")
}

fn short(t_end: f64) -> SimOptions {
    SimOptions {
        t_end,
        rate: 10_000.0,
        ..Default::default()
    }
}

#[test]
fn thesis_case1_response_is_linear_in_the_input_torque() {
    // Case 1 has no clearance: doubling the torque doubles every displacement. The
    // output torque follows the input in the model file, so only one number changes.
    let opts = short(0.2);
    let base = run(&thesis(), &[], Some("1"), &opts);
    let double = run(
        &thesis(),
        &[("planet_spring_deflection", "1.5e-4 m")],
        Some("1"),
        &opts,
    );
    assert!(base.error.is_none() && double.error.is_none());
    let (a, b) = (column(&base, "x_signal"), column(&double, "x_signal"));
    let ratio = rms(b) / rms(a);
    assert!((ratio - 2.0).abs() < 2e-3, "ratio {ratio}");
    // Sample by sample, linear up to the exact kinematics' geometric terms, whose
    // relative size is the static carrier twist (1.4e-3 rad): checked on the planets'
    // bearing deflections. (The summed x_signal, in which the planets' motions cancel,
    // shows the same absolute deviations at about 3 % of its own RMS.)
    for n in 1..=4 {
        let name = format!("rho_cp[{n}]");
        let (a, b) = (column(&base, &name), column(&double, &name));
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (y - 2.0 * x).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3 * rms(b), "{name}: worst deviation {worst:e}");
    }
}

#[test]
fn thesis_case1_rms_is_converged_in_output_rate_and_tolerance() {
    let opts = short(0.3);
    let base = rms(column(&run(&thesis(), &[], Some("1"), &opts), "x_signal"));
    let fine_rate = SimOptions {
        rate: 20_000.0,
        ..opts.clone()
    };
    let r2 = rms(column(
        &run(&thesis(), &[], Some("1"), &fine_rate),
        "x_signal",
    ));
    let tight = SimOptions {
        rtol: opts.rtol / 10.0,
        atol: opts.atol / 10.0,
        ..opts.clone()
    };
    let r3 = rms(column(&run(&thesis(), &[], Some("1"), &tight), "x_signal"));
    let d_rate = (r2 - base).abs() / base;
    let d_tol = (r3 - base).abs() / base;
    println!("RMS {base:e}: rate x2 changes it by {d_rate:e}, rtol/10 by {d_tol:e}");
    assert!(d_rate < 1e-3, "rate doubling changed RMS by {d_rate:e}");
    assert!(
        d_tol < 1e-3,
        "tolerance tightening changed RMS by {d_tol:e}"
    );
}

#[test]
fn thesis_equilibrium_start_reproduces_the_calibrated_static_deflection_without_transient() {
    // The input torque is calibrated (in the model file) so that the static planet-bearing
    // deflection is the thesis's 0.75e-4 m (result.planet_bearing_differential).
    // Started at the static equilibrium, the deflection sits there from the first sample;
    // started from zero, it swings through the whole static value.
    let reference: toml::Value =
        toml::from_str(&std::fs::read_to_string(root().join("data/reference.toml")).unwrap())
            .unwrap();
    let target = reference["value"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["id"].as_str() == Some("result.planet_bearing_differential"))
        .unwrap()["value"]
        .as_float()
        .unwrap();
    let eq = run(&thesis(), &[], Some("1"), &short(0.05));
    // Planet 3 meets the cracked tooth only at 0.8 s: its mesh is healthy here.
    let rho = column(&eq, "rho_cp[3]");
    assert!(
        (rho[0] - target).abs() < 2e-3 * target,
        "static {} vs {target}",
        rho[0]
    );
    let swing = rho.iter().map(|v| (v - rho[0]).abs()).fold(0.0, f64::max);
    assert!(
        swing < 0.05 * target,
        "equilibrium start swings by {swing:e}"
    );
    let zero = run(
        &thesis(),
        &[],
        Some("1"),
        &SimOptions {
            init: Init::Zero,
            ..short(0.05)
        },
    );
    let rho0 = column(&zero, "rho_cp[3]");
    let swing0 = rho0.iter().map(|v| (v - rho0[0]).abs()).fold(0.0, f64::max);
    assert!(
        swing0 > 0.5 * target,
        "zero start swings by only {swing0:e}"
    );
}

#[test]
fn zero_start_differs_from_equilibrium_start() {
    let eq = run(&thesis(), &[], Some("1"), &short(0.05));
    let zero = run(
        &thesis(),
        &[],
        Some("1"),
        &SimOptions {
            init: Init::Zero,
            ..short(0.05)
        },
    );
    assert!(zero.initial_state.iter().all(|&v| v == 0.0));
    assert!(eq.initial_state.iter().any(|&v| v != 0.0));
}

#[test]
fn tight_tolerance_runs_restart_cleanly_at_table_jumps() {
    // At rtol 1e-9 a stop time that rounds to the left of its jump made the restarted
    // step straddle the jump and stall (t = 0.0835 s is the first such breakpoint).
    let opts = SimOptions {
        t_end: 0.09,
        rtol: 1e-9,
        atol: 1e-12,
        ..short(0.09)
    };
    let r = run(&thesis(), &[], Some("1"), &opts);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(r.stats.stop_times > 5);
}

/// Every restart strategy at the table jumps runs the thesis model (Case 1 and Case 8,
/// with its clearances) through its stop times, the non-default ones really change the
/// integration (other step counts), and x_signal's RMS stays within 1e-4 of the cold
/// restarts' at the default tolerances.
#[test]
fn jump_restart_strategies_agree_with_cold_restarts() {
    use gearc::simulate::JumpRestart;
    for case in ["1", "8"] {
        let with = |jump_restart| {
            let r = run(
                &thesis(),
                &[],
                Some(case),
                &SimOptions {
                    jump_restart,
                    ..short(0.05)
                },
            );
            assert!(
                r.error.is_none(),
                "case {case} {jump_restart:?}: {:?}",
                r.error
            );
            assert!(
                r.stats.stop_times > 5,
                "case {case}: {}",
                r.stats.stop_times
            );
            r
        };
        let cold = with(JumpRestart::Cold);
        let reference = rms(column(&cold, "x_signal"));
        for other in [JumpRestart::KeepStep, JumpRestart::KeepHistory] {
            let r = with(other);
            assert_ne!(
                r.stats.solver.steps, cold.stats.solver.steps,
                "case {case} {other:?}"
            );
            let e = (rms(column(&r, "x_signal")) - reference).abs() / reference;
            assert!(
                e < 1e-4,
                "case {case} {other:?}: x_signal RMS off by {e:.1e}"
            );
        }
    }
}
