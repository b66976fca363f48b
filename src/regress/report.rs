//! The regression's text table and its markdown report with plots.

use super::reference::RunSelector;
use super::runs::{find, selector_keys, RunMetrics};
use super::{Check, RegressError, Regression, Status, Tolerance, Val};
use crate::plot::{
    plot_spectrum, plot_time_series, plot_trends_with_reference, ReferenceLine, SpectrumMarks,
    SpectrumScale,
};
use crate::signal::{Spectrum, Window};
use std::fmt::Write as _;
use std::path::Path;

/// Upper end of the plotted spectra, in multiples of the report mesh's frequency.
const SPECTRUM_HARMONICS: f64 = 35.0;
/// How many misses the summary lists.
const WORST: usize = 12;

/// A number for tables: 4 significant digits, scientific outside [1e-3, 1e5).
pub(crate) fn num(v: f64) -> String {
    if v.is_nan() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.3e}");
        match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

fn val(v: &Val) -> String {
    match v {
        Val::Num(x) => num(*x),
        Val::Text(t) => t.clone(),
    }
}

fn rel(c: &Check) -> String {
    let r = c.relative_difference();
    if r.is_nan() {
        match (&c.published, &c.gearc) {
            (Val::Num(t), Val::Num(g)) if g.is_finite() => format!("Δ {}", num(g - t)),
            _ => "—".into(),
        }
    } else {
        format!("{:+.1} %", 100.0 * r)
    }
}

/// Parameter values, readably (`crack = 0.5`).
fn sets(s: &[(String, f64)]) -> String {
    s.iter()
        .map(|(k, v)| format!("{k} = {}", num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn cells(c: &Check) -> [String; 8] {
    [
        c.quantity.clone(),
        c.case.clone().unwrap_or_default(),
        sets(&c.sets),
        val(&c.published),
        val(&c.gearc),
        rel(c),
        c.tolerance.describe(),
        c.status.label().to_string(),
    ]
}

/// How far a numeric miss is, for ranking: |ln(gearc / thesis)|, or the absolute
/// difference over the tolerance for absolute tolerances.
fn miss_size(c: &Check) -> f64 {
    match (&c.published, &c.gearc, c.tolerance) {
        (Val::Num(t), Val::Num(g), Tolerance::Absolute(a) | Tolerance::Printed(a)) => {
            (g - t).abs() / a.max(1e-300)
        }
        (Val::Num(t), Val::Num(g), _) if *t != 0.0 && g / t > 0.0 => (g / t).ln().abs(),
        _ => f64::INFINITY,
    }
}

fn failures(r: &Regression) -> Vec<&Check> {
    let mut f: Vec<&Check> = r
        .checks
        .iter()
        .filter(|c| c.status == Status::Fail)
        .collect();
    f.sort_by(|a, b| {
        let rank = |c: &Check| matches!(c.tolerance, Tolerance::Relative(_));
        rank(b)
            .cmp(&rank(a))
            .then(miss_size(b).total_cmp(&miss_size(a)))
    });
    f
}

fn counts_line(r: &Regression) -> String {
    let c = r.counts();
    format!(
        "{} pass, {} fail, {} known (documented by the source), {} calibration, {} info",
        c.pass, c.fail, c.known, c.calibration, c.info
    )
}

/// Pads columns to their widest cell.
fn aligned(header: &[&str], rows: &[Vec<String>]) -> String {
    let n = header.len();
    let mut w: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate().take(n) {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let line = |cells: Vec<String>| {
        let mut s = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = w[i].saturating_sub(c.chars().count());
            s.push_str(c);
            if i + 1 < cells.len() {
                s.push_str(&" ".repeat(pad + 2));
            }
        }
        s.trim_end().to_string()
    };
    let mut out = line(header.iter().map(|h| h.to_string()).collect());
    out.push('\n');
    out.push_str(&line(w.iter().map(|n| "-".repeat(*n)).collect()));
    out.push('\n');
    for r in rows {
        out.push_str(&line(r.clone()));
        out.push('\n');
    }
    out
}

/// The check table's columns; the published value's column is named by the reference
/// file (`[report] source_label`, e.g. "thesis").
fn header(r: &Regression) -> [&str; 9] {
    [
        "id",
        "quantity",
        "case",
        "parameters",
        r.reference.report.source_label.as_str(),
        "gearc",
        "rel diff",
        "tolerance",
        "status",
    ]
}

/// The plain-text report.
pub(crate) fn text(r: &Regression) -> String {
    let mut out = String::new();
    let rows: Vec<Vec<String>> = r
        .checks
        .iter()
        .map(|c| {
            let mut row = vec![c.id.clone()];
            row.extend(cells(c));
            row
        })
        .collect();
    out.push_str(&aligned(&header(r), &rows));
    out.push_str("\nConclusions\n");
    for c in &r.conclusions {
        let _ = writeln!(out, "[{}] {}: {}", c.status.label(), c.id, c.text);
        if let Status::Info(why) = &c.status {
            let _ = writeln!(out, "    {why}");
        }
        for rel in &c.relations {
            let mark = if rel.holds { "ok  " } else { "FAIL" };
            let _ = writeln!(
                out,
                "    {mark} {} = {} {} {}",
                rel.expr,
                num(rel.value),
                rel.op,
                num(rel.limit)
            );
        }
    }
    let unhandled: Vec<&str> = r
        .accounting
        .iter()
        .filter(|a| !a.handled)
        .map(|a| a.id.as_str())
        .collect();
    if !unhandled.is_empty() {
        let _ = writeln!(
            out,
            "\nFAIL: reference entries no check handles: {}",
            unhandled.join(", ")
        );
    }
    for run in r.runs.iter().filter(|x| x.error.is_some()) {
        let _ = writeln!(
            out,
            "FAIL: run case {} {}: {}",
            run.key.case.as_deref().unwrap_or("(default)"),
            run.key.describe_sets(),
            run.error.as_deref().unwrap_or_default()
        );
    }
    if r.quick {
        out.push_str(
            "\nQuick runs (not compared: short records have none of the reference's indicators)\n",
        );
        out.push_str(&quick_runs_table(r, false));
    }
    let _ = writeln!(out, "\n{}", counts_line(r));
    out
}

fn quick_runs_table(r: &Regression, markdown: bool) -> String {
    let mut header = vec!["case".to_string(), "parameters".to_string()];
    let names: Vec<&str> = r
        .runs
        .first()
        .map(|x| x.values.iter().map(|v| v.0.as_str()).collect())
        .unwrap_or_default();
    header.extend(names.iter().map(|n| n.to_string()));
    let rows: Vec<Vec<String>> = r
        .runs
        .iter()
        .map(|x| {
            let mut row = vec![
                x.key.case.clone().unwrap_or_default(),
                x.key.describe_sets(),
            ];
            row.extend(x.values.iter().map(|v| num(v.1)));
            row
        })
        .collect();
    if markdown {
        md_table(
            &header.iter().map(String::as_str).collect::<Vec<_>>(),
            &rows,
        )
    } else {
        aligned(
            &header.iter().map(String::as_str).collect::<Vec<_>>(),
            &rows,
        )
    }
}

fn md_escape(s: &str) -> String {
    s.replace('|', "\\|")
}

fn md_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        " --- |".repeat(header.len())
    );
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| md_escape(c)).collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
    out
}

/// Writes the markdown report, its plots and the runs table (`runs.csv`) in a folder
/// named after the report.
pub(crate) fn write_markdown(
    r: &Regression,
    path: &Path,
    command: &str,
) -> Result<(), RegressError> {
    let err = |e: String| RegressError::Report(e);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "report".into());
    let parent = path.parent().unwrap_or(Path::new(""));
    let plot_dir = parent.join(&stem);
    std::fs::create_dir_all(&plot_dir)
        .map_err(|e| err(format!("cannot create {}: {e}", plot_dir.display())))?;
    let figures = plots(r, &plot_dir).map_err(|e| err(e.to_string()))?;
    let csv = plot_dir.join("runs.csv");
    std::fs::write(&csv, runs_csv(r))
        .map_err(|e| err(format!("cannot write {}: {e}", csv.display())))?;
    let mut md = String::new();
    md_header(&mut md, r, command);
    md_headline(&mut md, r);
    md_conventions(&mut md, r);
    md_misses(&mut md, r);
    md_checks(&mut md, r);
    md_conclusions(&mut md, r);
    md_accounting(&mut md, r);
    md_runs(&mut md, r, &stem);
    if !figures.is_empty() {
        md.push_str("\n## Plots\n\nEach figure is also written as SVG beside the PNG.\n\n");
        for (title, file) in &figures {
            let _ = writeln!(md, "### {title}\n\n![{title}]({stem}/{file})\n");
        }
    }
    std::fs::write(path, md).map_err(|e| err(format!("cannot write {}: {e}", path.display())))
}

/// Title, provenance, run settings, result line, statuses, tolerance tiers, conventions.
fn md_header(md: &mut String, r: &Regression, command: &str) {
    let title = r
        .reference
        .report
        .title
        .as_deref()
        .unwrap_or("Regression report");
    let _ = writeln!(md, "# {title}\n");
    let _ = writeln!(
        md,
        "Generated by `{command}` (do not edit by hand: run it again). Model `{}`; every \
         number of the reference file is compared with gearc's, or the report says why not.\n",
        r.model
    );
    let s = &r.sim;
    let _ = writeln!(
        md,
        "Runs: {} ({}), each {} s at {} Hz output unless a binding overrides it, rtol {}, \
         atol {}, initial state {:?}, analytic Jacobian {}.{}\n",
        r.runs.len(),
        if r.quick {
            "quick subset"
        } else {
            "every run the bindings and conclusions name"
        },
        num(s.t_end),
        num(s.rate),
        num(s.rtol),
        num(s.atol),
        s.init,
        s.analytic_jacobian,
        if r.quick {
            " With --quick the response values are not compared."
        } else {
            ""
        }
    );
    let _ = writeln!(md, "**Result: {}.**\n", counts_line(r));
    let _ = writeln!(
        md,
        "Statuses: `pass` within tolerance; `FAIL` outside it; `known` outside it for a reason \
         the source itself documents (the reason is given; each such reason has a bound beyond \
         which the check fails); `calibration` the number the model was calibrated to (not \
         evidence); `info` reported, not judged (reason given). The command exits non-zero on \
         any `FAIL`.\n"
    );
}

/// Tolerance tiers, conventions and the reference's own sections.
fn md_conventions(md: &mut String, r: &Regression) {
    md.push_str("## Tolerances\n\n");
    let tiers: Vec<Vec<String>> = r
        .reference
        .tolerances
        .iter()
        .map(|t| {
            let bound = if t.printed {
                "half a unit of the last printed digit".to_string()
            } else if let Some(x) = t.relative {
                format!("{} %", num(100.0 * x))
            } else if let Some(x) = t.absolute {
                num(x)
            } else {
                "relations".to_string()
            };
            vec![t.what.clone(), bound, t.reason.clone()]
        })
        .collect();
    md.push_str(&md_table(&["quantity", "tolerance", "why"], &tiers));
    let rs = &r.reference.report;
    if let Some(c) = &rs.line_convention {
        let _ = writeln!(md, "\n## Which spectrum line\n\n{c}\n");
    }
    if let Some(o) = &rs.open_parameters {
        let _ = writeln!(md, "## Why response values can miss\n\n{o}\n");
    }
    for (title, text) in &rs.sections {
        let _ = writeln!(md, "## {title}\n\n{}\n", text.trim());
    }
}

/// Whether a check compares a by-case response value (the headline table).
fn is_headline(r: &Regression, c: &Check) -> bool {
    c.id != "cases"
        && r.reference
            .value(&c.id)
            .is_some_and(|v| v.kind == "result" && !v.by_case.is_empty())
}

/// Every by-case value against gearc's, with the count within tolerance and each miss's
/// explanation.
fn md_headline(md: &mut String, r: &Regression) {
    let rows: Vec<&Check> = r.checks.iter().filter(|c| is_headline(r, c)).collect();
    if rows.is_empty() {
        return;
    }
    let within = rows.iter().filter(|c| c.status == Status::Pass).count();
    let mut cases: Vec<String> = rows.iter().filter_map(|c| c.case.clone()).collect();
    cases.sort_by(|a, b| super::case_order(a, b));
    cases.dedup();
    let by_case: Vec<String> = cases
        .iter()
        .map(|case| {
            let mine: Vec<&&Check> = rows
                .iter()
                .filter(|c| c.case.as_ref() == Some(case))
                .collect();
            let n = mine.iter().filter(|c| c.status == Status::Pass).count();
            format!("case {case}: {n} of {}", mine.len())
        })
        .collect();
    let _ = writeln!(
        md,
        "## Headline: every by-case value\n\n{within} of {} within tolerance ({}).\n",
        rows.len(),
        by_case.join("; ")
    );
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|c| {
            let mut row = vec![c.id.clone()];
            row.extend(cells(c));
            row
        })
        .collect();
    md.push_str(&md_table(&header(r), &table));
    let mut ids: Vec<&str> = Vec::new();
    for c in rows.iter().filter(|c| c.status != Status::Pass) {
        if !ids.contains(&c.id.as_str()) {
            ids.push(&c.id);
        }
    }
    if !ids.is_empty() {
        md.push_str("\nThe misses, by entry:\n\n");
        for id in ids {
            let why = r
                .reference
                .value(id)
                .and_then(|v| v.why.clone())
                .unwrap_or_else(|| "no explanation in the reference file".into());
            let _ = writeln!(md, "- `{id}`: {why}");
        }
    }
    md.push('\n');
}

/// The largest failures.
fn md_misses(md: &mut String, r: &Regression) {
    let fails = failures(r);
    if fails.is_empty() {
        return;
    }
    let _ = writeln!(md, "## Biggest misses\n");
    let rows: Vec<Vec<String>> = fails
        .iter()
        .take(WORST)
        .map(|c| {
            let mut row = vec![c.id.clone()];
            row.extend(cells(c));
            row
        })
        .collect();
    md.push_str(&md_table(&header(r), &rows));
    md.push('\n');
}

/// Every check, grouped by reference entry, with the reasons of known and info statuses
/// and the explanation of a failure.
fn md_checks(md: &mut String, r: &Regression) {
    md.push_str("## Checks\n\n");
    let mut ids: Vec<&str> = Vec::new();
    for c in &r.checks {
        if !ids.contains(&c.id.as_str()) {
            ids.push(&c.id);
        }
    }
    for id in ids {
        let group: Vec<&Check> = r.checks.iter().filter(|c| c.id == id).collect();
        let _ = writeln!(md, "### `{id}`\n");
        let rows: Vec<Vec<String>> = group.iter().map(|c| cells(c).to_vec()).collect();
        md.push_str(&md_table(&header(r)[1..], &rows));
        let mut reasons: Vec<String> = Vec::new();
        for c in &group {
            if let Status::Known(why) | Status::Info(why) = &c.status {
                let line = format!("- {}: {why}", c.status.label());
                if !reasons.contains(&line) {
                    reasons.push(line);
                }
            }
        }
        if group.iter().any(|c| c.status == Status::Fail) {
            if let Some(why) = r.reference.value(id).and_then(|v| v.why.as_ref()) {
                reasons.push(format!("- why it misses: {why}"));
            }
        }
        if !reasons.is_empty() {
            md.push('\n');
            md.push_str(&reasons.join("\n"));
            md.push('\n');
        }
        md.push('\n');
    }
    if r.quick {
        md.push_str("## Quick runs (not compared)\n\n");
        md.push_str(&quick_runs_table(r, true));
        md.push('\n');
    }
}

/// Every conclusion with its reading and relations.
fn md_conclusions(md: &mut String, r: &Regression) {
    md.push_str("## Conclusions\n\n");
    for c in &r.conclusions {
        let _ = writeln!(
            md,
            "### `{}`: {}\n\n> {} ({})\n",
            c.id,
            c.status.label(),
            c.text,
            c.source
        );
        if let Some(reading) = &c.reading {
            let _ = writeln!(md, "Read as: {reading}\n");
        }
        if let Status::Info(why) = &c.status {
            let _ = writeln!(md, "{why}\n");
        }
        if c.status == Status::Fail {
            if let Some(why) = &c.why {
                let _ = writeln!(md, "Why it fails: {why}\n");
            }
        }
        if !c.relations.is_empty() {
            let rows: Vec<Vec<String>> = c
                .relations
                .iter()
                .map(|x| {
                    vec![
                        x.expr.clone(),
                        num(x.value),
                        format!("{} {}", x.op, num(x.limit)),
                        if x.holds { "holds" } else { "FAILS" }.to_string(),
                    ]
                })
                .collect();
            md.push_str(&md_table(&["relation", "gearc", "required", ""], &rows));
            md.push('\n');
        }
    }
}

/// How each reference entry is used, and the source's own inconsistencies.
fn md_accounting(md: &mut String, r: &Regression) {
    md.push_str("## Every reference entry\n\n");
    let rows: Vec<Vec<String>> = r
        .accounting
        .iter()
        .map(|a| {
            vec![
                format!("`{}`", a.id),
                a.kind.clone(),
                if a.handled {
                    a.how.clone()
                } else {
                    format!("FAIL: {}", a.how)
                },
            ]
        })
        .collect();
    md.push_str(&md_table(&["entry", "kind", "how it is used"], &rows));
    if r.reference.known_inconsistencies.is_empty() {
        return;
    }
    md.push_str("\n## The source's known inconsistencies\n\n");
    let rows: Vec<Vec<String>> = r
        .reference
        .known_inconsistencies
        .iter()
        .map(|(k, v)| vec![format!("`{k}`"), v.clone()])
        .collect();
    md.push_str(&md_table(&["key", "inconsistency"], &rows));
}

/// The runs with their statistics and the named metrics.
fn md_runs(md: &mut String, r: &Regression, stem: &str) {
    let _ = writeln!(
        md,
        "\n## Runs\n\nEvery measure of every run: `{stem}/runs.csv`.\n"
    );
    let metrics = &r.reference.metrics;
    let mut header: Vec<String> = [
        "case",
        "parameters",
        "wall s",
        "steps",
        "contact events",
        "chatter releases",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend(metrics.iter().map(|m| m.name.clone()));
    header.push("result".into());
    let rows: Vec<Vec<String>> = r
        .runs
        .iter()
        .map(|x| {
            let mut row = vec![
                x.key.case.clone().unwrap_or_default(),
                x.key.describe_sets(),
                format!("{:.1}", x.wall_time),
                x.steps.to_string(),
                x.contact_events.to_string(),
                x.chatter_releases.to_string(),
            ];
            row.extend(metrics.iter().map(|m| num(x.value(&m.measure.label()))));
            row.push(x.error.clone().unwrap_or_else(|| "ok".into()));
            row
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    md.push_str(&md_table(&h, &rows));
    let names: Vec<String> = metrics
        .iter()
        .map(|m| format!("`{}` = {}", m.name, m.measure.label()))
        .collect();
    if !names.is_empty() {
        let _ = writeln!(md, "\nMetrics: {}.", names.join("; "));
    }
}

/// Every run and every measure as CSV (full precision), for comparisons between versions.
fn runs_csv(r: &Regression) -> String {
    let labels: Vec<&str> = r
        .runs
        .first()
        .map(|x| x.values.iter().map(|v| v.0.as_str()).collect())
        .unwrap_or_default();
    let quote = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let mut out = String::from("case,parameters,steps,contact_events,error");
    for l in &labels {
        out.push(',');
        out.push_str(&quote(l));
    }
    out.push('\n');
    for x in &r.runs {
        let _ = write!(
            out,
            "{},{},{},{},{}",
            quote(x.key.case.as_deref().unwrap_or("")),
            quote(&x.key.describe_sets()),
            x.steps,
            x.contact_events,
            quote(x.error.as_deref().unwrap_or(""))
        );
        for l in &labels {
            let _ = write!(out, ",{:e}", x.value(l));
        }
        out.push('\n');
    }
    out
}

/// The runs a list of selectors picks, when made and with `signal` kept.
fn picked<'a>(r: &'a Regression, sels: &[RunSelector], signal: &str) -> Vec<&'a RunMetrics> {
    sels.iter()
        .flat_map(selector_keys)
        .filter_map(|k| find(&r.runs, &k))
        .filter(|x| x.signal(signal).is_some_and(|s| !s.is_empty()))
        .collect()
}

/// A run's name in legends and titles.
fn run_label(x: &RunMetrics) -> String {
    let case = x.key.case.as_deref().unwrap_or("default");
    match x.key.describe_sets() {
        s if s.is_empty() => format!("case {case}"),
        s => format!("case {case}, {s}"),
    }
}

/// Writes the figures; returns (title, PNG file name) of each.
fn plots(r: &Regression, dir: &Path) -> Result<Vec<(String, String)>, crate::plot::PlotError> {
    let mut out = Vec::new();
    let rs = &r.reference.report;
    let Some(signal) = rs.signal.as_deref() else {
        return Ok(out);
    };
    let chosen = picked(r, &rs.time_series, signal);
    if let Some(first) = chosen.first() {
        let n = first.signal(signal).map_or(0, <[f64]>::len);
        let t: Vec<f64> = (0..n).map(|k| k as f64 / first.rate).collect();
        let names: Vec<String> = chosen
            .iter()
            .map(|x| format!("{signal}, {}", run_label(x)))
            .collect();
        let series: Vec<(&str, &str, &[f64])> = chosen
            .iter()
            .zip(&names)
            .filter_map(|(x, name)| x.signal(signal).map(|s| (name.as_str(), s)))
            .filter(|(_, s)| s.len() == n)
            .map(|(name, s)| (name, "m", s))
            .collect();
        let title = format!("{signal} against time");
        plot_time_series(&dir.join("signal_time"), &title, &t, &series)?;
        out.push((title, "signal_time.png".to_string()));
    }
    let fm = r.mesh_frequency;
    let markers: Vec<(f64, String)> = rs
        .markers
        .iter()
        .map(|&h| {
            let label = if h == 1 {
                "f_m".to_string()
            } else {
                format!("{h} f_m")
            };
            (h as f64 * fm, label)
        })
        .collect();
    let marks: Vec<(f64, &str)> = markers.iter().map(|(f, l)| (*f, l.as_str())).collect();
    for (i, x) in picked(r, &rs.spectra, signal).into_iter().enumerate() {
        let Some(s) = x.signal(signal) else { continue };
        let spec = Spectrum::compute(s, x.rate, Window::Hann);
        let title = format!("Spectrum of {signal}, {} (Hann window)", run_label(x));
        let file = format!("spectrum_{}", i + 1);
        let f_max = if fm.is_finite() {
            SPECTRUM_HARMONICS * fm
        } else {
            x.rate / 2.0
        };
        plot_spectrum(
            &dir.join(&file),
            &title,
            &spec.freqs,
            &spec.amps,
            &SpectrumMarks {
                unit: "m",
                window: "Hann",
                scale: SpectrumScale::Linear,
                f_max,
                lines: &marks,
                sidebands: &[],
            },
        )?;
        out.push((title, format!("{file}.png")));
    }
    out.extend(trend_plots(r, dir)?);
    Ok(out)
}

/// The published values of `measure` against `param` in `case`: the rows of every entry
/// bound to that signal and indicator with `param` as its one set parameter, as
/// `(param, value)` points.
fn published_trend(
    r: &Regression,
    measure: &crate::regress::reference::Measure,
    param: &str,
    case: &str,
) -> Vec<(f64, f64)> {
    let window = |w: &Option<String>| w.clone().unwrap_or_else(|| "flattop".into());
    let mut pts: Vec<(f64, f64)> = r
        .reference
        .values
        .iter()
        .filter(|v| {
            v.binds.iter().any(|b| {
                b.signal.as_deref() == Some(measure.signal.as_str())
                    && b.indicator.as_deref() == Some(measure.indicator.as_str())
                    && b.mesh == measure.mesh
                    && b.harmonic == measure.harmonic
                    && window(&b.window) == window(&measure.window)
                    && b.set.len() == 1
                    && b.set[0] == param
                    && b.reference.is_none()
                    && b.column.is_none()
            })
        })
        .flat_map(|v| v.by_case.iter())
        .filter(|(c, _)| c == case)
        .flat_map(|(_, rows)| rows.iter())
        .filter(|row| row.len() == 2)
        .map(|row| (row[0].value, row[1].value))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|a, b| a.0 == b.0);
    pts
}

/// The report's metrics against its trend parameter, one line per case, with the
/// published values of the same case overlaid.
fn trend_plots(
    r: &Regression,
    dir: &Path,
) -> Result<Vec<(String, String)>, crate::plot::PlotError> {
    let rs = &r.reference.report;
    let Some(param) = rs.trend_parameter.as_deref() else {
        return Ok(Vec::new());
    };
    let mut cases: Vec<String> = r
        .runs
        .iter()
        .filter(|x| x.key.get(param).is_some())
        .filter_map(|x| x.key.case.clone())
        .collect();
    cases.sort_by(|a, b| super::case_order(a, b));
    cases.dedup();
    let mut out = Vec::new();
    for name in &rs.trends {
        let Some(m) = r.reference.metric(name) else {
            continue;
        };
        let label = m.label();
        let lines: Vec<(String, Vec<(f64, f64)>)> = cases
            .iter()
            .map(|case| {
                let mut pts: Vec<(f64, f64)> = r
                    .runs
                    .iter()
                    .filter(|x| x.key.case.as_ref() == Some(case) && x.key.run.t_end.is_none())
                    .filter_map(|x| x.key.get(param).map(|p| (p, x.value(&label))))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                (format!("case {case}"), pts)
            })
            .filter(|(_, pts)| pts.len() > 1)
            .collect();
        if lines.is_empty() {
            continue;
        }
        let source = r.reference.report.source_label.as_str();
        let published: Vec<ReferenceLine<String>> = cases
            .iter()
            .filter(|case| lines.iter().any(|(l, _)| *l == format!("case {case}")))
            .enumerate()
            .map(|(i, case)| {
                let pts = published_trend(r, m, param, case);
                (i, format!("case {case}, {source}"), pts)
            })
            .filter(|(_, _, pts)| !pts.is_empty())
            .collect();
        let title = format!("{label} against {param}: gearc (solid) and {source} (dashed, hollow)");
        let file = format!("trend_{name}");
        plot_trends_with_reference(&dir.join(&file), &title, param, &lines, &published, &label)?;
        out.push((title, format!("{file}.png")));
    }
    Ok(out)
}
