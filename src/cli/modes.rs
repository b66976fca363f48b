//! `gearc modes`: linearise a model about its static equilibrium, print its natural
//! modes (frequency, damping ratio, Lin & Parker type, where the strain energy sits),
//! write M, C, G, K with coordinate names, and plot the Campbell diagram.

use super::{ModelArgs, Outcome};
use crate::linear::campbell::{campbell, input_speed};
use crate::linear::{linearise, modal_analysis, prepare, LinearSystem, ModalAnalysis};
use clap::Args;
use nalgebra::DMatrix;
use serde_json::{json, Value};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Arguments of `gearc modes`.
#[derive(Args, Debug)]
pub struct ModesArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Print the modes as JSON on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Output folder for the matrices and plots; default `out/<model>[-case<N>]/modes`.
    #[arg(short = 'o', long)]
    out: Option<PathBuf>,
    /// Campbell diagram over an input-speed range, `FROM:TO` with `rpm` (default) or
    /// `rad/s`, e.g. `0:3000rpm`; the input is the first mesh's gear `a`.
    #[arg(long, value_name = "FROM:TO")]
    campbell: Option<String>,
    /// Points of the Campbell diagram.
    #[arg(long, default_value_t = 31)]
    campbell_points: usize,
    /// Mode-shape figures of the lowest N elastic modes, in `<out>/shapes` (0: none).
    #[arg(long, value_name = "N", default_value_t = 12)]
    shapes: usize,
}

/// Parses `FROM:TO[rpm|rad/s]` into input speeds in rad/s.
fn speed_range(s: &str) -> Result<(f64, f64), String> {
    let t = s.trim();
    let (body, scale) = if let Some(b) = t.strip_suffix("rad/s") {
        (b, 1.0)
    } else {
        (t.strip_suffix("rpm").unwrap_or(t), PI / 30.0)
    };
    let bad = || format!("--campbell expects FROM:TO with rpm or rad/s, e.g. 0:3000rpm; got `{s}`");
    let (a, b) = body.split_once(':').ok_or_else(bad)?;
    let parse = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
    };
    match (parse(a), parse(b)) {
        (Some(a), Some(b)) if b > a => Ok((a * scale, b * scale)),
        _ => Err(bad()),
    }
}

/// The `--json` document (the schema of docs/modes.md).
pub fn modes_json(lin: &LinearSystem, analysis: &ModalAnalysis) -> Value {
    let modes: Vec<Value> = analysis
        .modes
        .iter()
        .map(|m| {
            let energy: serde_json::Map<String, Value> = m
                .energy
                .iter()
                .map(|(k, v)| (k.clone(), json!(v)))
                .collect();
            json!({
                "index": m.index,
                "frequency_hz": m.frequency_hz,
                "damping_ratio": m.damping_ratio,
                "type": m.kind.name(),
                "multiplicity": m.multiplicity,
                "rigid": m.rigid,
                "eigenvalue": m.eigenvalue,
                "energy": energy,
                "shape": m.shape,
            })
        })
        .collect();
    crate::output::json::document(
        "modes",
        json!({
            "coordinates": lin.coordinates,
            "modes": modes,
            "damped_eigenvalues": analysis.damped_eigenvalues,
            "stiffness_asymmetry": lin.stiffness_asymmetry,
            "tolerances": {
                "zero": crate::linear::modes::ZERO_TOLERANCE,
                "multiplicity": crate::linear::modes::MULTIPLICITY_TOLERANCE,
                "shape": crate::linear::classify::SHAPE_TOLERANCE,
            },
        }),
    )
}

fn matrix_json(m: &DMatrix<f64>) -> Value {
    json!((0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect::<Vec<f64>>())
        .collect::<Vec<_>>())
}

/// Writes `M.csv`, `C.csv`, `G.csv`, `K.csv` (coordinate names as header and first
/// column) and `matrices.json` into `dir`.
pub fn write_matrices(dir: &Path, lin: &LinearSystem) -> Result<(), String> {
    let io = |p: &Path, e: &dyn std::fmt::Display| format!("{}: {e}", p.display());
    let named = [
        ("M", &lin.mass),
        ("C", &lin.damping),
        ("G", &lin.gyroscopic),
        ("K", &lin.stiffness),
    ];
    for (name, m) in named {
        let path = dir.join(format!("{name}.csv"));
        let mut w = csv::Writer::from_path(&path).map_err(|e| io(&path, &e))?;
        let mut header = vec![String::new()];
        header.extend(lin.coordinates.iter().cloned());
        w.write_record(&header).map_err(|e| io(&path, &e))?;
        for (i, c) in lin.coordinates.iter().enumerate() {
            let mut row = vec![c.clone()];
            row.extend(m.row(i).iter().map(|v| format!("{v:e}")));
            w.write_record(&row).map_err(|e| io(&path, &e))?;
        }
        w.flush().map_err(|e| io(&path, &e))?;
    }
    let doc = json!({
        "coordinates": lin.coordinates,
        "M": matrix_json(&lin.mass),
        "C": matrix_json(&lin.damping),
        "G": matrix_json(&lin.gyroscopic),
        "K": matrix_json(&lin.stiffness),
        "equilibrium": lin.equilibrium[..lin.n()].to_vec(),
    });
    let path = dir.join("matrices.json");
    std::fs::write(&path, doc.to_string()).map_err(|e| io(&path, &e))
}

fn print_table(lin: &LinearSystem, analysis: &ModalAnalysis) {
    println!(
        "{} coordinates; K asymmetry {:.1e}; frequencies from K phi = w^2 M phi (mean mesh stiffness), damping ratios from the damped eigenvalues",
        lin.n(),
        lin.stiffness_asymmetry
    );
    println!(
        "{:>4} {:>12} {:>9} {:<14} {:>4}  strain energy",
        "mode", "f [Hz]", "zeta", "type", "mult"
    );
    for m in &analysis.modes {
        let zeta = m
            .damping_ratio
            .map(|z| format!("{z:.4}"))
            .unwrap_or_else(|| "-".into());
        let kind = if m.rigid {
            format!("{} (rigid)", m.kind.name())
        } else if m.eigenvalue < 0.0 {
            format!("{} (divergent)", m.kind.name())
        } else {
            m.kind.name().to_string()
        };
        let energy: Vec<String> = m
            .energy
            .iter()
            .take(3)
            .filter(|(_, f)| *f >= 0.01)
            .map(|(e, f)| format!("{e} {:.0}%", 100.0 * f))
            .collect();
        println!(
            "{:>4} {:>12.3} {:>9} {:<14} {:>4}  {}",
            m.index,
            m.frequency_hz,
            zeta,
            kind,
            m.multiplicity,
            energy.join(", ")
        );
    }
}

fn write_campbell(
    dir: &Path,
    model: &crate::model::InstanceModel,
    spec: &str,
    points: usize,
) -> Result<(), String> {
    let (from, to) = speed_range(spec)?;
    let points = points.max(2);
    let speeds: Vec<f64> = (0..points)
        .map(|i| from + (to - from) * i as f64 / (points - 1) as f64)
        .collect();
    let c = campbell(model, &speeds)?;
    let rpm: Vec<f64> = speeds.iter().map(|w| w * 30.0 / PI).collect();
    let n_modes = c.frequencies.first().map_or(0, |f| f.len());
    let f_top = c
        .frequencies
        .iter()
        .flatten()
        .fold(0.0_f64, |a, &f| a.max(f));
    let mut lines: Vec<(String, Vec<(f64, f64)>)> = (0..n_modes)
        .filter(|&i| c.frequencies.iter().any(|f| f[i] > 0.0))
        .map(|i| {
            let pts = rpm
                .iter()
                .zip(&c.frequencies)
                .map(|(&x, f)| (x, f[i]))
                .collect();
            (format!("mode {}", i + 1), pts)
        })
        .collect();
    let fm_top = c
        .mesh_frequencies
        .iter()
        .flatten()
        .fold(0.0_f64, |a, &f| a.max(f));
    let harmonics = if fm_top > 0.0 {
        ((f_top / fm_top).ceil() as usize).clamp(1, 8)
    } else {
        0
    };
    for h in 1..=harmonics {
        let pts = rpm
            .iter()
            .zip(&c.mesh_frequencies)
            .map(|(&x, f)| (x, h as f64 * f.first().copied().unwrap_or(0.0)))
            .collect();
        lines.push((format!("{h} f_m"), pts));
    }
    let doc = serde_json::to_string_pretty(&c).map_err(|e| e.to_string())?;
    let path = dir.join("campbell.json");
    std::fs::write(&path, doc).map_err(|e| format!("{}: {e}", path.display()))?;
    crate::plot::plot_trends(
        &dir.join("campbell"),
        &format!("{}: Campbell diagram", model.name),
        "Input speed [rpm]",
        &lines,
        "Frequency [Hz]",
    )
    .map_err(|e| format!("Campbell plot: {e}"))?;
    Ok(())
}

/// Runs `gearc modes`.
pub fn run(a: &ModesArgs) -> Outcome {
    let opts = match a.model.load_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    if let Some(spec) = &a.campbell {
        if let Err(e) = speed_range(spec) {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    }
    let lm = match prepare(&a.model.model, &opts) {
        Ok(m) => m,
        Err(e) => {
            eprint!("{e}");
            return Outcome::UserError;
        }
    };
    let lin = match linearise(&lm.compiled) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::UserError;
        }
    };
    let analysis = modal_analysis(&lm, &lin);
    let dir = a.out.clone().unwrap_or_else(|| {
        super::simulate::default_out_dir(&a.model.model, lm.model.case.as_deref()).join("modes")
    });
    let mut failed = false;
    let written = std::fs::create_dir_all(&dir)
        .map_err(|e| format!("cannot create {}: {e}", dir.display()))
        .and_then(|_| write_matrices(&dir, &lin))
        .and_then(|_| {
            let path = dir.join("modes.json");
            std::fs::write(&path, modes_json(&lin, &analysis).to_string())
                .map_err(|e| format!("{}: {e}", path.display()))
        });
    if let Err(e) = written {
        eprintln!("error: {e}");
        failed = true;
    }
    if a.shapes > 0 {
        let shapes = dir.join("shapes");
        if let Err(e) = crate::linear::shapes::plot_mode_shapes(&shapes, &lm, &analysis, a.shapes) {
            eprintln!("error: {e}");
            failed = true;
        }
    }
    if a.json {
        if let Err(o) = super::emit(&format!("{}\n", modes_json(&lin, &analysis))) {
            return o;
        }
    } else {
        print_table(&lin, &analysis);
    }
    if let Some(spec) = &a.campbell {
        if input_speed(&lm.model).is_none() {
            eprintln!("error: --campbell needs a model with a mesh");
            return Outcome::UserError;
        }
        if let Err(e) = write_campbell(&dir, &lm.model, spec, a.campbell_points) {
            eprintln!("error: {e}");
            failed = true;
        }
    }
    if !a.json {
        println!("matrices and modes in {}", dir.display());
    }
    if failed {
        Outcome::Failure
    } else {
        Outcome::Success
    }
}

#[cfg(test)]
mod tests {
    use super::speed_range;
    use std::f64::consts::PI;

    #[test]
    fn speed_ranges_parse_with_units_and_reject_nonsense() {
        let (a, b) = speed_range("0:3000rpm").unwrap();
        assert_eq!(a, 0.0);
        assert!((b - 100.0 * PI).abs() < 1e-9);
        assert_eq!(speed_range("1:2rad/s").unwrap(), (1.0, 2.0));
        assert!(speed_range("3000").is_err());
        assert!(speed_range("10:5rpm").is_err());
        assert!(speed_range("a:b").is_err());
    }
}
