//! Elements written in the language (stdlib/elements.gear, docs/elements.md): the thesis
//! model with every bearing and load re-expressed as a stdlib element gives the same
//! equations and the same run as with the built-ins, and the new elements match closed
//! forms.

use gearc::compile::CompiledModel;
use gearc::lang::LoadOptions;
use gearc::pipeline::prepare;
use gearc::simulate::{simulate, SimOptions, SimResult};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn options(case: Option<&str>) -> LoadOptions {
    LoadOptions {
        sets: Vec::new(),
        case: case.map(String::from),
    }
}

/// The test copy of the thesis model with elements; without clearances (`linear`) its
/// clearance bearings become linear ones, as the built-in bearing does at clearance 0.
fn element_model(linear: bool) -> PathBuf {
    let copy = root().join("tests/elements/uofa_stage2_elements.gear");
    if !linear {
        return copy;
    }
    let mut text = std::fs::read_to_string(&copy).unwrap();
    for c in ["sun_clearance", "carrier_clearance", "planet_clearance"] {
        let arg = format!(", clearance = {c})");
        assert!(text.contains(&arg), "{arg}");
        text = text.replace(&arg, ")");
    }
    text = text.replace("ClearanceBearing(", "LinearBearing(");
    let dir = tempfile::tempdir().unwrap().keep();
    let path = dir.join("uofa_stage2_linear_elements.gear");
    std::fs::write(&path, text).unwrap();
    path
}

fn compiled(path: &Path, case: Option<&str>) -> (CompiledModel, Vec<f64>) {
    let p = prepare(path, &options(case)).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let bps = p.system.breakpoints(10.0);
    (CompiledModel::new(p.system), bps)
}

fn run(path: &Path, case: Option<&str>, t_end: f64, rtol: f64) -> SimResult {
    let p = prepare(path, &options(case)).unwrap();
    let bps = p.system.breakpoints(t_end);
    let cm = CompiledModel::new(p.system);
    let opts = SimOptions {
        t_end,
        rate: 10_000.0,
        rtol,
        atol: rtol * 1e-3,
        ..Default::default()
    };
    simulate(&cm, &bps, &opts, |_| {})
}

/// A deterministic pseudo-random number in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// Largest |Q_builtin - Q_element| over random states and contact modes, relative to the
/// largest |Q| at that state.
fn force_difference(builtin: &CompiledModel, element: &CompiledModel) -> f64 {
    assert_eq!(builtin.state_len(), element.state_len());
    assert_eq!(builtin.num_switches(), element.num_switches());
    let n = builtin.state_len();
    let mut seed = 7;
    let (mut eb, mut ee) = (builtin.evaluator(), element.evaluator());
    let mut worst: f64 = 0.0;
    for trial in 0..200 {
        let y: Vec<f64> = (0..n)
            .map(|i| {
                let scale = if i < n / 2 { 1e-4 } else { 1e-2 };
                scale * lcg(&mut seed)
            })
            .collect();
        let modes: Vec<u8> = (0..builtin.num_switches())
            .map(|k| u8::from((trial >> k) & 1 == 1))
            .collect();
        let t = 0.37 * lcg(&mut seed).abs();
        let mut qb = vec![0.0; n];
        let mut qe = vec![0.0; n];
        builtin.forces(&mut eb, t, &y, &modes, false, &mut qb);
        element.forces(&mut ee, t, &y, &modes, false, &mut qe);
        let scale = qb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in qb.iter().zip(&qe) {
            worst = worst.max((a - b).abs() / scale);
        }
    }
    worst
}

#[test]
fn thesis_model_with_elements_has_the_builtins_parameters() {
    let b = gearc::lang::load(&root().join("models/uofa_stage2.gear"), &options(None)).unwrap();
    let e = gearc::lang::load(&element_model(false), &options(None)).unwrap();
    for p in &b.model.parameters {
        let q = e
            .model
            .parameters
            .iter()
            .find(|q| q.path == p.path)
            .unwrap_or_else(|| panic!("the element copy lacks `{}`", p.path));
        assert_eq!(p.value.to_bits(), q.value.to_bits(), "{}", p.path);
    }
    assert!(e.model.bearings.is_empty() && e.model.loads.is_empty());
    assert_eq!(e.model.elements.len(), 10);
}

#[test]
fn thesis_model_with_elements_gives_the_same_forces() {
    let builtin = root().join("models/uofa_stage2.gear");
    for (case, linear) in [(None, true), (Some("8"), false)] {
        let (b, _) = compiled(&builtin, case);
        let (e, _) = compiled(&element_model(linear), case);
        let d = force_difference(&b, &e);
        println!("case {case:?}: largest force difference {d:e} of the largest force");
        assert!(d < 1e-13, "case {case:?}: {d:e}");
    }
}

/// Largest sample difference of every output, relative to the output's largest value.
fn run_difference(a: &SimResult, b: &SimResult) -> f64 {
    assert!(a.error.is_none() && b.error.is_none(), "{:?} {:?}", a.error, b.error);
    assert_eq!(a.t.len(), b.t.len());
    let mut worst: f64 = 0.0;
    for (k, (ca, cb)) in a.columns.iter().zip(&b.columns).enumerate() {
        let scale = ca.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut col: f64 = 0.0;
        for (x, y) in ca.iter().zip(cb) {
            col = col.max((x - y).abs() / scale);
        }
        println!("  {}: {col:e}", a.outputs[k].0);
        worst = worst.max(col);
    }
    worst
}

/// The runs agree within the integrator's error control: the last-bit differences of
/// the forces only steer CVODE's step choices, so the difference shrinks with the
/// tolerance (measured over 0.1 s: 8.8e-4 of an output's range at rtol 1e-4, 4.1e-8 at
/// rtol 1e-8, Case 1; 1.3e-4 and 3.9e-8, Case 2).
#[test]
fn thesis_model_with_elements_gives_the_same_run() {
    let builtin = root().join("models/uofa_stage2.gear");
    for (case, linear) in [(None, true), (Some("2"), false)] {
        let mut diffs = Vec::new();
        for rtol in [1e-4, 1e-8] {
            let rb = run(&builtin, case, 0.1, rtol);
            let re = run(&element_model(linear), case, 0.1, rtol);
            let init = rb
                .initial_state
                .iter()
                .zip(&re.initial_state)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let d = run_difference(&rb, &re);
            println!(
                "case {case:?}, rtol {rtol:e}: outputs differ by {d:e} of their range; initial states by {init:e} m; contact events {} and {}",
                rb.stats.contact_events, re.stats.contact_events
            );
            assert!(init < 1e-15, "{init:e}");
            assert_eq!(rb.stats.contact_events, re.stats.contact_events);
            diffs.push(d);
        }
        assert!(diffs[1] < 1e-6, "case {case:?}: {diffs:?}");
        assert!(diffs[1] < diffs[0] / 100.0, "case {case:?}: {diffs:?}");
    }
}
