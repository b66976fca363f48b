//! `gearc equations`: print the assembled equations of motion, one per coordinate, in
//! the form `inertia * q'' = generalised force`.

use super::{ModelArgs, Outcome};
use crate::assemble::EquationSystem;
use crate::symbolic::print::{render, Names, Syntax};
use clap::Args;

/// Arguments of `gearc equations`.
#[derive(Args, Debug)]
pub struct EquationsArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Print LaTeX instead of plain text.
    #[arg(long)]
    latex: bool,
}

/// The printed name of state entry `i`: a coordinate, its velocity (`sun.x'`), or an
/// auxiliary state after [q, v] (the angle of a frame with a time-varying speed).
fn state_name(sys: &EquationSystem, i: usize) -> String {
    let n = sys.n();
    if i < n {
        sys.coords[i].name.clone()
    } else if i < 2 * n {
        format!("{}'", sys.coords[i - n].name)
    } else {
        sys.aux_names[i - 2 * n].clone()
    }
}

/// Formats every equation of a system.
pub fn format_equations(sys: &EquationSystem, syntax: Syntax) -> String {
    let coord = |i: usize| state_name(sys, i);
    let table = |i: usize| sys.table_names[i].clone();
    let mode = |i: usize| format!("contact({})", sys.switches[i].bearing);
    let names = Names {
        var: &coord,
        table: &table,
        mode: &mode,
    };
    let mut out = String::new();
    for (i, c) in sys.coords.iter().enumerate() {
        let rhs = render(&sys.graph, sys.forces[i], &names, syntax);
        let inertia = crate::symbolic::print::number(c.inertia);
        match syntax {
            Syntax::Plain => out.push_str(&format!("{inertia} * {}'' = {rhs}\n", c.name)),
            Syntax::Latex => out.push_str(&format!(
                "{inertia} \\, \\ddot{{\\mathrm{{{}}}}} = {rhs} \\\\\n",
                c.name.replace('_', "\\_")
            )),
        }
    }
    out
}

/// Formats what each element written in the language adds to the equations, by
/// instance name: one `Q[coordinate] += term` line per coordinate it acts on.
pub fn format_element_terms(sys: &EquationSystem, syntax: Syntax) -> String {
    let coord = |i: usize| state_name(sys, i);
    let table = |i: usize| sys.table_names[i].clone();
    let mode = |i: usize| format!("contact({})", sys.switches[i].bearing);
    let names = Names {
        var: &coord,
        table: &table,
        mode: &mode,
    };
    let mut out = String::new();
    for el in &sys.elements {
        out.push_str(&format!("\nelement {} ({}):\n", el.name, el.definition));
        for &(i, term) in &el.terms {
            let rhs = render(&sys.graph, term, &names, syntax);
            out.push_str(&format!("  Q[{}] += {rhs}\n", sys.coords[i].name));
        }
    }
    out
}

/// Runs `gearc equations`.
pub fn run(a: &EquationsArgs) -> Outcome {
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    match crate::pipeline::prepare(&a.model.model, &opts) {
        Ok(p) => {
            let syntax = if a.latex {
                Syntax::Latex
            } else {
                Syntax::Plain
            };
            let text =
                format_equations(&p.system, syntax) + &format_element_terms(&p.system, syntax);
            super::emit_then(&text, Outcome::Success)
        }
        Err(e) => {
            eprint!("{e}");
            Outcome::UserError
        }
    }
}
