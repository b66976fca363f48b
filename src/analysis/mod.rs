//! Summary of a run: per output signal its condition indicators and its spectrum lines
//! at the mesh frequency f_m and harmonics (f_m from the model's kinematics), together
//! with the solver statistics and the exact parameters, as written to `summary.json`.
//!
//! Conventions (docs/simulate.md): RMS is of the raw signal, mean included; kurtosis is
//! E[(x - mu)^4] / sigma^4 (3 for a Gaussian); spectrum lines are single-sided
//! amplitudes read with a flat-top window, so a line reads its height wherever it falls
//! on the FFT grid. In a fixed-frame signal the mesh line sits at f_m - f_c (carrier
//! modulation); with a 3 s record the two cannot be separated, so "amplitude at f_m" is
//! the largest flat-top line within 1.5 lines of f_m, which includes f_m - f_c.

use crate::model::ParameterValue;
use crate::signal::{Indicators, Spectrum, Window};
use crate::simulate::{RunStats, SimResult};
use serde::Serialize;

/// One spectrum line.
#[derive(Clone, Debug, Serialize)]
pub struct Line {
    /// Harmonic number k (line at k f_m).
    pub harmonic: usize,
    /// Its frequency, Hz.
    pub frequency: f64,
    /// Single-sided amplitude, in the signal's unit.
    pub amplitude: f64,
}

/// Indicators and lines of one output.
#[derive(Clone, Debug, Serialize)]
pub struct OutputSummary {
    /// Output name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// RMS, kurtosis, peak, mean, crest factor.
    pub indicators: Indicators,
    /// Amplitude at f_m (see the module docs).
    pub fm_amplitude: f64,
    /// Lines at k f_m, k = 1..=harmonics (below Nyquist).
    pub harmonics: Vec<Line>,
}

/// Everything `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Model name.
    pub model: String,
    /// Case chosen, if any.
    pub case: Option<String>,
    /// Every parameter's final value.
    pub parameters: Vec<ParameterValue>,
    /// End time, s.
    pub t_end: f64,
    /// Output rate, Hz.
    pub rate: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Initial state choice.
    pub init: String,
    /// Mesh frequency of the first mesh, Hz (None without meshes).
    pub mesh_frequency: Option<f64>,
    /// Every distinct mesh frequency, Hz.
    pub mesh_frequencies: Vec<f64>,
    /// Per-output summaries.
    pub outputs: Vec<OutputSummary>,
    /// Solver and event counters, wall time.
    pub stats: RunStats,
    /// Seconds to load, assemble and compile.
    pub compile_time: f64,
    /// How the equations were evaluated (native code or the interpreter).
    pub backend: crate::compile::Backend,
    /// The error that stopped the run early, if any.
    pub error: Option<String>,
}

/// Summaries of every output of a run.
pub fn summarize_outputs(
    result: &SimResult,
    rate: f64,
    mesh_frequency: Option<f64>,
    harmonics: usize,
) -> Vec<OutputSummary> {
    result
        .outputs
        .iter()
        .zip(&result.columns)
        .map(|((name, unit), x)| {
            let spec = Spectrum::compute(x, rate, Window::FlatTop);
            let (fm_amplitude, lines) = match mesh_frequency {
                Some(fm) if fm > 0.0 => {
                    let lines = (1..=harmonics)
                        .map(|k| (k, k as f64 * fm))
                        .filter(|&(_, f)| f < rate / 2.0)
                        .map(|(k, f)| Line {
                            harmonic: k,
                            frequency: f,
                            amplitude: spec.amplitude_at(f),
                        })
                        .collect();
                    (spec.amplitude_at(fm), lines)
                }
                _ => (f64::NAN, Vec::new()),
            };
            OutputSummary {
                name: name.clone(),
                unit: unit.clone(),
                indicators: Indicators::compute(x),
                fm_amplitude,
                harmonics: lines,
            }
        })
        .collect()
}

/// Distinct mesh frequencies (to 1e-9 relative), in order of first appearance.
pub fn distinct_frequencies(freqs: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for f in freqs {
        if !out
            .iter()
            .any(|&g| (g - f).abs() <= 1e-9 * f.abs().max(1e-300))
        {
            out.push(f);
        }
    }
    out
}
