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

use crate::model::kinematics::MeshKinematics;
use crate::model::{InstanceModel, ParameterValue};
use crate::signal::condition::GearIndicators;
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

/// How many sidebands on each side of a mesh frequency the summary reads.
const SIDEBANDS: i32 = 3;

/// The frequencies of one mesh, by name: its tooth-passing frequency, the rotation of the
/// frame its gears' centres are fixed in, and each gear's rotation relative to that
/// frame (the once-per-turn modulation a defect on that gear's teeth gives).
#[derive(Clone, Debug, Serialize)]
pub struct MeshFrequencies {
    /// The mesh's name.
    pub name: String,
    /// Mesh (tooth-passing) frequency f_m, Hz.
    pub frequency: f64,
    /// Rotation frequency of the mesh's frame, Hz (0 for gears on fixed axes; NaN when
    /// the frame's speed varies in time).
    pub frame_frequency: f64,
    /// Each gear's name with its rotation frequency relative to the frame, f_m / Z, Hz.
    pub gears: [(String, f64); 2],
}

/// The frequencies of every mesh of a model, in the model's order.
pub fn mesh_frequencies(
    model: &InstanceModel,
    kinematics: &[MeshKinematics],
) -> Vec<MeshFrequencies> {
    model
        .meshes
        .iter()
        .zip(kinematics)
        .map(|(mesh, k)| {
            let frame_frequency = model.frames[k.frame]
                .speed
                .as_const()
                .map_or(f64::NAN, |w| w.abs() / (2.0 * std::f64::consts::PI));
            let gear = |i: usize| {
                (
                    model.bodies[if i == 0 { mesh.gear_a } else { mesh.gear_b }]
                        .name
                        .clone(),
                    k.frequency / f64::from(mesh.teeth[i]),
                )
            };
            MeshFrequencies {
                name: mesh.name.clone(),
                frequency: k.frequency,
                frame_frequency,
                gears: [gear(0), gear(1)],
            }
        })
        .collect()
}

/// One sideband line: `frequency = f_m + order * spacing`.
#[derive(Clone, Debug, Serialize)]
pub struct Sideband {
    /// What the spacing is: `frame` (the frame's rotation) or a gear's name (its
    /// rotation relative to the frame).
    pub of: String,
    /// Signed order k.
    pub order: i32,
    /// Its frequency, Hz.
    pub frequency: f64,
    /// Single-sided amplitude (flat-top), in the signal's unit.
    pub amplitude: f64,
}

/// The lines of one group of meshes sharing a mesh frequency (a stage), in one output.
#[derive(Clone, Debug, Serialize)]
pub struct StageLines {
    /// The meshes at this frequency, by name.
    pub meshes: Vec<String>,
    /// Their mesh frequency, Hz.
    pub frequency: f64,
    /// Lines at k f_m (below Nyquist).
    pub harmonics: Vec<Line>,
    /// Sidebands of f_m at +-1..3 times the frame's rotation and each gear's.
    pub sidebands: Vec<Sideband>,
    /// Gear indicators from the average over the frame's revolutions (the first gear's
    /// when the frame does not turn); NaN when the record holds no whole revolution.
    pub condition: GearIndicators,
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
    /// The lines and gear indicators of every stage (meshes sharing a frequency).
    pub stages: Vec<StageLines>,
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
    /// The measurement noise added to the outputs after the run, if any.
    pub noise: Option<crate::signal::Noise>,
    /// Mesh frequency of the first mesh, Hz (None without meshes).
    pub mesh_frequency: Option<f64>,
    /// Every distinct mesh frequency, Hz.
    pub mesh_frequencies: Vec<f64>,
    /// Every mesh's frequencies, by name.
    pub meshes: Vec<MeshFrequencies>,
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

/// Summaries of every output of a run: the first mesh's f_m line and harmonics, and the
/// lines and gear indicators of every stage of `meshes`.
pub fn summarize_outputs(
    result: &SimResult,
    rate: f64,
    meshes: &[MeshFrequencies],
    harmonics: usize,
) -> Vec<OutputSummary> {
    let stages = stages(meshes);
    result
        .outputs
        .iter()
        .zip(&result.columns)
        .map(|((name, unit), x)| {
            let spec = Spectrum::compute(x, rate, Window::FlatTop);
            let lines = |fm: f64| -> Vec<Line> {
                (1..=harmonics)
                    .map(|k| (k, k as f64 * fm))
                    .filter(|&(_, f)| f < rate / 2.0)
                    .map(|(k, f)| Line {
                        harmonic: k,
                        frequency: f,
                        amplitude: spec.amplitude_at(f),
                    })
                    .collect()
            };
            let (fm_amplitude, first) = match meshes.first().map(|m| m.frequency) {
                Some(fm) if fm > 0.0 => (spec.amplitude_at(fm), lines(fm)),
                _ => (f64::NAN, Vec::new()),
            };
            let stages = stages
                .iter()
                .map(|st| StageLines {
                    meshes: st.iter().map(|m| m.name.clone()).collect(),
                    frequency: st[0].frequency,
                    harmonics: lines(st[0].frequency),
                    sidebands: sidebands(&spec, st[0], rate),
                    condition: stage_condition(x, rate, st[0]),
                })
                .collect();
            OutputSummary {
                name: name.clone(),
                unit: unit.clone(),
                indicators: Indicators::compute(x),
                fm_amplitude,
                harmonics: first,
                stages,
            }
        })
        .collect()
}

/// The meshes grouped by mesh frequency (to 1e-9 relative), in order of first appearance:
/// the stages of a gear train.
pub fn stages(meshes: &[MeshFrequencies]) -> Vec<Vec<&MeshFrequencies>> {
    let mut out: Vec<Vec<&MeshFrequencies>> = Vec::new();
    for m in meshes {
        let same = |g: &&mut Vec<&MeshFrequencies>| {
            (g[0].frequency - m.frequency).abs() <= 1e-9 * m.frequency.abs().max(1e-300)
        };
        match out.iter_mut().find(|g| same(g)) {
            Some(g) => g.push(m),
            None => out.push(vec![m]),
        }
    }
    out
}

/// The sidebands of a mesh's f_m at +-1..3 times the frame's and each gear's rotation
/// frequency, those between 0 and Nyquist.
fn sidebands(spec: &Spectrum, m: &MeshFrequencies, rate: f64) -> Vec<Sideband> {
    let spacings = [("frame".to_string(), m.frame_frequency)]
        .into_iter()
        .chain(m.gears.iter().cloned());
    let mut out = Vec::new();
    for (of, df) in spacings {
        if df.is_nan() || df <= 0.0 {
            continue;
        }
        for order in (-SIDEBANDS..=SIDEBANDS).filter(|&k| k != 0) {
            let f = m.frequency + f64::from(order) * df;
            if f > 0.0 && f < rate / 2.0 {
                out.push(Sideband {
                    of: of.clone(),
                    order,
                    frequency: f,
                    amplitude: spec.amplitude_at(f),
                });
            }
        }
    }
    out
}

/// The gear indicators of `x` for a mesh: averaged over its frame's revolutions, or its
/// first gear's when the frame does not turn.
fn stage_condition(x: &[f64], rate: f64, m: &MeshFrequencies) -> GearIndicators {
    let revolution = if m.frame_frequency > 0.0 {
        m.frame_frequency
    } else {
        m.gears[0].1
    };
    GearIndicators::compute(x, rate, revolution, m.frequency)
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
