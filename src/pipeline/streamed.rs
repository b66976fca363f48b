//! A run whose samples are too many to hold in memory (issue 21): the integrator hands
//! each sample to a [`SampleSpool`] file as it produces it, and the summary is then
//! made one output at a time, read back from the spool (measurement noise added and
//! written back the same way). Every indicator is computed from the same values as in
//! memory, so the results are the same; memory holds a few columns, not the run.

use super::{budget::Estimate, PipelineError, Prepared, Run, Started};
use crate::output::SampleSpool;
use crate::simulate::{SimOptions, SimResult};
use std::path::Path;

/// Whether a run of `p` with `sim` streams its samples to disk: when holding them would
/// take more than `stream_above` bytes.
pub fn streams(p: &Prepared, sim: &SimOptions, stream_above: f64) -> bool {
    Estimate::of_run(&p.system, sim).sample_memory() > stream_above
}

/// [`super::execute_with_noise`] with the samples streamed to a spool file at
/// `spool_path` (which must not exist): refused when the streamed [`Estimate`] exceeds
/// `size_limit`; the returned [`Run`] holds the spool, and its result no samples.
pub fn execute_streamed(
    p: Prepared,
    sim: &SimOptions,
    size_limit: f64,
    noise: Option<&crate::signal::Noise>,
    spool_path: &Path,
    progress: impl FnMut(f64),
) -> Result<Run, PipelineError> {
    Estimate::of_run(&p.system, sim)
        .streamed()
        .check(size_limit)?;
    let started = Started::new(p, sim, None);
    let mut columns = vec![("time".to_string(), "s".to_string())];
    columns.extend(started.compiled.outputs.iter().cloned());
    let capacity = (sim.t_end * sim.rate).round() as usize + 1;
    let mut spool = SampleSpool::create(spool_path, columns, capacity)?;
    let mut row = Vec::with_capacity(started.compiled.outputs.len() + 1);
    let mut sink = |t: f64, values: &[f64]| {
        row.clear();
        row.push(t);
        row.extend_from_slice(values);
        spool.push(&row)
    };
    let result = crate::simulate::simulate_streamed(
        &started.compiled,
        &started.breakpoints,
        sim,
        progress,
        &mut sink,
    );
    spool.finish()?;
    let (outputs, nonfinite) = summarize_spooled(&mut spool, &result, sim, &started, noise)?;
    let summary = started.summary(sim, noise, outputs, &result);
    Ok(Run {
        nonfinite,
        model: started.model,
        result,
        summary,
        spool: Some(spool),
    })
}

/// The outputs' summaries and the first non-finite sample, one output at a time from
/// the spool; with `noise`, each output's noise is added (the stream and values of
/// [`crate::signal::Noise::apply`]) and written back first.
fn summarize_spooled(
    spool: &mut SampleSpool,
    result: &SimResult,
    sim: &SimOptions,
    started: &Started,
    noise: Option<&crate::signal::Noise>,
) -> Result<
    (
        Vec<crate::analysis::OutputSummary>,
        Option<super::NonFinite>,
    ),
    PipelineError,
> {
    let mut summaries = Vec::with_capacity(result.outputs.len());
    // (row, output) of the earliest non-finite sample.
    let mut first: Option<(usize, usize)> = None;
    for (j, output) in result.outputs.iter().enumerate() {
        let mut x = spool.read_column(j + 1)?;
        if let Some(noise) = noise {
            let e = noise.record(j as u64, &x, sim.rate);
            x.iter_mut().zip(e).for_each(|(v, n)| *v += n);
            spool.write_column(j + 1, &x)?;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            if first.is_none_or(|(fi, _)| i < fi) {
                first = Some((i, j));
            }
        }
        let one = SimResult {
            t: Vec::new(),
            columns: vec![x],
            outputs: vec![output.clone()],
            stats: Default::default(),
            initial_state: Vec::new(),
            error: None,
        };
        summaries.extend(crate::analysis::summarize_outputs(
            &one,
            sim.rate,
            &started.meshes,
            30,
        ));
    }
    let nonfinite = match first {
        None => None,
        Some((i, j)) => Some(super::NonFinite {
            output: result.outputs[j].0.clone(),
            time: spool.value(0, i)?,
            value: spool.value(j + 1, i)?,
        }),
    };
    Ok((summaries, nonfinite))
}
