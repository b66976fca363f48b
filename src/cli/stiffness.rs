//! `gearc stiffness`: write every mesh's stiffness against time (CSV, one column per
//! mesh, named after it) and plot them (PNG and SVG), in the style of the thesis's
//! Figs. 4.2-4.6: each mesh's table played at its mesh frequency and phase.

use super::json::Reporter;
use super::{emit_then, quantity, ModelArgs, Outcome};
use crate::model::kinematics::MeshKinematics;
use crate::model::Table;
use crate::output::{write_csv, Column};
use crate::pipeline::budget::sample_count;
use crate::pipeline::{Estimate, RunSettings};
use crate::simulate::SimOptions;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `gearc stiffness`.
#[derive(Args, Debug)]
pub struct StiffnessArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Only these meshes (repeatable; e.g. `--mesh sun_planet[1]`).
    #[arg(long)]
    mesh: Vec<String>,
    /// Time span to tabulate; default: the model's t_end, else 3 s.
    #[arg(long)]
    t_end: Option<String>,
    /// Samples per second.
    #[arg(long, default_value = "20kHz")]
    rate: String,
    /// Output folder.
    #[arg(short = 'o', long, default_value = "out/stiffness")]
    out: PathBuf,
    /// Largest estimated memory, and output size, the tables may need (e.g. `16GiB`).
    #[arg(long, default_value = "4GiB")]
    size_limit: String,
    /// Print what was written as a `gearc/1` JSON document on stdout (docs/json.md);
    /// errors too become a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Runs `gearc stiffness`.
pub fn run(a: &StiffnessArgs) -> Outcome {
    let report = Reporter { json: a.json };
    let user = |m: String| report.fail_plain("arguments", &m, Outcome::UserError);
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => return user(e),
    };
    let p = match crate::pipeline::prepare(&a.model.model, &opts) {
        Ok(p) => p,
        Err(e) => return report.fail_pipeline(&e),
    };
    let t_end = match a.t_end.as_deref().map(quantity::time).transpose() {
        // The one resolution of settings: the command line, the model's block, gearc's
        // default end time.
        Ok(t_end) => match (RunSettings {
            t_end,
            ..Default::default()
        })
        .resolve(&p.model.simulation, &SimOptions::default())
        {
            Ok(sim) => sim.t_end,
            Err(e) => return user(e.to_string()),
        },
        Err(e) => return user(e),
    };
    let (rate, limit) = match (quantity::frequency(&a.rate), quantity::bytes(&a.size_limit)) {
        (Ok(r), Ok(l)) => (r, l),
        (Err(e), _) | (_, Err(e)) => return user(e),
    };
    let names: Vec<&str> = p.model.meshes.iter().map(|m| m.name.as_str()).collect();
    for wanted in &a.mesh {
        if !names.contains(&wanted.as_str()) {
            return user(format!(
                "no mesh named `{wanted}`; the model's meshes are: {}",
                names.join(", ")
            ));
        }
    }
    let shown = if a.mesh.is_empty() {
        names.len()
    } else {
        a.mesh.len()
    };
    let samples = sample_count(t_end, rate);
    if let Err(e) = Estimate::of_table(samples, shown + 1).check(limit) {
        return user(e.to_string());
    }
    let samples = samples as usize;
    let t: Vec<f64> = (0..samples).map(|i| i as f64 / rate).collect();
    let mut cols = vec![Column::new("time", "s", t.clone())];
    for ((mesh, table), kin) in p
        .model
        .meshes
        .iter()
        .zip(&p.system.tables)
        .zip(&p.system.mesh_kinematics)
    {
        if !a.mesh.is_empty() && !a.mesh.contains(&mesh.name) {
            continue;
        }
        let k = t.iter().map(|&ti| table.eval(kin.position(ti))).collect();
        cols.push(Column::new(mesh.name.clone(), "N/m", k));
    }
    let written = std::fs::create_dir_all(&a.out)
        .map_err(|e| format!("cannot create {}: {e}", a.out.display()))
        .and_then(|()| write_csv(a.out.join("stiffness.csv"), &cols).map_err(|e| e.to_string()));
    if let Err(e) = written {
        return report.fail_plain("output", &e, Outcome::OutputFailed);
    }
    let shown: Vec<(&Table, &MeshKinematics)> = p
        .model
        .meshes
        .iter()
        .zip(p.system.tables.iter().zip(&p.system.mesh_kinematics))
        .filter(|(mesh, _)| a.mesh.is_empty() || a.mesh.contains(&mesh.name))
        .map(|(_, pair)| pair)
        .collect();
    let context = super::run_plots::title_context(
        &p.model.name,
        p.model.case_label().as_deref(),
        &a.model.sets,
    );
    if let Err(e) = plot_stiffness(&a.out, &context, &t, &cols[1..], &shown) {
        eprintln!("warning: plot: {e}");
    }
    finish(a, t_end, &cols[1..])
}

/// Plots the tables against tooth cycles (mesh periods since t = 0) when every mesh shown
/// has one mesh frequency, else against time, with each mesh's passages of its odd tooth
/// cycles ([`Table::odd_cycles`]: a cracked tooth in mesh) shaded.
fn plot_stiffness(
    out: &std::path::Path,
    context: &str,
    t: &[f64],
    cols: &[Column],
    shown: &[(&Table, &MeshKinematics)],
) -> Result<(), crate::plot::PlotError> {
    let f0 = shown.first().map_or(f64::NAN, |(_, k)| k.frequency);
    let one_frequency = f0 > 0.0
        && shown
            .iter()
            .all(|(_, k)| (k.frequency - f0).abs() <= 1e-9 * f0);
    let (x, x_label): (Vec<f64>, &str) = if one_frequency {
        (
            t.iter().map(|&ti| f0 * ti).collect(),
            "Tooth cycle (mesh periods since t = 0)",
        )
    } else {
        (t.to_vec(), "Time [s]")
    };
    let t_end = t.last().copied().unwrap_or(0.0);
    let spans: Vec<Vec<(f64, f64)>> = shown
        .iter()
        .map(|(table, kin)| {
            let to_x = |u: f64| {
                let time = (u - kin.phase) / kin.frequency;
                if one_frequency {
                    f0 * time
                } else {
                    time
                }
            };
            odd_passages(table, kin, t_end)
                .into_iter()
                .map(|(u0, u1)| (to_x(u0), to_x(u1)))
                .collect()
        })
        .collect();
    let labels: Vec<String> = cols.iter().map(|c| format!("{} [N/m]", c.name)).collect();
    let lines: Vec<[(&str, &[f64]); 1]> = cols
        .iter()
        .map(|c| [(c.name.as_str(), c.values.as_slice())])
        .collect();
    let panels: Vec<crate::plot::TablePanel> = labels
        .iter()
        .zip(&lines)
        .zip(&spans)
        .map(|((label, lines), spans)| crate::plot::TablePanel {
            y_label: label,
            lines,
            spans,
        })
        .collect();
    crate::plot::plot_tables(
        &out.join("stiffness"),
        &format!("Mesh stiffness: {context}"),
        &x,
        x_label,
        &panels,
    )
    .map(|_| ())
}

/// The table positions `[u0, u1)` within `[0, t_end]` of the mesh's run where the table
/// is in one of its odd cycles.
fn odd_passages(table: &Table, kin: &MeshKinematics, t_end: f64) -> Vec<(f64, f64)> {
    let odd = table.odd_cycles();
    if odd.is_empty() || !kin.frequency.is_finite() || kin.frequency <= 0.0 {
        return Vec::new();
    }
    let (start, end) = (kin.position(0.0), kin.position(t_end));
    let first_period = (start / table.period).floor() as i64;
    let last_period = (end / table.period).floor() as i64;
    let mut out = Vec::new();
    for k in first_period..=last_period {
        for &c in &odd {
            let u0 = k as f64 * table.period + c as f64;
            let (u0, u1) = (u0.max(start), (u0 + 1.0).min(end));
            if u1 > u0 {
                out.push((u0, u1));
            }
        }
    }
    out
}

/// The report of the tables written: one line per mesh (its range), or the JSON
/// document.
fn finish(a: &StiffnessArgs, t_end: f64, meshes: &[Column]) -> Outcome {
    let range = |c: &Column| {
        c.values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            })
    };
    if a.json {
        let tables: Vec<serde_json::Value> = meshes
            .iter()
            .map(|c| {
                let (lo, hi) = range(c);
                serde_json::json!({"name": c.name, "unit": c.unit, "min": lo, "max": hi})
            })
            .collect();
        let fields = serde_json::json!({
            "out": a.out.display().to_string(),
            "t_end": t_end,
            "files": ["stiffness.csv"],
            "meshes": tables,
        });
        return Reporter::success("stiffness", fields, Outcome::Success);
    }
    let mut text = format!(
        "{} mesh table(s) over 0-{t_end} s written to {}\n",
        meshes.len(),
        a.out.display()
    );
    for c in meshes {
        let (lo, hi) = range(c);
        text.push_str(&format!(
            "  {:<20} min {:.4e} N/m, max {:.4e} N/m\n",
            c.name, lo, hi
        ));
    }
    emit_then(&text, Outcome::Success)
}
