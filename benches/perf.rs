//! gearc's performance benchmarks (a bench binary: warm-up, repeats, medians).
//!
//! `cargo bench --bench perf -- <what> [options]`, where `<what>` is one of
//!
//! - `compile`: parse + elaborate (with the stiffness tables), assemble, compile the thesis
//!   model; median of 10.
//! - `evals`: RHS and Jacobian evaluations per second, gearc's tapes vs the hand-written
//!   floor, at the same random states, in one run.
//! - `thesis [--t-end S] [--reps N]`: one thesis run (50 % crack) with the floor (CVODE
//!   dense), gearc dense and gearc structured in Case 1, and gearc dense/structured in
//!   Case 8; the runs are interleaved, the median of `reps` is reported with x_signal's
//!   indicators.
//! - `work-precision [--t-end S] [--case 1,8] [--crack 0.5,0] [--set NAME=VALUE]...
//!   [--ref-rtol R] [--min-rtol E] [--max-rtol E0] [--restart cold,keep-step,keep-history]`:
//!   for every case and crack level (default Case 1 at
//!   50 %, 1 s; `--set` overrides a parameter in every run), indicator errors
//!   against a tight reference (default rtol 1e-10, cold restarts at the jumps) for
//!   rtol 1e-E0 ... 1e-E (default 1e-3 ... 1e-9; atol = 1e-3 rtol everywhere) and each
//!   restart strategy at the table jumps (default cold), with steps, wall time and contact events. The
//!   indicators: RMS, kurtosis and f_m amplitude of x_signal and y_signal, the peak of
//!   x_signal, mean and peak of the sun's displacement, mean planet-bearing deflection;
//!   and the pointwise error of x_signal (RMS of the difference over the RMS of the
//!   reference's fluctuation).
//! - `scaling [--t-end S]`: compile time and run time per simulated second with the
//!   dense, structured-dense and structured-sparse solvers for 3, 4, 6, 8, 12, 16, 32
//!   planets in one stage and 1, 2, 3, 4, 8 chained stages (model files generated), with
//!   the density of the structured pattern and the automatic choice.
//! - `compile-scaling [--planets 50,100,200,400] [--reps 3]`: compile time per stage
//!   (lang, assemble, Jacobian, tapes, native code) of one generated planetary stage with
//!   each number of planets, with the graph and tape sizes; median of `reps`.
//! - `export [--t-end S] [--out FILE]`: the thesis model's parameters, tables, initial
//!   state and breakpoints as JSON, for the SciPy peer (`benches/peers/`).
//!
//! Results are printed as Markdown table rows (BENCHMARKS.md).

#[path = "floor/thesis.rs"]
mod thesis;

use gearc::compile::{Backend, CompiledModel};
use gearc::lang::LoadOptions;
use gearc::model::InstanceModel;
use gearc::signal::{amplitude_at, Indicators};
use gearc::simulate::{simulate, JumpRestart, LinearSolver, SimOptions, SimResult};
use gearc::solver::{SparsityPattern, StructuredStorage};
use std::path::{Path, PathBuf};
use std::time::Instant;
use thesis::{coord_names, run_floor, ThesisFloor, N};

const THESIS: &str = "models/uofa_stage2.gear";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A prepared model: instance, compiled equations, breakpoints up to `t_end`, f_m.
struct Prepared {
    model: InstanceModel,
    compiled: CompiledModel,
    breakpoints: Vec<f64>,
    fm: f64,
}

fn prepare(path: &Path, case: Option<&str>, t_end: f64) -> Prepared {
    prepare_backend(path, case, t_end, Backend::Native)
}

/// [`prepare`] evaluating with the given backend.
fn prepare_backend(path: &Path, case: Option<&str>, t_end: f64, backend: Backend) -> Prepared {
    prepare_load(
        path,
        &LoadOptions {
            case: case.map(String::from),
            ..LoadOptions::default()
        },
        t_end,
        backend,
    )
}

/// [`prepare`] of a case with parameter overrides (as `--set name=value`).
fn prepare_with(path: &Path, case: &str, sets: Vec<(String, String)>, t_end: f64) -> Prepared {
    prepare_load(
        path,
        &LoadOptions {
            case: Some(case.to_string()),
            sets,
        },
        t_end,
        Backend::Native,
    )
}

fn prepare_load(path: &Path, load: &LoadOptions, t_end: f64, backend: Backend) -> Prepared {
    let p =
        gearc::pipeline::prepare(path, load).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let breakpoints = p.system.breakpoints(t_end);
    let fm = p
        .system
        .mesh_kinematics
        .first()
        .map_or(f64::NAN, |k| k.frequency);
    Prepared {
        model: p.model,
        compiled: CompiledModel::with_backend(p.system, backend),
        breakpoints,
        fm,
    }
}

/// RMS, kurtosis and f_m amplitude of a signal.
fn indicators(x: &[f64], rate: f64, fm: f64) -> [f64; 3] {
    let i = Indicators::compute(x);
    [i.rms, i.kurtosis, amplitude_at(x, rate, fm)]
}

fn x_signal(r: &SimResult) -> &[f64] {
    let k = r
        .outputs
        .iter()
        .position(|(n, _)| n == "x_signal" || n == "x")
        .unwrap_or(0);
    &r.columns[k]
}

fn sim_opts(t_end: f64, rtol: f64, atol: f64, ls: LinearSolver) -> SimOptions {
    SimOptions {
        t_end,
        rtol,
        atol,
        linear_solver: ls,
        ..SimOptions::default()
    }
}

fn run(p: &Prepared, opts: &SimOptions) -> SimResult {
    let r = simulate(&p.compiled, &p.breakpoints, opts, |_| {});
    if let Some(e) = &r.error {
        panic!("run failed: {e}");
    }
    r
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

// ------------------------------------------------------------------ compile

fn bench_compile() {
    let path = Path::new(THESIS);
    let opts = LoadOptions::default();
    let mut load = Vec::new();
    let mut asm = Vec::new();
    let mut comp = Vec::new();
    let mut interp = Vec::new();
    for _ in 0..11 {
        let t0 = Instant::now();
        let l = gearc::lang::load(path, &opts).expect("loads");
        let t1 = Instant::now();
        let sys = gearc::assemble::assemble(&l.model).expect("assembles");
        let t2 = Instant::now();
        let c = CompiledModel::new(sys);
        let t3 = Instant::now();
        std::hint::black_box(&c);
        let sys = gearc::assemble::assemble(&l.model).expect("assembles");
        let t4 = Instant::now();
        std::hint::black_box(CompiledModel::with_backend(sys, Backend::Interpreter));
        interp.push(t4.elapsed().as_secs_f64());
        load.push((t1 - t0).as_secs_f64());
        asm.push((t2 - t1).as_secs_f64());
        comp.push((t3 - t2).as_secs_f64());
    }
    // The first repetition warms the stiffness cache; drop it.
    let (l, a, c) = (
        median(load[1..].to_vec()),
        median(asm[1..].to_vec()),
        median(comp[1..].to_vec()),
    );
    println!("| stage | median (ms) |\n|---|---|");
    println!("| parse + elaborate + stiffness tables | {:.2} |", 1e3 * l);
    println!("| assemble (equations) | {:.2} |", 1e3 * a);
    println!(
        "| compile (Jacobian, tapes, native code) | {:.2} |",
        1e3 * c
    );
    println!("| total | {:.2} |", 1e3 * (l + a + c));
    println!(
        "| (compile with the interpreter backend: no native code) | {:.2} |",
        1e3 * median(interp[1..].to_vec())
    );
}

// ------------------------------------------------------------------ evals

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        u as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn bench_evals() {
    let p = prepare(Path::new(THESIS), Some("1"), 3.0);
    let interp = prepare_backend(Path::new(THESIS), Some("1"), 3.0, Backend::Interpreter).compiled;
    assert_eq!(p.compiled.backend(), Backend::Native);
    let mut floor = ThesisFloor::from_instance(&p.model);
    let perm: Vec<usize> = coord_names()
        .iter()
        .map(|n| p.compiled.coord_names.iter().position(|c| c == n).unwrap())
        .collect();
    let mut rng = Rng(42);
    // Consecutive times 2.4 us apart, as in a run (the table segment rarely changes).
    let states: Vec<(f64, Vec<f64>, Vec<f64>)> = (0..1000)
        .map(|k| {
            let yf: Vec<f64> = (0..2 * N)
                .map(|i| rng.next() * if i < N { 1e-5 } else { 1e-2 })
                .collect();
            let mut yg = vec![0.0; 2 * N];
            for i in 0..2 * N {
                let j = if i < N { perm[i] } else { N + perm[i - N] };
                yg[j] = yf[i];
            }
            (0.1 + k as f64 * 2.4e-6, yf, yg)
        })
        .collect();
    let mut out = vec![0.0; 2 * N];
    let mut jac = vec![0.0; 4 * N * N];
    let reps = 200;
    let time = |f: &mut dyn FnMut()| {
        let mut v = Vec::new();
        for _ in 0..7 {
            let t0 = Instant::now();
            f();
            v.push(t0.elapsed().as_secs_f64());
        }
        (reps * states.len()) as f64 / median(v)
    };
    let mut rhs_rate = |m: &CompiledModel| {
        let mut ev = m.evaluator();
        time(&mut || {
            for _ in 0..reps {
                for (t, _, y) in &states {
                    m.rhs(&mut ev, *t, y, &[], false, &mut out);
                    std::hint::black_box(&out);
                }
            }
        })
    };
    let native_rhs = rhs_rate(&p.compiled);
    let interp_rhs = rhs_rate(&interp);
    let floor_rhs = time(&mut || {
        for _ in 0..reps {
            for (t, y, _) in &states {
                floor.rhs(*t, y, &mut out);
                std::hint::black_box(&out);
            }
        }
    });
    let mut jac_rate = |m: &CompiledModel| {
        let mut ev = m.evaluator();
        time(&mut || {
            for _ in 0..reps {
                for (t, _, y) in &states {
                    jac.fill(0.0);
                    m.jacobian(&mut ev, *t, y, &[], false, |r, c, v| jac[r + 2 * N * c] = v);
                    std::hint::black_box(&jac);
                }
            }
        })
    };
    let native_jac = jac_rate(&p.compiled);
    let interp_jac = jac_rate(&interp);
    let floor_jac = time(&mut || {
        for _ in 0..reps {
            for (t, _, _) in &states {
                jac.fill(0.0);
                floor.jacobian(*t, |r, c, v| jac[r + 2 * N * c] += v);
                std::hint::black_box(&jac);
            }
        }
    });
    let (rl, jl) = p.compiled.tape_sizes();
    println!("tape sizes: rhs {rl} instructions, jacobian {jl} instructions");
    println!("| evaluation | hand-written (1/s) | gearc native (1/s) | native / hand-written time | gearc interpreter (1/s) | interpreter / hand-written time |");
    println!("|---|---|---|---|---|---|");
    for (what, f, n, i) in [
        ("RHS", floor_rhs, native_rhs, interp_rhs),
        (
            "Jacobian (dense 42 x 42 fill)",
            floor_jac,
            native_jac,
            interp_jac,
        ),
    ] {
        println!(
            "| {what} | {f:.3e} | {n:.3e} | {:.2} | {i:.3e} | {:.2} |",
            f / n,
            f / i
        );
    }
}

// ------------------------------------------------------------------ thesis

fn bench_thesis(args: &[String]) {
    let t_end: f64 = arg(args, "--t-end", 3.0);
    let reps: usize = arg(args, "--reps", 3);
    let (rtol, atol, rate) = (1e-6, 1e-9, 10_000.0);
    let p1 = prepare(Path::new(THESIS), Some("1"), t_end);
    let p8 = prepare(Path::new(THESIS), Some("8"), t_end);
    let p1i = prepare_backend(Path::new(THESIS), Some("1"), t_end, Backend::Interpreter);
    let floor = ThesisFloor::from_instance(&p1.model);
    let perm: Vec<usize> = coord_names()
        .iter()
        .map(|n| p1.compiled.coord_names.iter().position(|c| c == n).unwrap())
        .collect();
    let mut names: Vec<&str> = Vec::new();
    let mut times: Vec<Vec<f64>> = Vec::new();
    let mut info: Vec<String> = Vec::new();
    let mut row = |name: &'static str, k: usize, wall: f64, s: String| {
        if names.len() <= k {
            names.push(name);
            times.push(Vec::new());
            info.push(s);
        }
        times[k].push(wall);
    };
    for _ in 0..reps {
        let dense = sim_opts(t_end, rtol, atol, LinearSolver::Dense);
        let structured = sim_opts(t_end, rtol, atol, LinearSolver::Structured);
        let r = run(&p1, &dense);
        // The floor starts from gearc's equilibrium state, in its own coordinate order.
        let y0: Vec<f64> = (0..2 * N)
            .map(|i| {
                let j = if i < N { perm[i] } else { N + perm[i - N] };
                r.initial_state[j]
            })
            .collect();
        let f = run_floor(&floor, &y0, t_end, rate, rtol, atol).expect("floor run");
        let fi = indicators(&f.x_signal, rate, p1.fm);
        row(
            "floor: hand-written, CVODE dense (Case 1)",
            0,
            f.wall_time,
            format!(
                "{} | {} | {} | {:.6e} | {:.5} | {:.6e}",
                f.steps, f.rhs_evals, f.jac_evals, fi[0], fi[1], fi[2]
            ),
        );
        let mut add = |name, k, r: &SimResult, p: &Prepared| {
            let s = &r.stats.solver;
            let i = indicators(x_signal(r), rate, p.fm);
            row(
                name,
                k,
                r.stats.wall_time,
                format!(
                    "{} | {} | {} | {:.6e} | {:.5} | {:.6e}",
                    s.steps, s.rhs_evals, s.jac_evals, i[0], i[1], i[2]
                ),
            );
        };
        add("gearc, dense (Case 1)", 1, &r, &p1);
        let r = run(&p1i, &dense);
        add("gearc, dense, interpreter (Case 1)", 2, &r, &p1i);
        let r = run(&p1, &structured);
        add("gearc, structured (Case 1)", 3, &r, &p1);
        let r = run(&p8, &dense);
        add("gearc, dense (Case 8)", 4, &r, &p8);
        let r = run(&p8, &structured);
        add("gearc, structured (Case 8)", 5, &r, &p8);
    }
    let floor_time = median(times[0].clone());
    let dense8 = median(times[4].clone());
    println!("t_end = {t_end} s, rtol {rtol:e}, atol {atol:e}, {rate} Hz output, median of {reps}");
    println!("| run | wall (s) | vs floor | steps | RHS evals | Jacobian evals | x_signal RMS (m) | kurtosis | f_m amplitude (m) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for k in 0..names.len() {
        let w = median(times[k].clone());
        let ratio = if k >= 4 {
            format!("{:.2} (vs Case-8 dense)", w / dense8)
        } else {
            format!("{:.2}", w / floor_time)
        };
        println!("| {} | {:.3} | {} | {} |", names[k], w, ratio, info[k]);
    }
}

// ------------------------------------------------------------------ work-precision

/// The indicators the work-precision study compares, in table order: the thesis's
/// condition indicators of x_signal and y_signal (RMS, kurtosis, f_m amplitude), the peak
/// of x_signal, the sun's displacement magnitude rho_s = |(sun_x, sun_y)| (mean, peak)
/// and the planet-bearing deflection rho_cp (mean over the planets and the record).
const WP_INDICATORS: [&str; 10] = [
    "x RMS",
    "x kurtosis",
    "x f_m amp",
    "x peak",
    "y RMS",
    "y kurtosis",
    "y f_m amp",
    "rho_s mean",
    "rho_s peak",
    "rho_cp mean",
];

fn column<'a>(r: &'a SimResult, name: &str) -> &'a [f64] {
    let k = r
        .outputs
        .iter()
        .position(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("the model has no output `{name}`"));
    &r.columns[k]
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The values of [`WP_INDICATORS`] for one run of the thesis model.
fn wp_indicators(r: &SimResult, rate: f64, fm: f64) -> [f64; 10] {
    let x = indicators(column(r, "x_signal"), rate, fm);
    let y = indicators(column(r, "y_signal"), rate, fm);
    let peak_x = Indicators::compute(column(r, "x_signal")).peak;
    let rho_s: Vec<f64> = column(r, "sun_x")
        .iter()
        .zip(column(r, "sun_y"))
        .map(|(a, b)| a.hypot(*b))
        .collect();
    let rho_cp: Vec<f64> = (1..)
        .map_while(|n| {
            let name = format!("rho_cp[{n}]");
            r.outputs
                .iter()
                .position(|(o, _)| *o == name)
                .map(|k| mean(&r.columns[k]))
        })
        .collect();
    let s = Indicators::compute(&rho_s);
    [
        x[0],
        x[1],
        x[2],
        peak_x,
        y[0],
        y[1],
        y[2],
        s.mean,
        s.peak,
        mean(&rho_cp),
    ]
}

/// The time series' own error: RMS of (x - x_ref) over the RMS of x_ref's fluctuation
/// (x_ref minus its mean), both sampled at the same times.
fn pointwise_error(x: &[f64], x_ref: &[f64]) -> f64 {
    let m = mean(x_ref);
    let diff: f64 = x.iter().zip(x_ref).map(|(a, b)| (a - b).powi(2)).sum();
    let fluct: f64 = x_ref.iter().map(|b| (b - m).powi(2)).sum();
    (diff / fluct).sqrt()
}

/// Comma-separated list option, e.g. `--case 1,8`.
fn list_arg(args: &[String], name: &str, default: &str) -> Vec<String> {
    arg(args, name, default.to_string())
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// `work-precision`: for every case x crack level (with the `--set NAME=VALUE`
/// overrides), a reference at `--ref-rtol` and then rtol 1e-3 ... 1e-`--min-rtol`
/// (atol = 1e-3 rtol everywhere), each with steps, wall time, contact events,
/// chattering-guard releases, the relative error of every indicator of
/// [`WP_INDICATORS`] against the reference, and x_signal's pointwise error
/// ([`pointwise_error`]).
fn bench_work_precision(args: &[String]) {
    let t_end: f64 = arg(args, "--t-end", 1.0);
    let cases = list_arg(args, "--case", "1");
    let cracks: Vec<f64> = list_arg(args, "--crack", "0.5")
        .iter()
        .map(|c| {
            c.parse()
                .unwrap_or_else(|_| panic!("--crack: bad number `{c}`"))
        })
        .collect();
    let ref_rtol: f64 = arg(args, "--ref-rtol", 1e-10);
    let min_exp: i32 = arg(args, "--min-rtol", 9);
    let max_exp: i32 = arg(args, "--max-rtol", 3);
    let restarts: Vec<JumpRestart> = list_arg(args, "--restart", "cold")
        .iter()
        .map(|r| match r.as_str() {
            "cold" => JumpRestart::Cold,
            "keep-step" => JumpRestart::KeepStep,
            "keep-history" => JumpRestart::KeepHistory,
            _ => panic!("--restart: cold, keep-step or keep-history, not `{r}`"),
        })
        .collect();
    let sets: Vec<(String, String)> = args
        .iter()
        .zip(args.iter().skip(1))
        .filter(|(a, _)| *a == "--set")
        .map(|(_, v)| {
            let (k, v) = v
                .split_once('=')
                .unwrap_or_else(|| panic!("--set expects NAME=VALUE, got `{v}`"));
            (k.to_string(), v.to_string())
        })
        .collect();
    let set_text: String = sets.iter().map(|(k, v)| format!(", {k} = {v}")).collect();
    let rate = 10_000.0;
    for case in &cases {
        for &crack in &cracks {
            let mut load = vec![("crack".to_string(), format!("{crack}"))];
            load.extend(sets.iter().cloned());
            let p = prepare_with(Path::new(THESIS), case, load, t_end);
            let opts = |rtol: f64, jump_restart| SimOptions {
                jump_restart,
                ..sim_opts(t_end, rtol, 1e-3 * rtol, LinearSolver::Structured)
            };
            let reference = run(&p, &opts(ref_rtol, JumpRestart::Cold));
            let ri = wp_indicators(&reference, rate, p.fm);
            println!(
                "\nCase {case}, crack {:.0} %{set_text}, t_end = {t_end} s; reference: rtol {ref_rtol:e}, atol {:e}, {} steps, {:.2} s, {} contact events, {} chatter releases",
                100.0 * crack,
                1e-3 * ref_rtol,
                reference.stats.solver.steps,
                reference.stats.wall_time,
                reference.stats.contact_events,
                reference.stats.chatter_releases,
            );
            let values: Vec<String> = WP_INDICATORS
                .iter()
                .zip(ri)
                .map(|(n, v)| format!("{n} {v:.9e}"))
                .collect();
            println!("reference values: {}", values.join(", "));
            println!(
                "| restart | rtol | atol | steps | wall (s) | contact events | chatter releases | {} | largest | x_signal pointwise |",
                WP_INDICATORS.join(" | ")
            );
            println!("|{}", "---|".repeat(9 + WP_INDICATORS.len()));
            for (e, restart) in
                (max_exp..=min_exp).flat_map(|e| restarts.iter().map(move |r| (e, *r)))
            {
                let rtol = 10f64.powi(-e);
                let r = run(&p, &opts(rtol, restart));
                let errs: Vec<f64> = wp_indicators(&r, rate, p.fm)
                    .iter()
                    .zip(ri)
                    .map(|(v, w)| rel(*v, w))
                    .collect();
                let (worst, largest) =
                    errs.iter()
                        .enumerate()
                        .fold((0, 0.0), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
                let cells: Vec<String> = errs.iter().map(|v| format!("{v:.1e}")).collect();
                println!(
                    "| {restart:?} | 1e-{e} | 1e-{} | {} | {:.2} | {} | {} | {} | {largest:.1e} ({}) | {:.1e} |",
                    e + 3,
                    r.stats.solver.steps,
                    r.stats.wall_time,
                    r.stats.contact_events,
                    r.stats.chatter_releases,
                    cells.join(" | "),
                    WP_INDICATORS[worst],
                    pointwise_error(column(&r, "x_signal"), column(&reference, "x_signal"))
                );
            }
        }
    }
}

// ------------------------------------------------------------------ scaling

fn stage(name: &str, planets: usize, sun_speed: &str) -> String {
    format!(
        "part {name} = PlanetaryStage(sun_teeth = 19, planet_teeth = 31, ring_teeth = 81, \
         planets = {planets}, module = 3.175 mm, sun_speed = {sun_speed}, sun_mass = 0.7 kg, \
         planet_mass = 1.822 kg, ring_mass = 5.982 kg, carrier_mass = 3 kg, \
         carrier_disc_radius = 100 mm, sun_mesh_stiffness = k.k, ring_mesh_stiffness = k.k)\n"
    )
}

/// A chain of `stages` planetary stages with `planets` planets each: stage i's carrier
/// drives stage i+1's sun through a rotational joint.
fn chain_model(stages: usize, planets: usize) -> String {
    let mut s = String::from(
        "// Generated by benches/perf.rs (scaling).\nimport \"planetary.gear\"\nimport \"gears.gear\"\n\
         part k = SquareWaveStiffness()\n",
    );
    for i in 1..=stages {
        let speed = if i == 1 {
            "20 rad/s".to_string()
        } else {
            format!("s{}.carrier_speed", i - 1)
        };
        s += &stage(&format!("s{i}"), planets, &speed);
        if i > 1 {
            s += &format!(
                "joint shaft{i}(a = s{}.carrier, b = s{i}.sun, dofs = [rot])\n",
                i - 1
            );
        }
    }
    let ratio: Vec<String> = (1..=stages).map(|i| format!("s{i}.ratio")).collect();
    s += "load input(body = s1.sun, torque = 100 N*m)\n";
    s += &format!(
        "load output(body = s{stages}.carrier, torque = -100 N*m * {})\n",
        ratio.join(" * ")
    );
    let sig: Vec<String> = (1..=stages).map(|i| format!("s{i}.x_signal")).collect();
    s += &format!("output x = {}\n", sig.join(" + "));
    s
}

/// The structured solver's n x n pattern (A_q and A_v folded onto one pattern, plus the
/// diagonal), as the simulation builds it.
fn structured_pattern(c: &CompiledModel) -> SparsityPattern {
    let n = c.n;
    let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
    let mut ev = c.evaluator();
    let y = vec![0.0; c.state_len()];
    c.force_jacobian(&mut ev, 0.0, &y, &[], false, |i, j, _| {
        if j < 2 * n {
            entries.push((i, j % n))
        }
    });
    SparsityPattern::from_entries(n, entries).expect("the pattern is in range")
}

fn bench_scaling(args: &[String]) {
    let t_end: f64 = arg(args, "--t-end", 0.05);
    let dir = std::env::temp_dir().join("gearc-scaling");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let cases: Vec<(String, usize, usize)> = [3, 4, 6, 8, 12, 16, 32]
        .iter()
        .map(|&p| (format!("1 stage, {p} planets"), 1, p))
        .chain(
            [1, 2, 3, 4, 8]
                .iter()
                .map(|&s| (format!("{s} stage(s), 3 planets"), s, 3)),
        )
        .collect();
    println!("t_end = {t_end} s, rtol 1e-6, atol 1e-9; run times per simulated second");
    println!(
        "| model | coordinates | pattern density | compile (ms) | steps / s | dense (s per s) \
         | structured-dense (s per s) | structured-sparse (s per s) | structured-dense / dense \
         | structured-sparse / structured-dense | auto |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, stages, planets) in cases {
        let path: PathBuf = dir.join(format!("chain_{stages}_{planets}.gear"));
        std::fs::write(&path, chain_model(stages, planets)).expect("write model");
        let mut compile = Vec::new();
        for _ in 0..3 {
            let t0 = Instant::now();
            std::hint::black_box(prepare(&path, None, t_end));
            compile.push(t0.elapsed().as_secs_f64());
        }
        let p = prepare(&path, None, t_end);
        let pattern = structured_pattern(&p.compiled);
        let density = pattern.density();
        let wall = |ls| run(&p, &sim_opts(t_end, 1e-6, 1e-9, ls));
        let d = wall(LinearSolver::Dense);
        let sd = wall(LinearSolver::StructuredDense);
        let ss = wall(LinearSolver::StructuredSparse);
        let auto = if StructuredStorage::prefers_sparse(&pattern) {
            "sparse"
        } else {
            "dense"
        };
        println!(
            "| {name} | {} | {:.3} | {:.1} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {auto} |",
            p.compiled.n,
            density,
            1e3 * median(compile),
            sd.stats.solver.steps as f64 / t_end,
            d.stats.wall_time / t_end,
            sd.stats.wall_time / t_end,
            ss.stats.wall_time / t_end,
            sd.stats.wall_time / d.stats.wall_time,
            ss.stats.wall_time / sd.stats.wall_time,
        );
    }
}

// ------------------------------------------------------------------ compile scaling

/// One planetary stage with `planets` planets whose geometry holds for every count used
/// here: 2583 + 2617 teeth is a multiple of 400 (equal spacing assembles) and the planet
/// circle is wide enough for 400 planets' tip circles.
fn wide_stage_model(planets: usize) -> String {
    format!(
        "// Generated by benches/perf.rs (compile-scaling).\nimport \"planetary.gear\"\n\
         import \"gears.gear\"\npart k = SquareWaveStiffness()\n\
         part s1 = PlanetaryStage(sun_teeth = 2583, planet_teeth = 17, ring_teeth = 2617, \
         planets = {planets}, module = 3.175 mm, sun_speed = 20 rad/s, sun_mass = 0.7 kg, \
         planet_mass = 1.822 kg, ring_mass = 5.982 kg, carrier_mass = 3 kg, \
         carrier_disc_radius = 100 mm, sun_mesh_stiffness = k.k, ring_mesh_stiffness = k.k)\n\
         load input(body = s1.sun, torque = 100 N*m)\n\
         load output(body = s1.carrier, torque = -100 N*m * s1.ratio)\n\
         output x = s1.x_signal\n"
    )
}

fn bench_compile_scaling(args: &[String]) {
    let reps: usize = arg(args, "--reps", 3);
    let list = list_arg(args, "--planets", "50,100,200,400");
    let dir = std::env::temp_dir().join("gearc-compile-scaling");
    std::fs::create_dir_all(&dir).expect("temp dir");
    println!(
        "| planets | coordinates | graph nodes | tape instructions | lang (ms) | assemble (ms) \
         | Jacobian (ms) | tapes (ms) | native code (ms) | total (ms) | total per coordinate (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for planets in list {
        let planets: usize = planets.parse().expect("--planets takes numbers");
        let path = dir.join(format!("stage_{planets}.gear"));
        std::fs::write(&path, wide_stage_model(planets)).expect("write model");
        let mut rows: Vec<[f64; 6]> = Vec::new();
        let mut sizes = (0, 0, 0);
        for _ in 0..reps {
            let t0 = Instant::now();
            let l = gearc::lang::load(&path, &LoadOptions::default())
                .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
            let t1 = Instant::now();
            let sys = gearc::assemble::assemble(&l.model).expect("assembles");
            let t2 = Instant::now();
            let (c, times) = CompiledModel::timed(sys, Backend::Native);
            let t3 = Instant::now();
            sizes = (c.n, times.graph_nodes, times.instructions);
            rows.push([
                (t1 - t0).as_secs_f64(),
                (t2 - t1).as_secs_f64(),
                times.jacobian,
                times.tapes,
                times.native,
                (t3 - t0).as_secs_f64(),
            ]);
        }
        let med = |k: usize| 1e3 * median(rows.iter().map(|r| r[k]).collect());
        println!(
            "| {planets} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} |",
            sizes.0,
            sizes.1,
            sizes.2,
            med(0),
            med(1),
            med(2),
            med(3),
            med(4),
            med(5),
            med(5) / sizes.0 as f64,
        );
    }
}

// ------------------------------------------------------------------ export

fn bench_export(args: &[String]) {
    let t_end: f64 = arg(args, "--t-end", 3.0);
    let out: String = arg(args, "--out", "target/thesis_peer.json".to_string());
    let p = prepare(Path::new(THESIS), Some("1"), t_end);
    let perm: Vec<usize> = coord_names()
        .iter()
        .map(|n| p.compiled.coord_names.iter().position(|c| c == n).unwrap())
        .collect();
    let r = run(&p, &sim_opts(t_end, 1e-6, 1e-9, LinearSolver::Structured));
    let y0: Vec<f64> = (0..2 * N)
        .map(|i| r.initial_state[if i < N { perm[i] } else { N + perm[i - N] }])
        .collect();
    let params: serde_json::Map<String, serde_json::Value> = p
        .model
        .parameters
        .iter()
        .filter(|q| q.unit != "table")
        .map(|q| (q.path.clone(), serde_json::json!(q.value)))
        .collect();
    let tables: serde_json::Map<String, serde_json::Value> = p
        .model
        .meshes
        .iter()
        .map(|m| {
            (
                m.name.clone(),
                serde_json::json!({"period": m.stiffness.period, "x": m.stiffness.x, "y": m.stiffness.y}),
            )
        })
        .collect();
    let i = indicators(x_signal(&r), 10_000.0, p.fm);
    let doc = serde_json::json!({
        "coordinates": coord_names(),
        "parameters": params,
        "tables": tables,
        "y0": y0,
        "breakpoints": p.breakpoints,
        "t_end": t_end,
        "rate": 10_000.0,
        "rtol": 1e-6,
        "atol": 1e-9,
        "mesh_frequency": p.fm,
        "gearc": {"wall_time": r.stats.wall_time, "rms": i[0], "kurtosis": i[1], "fm_amplitude": i[2],
                  "x_signal": x_signal(&r)},
    });
    std::fs::write(&out, serde_json::to_string(&doc).expect("json")).expect("write");
    println!("wrote {out}");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `cargo bench` passes `--bench`; ignore flags before the subcommand.
    let what = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_default();
    match what.as_str() {
        "compile" => bench_compile(),
        "evals" => bench_evals(),
        "thesis" => bench_thesis(&args),
        "work-precision" => bench_work_precision(&args),
        "scaling" => bench_scaling(&args),
        "compile-scaling" => bench_compile_scaling(&args),
        "export" => bench_export(&args),
        _ => eprintln!(
            "usage: cargo bench --bench perf -- compile | evals | thesis | work-precision | scaling | compile-scaling | export"
        ),
    }
}
