//! `gearc dataset`: a labelled dataset of sensor records (docs/signals.md), the command
//! line's side; the work is in [`crate::dataset`].

use super::simulate::NoiseArgs;
use super::{emit, quantity, Outcome};
use crate::dataset::{parse_range, parse_shard, run_dataset, DatasetOptions, Plan, Sampling};
use crate::pipeline::{worker_count, RunSettings, DEFAULT_SIZE_LIMIT};
use crate::simulate::SimOptions;
use clap::{Args, ValueEnum};
use std::io::IsTerminal;
use std::path::PathBuf;

/// How the parameter ranges are sampled, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplingArg {
    /// Latin hypercube (default): every parameter's range covered evenly.
    Lhs,
    /// Independent uniform draws.
    Random,
}

/// Arguments of `gearc dataset`.
#[derive(Args, Debug)]
pub struct DatasetArgs {
    /// The model file (.gear).
    model: PathBuf,
    /// Number of samples.
    #[arg(long)]
    samples: usize,
    /// The varied parameters: `crack=0:0.5,input_torque=200N*m:600N*m`.
    #[arg(long)]
    vary: String,
    /// Cases, used in turn (`1..8`, `1,3`); default: the model's default case.
    #[arg(long)]
    cases: Option<String>,
    /// Sampling of the ranges.
    #[arg(long, value_enum, default_value = "lhs")]
    sampling: SamplingArg,
    /// Master seed: the samples, and each sample's noise seed, follow from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Length of each record (e.g. `1s`, `200ms`).
    #[arg(long, default_value = "1s")]
    record: String,
    /// Output sample rate (e.g. `10kHz`); default: the model's, else 10 kHz.
    #[arg(long)]
    rate: Option<String>,
    /// Relative tolerance; default: the model's, else 1e-4.
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance; default: the model's, else 1e-7.
    #[arg(long)]
    atol: Option<f64>,
    /// The outputs recorded, comma-separated; default: the model's primary outputs.
    #[arg(long)]
    signals: Option<String>,
    #[command(flatten)]
    noise: NoiseArgs,
    /// Run only slice K of N of the samples (`--shard 2/8`): every N-th from K - 1.
    #[arg(long)]
    shard: Option<String>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Output folder.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// The options of a dataset run from its arguments, or a message for a bad one.
fn options(a: &DatasetArgs) -> Result<DatasetOptions, String> {
    let ranges = a
        .vary
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(parse_range)
        .collect::<Result<Vec<_>, _>>()?;
    if a.samples == 0 {
        return Err("--samples must be at least 1".into());
    }
    let cases = super::name_list(a.cases.as_deref());
    let settings = RunSettings {
        t_end: Some(quantity::time(&a.record).map_err(|e| format!("--record: {e}"))?),
        rate: a.rate.as_deref().map(quantity::frequency).transpose()?,
        rtol: a.rtol,
        atol: a.atol,
        max_steps: None,
    };
    let model = crate::pipeline::prepare(&a.model, &crate::lang::LoadOptions::default())
        .map_err(|e| e.to_string())?;
    let sim = settings
        .resolve(&model.model.simulation, &SimOptions::default())
        .map_err(|e| e.to_string())?;
    let noise = a.noise.noise()?.map(|n| (n.level, n.band));
    let (jobs, warning) = worker_count(a.jobs, false);
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    Ok(DatasetOptions {
        model: a.model.clone(),
        plan: Plan {
            samples: a.samples,
            ranges,
            cases,
            sampling: match a.sampling {
                SamplingArg::Lhs => Sampling::Lhs,
                SamplingArg::Random => Sampling::Random,
            },
            seed: a.seed,
        },
        sim,
        noise,
        signals: super::name_list(a.signals.as_deref()),
        shard: a.shard.as_deref().map(parse_shard).transpose()?,
        jobs,
        size_limit: DEFAULT_SIZE_LIMIT,
        progress: !a.quiet && std::io::stderr().is_terminal(),
    })
}

/// Runs `gearc dataset`.
pub fn run(a: &DatasetArgs) -> Outcome {
    let opts = match options(a) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    let started = std::time::Instant::now();
    match run_dataset(&opts, &a.out) {
        Ok(r) => {
            let text = format!(
                "{} samples ({} run now, {} failed) in {:.1} s: {}\n",
                r.samples,
                r.ran,
                r.failed,
                started.elapsed().as_secs_f64(),
                r.path.display()
            );
            if !a.quiet {
                if let Err(o) = emit(&text) {
                    return o;
                }
            }
            if r.failed > 0 {
                Outcome::Failure
            } else {
                Outcome::Success
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            if e.is_user_error() {
                Outcome::UserError
            } else {
                Outcome::OutputFailed
            }
        }
    }
}
