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
    assert!(
        a.error.is_none() && b.error.is_none(),
        "{:?} {:?}",
        a.error,
        b.error
    );
    assert_eq!(a.t.len(), b.t.len());
    let mut worst: f64 = 0.0;
    for (ca, cb) in a.columns.iter().zip(&b.columns) {
        let scale = ca.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut col: f64 = 0.0;
        for (x, y) in ca.iter().zip(cb) {
            col = col.max((x - y).abs() / scale);
        }
        worst = worst.max(col);
    }
    worst
}

/// The runs agree within the integrator's error control: the last-bit differences of
/// the forces only steer CVODE's step choices, so the difference shrinks with the
/// tolerance (measured over 0.1 s: 1.2e-4 of an output's range at rtol 1e-4, 4.1e-8 at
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

// ------------------------------------------------------------ new elements, closed forms

fn param(m: &gearc::model::InstanceModel, path: &str) -> f64 {
    m.parameters
        .iter()
        .find(|p| p.path == path)
        .unwrap_or_else(|| panic!("no parameter {path}"))
        .value
}

/// The static equilibrium a run starts from, by coordinate name, and the model.
fn equilibrium(src: &str) -> (Vec<(String, f64)>, gearc::model::InstanceModel) {
    let loaded = gearc::lang::load_str("test.gear", src, &options(None))
        .unwrap_or_else(|f| panic!("{}", gearc::lang::render(&f.diagnostics, &f.sources)));
    let sys = gearc::assemble::assemble(&loaded.model).unwrap();
    let names: Vec<String> = sys.coords.iter().map(|c| c.name.clone()).collect();
    let bps = sys.breakpoints(1e-3);
    let cm = CompiledModel::new(sys);
    let opts = SimOptions {
        t_end: 1e-3,
        rate: 1e4,
        ..Default::default()
    };
    let r = simulate(&cm, &bps, &opts, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let q = names.into_iter().zip(r.initial_state).collect();
    (q, loaded.model)
}

fn coord(q: &[(String, f64)], name: &str) -> f64 {
    q.iter().find(|c| c.0 == name).unwrap().1
}

#[test]
fn backlash_coupling_deflects_by_half_the_play_plus_torque_over_stiffness() {
    for torque in [3.0_f64, -3.0, 0.0] {
        let src = format!(
            "import \"elements.gear\"\n\
             body shaft(mass = 1 kg, inertia = 1e-3 kg*m^2, dofs = [rot])\n\
             part c = BacklashCoupling(a = shaft, stiffness = 600 N*m/rad, backlash = 2 deg)\n\
             part t = Torque(target = shaft, torque = {torque} N*m)\n"
        );
        let (q, m) = equilibrium(&src);
        let (k, play) = (param(&m, "c.stiffness"), param(&m, "c.backlash"));
        let theta = coord(&q, "shaft.rot");
        // Inside the play (no torque) any angle in [-play/2, play/2] balances; the
        // equilibrium search starts at 0 and stays there.
        let exact = if torque == 0.0 {
            0.0
        } else {
            torque.signum() * play / 2.0 + torque / k
        };
        println!("T = {torque} N m: twist {theta:e} rad, closed form {exact:e}");
        assert!((theta - exact).abs() < 1e-9 * play, "{theta} vs {exact}");
    }
}

#[test]
fn hertz_bearing_static_deflection_follows_the_three_halves_law() {
    for load in [100.0, 500.0, 2000.0] {
        let src = format!(
            "import \"elements.gear\"\n\
             body shaft(mass = 2 kg, dofs = [x, y])\n\
             part b = HertzBearing(target = shaft, load_ref = 1000 N, deflection_ref = 10 um, clearance = 5 um)\n\
             part w = Force(target = shaft, force_y = -{load} N)\n"
        );
        let (q, m) = equilibrium(&src);
        let (f0, d0, c) = (
            param(&m, "b.load_ref"),
            param(&m, "b.deflection_ref"),
            param(&m, "b.clearance"),
        );
        let exact = -(c + d0 * (load / f0).powf(2.0 / 3.0));
        let y = coord(&q, "shaft.y");
        println!("W = {load} N: deflection {y:e} m, closed form {exact:e}");
        assert!((y - exact).abs() < 1e-9 * exact.abs(), "{y} vs {exact}");
        assert!(coord(&q, "shaft.x").abs() < 1e-15);
    }
}

#[test]
fn outer_race_defect_puts_a_spectrum_line_at_the_ball_pass_frequency() {
    let path = root().join("examples/outer_race_defect.gear");
    let m = gearc::lang::load(&path, &options(None)).unwrap().model;
    let (z, f, d, pd) = (
        param(&m, "bearing.balls"),
        param(&m, "bearing.shaft_frequency"),
        param(&m, "bearing.ball_diameter"),
        param(&m, "bearing.pitch_diameter"),
    );
    let bpfo = z / 2.0 * f * (1.0 - d / pd);
    let r = run(&path, None, 1.0, 1e-6);
    assert!(r.error.is_none(), "{:?}", r.error);
    // Two switch events (entry, exit) per ball pass.
    let passes = (bpfo * 1.0).floor() as usize;
    assert!(
        r.stats.contact_events.abs_diff(2 * passes) <= 2,
        "{} events, {passes} passes",
        r.stats.contact_events
    );
    let y = &r.columns[0];
    let s = gearc::signal::Spectrum::compute(y, 10_000.0, gearc::signal::Window::Hann);
    // The spectrum's peaks (local maxima above 10 Hz), largest first.
    let mut peaks: Vec<(f64, f64)> = (1..s.amps.len() - 1)
        .filter(|&i| s.freqs[i] > 10.0 && s.amps[i] > s.amps[i - 1] && s.amps[i] >= s.amps[i + 1])
        .map(|i| (s.freqs[i], s.amps[i]))
        .collect();
    peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
    let below = peaks
        .iter()
        .find(|p| p.0 < 1.5 * bpfo)
        .expect("a line below 1.5 BPFO");
    println!(
        "BPFO {bpfo} Hz; largest line below 1.5 BPFO at {} Hz; five largest lines {:?} (resolution {} Hz)",
        below.0,
        &peaks[..5],
        s.resolution
    );
    assert!(
        (below.0 - bpfo).abs() <= s.resolution,
        "{} vs {bpfo}",
        below.0
    );
    // A periodic pulse train: every strong line is a harmonic of BPFO.
    for p in &peaks[..5] {
        let k = (p.0 / bpfo).round();
        assert!(
            k >= 1.0 && (p.0 - k * bpfo).abs() <= 1.5 * s.resolution,
            "line at {} Hz is no harmonic of {bpfo} Hz",
            p.0
        );
    }
}

#[test]
fn housing_on_isolators_bounces_and_rocks_at_the_closed_form_frequencies() {
    let path = root().join("examples/housing_isolators.gear");
    let lm = gearc::linear::prepare(&path, &options(None)).unwrap();
    let lin = gearc::linear::linearise(&lm.compiled).unwrap();
    let (values, _) = gearc::linear::modes::undamped(&lin);
    let m = &lm.model;
    let (mass, j, k, a, b) = (
        param(m, "housing_mass"),
        param(m, "housing_inertia"),
        param(m, "isolator_stiffness"),
        param(m, "half_length"),
        param(m, "half_width"),
    );
    let two_pi = 2.0 * std::f64::consts::PI;
    let bounce = (4.0 * k / mass).sqrt() / two_pi;
    let rock = (4.0 * k * (a * a + b * b) / j).sqrt() / two_pi;
    let mut got: Vec<f64> = values.iter().map(|v| v.sqrt() / two_pi).collect();
    got.sort_by(f64::total_cmp);
    let mut want = vec![bounce, bounce, rock];
    want.sort_by(f64::total_cmp);
    println!("frequencies {got:?} Hz, closed form {want:?} Hz");
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-9 * w, "{g} vs {w}");
    }
}

#[test]
fn table_spring_deflects_where_the_tabulated_force_balances_the_load() {
    let (d, f) = ([-1e-3, 0.0, 1e-3, 2e-3], [-100.0, 0.0, 100.0, 500.0]);
    for load in [-50.0, 60.0, 300.0, 700.0] {
        let src = format!(
            "import \"elements.gear\"\n\
             body m(mass = 1 kg, dofs = [x])\n\
             part s = TableSpring(a = m, deflections = [{}, {}, {}, {}] m, forces = [{}, {}, {}, {}] N)\n\
             part w = Force(target = m, force_x = {load} N)\n",
            d[0], d[1], d[2], d[3], f[0], f[1], f[2], f[3]
        );
        let (q, _) = equilibrium(&src);
        // Invert the piecewise-linear table (extended linearly past its ends).
        let seg = (0..3).find(|&i| load <= f[i + 1]).unwrap_or(2);
        let exact = d[seg] + (load - f[seg]) * (d[seg + 1] - d[seg]) / (f[seg + 1] - f[seg]);
        let x = coord(&q, "m.x");
        println!("F = {load} N: deflection {x:e} m, table {exact:e} m");
        assert!((x - exact).abs() < 1e-9 * exact.abs(), "{x} vs {exact}");
    }
}
