//! `gearc stiffness`: write every mesh's stiffness against time (CSV, one column per
//! mesh, named after it) and plot them (PNG and SVG), in the style of the thesis's
//! Figs. 4.2-4.6: each mesh's table played at its mesh frequency and phase.

use super::json::Reporter;
use super::{emit_then, quantity, ModelArgs, Outcome};
use crate::output::{write_csv, Column};
use crate::pipeline::budget::sample_count;
use crate::pipeline::{Estimate, RunSettings};
use crate::simulate::SimOptions;
use clap::Args;
use std::path::PathBuf;

/// One plot panel: its label and its (name, values) lines.
type Panel<'a> = (String, Vec<(&'a str, &'a [f64])>);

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
    let panels: Vec<Panel> = cols[1..]
        .iter()
        .map(|c| {
            (
                format!("{} [N/m]", c.name),
                vec![(c.name.as_str(), c.values.as_slice())],
            )
        })
        .collect();
    let panel_refs: Vec<crate::plot::TablePanel> = panels
        .iter()
        .map(|(label, lines)| crate::plot::TablePanel {
            y_label: label,
            lines,
        })
        .collect();
    if let Err(e) = crate::plot::plot_tables(
        &a.out.join("stiffness"),
        &format!("{}: mesh stiffness", p.model.name),
        &t,
        "Time [s]",
        &panel_refs,
    ) {
        eprintln!("warning: plot: {e}");
    }
    finish(a, t_end, &cols[1..])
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
