//! The `gearc` command line: argument definitions and dispatch. Each subcommand lives
//! in its own file and returns an [`Outcome`] that maps onto the documented exit codes.

mod check;
mod cluster;
mod dataset;
mod equations;
mod interrupt;
mod json;
pub use equations::{format_element_terms, format_equations};
mod modes;
pub use modes::modes_json;
mod quantity;
mod regress;
mod run_plots;
mod simulate;
pub use simulate::summary_value;
mod stability;
mod stability_chart;
pub use stability::stability_json;
mod stiffness;
mod sweep;
pub use sweep::sweep_with_args;

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit codes (README, "Exit codes").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// 0: success.
    Success,
    /// 1: a problem in the user's model or arguments.
    UserError,
    /// 2: a solver or internal failure.
    Failure,
    /// 3: an output could not be written: stdout closed (a broken pipe) or full, or a
    /// file write failed (a full disk).
    OutputFailed,
    /// 130 (128 + SIGINT, as a shell reports a process ended by Ctrl-C): the run was
    /// interrupted and wrote nothing new (see [`interrupt`]).
    Interrupted,
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Success => ExitCode::SUCCESS,
            Outcome::UserError => ExitCode::from(1),
            Outcome::Failure => ExitCode::from(2),
            Outcome::OutputFailed => ExitCode::from(3),
            Outcome::Interrupted => ExitCode::from(130),
        }
    }
}

/// The names of a comma-separated option (`--outputs x,y`, `--signals a, b`), trimmed,
/// empty items dropped; none when the option is absent.
fn name_list(s: Option<&str>) -> Vec<String> {
    s.map(|s| {
        s.split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect()
    })
    .unwrap_or_default()
}

/// Writes `text` to stdout and flushes it; a closed or full stdout (a broken pipe, as in
/// `gearc check m.gear --json | head -1`, or a full disk) is reported on stderr and
/// becomes [`Outcome::OutputFailed`] instead of a panic.
pub fn emit(text: &str) -> Result<(), Outcome> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) => {
            let why = if e.kind() == std::io::ErrorKind::BrokenPipe {
                "stdout was closed (broken pipe)".to_string()
            } else {
                e.to_string()
            };
            // stderr may be closed too; nothing is left to report to then.
            let _ = writeln!(std::io::stderr(), "error: writing to stdout: {why}");
            Err(Outcome::OutputFailed)
        }
    }
}

/// [`emit`] as the command's outcome: `then` when stdout took the text.
pub fn emit_then(text: &str, then: Outcome) -> Outcome {
    match emit(text) {
        Ok(()) => then,
        Err(o) => o,
    }
}

/// gearc: a compiler and simulator for gearbox dynamics.
///
/// Exit codes: 0 success; 1 a problem in the model file or the arguments; 2 a solver
/// or internal failure; 3 an output could not be written (stdout closed, disk full).
#[derive(Parser, Debug)]
#[command(name = "gearc", version, about, long_about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Model selection shared by every command that reads a model.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// The model file (.gear).
    pub model: PathBuf,
    /// A named case from the model file (e.g. `--case 8`).
    #[arg(long)]
    pub case: Option<String>,
    /// Override a parameter: `--set crack=0.3 --set sun_bearing.clearance=0.05mm`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
}

impl ModelArgs {
    /// The language's load options, or a message for a malformed `--set`.
    pub fn load_options(&self) -> Result<crate::lang::LoadOptions, String> {
        let mut sets = Vec::new();
        for s in &self.sets {
            let Some((k, v)) = s.split_once('=') else {
                return Err(format!(
                    "--set expects NAME=VALUE (e.g. --set crack=0.3), got `{s}`"
                ));
            };
            let (k, v) = (k.trim(), v.trim());
            if k.is_empty() || v.is_empty() {
                return Err(format!("--set expects NAME=VALUE, got `{s}`"));
            }
            sets.push((k.to_string(), v.to_string()));
        }
        Ok(crate::lang::LoadOptions {
            sets,
            case: self.case.clone(),
        })
    }
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Check a model: print what it contains, or its diagnostics.
    Check(check::CheckArgs),
    /// Print the assembled equations of motion, one per degree of freedom.
    Equations(equations::EquationsArgs),
    /// Simulate a model and write its outputs, summary and plots.
    Simulate(simulate::SimulateArgs),
    /// Natural modes about the static equilibrium: frequencies, damping, Lin & Parker
    /// types, strain energy per element; writes M, C, G, K.
    Modes(modes::ModesArgs),
    /// Floquet stability of the linearised system over one mesh-stiffness period.
    Stability(stability::StabilityArgs),
    /// Write and plot every mesh's stiffness table against time.
    Stiffness(stiffness::StiffnessArgs),
    /// Run a parameter sweep in parallel into a resumable results table.
    Sweep(sweep::SweepArgs),
    /// Make a labelled dataset of sensor records: sampled parameters, one run each.
    Dataset(dataset::DatasetArgs),
    /// Merge the results tables of a sharded sweep.
    Merge(sweep::MergeArgs),
    /// Write the job scripts of a sweep for a cluster scheduler (Slurm).
    Cluster(cluster::ClusterArgs),
    /// Compare a model with the thesis's numbers; exit 2 when any check fails.
    Regress(regress::RegressArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Outcome {
    match cli.command {
        Command::Check(a) => check::run(&a),
        Command::Equations(a) => equations::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Modes(a) => modes::run(&a),
        Command::Stability(a) => stability::run(&a),
        Command::Stiffness(a) => stiffness::run(&a),
        Command::Sweep(a) => sweep::run(&a),
        Command::Dataset(a) => dataset::run(&a),
        Command::Merge(a) => sweep::merge(&a),
        Command::Cluster(a) => cluster::run(&a),
        Command::Regress(a) => regress::run(&a),
    }
}
