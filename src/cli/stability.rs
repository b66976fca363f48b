//! `gearc stability`: Floquet analysis of the linearised periodic system over one
//! period of the mesh stiffness; prints the multipliers, exponents and a verdict.

use super::{ModelArgs, Outcome};
use crate::linear::floquet::{floquet, Floquet};
use crate::linear::{linearise, prepare, LinearSystem};
use clap::Args;
use serde_json::{json, Value};

/// Arguments of `gearc stability`.
#[derive(Args, Debug)]
pub struct StabilityArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// A stability chart: the analysis over a grid of one or two parameters, in the
    /// sweep's syntax (`--param motor_speed=600rpm:300rpm:3000rpm --param
    /// damping_ratio=0.01,0.05`); writes stability.csv, stability.json and a plot.
    #[arg(long = "param", value_name = "NAME=RANGE")]
    params: Vec<String>,
    /// Output folder of a chart; default `out/<model>[-case<N>]/stability`.
    #[arg(short = 'o', long)]
    out: Option<std::path::PathBuf>,
    /// Worker threads of a chart (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// The `--json` document (the schema of docs/modes.md).
pub fn stability_json(f: &Floquet) -> Value {
    crate::output::json::document(
        "stability",
        json!({
            "period_s": f.period.seconds,
            "commensurate": f.period.commensurate,
            "mesh_periods_s": f.period.mesh_periods,
            "multipliers": f.multipliers,
            "rigid_multipliers": f.rigid,
            "exponents_per_s": f.exponents,
            "max_exponent_per_s": f.max_exponent_per_s,
            "undeflated_max_exponent_per_s": f.undeflated_max_exponent_per_s,
            "tolerance_per_s": f.tolerance_per_s,
            "stable": f.stable(),
            "verdict": f.verdict(),
            "growth_shape": f.growth_shape,
            "dominant_frequency_hz": f.dominant_frequency_hz,
            "steps_per_period": f.steps,
        }),
    )
}

fn print_report(lin: &LinearSystem, f: &Floquet) {
    let p = &f.period;
    println!(
        "period T = {:.6e} s ({}), {} Magnus steps per period",
        p.seconds,
        if p.commensurate {
            format!("common period of {} mesh period(s)", p.mesh_periods.len())
        } else {
            "mesh periods incommensurate: the longest is used, an approximation".into()
        },
        f.steps
    );
    println!(
        "{} multipliers ({} of rigid modes, from the symmetry: 1 and the rates' decay); largest |mu|:",
        f.multipliers.len(),
        f.rigid
    );
    println!(
        "{:>4} {:>14} {:>14} {:>12} {:>14}",
        "", "Re mu", "Im mu", "|mu|", "exponent [1/s]"
    );
    for (i, (m, e)) in f.multipliers.iter().zip(&f.exponents).take(8).enumerate() {
        println!(
            "{:>4} {:>14.6e} {:>14.6e} {:>12.6e} {:>14.4e}",
            i + 1,
            m[0],
            m[1],
            m[0].hypot(m[1]),
            e
        );
    }
    println!(
        "max exponent {:.4e} 1/s (resolution {:.1e} 1/s): {}",
        f.max_exponent_per_s,
        f.tolerance_per_s,
        f.verdict()
    );
    println!(
        "(multipliers below 1e-13 are at the rounding floor of the monodromy matrix: exponents under {:.1} 1/s are not resolved)",
        (1e-13f64).ln() / p.seconds
    );
    if let Some(u) = f.undeflated_max_exponent_per_s {
        println!(
            "with the rigid modes left in: max exponent {u:.4e} 1/s (the quasi-static orbit's error along the free rotation; not used in the verdict)"
        );
    }
    let mut dominant: Vec<(usize, f64)> = f.growth_shape.iter().copied().enumerate().collect();
    dominant.sort_by(|a, b| b.1.total_cmp(&a.1));
    let names: Vec<String> = dominant
        .iter()
        .take(4)
        .map(|&(i, v)| format!("{} {v:.2}", lin.coordinates[i]))
        .collect();
    println!(
        "fastest-growing solution: {:.3} Hz, largest in {}",
        f.dominant_frequency_hz,
        names.join(", ")
    );
}

/// Runs a stability chart (`--param` given).
fn run_chart(a: &StabilityArgs, opts: &crate::lang::LoadOptions) -> Outcome {
    use super::stability_chart as chart;
    let axes = match chart::chart_axes(&a.params) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    // The model itself must load before the grid runs (its errors once, with carets).
    if let Err(e) = prepare(&a.model.model, opts) {
        eprint!("{e}");
        return Outcome::UserError;
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, 256);
    let points = match chart::run_chart(&a.model.model, opts, &axes, jobs, a.quiet || a.json) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::Failure;
        }
    };
    let dir = a.out.clone().unwrap_or_else(|| {
        super::simulate::default_out_dir(&a.model.model, opts.case.as_deref()).join("stability")
    });
    let name = a
        .model
        .model
        .file_stem()
        .map_or_else(|| "the model".into(), |s| s.to_string_lossy().into_owned());
    if let Err(e) = chart::write_chart(&dir, &name, &axes, &points) {
        eprintln!("error: {e}");
        return Outcome::OutputFailed;
    }
    let failed = points.iter().filter(|p| p.error.is_some()).count();
    if a.json {
        return super::emit_then(
            &format!(
                "{}\n",
                crate::output::json::document("stability", chart::chart_json(&axes, &points))
            ),
            if failed > 0 {
                Outcome::Failure
            } else {
                Outcome::Success
            },
        );
    }
    let names: Vec<&str> = axes.iter().map(|x| x.name.as_str()).collect();
    println!(
        "{:>30} {:>14} {:>10} {:>12}",
        names.join(", "),
        "max exp [1/s]",
        "verdict",
        "f_dom [Hz]"
    );
    for p in &points {
        let at: Vec<&str> = p.sets.iter().map(|s| s.1.as_str()).collect();
        println!(
            "{:>30} {:>14.4e} {:>10} {:>12.3}",
            at.join(", "),
            p.max_exponent_per_s,
            p.verdict,
            p.dominant_frequency_hz
        );
        if let Some(e) = &p.error {
            println!("{:>30} error: {e}", "");
        }
    }
    let unstable = points.iter().filter(|p| p.verdict == "unstable").count();
    println!(
        "{} points: {unstable} unstable, {failed} failed; chart in {}",
        points.len(),
        dir.display()
    );
    if failed > 0 {
        Outcome::Failure
    } else {
        Outcome::Success
    }
}

/// Runs `gearc stability`.
pub fn run(a: &StabilityArgs) -> Outcome {
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    if !a.params.is_empty() {
        return run_chart(a, &opts);
    }
    let lm = match prepare(&a.model.model, &opts) {
        Ok(m) => m,
        Err(e) => {
            eprint!("{e}");
            return Outcome::UserError;
        }
    };
    let Some(period) = lm.period.clone() else {
        eprintln!("error: no mesh stiffness varies in time (no turning mesh with a varying table): the system is time-invariant; use `gearc modes` (its damped eigenvalues decide stability)");
        return Outcome::UserError;
    };
    let lin = match linearise(&lm.compiled) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    let f = match floquet(&lm.compiled, &lin, &period, &lm.breakpoints) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::Failure;
        }
    };
    if a.json {
        return super::emit_then(&format!("{}\n", stability_json(&f)), Outcome::Success);
    }
    print_report(&lin, &f);
    Outcome::Success
}
