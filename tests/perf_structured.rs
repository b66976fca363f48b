//! The structured (n x n) Newton solver, with dense and with sparse storage, gives the
//! same indicators as the dense one, within the integration tolerance: thesis model,
//! Case 1 and Case 8 (clearances, roots).

use gearc::compile::CompiledModel;
use gearc::lang::LoadOptions;
use gearc::signal::{amplitude_at, Indicators};
use gearc::simulate::{simulate, LinearSolver, SimOptions};
use std::path::Path;

fn indicators(case: &str, ls: LinearSolver) -> ([f64; 3], i64) {
    let p = gearc::pipeline::prepare(
        Path::new("models/uofa_stage2.gear"),
        &LoadOptions {
            case: Some(case.into()),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    let t_end = 0.25;
    let bps = p.system.breakpoints(t_end);
    let fm = p.system.mesh_kinematics[0].frequency;
    let model = CompiledModel::new(p.system);
    let opts = SimOptions {
        t_end,
        linear_solver: ls,
        ..SimOptions::default()
    };
    let r = simulate(&model, &bps, &opts, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let k = r.outputs.iter().position(|(n, _)| n == "x_signal").unwrap();
    let x = &r.columns[k];
    let i = Indicators::compute(x);
    (
        [i.rms, i.kurtosis, amplitude_at(x, opts.rate, fm)],
        r.stats.solver.steps,
    )
}

#[test]
fn structured_and_dense_indicators_agree() {
    for case in ["1", "8"] {
        let (d, dsteps) = indicators(case, LinearSolver::Dense);
        for ls in [
            LinearSolver::Structured,
            LinearSolver::StructuredDense,
            LinearSolver::StructuredSparse,
        ] {
            let (s, ssteps) = indicators(case, ls);
            for (name, a, b) in [
                ("RMS", d[0], s[0]),
                ("kurtosis", d[1], s[1]),
                ("f_m amplitude", d[2], s[2]),
            ] {
                let rel = ((a - b) / a).abs();
                assert!(
                    rel < 1e-4,
                    "case {case}, {ls:?}: {name} dense {a} structured {b} ({rel:e})"
                );
            }
            // Same Newton iterates up to rounding: the step counts are within 1 %.
            let ds = (dsteps - ssteps).abs() as f64 / dsteps as f64;
            assert!(ds < 0.01, "case {case}, {ls:?}: steps {dsteps} vs {ssteps}");
        }
    }
}
