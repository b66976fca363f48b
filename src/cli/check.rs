//! `gearc check`: load a model and print what it contains, or its diagnostics.

use super::json::Reporter;
use super::{emit_then, ModelArgs, Outcome};
use crate::lang::Located;
use clap::Args;

/// Arguments of `gearc check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Print the elaborated model as a `gearc/1` JSON document (docs/json.md); errors
    /// too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Skip the statics (the equilibrium solve, mesh forces and floating modes).
    #[arg(long)]
    no_statics: bool,
}

/// Models with more coordinates than this get no statics section (its dense
/// eigenproblem grows as n^3); `gearc modes` still analyses them.
const STATICS_MAX_COORDINATES: usize = 600;

/// The statics section and its warnings (mesh in tension, divergent modes), or a line
/// saying why there is none.
fn statics(
    model: &crate::model::InstanceModel,
    skip: bool,
) -> (String, Vec<crate::lang::Diagnostic>) {
    if skip {
        return (String::new(), Vec::new());
    }
    match crate::linear::statics::of_model(model, STATICS_MAX_COORDINATES) {
        Ok((lm, s)) => (s.describe(&lm), s.warnings(&lm)),
        Err(why) => (format!("\nstatics: none ({why})\n"), Vec::new()),
    }
}

/// Runs `gearc check`.
pub fn run(a: &CheckArgs) -> Outcome {
    let report = Reporter { json: a.json };
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => return report.fail_plain("arguments", &e, Outcome::UserError),
    };
    if let Some(kind) = crate::pipeline::special_file_kind(&a.model.model) {
        let e = crate::pipeline::PipelineError::NotAFile {
            path: a.model.model.clone(),
            kind,
        };
        return report.fail_pipeline(&e);
    }
    match crate::lang::load(&a.model.model, &opts) {
        Ok(l) => {
            let warnings = crate::lang::render(&l.warnings, &l.sources);
            if !warnings.is_empty() {
                eprint!("{warnings}");
            }
            // Assembly checks what elaboration cannot (frames, kinematics).
            let system = match crate::assemble::assemble(&l.model) {
                Ok(s) => s,
                Err(e) => {
                    let d = crate::pipeline::assemble_diagnostic(&e);
                    let text = crate::lang::render(std::slice::from_ref(&d), &l.sources);
                    return report.fail(&Located::of(&d, &l.sources), &text, Outcome::UserError);
                }
            };
            if a.json {
                let text = format!("{}\n", crate::lang::describe_json(&l.model));
                return emit_then(&text, Outcome::Success);
            }
            let (statics, warnings) = statics(&l.model, a.no_statics);
            if !warnings.is_empty() {
                eprint!("{}", crate::lang::render(&warnings, &l.sources));
            }
            let text = format!(
                "{}{}{statics}",
                crate::lang::describe(&l.model),
                mesh_phases(&l.model, &system)
            );
            emit_then(&text, Outcome::Success)
        }
        Err(f) => {
            let text = crate::lang::render(&f.diagnostics, &f.sources);
            let first = Located::first_error(&f.diagnostics, &f.sources)
                .unwrap_or_else(|| super::json::plain("model", "the model did not load"));
            report.fail(&first, &text, Outcome::UserError)
        }
    }
}

/// The mesh-phase section of `gearc check` (empty for a model without meshes).
fn mesh_phases(
    model: &crate::model::InstanceModel,
    system: &crate::assemble::EquationSystem,
) -> String {
    if model.meshes.is_empty() {
        return String::new();
    }
    format!(
        "\n{}",
        crate::model::kinematics::describe_phases(model, &system.mesh_kinematics)
    )
}
