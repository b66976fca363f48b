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
        "{} multipliers ({} of rigid modes, exactly 1); largest |mu|:",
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

/// Runs `gearc stability`.
pub fn run(a: &StabilityArgs) -> Outcome {
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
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
