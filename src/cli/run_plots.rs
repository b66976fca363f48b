//! The figures of one run (`gearc simulate`): each output against time and its spectrum,
//! titled with the model, the case (with its description) and the parameters set on the
//! command line, the spectrum marking every stage's mesh lines and sidebands.

use super::quantity;
use crate::analysis::OutputSummary;
use crate::plot::{SpectrumMarks, SpectrumScale};
use clap::Args;
use std::path::Path;

/// How many harmonics of each stage's mesh frequency a spectrum marks.
const MARKED_HARMONICS: usize = 6;

/// Plot options of `gearc simulate`.
#[derive(Args, Debug, Clone, Default)]
pub struct PlotArgs {
    /// Time window of the time plots, `START:END` (e.g. `0.1s:0.12s`); default: the
    /// whole record. The spectra always use the whole record.
    #[arg(long, value_name = "START:END")]
    plot_window: Option<String>,
    /// Amplitude axis of the spectrum plots: linear, or dB re the largest line.
    #[arg(long, value_enum, default_value = "linear")]
    spectrum_scale: SpectrumScale,
}

/// The resolved plot options.
#[derive(Clone, Debug)]
pub struct PlotOptions {
    /// The time window of the time plots, seconds.
    pub window: Option<(f64, f64)>,
    /// The spectrum plots' amplitude axis.
    pub scale: SpectrumScale,
    /// What the titles say after the output's name: model, case, parameters set.
    pub context: String,
}

impl PlotArgs {
    /// The options, with `context` for the titles; a message for a malformed window.
    pub fn resolve(&self, context: String) -> Result<PlotOptions, String> {
        let window = match self.plot_window.as_deref() {
            None => None,
            Some(spec) => {
                let (a, b) = spec.split_once(':').ok_or_else(|| {
                    format!("--plot-window expects START:END (e.g. 0.1s:0.12s), got `{spec}`")
                })?;
                let (a, b) = (quantity::time(a.trim())?, quantity::time(b.trim())?);
                if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
                    return Err(format!(
                        "--plot-window {spec}: the end must be after the start, both at or after 0 s"
                    ));
                }
                Some((a, b))
            }
        };
        Ok(PlotOptions {
            window,
            scale: self.spectrum_scale,
            context,
        })
    }
}

/// The titles' context: `model, case 1 (no clearance), crack = 0.5`.
pub fn title_context(model: &str, case_label: Option<&str>, sets: &[String]) -> String {
    let mut parts = vec![model.to_string()];
    if let Some(c) = case_label {
        parts.push(format!("case {c}"));
    }
    parts.extend(sets.iter().map(|s| match s.split_once('=') {
        Some((k, v)) => format!("{} = {}", k.trim(), v.trim()),
        None => s.clone(),
    }));
    parts.join(", ")
}

/// A file-name stem for an output name: letters, digits, `-` and `_` kept, every run of
/// other characters one `_`, none at the ends (`planet[1].x` -> `planet_1_x`).
pub fn file_stem(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
            if c == '_' && out.ends_with('_') {
                continue;
            }
            out.push(c);
        } else if !out.is_empty() && !out.ends_with('_') {
            out.push('_');
        }
    }
    let trimmed = out.trim_end_matches('_');
    if trimmed.is_empty() {
        "output".to_string()
    } else {
        trimmed.to_string()
    }
}

/// Writes `plots/<stem>_time`, `_spectrum` and (when the record holds a revolution of
/// its first stage's frame) `_tsa`, PNG and SVG, for one output `x` sampled at `t`.
pub fn plot_output(
    plots: &Path,
    (name, unit): &(String, String),
    t: &[f64],
    x: &[f64],
    s: &OutputSummary,
    rate: f64,
    opts: &PlotOptions,
) -> Result<(), String> {
    let stem = file_stem(name);
    let (tw, range) = windowed_time(t, opts.window);
    let window_note = opts
        .window
        .map(|(a, b)| format!(", {a} s to {b} s"))
        .unwrap_or_default();
    crate::plot::plot_time_series(
        &plots.join(format!("{stem}_time")),
        &format!("{name}: {}{window_note}", opts.context),
        tw,
        &[(name.as_str(), unit.as_str(), &x[range])],
    )
    .map_err(|e| format!("plot of {name}: {e}"))?;
    spectrum_plot(
        &plots.join(format!("{stem}_spectrum")),
        x,
        unit,
        s,
        rate,
        opts,
    )
    .map_err(|e| format!("spectrum plot of {name}: {e}"))?;
    tsa_plot(&plots.join(format!("{stem}_tsa")), x, unit, s, rate, opts)
        .map_err(|e| format!("TSA plot of {name}: {e}"))
}

/// The time-synchronous average of one output over its first stage's frame revolutions,
/// with its residual and difference signals (`signal::condition`), against the fraction
/// of a revolution; nothing when the record holds no whole revolution.
fn tsa_plot(
    stem: &Path,
    x: &[f64],
    unit: &str,
    s: &OutputSummary,
    rate: f64,
    opts: &PlotOptions,
) -> Result<(), crate::plot::PlotError> {
    use crate::signal::condition::{difference, residual, tsa};
    let Some(g) = s.stages.first().map(|st| st.condition) else {
        return Ok(());
    };
    if g.revolutions == 0 || g.mesh_order == 0 {
        return Ok(());
    }
    let points = (rate / g.revolution_frequency).floor() as usize;
    let (avg, revolutions) = tsa(x, rate, g.revolution_frequency, points);
    if revolutions == 0 {
        return Ok(());
    }
    let (r, d) = (residual(&avg, g.mesh_order), difference(&avg, g.mesh_order));
    let turn: Vec<f64> = (0..avg.len())
        .map(|k| k as f64 / avg.len() as f64)
        .collect();
    let labels = [
        format!("TSA [{unit}]"),
        format!("residual [{unit}]"),
        format!("difference [{unit}]"),
    ];
    let series: [(&str, &[f64]); 3] = [("TSA", &avg), ("residual", &r), ("difference", &d)];
    let panels: Vec<crate::plot::TablePanel> = labels
        .iter()
        .zip(series.chunks(1))
        .map(|(label, lines)| crate::plot::TablePanel {
            y_label: label,
            lines,
            spans: &[],
        })
        .collect();
    crate::plot::plot_tables(
        stem,
        &format!(
            "{}, {}: TSA of {revolutions} rev. at {:.4} Hz; FM4 {:.3}, NA4 {:.3}",
            s.name, opts.context, g.revolution_frequency, g.fm4, g.na4
        ),
        &turn,
        "Fraction of a revolution of the mesh's frame",
        &panels,
    )
    .map(|_| ())
}

/// The samples of `t` inside `window` (all of them without one) and their index range.
fn windowed_time(t: &[f64], window: Option<(f64, f64)>) -> (&[f64], std::ops::Range<usize>) {
    let Some((a, b)) = window else {
        return (t, 0..t.len());
    };
    let start = t.partition_point(|&v| v < a);
    let end = t.partition_point(|&v| v <= b).max(start);
    (&t[start..end], start..end)
}

/// The Hann spectrum of one output with each stage's harmonics labelled (`fm`, `2fm`;
/// `fm1`, `fm2` when the train has more than one stage) and its sidebands dotted.
fn spectrum_plot(
    stem: &Path,
    x: &[f64],
    unit: &str,
    s: &OutputSummary,
    rate: f64,
    opts: &PlotOptions,
) -> Result<(), crate::plot::PlotError> {
    let (f, a) = crate::signal::spectrum(x, rate, crate::signal::Window::Hann);
    let several = s.stages.len() > 1;
    let labels: Vec<(f64, String)> = s
        .stages
        .iter()
        .enumerate()
        .flat_map(|(i, st)| {
            let tag = if several {
                format!("{}", i + 1)
            } else {
                String::new()
            };
            st.harmonics.iter().take(MARKED_HARMONICS).map(move |l| {
                let k = if l.harmonic == 1 {
                    String::new()
                } else {
                    l.harmonic.to_string()
                };
                (l.frequency, format!("{k}fm{tag}"))
            })
        })
        .collect();
    let lines: Vec<(f64, &str)> = labels.iter().map(|(f, l)| (*f, l.as_str())).collect();
    let sidebands: Vec<f64> = s
        .stages
        .iter()
        .flat_map(|st| st.sidebands.iter().map(|b| b.frequency))
        .collect();
    let f_max = s
        .stages
        .iter()
        .map(|st| (MARKED_HARMONICS as f64 + 0.5) * st.frequency)
        .fold(f64::NAN, f64::max);
    crate::plot::plot_spectrum(
        stem,
        &format!("{}: amplitude spectrum, {}", s.name, opts.context),
        &f,
        &a,
        &SpectrumMarks {
            unit,
            window: "Hann",
            scale: opts.scale,
            f_max,
            lines: &lines,
            sidebands: &sidebands,
        },
    )
    .map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_stems_have_no_double_underscores() {
        assert_eq!(file_stem("planet[1].x"), "planet_1_x");
        assert_eq!(file_stem("k__sp"), "k_sp");
        assert_eq!(file_stem("a b"), "a_b");
        assert_eq!(file_stem("[]"), "output");
        assert_eq!(file_stem("x_signal"), "x_signal");
    }

    #[test]
    fn windows_parse_and_select_their_samples() {
        let o = PlotArgs {
            plot_window: Some("0.1s:200ms".into()),
            ..Default::default()
        }
        .resolve(String::new())
        .unwrap();
        assert_eq!(o.window, Some((0.1, 0.2)));
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        let (w, r) = windowed_time(&t, o.window);
        assert_eq!((w.len(), r.start), (101, 100));
        for bad in ["0.2s:0.1s", "0.1s", "-1s:1s"] {
            let a = PlotArgs {
                plot_window: Some(bad.into()),
                ..Default::default()
            };
            assert!(a.resolve(String::new()).is_err(), "{bad}");
        }
    }

    #[test]
    fn titles_name_the_model_case_and_settings() {
        let c = title_context(
            "uofa",
            Some("2 (planet bearings)"),
            &["crack=0.5".to_string()],
        );
        assert_eq!(c, "uofa, case 2 (planet bearings), crack = 0.5");
    }
}
