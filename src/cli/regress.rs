//! `gearc regress`: compare a model with the numbers of a reference file (its bindings
//! say what each number is compared with; `docs/regress.md`), print the table of checks
//! and conclusions, and optionally write the markdown report. Exits 2 when any check or
//! conclusion fails.

use super::json::Reporter;
use super::Outcome;
use crate::regress::{Reference, RegressError, RegressOptions, Regression, Val};
use clap::Args;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Arguments of `gearc regress`.
#[derive(Args, Debug)]
pub struct RegressArgs {
    /// The model file (.gear), e.g. `models/uofa_stage2.gear`.
    model: PathBuf,
    /// The reference file: the numbers and their bindings to the model.
    #[arg(long, default_value = "data/reference.toml")]
    against: PathBuf,
    /// Also write a markdown report here, with its plots in a folder of the same name.
    #[arg(long)]
    report: Option<PathBuf>,
    /// The fast subset: static checks and the reference's `[quick]` runs (reported, not
    /// compared).
    #[arg(long)]
    quick: bool,
    /// Runs in parallel (default: one per core; at most the cores unless --force-jobs).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Use --jobs as given even past the machine's cores.
    #[arg(long)]
    force_jobs: bool,
    #[command(flatten)]
    solver: super::simulate::SolverArgs,
    /// Print the checks and conclusions as a `gearc/1` JSON document on stdout instead
    /// of the table (docs/json.md); errors too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// A compared value as plain JSON: a number or a string.
fn value(v: &Val) -> Value {
    match v {
        Val::Num(x) => json!(x),
        Val::Text(t) => json!(t),
    }
}

/// The `--json` document's fields.
fn regression_json(reg: &Regression) -> Value {
    let c = reg.counts();
    let checks: Vec<Value> = reg
        .checks
        .iter()
        .map(|k| {
            let diff = k.relative_difference();
            json!({
                "id": k.id,
                "quantity": k.quantity,
                "case": k.case,
                "sets": k.sets.iter().map(|(n, v)| json!({"name": n, "value": v})).collect::<Vec<_>>(),
                "unit": k.unit,
                "published": value(&k.published),
                "gearc": value(&k.gearc),
                "relative_difference": diff.is_finite().then_some(diff),
                "tolerance": k.tolerance.describe(),
                "status": k.status.label().to_lowercase(),
            })
        })
        .collect();
    let conclusions: Vec<Value> = reg
        .conclusions
        .iter()
        .map(|k| json!({"id": k.id, "text": k.text, "source": k.source, "status": k.status.label().to_lowercase()}))
        .collect();
    let runs: Vec<Value> = reg
        .runs
        .iter()
        .map(|r| {
            json!({
                "case": r.key.case,
                "sets": r.key.sets.iter().map(|(n, v)| json!({"name": n, "value": v})).collect::<Vec<_>>(),
                "t_end": r.t_end,
                "rate": r.rate,
                "error": r.error,
                "steps": r.steps,
                "wall_time": r.wall_time,
            })
        })
        .collect();
    json!({
        "model": reg.model,
        "quick": reg.quick,
        "passed": reg.passed(),
        "counts": {"pass": c.pass, "fail": c.fail, "known": c.known, "calibration": c.calibration, "info": c.info},
        "checks": checks,
        "conclusions": conclusions,
        "runs": runs,
    })
}

/// Runs `gearc regress`.
pub fn run(a: &RegressArgs) -> Outcome {
    let report = Reporter { json: a.json };
    let reference = match Reference::load(&a.against) {
        Ok(r) => r,
        Err(e) => return report.fail_plain("reference", &e.to_string(), Outcome::UserError),
    };
    let (jobs, warning) = crate::pipeline::worker_count(a.jobs, a.force_jobs);
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    let settings = match a.solver.run_settings() {
        Ok(s) => s,
        Err(e) => return report.fail_plain("arguments", &e, Outcome::UserError),
    };
    let opts = RegressOptions {
        quick: a.quick,
        jobs,
        settings,
        ..Default::default()
    };
    let result = crate::regress::run(&a.model, &reference, &opts, |line| eprintln!("{line}"));
    let reg = match result {
        Ok(r) => r,
        Err(RegressError::Model(e)) => {
            return report.fail(&model_error(&a.model, &e), &e, Outcome::UserError)
        }
        Err(RegressError::Settings(e)) => {
            return report.fail_plain("settings", &e, Outcome::UserError)
        }
        Err(e) => return report.fail_plain("internal", &e.to_string(), Outcome::Failure),
    };
    let passed = if reg.passed() {
        Outcome::Success
    } else {
        Outcome::Failure
    };
    let shown = if a.json {
        let doc = crate::output::json::document("regress", regression_json(&reg));
        super::emit(&format!("{doc}\n"))
    } else {
        super::emit(&reg.text())
    };
    if let Err(o) = shown {
        return o;
    }
    if let Some(path) = &a.report {
        let mut command = format!(
            "gearc regress {} --against {} --report {}",
            a.model.display(),
            a.against.display(),
            path.display()
        );
        if a.quick {
            command.push_str(" --quick");
        }
        command.push_str(&a.solver.flags());
        if let Err(e) = reg.write_markdown(path, &command) {
            eprintln!("error: {e}");
            return Outcome::Failure;
        }
        eprintln!("wrote {}", path.display());
    }
    passed
}

/// The model's error as plain values: regress keeps only the rendered diagnostics, so
/// the model is loaded again for the first error's place.
fn model_error(model: &std::path::Path, rendered: &str) -> crate::lang::Located {
    crate::lang::load(model, &Default::default())
        .err()
        .and_then(|f| crate::lang::Located::first_error(&f.diagnostics, &f.sources))
        .unwrap_or_else(|| super::json::plain("model", rendered.trim()))
}
