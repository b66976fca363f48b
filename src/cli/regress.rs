//! `gearc regress`: compare a model with the numbers of a reference file (its bindings
//! say what each number is compared with; `docs/regress.md`), print the table of checks
//! and conclusions, and optionally write the markdown report. Exits 2 when any check or
//! conclusion fails.

use super::Outcome;
use crate::regress::{Reference, RegressError, RegressOptions};
use clap::Args;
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
}

/// Runs `gearc regress`.
pub fn run(a: &RegressArgs) -> Outcome {
    let reference = match Reference::load(&a.against) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    let (jobs, warning) = crate::pipeline::worker_count(a.jobs, a.force_jobs);
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    let settings = match a.solver.run_settings() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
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
            eprint!("{e}");
            return Outcome::UserError;
        }
        Err(RegressError::Settings(e)) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::Failure;
        }
    };
    if let Err(o) = super::emit(&reg.text()) {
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
    if reg.passed() {
        Outcome::Success
    } else {
        Outcome::Failure
    }
}
