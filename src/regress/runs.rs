//! The simulations the reference's bindings need, the measures (signal + indicator) of
//! each, and the comparisons of those measures with the reference's response values.

use super::expr::{glob, Expr, Scope, Value};
use super::reference::{Bind, Measure, RefValue, Row, RunOverrides, RunSelector};
use super::statics::{drop_windows, DropWindow};
use super::{Check, Reference, RegressError, RegressOptions};
use crate::lang::LoadOptions;
use crate::model::SimulationDefaults;
use crate::signal::{Spectrum, Window};
use crate::simulate::{Init, SimOptions};
use rayon::prelude::*;
use std::path::Path;

/// Which run: a case of the model, parameter values and run-setting overrides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunKey {
    /// Case name (None: the model's default case).
    pub case: Option<String>,
    /// Parameter values, sorted by name.
    pub sets: Vec<(String, f64)>,
    /// Run-setting overrides.
    pub run: RunOverrides,
}

impl RunKey {
    /// A key from a case and parameter values (sorted here).
    pub fn new(case: Option<String>, mut sets: Vec<(String, f64)>, run: RunOverrides) -> RunKey {
        sets.sort_by(|a, b| a.0.cmp(&b.0));
        sets.dedup_by(|a, b| a.0 == b.0);
        RunKey { case, sets, run }
    }

    /// Whether two keys name the same run (parameter values within 1e-9).
    pub fn same(&self, other: &RunKey) -> bool {
        self.case == other.case
            && self.run == other.run
            && self.sets.len() == other.sets.len()
            && self
                .sets
                .iter()
                .zip(&other.sets)
                .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).abs() < 1e-9)
    }

    /// The parameter values, readably (`crack = 0.5`).
    pub fn describe_sets(&self) -> String {
        let mut parts: Vec<String> = self
            .sets
            .iter()
            .map(|(k, v)| format!("{k} = {}", super::report::num(*v)))
            .collect();
        parts.extend(self.run.set.iter().map(|(k, v)| format!("{k} = {v}")));
        let r = &self.run;
        parts.extend(r.init.iter().map(|i| format!("init {i}")));
        parts.extend(
            r.t_end
                .iter()
                .map(|t| format!("t_end {} s", super::report::num(*t))),
        );
        parts.extend(
            r.rate
                .iter()
                .map(|x| format!("rate {} Hz", super::report::num(*x))),
        );
        parts.join(", ")
    }

    /// The value of parameter `name` in this run, if set.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.sets.iter().find(|s| s.0 == name).map(|s| s.1)
    }
}

/// One run's numbers.
#[derive(Clone, Debug)]
pub struct RunMetrics {
    /// Which run.
    pub key: RunKey,
    /// Simulated time, s.
    pub t_end: f64,
    /// Output rate, Hz.
    pub rate: f64,
    /// The integration error, if it stopped early.
    pub error: Option<String>,
    /// Wall time of the integration, s.
    pub wall_time: f64,
    /// Solver steps.
    pub steps: usize,
    /// Contact events located.
    pub contact_events: usize,
    /// Releases of the chattering guard.
    pub chatter_releases: usize,
    /// Every measure the reference needs, by label ([`Measure::label`]).
    pub values: Vec<(String, f64)>,
    /// The signals kept whole (for impulse times and plots), by expression.
    pub series: Vec<(String, Vec<f64>)>,
}

impl RunMetrics {
    /// The measure with this label (NaN when not computed).
    pub fn value(&self, label: &str) -> f64 {
        self.values
            .iter()
            .find(|v| v.0 == label)
            .map_or(f64::NAN, |v| v.1)
    }

    /// A kept signal.
    pub fn signal(&self, expr: &str) -> Option<&[f64]> {
        self.series
            .iter()
            .find(|s| s.0 == expr)
            .map(|s| s.1.as_slice())
    }
}

/// The run `key`, if made.
pub(crate) fn find<'a>(runs: &'a [RunMetrics], key: &RunKey) -> Option<&'a RunMetrics> {
    runs.iter().find(|r| r.key.same(key))
}

/// The keys one selector stands for (a list of parameter values: one key per value; lists
/// in one selector expand in parallel).
pub(crate) fn selector_keys(sel: &RunSelector) -> Vec<RunKey> {
    let n = sel.sets.iter().map(|s| s.1.len()).max().unwrap_or(1).max(1);
    (0..n)
        .map(|i| {
            let sets = sel
                .sets
                .iter()
                .map(|(k, v)| (k.clone(), v[i.min(v.len() - 1)]))
                .collect();
            RunKey::new(sel.case.clone(), sets, RunOverrides::default())
        })
        .collect()
}

/// Replaces `{v0}`, `{v1}`, ... by the row's numbers (integers without a decimal point).
pub(crate) fn fill(template: &str, row: &[f64]) -> String {
    let mut out = template.to_string();
    for (i, v) in row.iter().enumerate() {
        let text = if v.fract() == 0.0 && v.abs() < 1e15 {
            format!("{}", *v as i64)
        } else {
            format!("{v}")
        };
        out = out.replace(&format!("{{v{i}}}"), &text);
    }
    out
}

/// Whether a binding needs runs (a signal, or impulse times).
pub(crate) fn is_run_bind(b: &Bind) -> bool {
    b.signal.is_some()
}

/// The run of one row of a run binding (and, for `impulse_times`, its baseline run).
pub(crate) fn bind_keys(b: &Bind, row: &Row) -> Vec<RunKey> {
    let case = b.case.clone().or_else(|| row.case.clone());
    let mut sets: Vec<(String, f64)> = b.at.iter().map(|(k, v)| (k.clone(), *v)).collect();
    for (name, p) in b.set.iter().zip(&row.numbers) {
        sets.push((name.clone(), p.value));
    }
    let mut out = vec![RunKey::new(case.clone(), sets.clone(), b.run.clone())];
    if b.indicator.as_deref() == Some("impulse_times") {
        let mut base = sets;
        base.retain(|s| !b.baseline.contains_key(&s.0));
        base.extend(b.baseline.iter().map(|(k, v)| (k.clone(), *v)));
        out.push(RunKey::new(case, base, b.run.clone()));
    }
    out
}

/// The measure of a run binding (None for `impulse_times`).
pub(crate) fn bind_measure(b: &Bind, row: &[f64]) -> Option<Measure> {
    let indicator = b.indicator.clone()?;
    if indicator == "impulse_times" {
        return None;
    }
    Some(Measure {
        signal: fill(b.signal.as_deref()?, row),
        indicator,
        mesh: b.mesh.as_deref().map(|m| fill(m, row)),
        harmonic: b.harmonic,
        window: b.window.clone(),
    })
}

/// What to run and measure.
pub(crate) struct Plan {
    /// The runs.
    pub keys: Vec<RunKey>,
    /// The measures computed on every run.
    pub measures: Vec<Measure>,
    /// The signals kept whole.
    pub keep: Vec<String>,
}

fn push_key(keys: &mut Vec<RunKey>, k: RunKey) {
    if !keys.iter().any(|x| x.same(&k)) {
        keys.push(k);
    }
}

/// The runs and measures the reference needs: with `quick`, its `[quick]` runs only.
pub(crate) fn plan(reference: &Reference, opts: &RegressOptions) -> Plan {
    let mut keys = Vec::new();
    let mut measures: Vec<Measure> = reference
        .metrics
        .iter()
        .map(|m| m.measure.clone())
        .collect();
    let mut keep: Vec<String> = reference.report.signal.iter().cloned().collect();
    for v in &reference.values {
        for b in v.binds.iter().filter(|b| is_run_bind(b)) {
            for row in v.data_rows() {
                let nums: Vec<f64> = row.numbers.iter().map(|p| p.value).collect();
                match bind_measure(b, &nums) {
                    Some(m) if !measures.contains(&m) => measures.push(m),
                    Some(_) => {}
                    None => {
                        let s = fill(b.signal.as_deref().unwrap_or_default(), &nums);
                        if !keep.contains(&s) {
                            keep.push(s);
                        }
                    }
                }
                for k in bind_keys(b, &row) {
                    push_key(&mut keys, k);
                }
            }
        }
    }
    for c in &reference.conclusions {
        for k in super::conclusions::needed(reference, c) {
            push_key(&mut keys, k);
        }
    }
    if opts.quick {
        keys = reference
            .quick
            .runs
            .iter()
            .flat_map(selector_keys)
            .collect();
    }
    Plan {
        keys,
        measures,
        keep,
    }
}

/// The solver settings of the runs: the command line over the model's simulation block
/// over `opts.sim` (quick runs: the quick span unless the command line gives one).
pub(crate) fn sim_options(
    model: &SimulationDefaults,
    reference: &Reference,
    opts: &RegressOptions,
) -> Result<SimOptions, crate::pipeline::SettingsError> {
    let mut settings = opts.settings.clone();
    if opts.quick && settings.t_end.is_none() {
        settings.t_end = Some(reference.quick.t_end.unwrap_or(opts.quick_t_end));
    }
    settings.resolve(model, &opts.sim)
}

/// A run's settings: `sim` with the key's overrides.
fn key_sim(sim: &SimOptions, key: &RunKey) -> Result<SimOptions, RegressError> {
    let mut s = sim.clone();
    if let Some(t) = key.run.t_end {
        s.t_end = t;
    }
    if let Some(r) = key.run.rate {
        s.rate = r;
    }
    match key.run.init.as_deref() {
        None => {}
        Some("zero") => s.init = Init::Zero,
        Some("equilibrium") => s.init = Init::Equilibrium,
        Some(other) => {
            return Err(RegressError::Model(format!(
                "error: run setting `init = \"{other}\"`: use `zero` or `equilibrium`\n"
            )))
        }
    }
    Ok(s)
}

/// Makes the runs, `jobs` at a time (0: one per core).
pub(crate) fn execute(
    model: &Path,
    plan: &Plan,
    sim: &SimOptions,
    jobs: usize,
    progress: &(impl Fn(&str) + Sync),
) -> Result<Vec<RunMetrics>, RegressError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| RegressError::Report(format!("cannot start the run pool: {e}")))?;
    // One stiffness cache for every run: a crack level computes its table once; and one
    // compile cache: the runs of a case that differ only in tables share their code.
    let cache = crate::mesh_stiffness::StiffnessCache::new();
    let compiled = crate::compile::CompileCache::new();
    pool.install(|| {
        plan.keys
            .par_iter()
            .map(|key| {
                let m = one(model, key, plan, &key_sim(sim, key)?, (&cache, &compiled))?;
                progress(&format!(
                    "case {} {}: {:.1} s{}",
                    key.case.as_deref().unwrap_or("(default)"),
                    key.describe_sets(),
                    m.wall_time,
                    m.error
                        .as_deref()
                        .map(|e| format!(" (FAILED: {e})"))
                        .unwrap_or_default()
                ));
                Ok(m)
            })
            .collect()
    })
}

/// Names of a run: output columns, else model parameters.
struct RunScope<'a> {
    run: &'a crate::pipeline::Run,
}

impl RunScope<'_> {
    fn column(&self, name: &str) -> Option<&[f64]> {
        let r = &self.run.result;
        r.outputs
            .iter()
            .position(|(n, _)| n == name)
            .map(|i| r.columns[i].as_slice())
    }

    fn matching(&self, pattern: &str) -> Vec<&[f64]> {
        let r = &self.run.result;
        r.outputs
            .iter()
            .zip(&r.columns)
            .filter(|((n, _), _)| glob(pattern, n))
            .map(|(_, c)| c.as_slice())
            .collect()
    }
}

impl Scope for RunScope<'_> {
    fn name(&self, name: &str) -> Result<Value, String> {
        if let Some(c) = self.column(name) {
            return Ok(Value::Series(c.to_vec()));
        }
        self.run
            .model
            .parameters
            .iter()
            .find(|p| p.path == name)
            .map(|p| Value::Scalar(p.value))
            .ok_or_else(|| format!("no output or parameter `{name}` in the model"))
    }

    fn call(&self, name: &str, args: &[Expr]) -> Result<Value, String> {
        let n = self.run.result.t.len();
        match (name, args) {
            ("sum" | "avg", [pattern]) => {
                let p = pattern
                    .as_name()
                    .ok_or_else(|| format!("`{name}` takes an output name pattern"))?;
                let cols = self.matching(p);
                if cols.is_empty() {
                    return Err(format!("no output matches `{p}`"));
                }
                let scale = if name == "avg" {
                    1.0 / cols.len() as f64
                } else {
                    1.0
                };
                Ok(Value::Series(
                    (0..n)
                        .map(|k| scale * cols.iter().map(|c| c[k]).sum::<f64>())
                        .collect(),
                ))
            }
            _ => Err(format!(
                "unknown function `{name}` with {} arguments (signals know sum, avg, abs, \
                 sqrt, hypot, sin, cos, tan)",
                args.len()
            )),
        }
    }
}

/// A signal of a run, evaluated.
fn signal(run: &crate::pipeline::Run, expr: &str) -> Result<Vec<f64>, String> {
    let e = Expr::parse(expr)?;
    Ok(e.eval(&RunScope { run })?.series(run.result.t.len()))
}

/// The value of one measure on a run.
fn measure(run: &crate::pipeline::Run, m: &Measure, rate: f64) -> Result<f64, String> {
    let x = signal(run, &m.signal).map_err(|e| format!("signal `{}`: {e}", m.signal))?;
    Ok(match m.indicator.as_str() {
        "rms" => crate::signal::rms(&x),
        "kurtosis" => crate::signal::kurtosis(&x),
        "peak" => crate::signal::peak(&x),
        "mean" => crate::signal::mean(&x),
        "line" => {
            let mesh = m.mesh.as_deref().ok_or("`line` needs `mesh`")?;
            let mk = run
                .model
                .meshes
                .iter()
                .find(|x| x.name == mesh)
                .ok_or_else(|| format!("no mesh `{mesh}` in the model"))?;
            let f = crate::model::kinematics::mesh_kinematics(&run.model, mk)?.frequency;
            let window = match m.window.as_deref() {
                None | Some("flattop") => Window::FlatTop,
                Some("rectangular") => Window::Rectangular,
                Some(w) => return Err(format!("window `{w}`: use flattop or rectangular")),
            };
            Spectrum::compute(&x, rate, window).amplitude_at(m.harmonic.unwrap_or(1) as f64 * f)
        }
        "dominant_frequency" => dominant_frequency(&x, rate),
        other => {
            return Err(format!(
                "indicator `{other}`: use rms, kurtosis, peak, mean, line or dominant_frequency"
            ))
        }
    })
}

/// The frequency of the largest line of `x` less its mean (Hann window), refined by a
/// parabola through the largest line and its neighbours.
fn dominant_frequency(x: &[f64], rate: f64) -> f64 {
    let s = Spectrum::compute(x, rate, Window::Hann);
    let a = &s.amps;
    let Some(k) = (1..a.len().saturating_sub(1)).max_by(|&i, &j| a[i].total_cmp(&a[j])) else {
        return f64::NAN;
    };
    let (l, c, r) = (a[k - 1], a[k], a[k + 1]);
    let den = l - 2.0 * c + r;
    let shift = if den != 0.0 { 0.5 * (l - r) / den } else { 0.0 };
    (k as f64 + shift) * s.resolution
}

/// One run and its measures.
fn one(
    model: &Path,
    key: &RunKey,
    plan: &Plan,
    sim: &SimOptions,
    (cache, compiled): (
        &crate::mesh_stiffness::StiffnessCache,
        &crate::compile::CompileCache,
    ),
) -> Result<RunMetrics, RegressError> {
    let load = LoadOptions {
        sets: key
            .sets
            .iter()
            .map(|(k, v)| (k.clone(), format!("{v}")))
            .chain(key.run.set.iter().map(|(k, v)| (k.clone(), v.clone())))
            .collect(),
        case: key.case.clone(),
    };
    let run = crate::pipeline::prepare_with(model, &load, cache)
        .and_then(|p| {
            let limit = crate::pipeline::DEFAULT_SIZE_LIMIT;
            crate::pipeline::execute_cached(p, sim, limit, None, compiled, |_| {})
        })
        .map_err(|e| RegressError::Model(e.to_string()))?;
    let bad = |e: String| RegressError::Model(format!("error: {e}\n"));
    let values = plan
        .measures
        .iter()
        .map(|m| Ok((m.label(), measure(&run, m, sim.rate).map_err(bad)?)))
        .collect::<Result<Vec<_>, RegressError>>()?;
    let series = plan
        .keep
        .iter()
        .map(|s| Ok((s.clone(), signal(&run, s).map_err(bad)?)))
        .collect::<Result<Vec<_>, RegressError>>()?;
    let r = &run.result;
    Ok(RunMetrics {
        key: key.clone(),
        t_end: sim.t_end,
        rate: sim.rate,
        error: r.error.as_ref().map(|e| e.to_string()),
        wall_time: r.stats.wall_time,
        steps: r.stats.solver.steps.max(0) as usize,
        contact_events: r.stats.contact_events,
        chatter_releases: r.stats.chatter_releases,
        values,
        series,
    })
}

/// Every response comparison of the reference's run bindings.
pub(crate) fn response_checks(
    model: &Path,
    reference: &Reference,
    runs: &[RunMetrics],
) -> Result<Vec<Check>, RegressError> {
    let mut out = Vec::new();
    for v in &reference.values {
        for b in v.binds.iter().filter(|b| is_run_bind(b)) {
            for row in v.data_rows() {
                if b.indicator.as_deref() == Some("impulse_times") {
                    out.extend(impulses(model, reference, v, b, &row, runs)?);
                    continue;
                }
                let nums: Vec<f64> = row.numbers.iter().map(|p| p.value).collect();
                let key = &bind_keys(b, &row)[0];
                let got = match (bind_measure(b, &nums), find(runs, key)) {
                    (Some(m), Some(r)) => r.value(&m.label()),
                    _ => f64::NAN,
                };
                out.push(super::judge(reference, v, b, &row, got, Some(key))?);
            }
        }
    }
    Ok(out)
}

/// Impulse times: the binding's signal at `at` less the same signal at `baseline` (the
/// part the change of parameters causes) is largest once between the starts of
/// consecutive drop windows of the meshes matching `mesh`; each reference number is one
/// such slot, in order.
fn impulses(
    model: &Path,
    reference: &Reference,
    v: &RefValue,
    b: &Bind,
    row: &Row,
    runs: &[RunMetrics],
) -> Result<Vec<Check>, RegressError> {
    let keys = bind_keys(b, row);
    let expr = fill(b.signal.as_deref().unwrap_or_default(), &[]);
    let windows: Vec<DropWindow> = match &b.mesh {
        Some(pattern) => drop_windows(model, pattern, &keys[0], &keys[1])?,
        None => Vec::new(),
    };
    let detected: Vec<f64> = match (find(runs, &keys[0]), find(runs, &keys[1])) {
        (Some(c), Some(h)) => match (c.signal(&expr), h.signal(&expr)) {
            (Some(x), Some(x0)) if x.len() == x0.len() => {
                let diff: Vec<f64> = x.iter().zip(x0).map(|(a, b)| a - b).collect();
                slots(&diff, &windows, c.rate, c.t_end)
            }
            _ => Vec::new(),
        },
        _ => Vec::new(),
    };
    row.numbers
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let one = Row {
                case: row.case.clone(),
                numbers: vec![*p],
            };
            let mut bind = b.clone();
            bind.quantity = fill(&b.quantity, &[(i + 1) as f64]);
            let got = detected.get(i).copied().unwrap_or(f64::NAN);
            super::judge(reference, v, &bind, &one, got, Some(&keys[0]))
        })
        .collect()
}

/// The time of the largest |diff| in each slot from one window's start to the next's.
fn slots(diff: &[f64], windows: &[DropWindow], rate: f64, t_end: f64) -> Vec<f64> {
    windows
        .iter()
        .enumerate()
        .filter_map(|(i, w)| {
            let end = windows.get(i + 1).map_or(t_end, |n| n.start);
            let lo = (w.start * rate).round() as usize;
            let hi = ((end * rate).round() as usize).min(diff.len());
            (lo < hi).then(|| {
                let k = (lo..hi)
                    .max_by(|&a, &b| diff[a].abs().total_cmp(&diff[b].abs()))
                    .unwrap_or(lo);
                k as f64 / rate
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::RunSettings;

    #[test]
    fn command_line_wins_over_the_model_and_the_quick_span() {
        let reference = Reference::default();
        let model = SimulationDefaults {
            t_end: Some(0.5),
            rtol: Some(1e-5),
            ..Default::default()
        };
        let mut opts = RegressOptions::default();
        let s = sim_options(&model, &reference, &opts).unwrap();
        assert_eq!((s.t_end, s.rtol), (0.5, 1e-5));
        opts.quick = true;
        let s = sim_options(&model, &reference, &opts).unwrap();
        assert_eq!(s.t_end, opts.quick_t_end);
        opts.settings = RunSettings {
            t_end: Some(0.2),
            rtol: Some(1e-7),
            ..Default::default()
        };
        let s = sim_options(&model, &reference, &opts).unwrap();
        assert_eq!((s.t_end, s.rtol), (0.2, 1e-7));
        opts.settings.rtol = Some(0.5);
        assert!(sim_options(&model, &reference, &opts).is_err());
    }
}
