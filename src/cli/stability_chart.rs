//! `gearc stability --param ...`: a stability chart, the Floquet analysis at every point
//! of a one- or two-parameter grid (the sweep's grid syntax), in parallel, written as
//! `stability.csv`, `stability.json` and a plot where the instability tongues show.

use super::quantity;
use crate::lang::LoadOptions;
use crate::linear::floquet::floquet;
use crate::linear::{linearise, prepare};
use crate::sweep::{grid, parse_axis, Axis, RunSpec};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::path::Path;

/// Largest number of grid points a chart runs (each point is a Floquet analysis).
pub const MAX_POINTS: usize = 10_000;

/// The Floquet result at one grid point, or why there is none.
#[derive(Clone, Debug)]
pub struct ChartPoint {
    /// The point's parameter values, in axis order.
    pub sets: Vec<(String, String)>,
    /// Largest non-rigid exponent, 1/s.
    pub max_exponent_per_s: f64,
    /// Its resolution, 1/s.
    pub tolerance_per_s: f64,
    /// "stable", "neutral" or "unstable".
    pub verdict: String,
    /// The excitation period, s.
    pub period_s: f64,
    /// The fastest-growing solution's dominant frequency, Hz.
    pub dominant_frequency_hz: f64,
    /// Why the analysis failed at this point (then the numbers are NaN).
    pub error: Option<String>,
}

/// Parses the `--param` axes of a chart (one or two, each a sweep axis).
pub fn chart_axes(params: &[String]) -> Result<Vec<Axis>, String> {
    let axes = params
        .iter()
        .map(|p| quantity::param_axis(p).and_then(|p| parse_axis(&p).map_err(|e| e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    if axes.len() > 2 {
        return Err(format!(
            "a stability chart has one or two --param axes, got {}",
            axes.len()
        ));
    }
    let points: usize = axes.iter().map(|a| a.values.len()).product();
    if points > MAX_POINTS {
        return Err(format!(
            "the chart has {points} points; at most {MAX_POINTS} are run (each is a Floquet analysis)"
        ));
    }
    Ok(axes)
}

fn analyse_point(model: &Path, base: &LoadOptions, spec: &RunSpec) -> ChartPoint {
    let mut opts = base.clone();
    opts.sets.extend(spec.sets.iter().cloned());
    let failed = |e: String| ChartPoint {
        sets: spec.sets.clone(),
        max_exponent_per_s: f64::NAN,
        tolerance_per_s: f64::NAN,
        verdict: "failed".into(),
        period_s: f64::NAN,
        dominant_frequency_hz: f64::NAN,
        error: Some(e.trim().replace('\n', " ")),
    };
    let lm = match prepare(model, &opts) {
        Ok(m) => m,
        Err(e) => return failed(e.to_string()),
    };
    let Some(period) = lm.period.clone() else {
        return failed("no mesh stiffness varies in time at this point".into());
    };
    let lin = match linearise(&lm.compiled) {
        Ok(l) => l,
        Err(e) => return failed(e),
    };
    match floquet(&lm.compiled, &lin, &period, &lm.breakpoints) {
        Ok(f) => ChartPoint {
            sets: spec.sets.clone(),
            max_exponent_per_s: f.max_exponent_per_s,
            tolerance_per_s: f.tolerance_per_s,
            verdict: f.verdict().into(),
            period_s: f.period.seconds,
            dominant_frequency_hz: f.dominant_frequency_hz,
            error: None,
        },
        Err(e) => failed(e),
    }
}

/// Runs the Floquet analysis at every point of the grid, on `jobs` threads, with a
/// progress bar on a terminal; a point that fails is recorded with its error, never
/// losing the others.
pub fn run_chart(
    model: &Path,
    base: &LoadOptions,
    axes: &[Axis],
    jobs: usize,
    quiet: bool,
) -> Result<Vec<ChartPoint>, String> {
    let specs = grid(std::slice::from_ref(&base.case), axes);
    let pb = if quiet || !std::io::stderr().is_terminal() {
        None
    } else {
        let pb =
            ProgressBar::with_draw_target(Some(specs.len() as u64), ProgressDrawTarget::stderr());
        pb.set_style(
            ProgressStyle::with_template("stability [{bar:40}] {pos}/{len} points, eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(pb)
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| format!("cannot start {jobs} worker threads: {e}"))?;
    let points = pool.install(|| {
        specs
            .par_iter()
            .map(|s| {
                let p = analyse_point(model, base, s);
                if let Some(pb) = &pb {
                    pb.inc(1);
                }
                p
            })
            .collect()
    });
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    Ok(points)
}

/// The chart as JSON: the axes and one object per point.
pub fn chart_json(axes: &[Axis], points: &[ChartPoint]) -> Value {
    let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    json!({
        "axes": axes.iter().map(|a| json!({"name": a.name, "values": a.values})).collect::<Vec<_>>(),
        "points": points.iter().map(|p| json!({
            "parameters": p.sets.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "period_s": finite(p.period_s),
            "max_exponent_per_s": finite(p.max_exponent_per_s),
            "tolerance_per_s": finite(p.tolerance_per_s),
            "stable": p.error.is_none() && p.verdict != "unstable",
            "verdict": p.verdict,
            "dominant_frequency_hz": finite(p.dominant_frequency_hz),
            "error": p.error,
        })).collect::<Vec<_>>(),
    })
}

/// The leading number of a grid value (`1200 rpm` -> 1200), for plotting.
fn number(v: &str) -> f64 {
    v.split_whitespace()
        .next()
        .and_then(|n| {
            let end = n
                .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
                .unwrap_or(n.len());
            n[..end].parse().ok()
        })
        .unwrap_or(f64::NAN)
}

/// The unit written after a grid value (`1200 rpm` -> `rpm`), or "" for SI numbers.
fn unit_of(v: &str) -> String {
    let t = v.trim();
    let start = t
        .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
        .or_else(|| t.find(' '));
    start.map(|i| t[i..].trim().to_string()).unwrap_or_default()
}

fn axis_label(a: &Axis) -> String {
    match a.values.first().map(|v| unit_of(v)) {
        Some(u) if !u.is_empty() => format!("{} [{u}]", a.name),
        _ => a.name.clone(),
    }
}

/// Writes `stability.csv`, `stability.json` and the plot (`stability_chart` for two
/// axes, `stability_trend` for one) into `dir`.
pub fn write_chart(
    dir: &Path,
    model_name: &str,
    axes: &[Axis],
    points: &[ChartPoint],
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut w = csv::Writer::from_path(dir.join("stability.csv"))
        .map_err(|e| format!("cannot write stability.csv: {e}"))?;
    let mut header: Vec<String> = axes.iter().map(|a| a.name.clone()).collect();
    header.extend(
        [
            "period_s",
            "max_exponent_per_s",
            "tolerance_per_s",
            "verdict",
            "dominant_frequency_hz",
            "error",
        ]
        .map(String::from),
    );
    let csv_err = |e: csv::Error| format!("cannot write stability.csv: {e}");
    w.write_record(&header).map_err(csv_err)?;
    for p in points {
        let mut row: Vec<String> = p.sets.iter().map(|s| s.1.clone()).collect();
        row.extend([
            format!("{:e}", p.period_s),
            format!("{:e}", p.max_exponent_per_s),
            format!("{:e}", p.tolerance_per_s),
            p.verdict.clone(),
            format!("{:e}", p.dominant_frequency_hz),
            p.error.clone().unwrap_or_default(),
        ]);
        w.write_record(&row).map_err(csv_err)?;
    }
    w.flush()
        .map_err(|e| format!("cannot write stability.csv: {e}"))?;
    let text = serde_json::to_string_pretty(&chart_json(axes, points))
        .map_err(|e| format!("cannot encode stability.json: {e}"))?;
    std::fs::write(dir.join("stability.json"), text + "\n")
        .map_err(|e| format!("cannot write stability.json: {e}"))?;
    let tolerance = points
        .iter()
        .map(|p| p.tolerance_per_s)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let title = format!("Stability chart of {model_name}: largest Floquet exponent");
    match axes {
        [x] => {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .map(|p| (number(&p.sets[0].1), p.max_exponent_per_s))
                .collect();
            crate::plot::plot_trends(
                &dir.join("stability_trend"),
                &title,
                &axis_label(x),
                &[("max exponent", pts)],
                "Largest exponent [1/s]",
            )
            .map_err(|e| format!("stability plot: {e}"))?;
        }
        [x, y] => {
            let xs: Vec<f64> = x.values.iter().map(|v| number(v)).collect();
            let ys: Vec<f64> = y.values.iter().map(|v| number(v)).collect();
            // grid() orders the first axis outermost.
            let values: Vec<Vec<f64>> = points
                .chunks(ys.len())
                .map(|row| row.iter().map(|p| p.max_exponent_per_s).collect())
                .collect();
            crate::plot::plot_stability_map(
                &dir.join("stability_chart"),
                &crate::plot::StabilityMap {
                    title: &title,
                    x: (&axis_label(x), &xs),
                    y: (&axis_label(y), &ys),
                    values: &values,
                    tolerance,
                },
            )
            .map_err(|e| format!("stability plot: {e}"))?;
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_split_into_number_and_unit() {
        assert_eq!(number("1200 rpm"), 1200.0);
        assert_eq!(number("1.5e3"), 1500.0);
        assert_eq!(number("2rpm"), 2.0);
        assert_eq!(unit_of("1200 rpm"), "rpm");
        assert_eq!(unit_of("1.5e3"), "");
        assert!(number("abc").is_nan());
    }

    #[test]
    fn charts_have_one_or_two_axes_within_the_point_limit() {
        assert_eq!(chart_axes(&["a=1,2".into()]).unwrap().len(), 1);
        assert!(chart_axes(&["a=1".into(), "b=1".into(), "c=1".into()]).is_err());
        let e = chart_axes(&["a=0:1:200".into(), "b=0:1:200".into()]).unwrap_err();
        assert!(e.contains("at most"), "{e}");
    }
}
