//! What the static equilibrium says about a model, for `gearc check`: each mesh's static
//! deflection and force (a mesh in tension is loaded on the wrong flank: W0005), and the
//! zero-stiffness (floating) and negative-stiffness (divergent, W0006) modes, each
//! named by the coordinates it moves.

use super::linearise::LinearSystem;
use super::modes::ModalAnalysis;
use super::prepare::{LinearModel, ProbeKind};
use crate::lang::diag::{codes, Diagnostic};
use std::fmt::Write;

/// A mesh's state at the static equilibrium.
#[derive(Clone, Debug)]
pub struct MeshStatics {
    /// The mesh's index in the model.
    pub mesh: usize,
    /// Deflection along the line of action, m (negative: the teeth pull apart).
    pub deflection: f64,
    /// Mean stiffness times deflection, N.
    pub force: f64,
}

/// A zero- or negative-stiffness mode at the equilibrium.
#[derive(Clone, Debug)]
pub struct SoftMode {
    /// omega^2, 1/s^2 (negative: divergent).
    pub eigenvalue: f64,
    /// Size of its multiplet.
    pub multiplicity: usize,
    /// The coordinates it moves most (name, share of the mass-weighted shape), largest
    /// first, down to 5 % of the shape.
    pub coordinates: Vec<(String, f64)>,
}

/// The statics of a model.
#[derive(Clone, Debug)]
pub struct Statics {
    /// Every mesh, in model order.
    pub meshes: Vec<MeshStatics>,
    /// The zero-stiffness modes.
    pub floating: Vec<SoftMode>,
    /// The negative-stiffness modes (statically unstable).
    pub divergent: Vec<SoftMode>,
}

/// Linearises `model` about its equilibrium and returns its statics, or why there are
/// none (no equilibrium, a massless coordinate, more than `max_coordinates`: the dense
/// eigenproblem grows as n^3).
pub fn of_model(
    model: &crate::model::InstanceModel,
    max_coordinates: usize,
) -> Result<(LinearModel, Statics), String> {
    // Counted before anything is compiled, so a huge model costs nothing here.
    let dofs: usize = model
        .bodies
        .iter()
        .map(|b| b.dofs.x as usize + b.dofs.y as usize + b.dofs.rot as usize)
        .sum();
    if dofs > max_coordinates {
        return Err(format!(
            "{dofs} coordinates, more than {max_coordinates}; run `gearc modes`"
        ));
    }
    let lm = super::prepare::build(model.clone()).map_err(|e| e.message)?;
    let lin = super::linearise(&lm.compiled)?;
    let modal = super::modal_analysis(&lm, &lin);
    let s = statics(&lm, &lin, &modal);
    Ok((lm, s))
}

/// Smallest share of a mode's mass-weighted shape for a coordinate to be named.
const NAMED_SHARE: f64 = 0.05;

/// The coordinates a mass-normalised shape moves, by share of phi^T M phi.
fn moved(lin: &LinearSystem, shape: &[f64]) -> Vec<(String, f64)> {
    let mut shares: Vec<(String, f64)> = shape
        .iter()
        .enumerate()
        .map(|(i, v)| (lin.coordinates[i].clone(), lin.mass[(i, i)] * v * v))
        .collect();
    let total: f64 = shares.iter().map(|s| s.1).sum();
    if total > 0.0 {
        for s in &mut shares {
            s.1 /= total;
        }
    }
    shares.retain(|s| s.1 >= NAMED_SHARE);
    shares.sort_by(|a, b| b.1.total_cmp(&a.1));
    shares
}

/// The statics of a linearised model: mesh deflections from the probe outputs at the
/// equilibrium; soft modes from the modal analysis (one entry per multiplet).
pub fn statics(lm: &LinearModel, lin: &LinearSystem, modal: &ModalAnalysis) -> Statics {
    let cm = &lm.compiled;
    let mut ev = cm.evaluator();
    let mut out = vec![0.0; cm.outputs.len()];
    cm.outputs(&mut ev, 0.0, &lin.equilibrium, &lin.contact_modes, &mut out);
    let meshes = lm
        .probes
        .iter()
        .filter_map(|p| match p.kind {
            ProbeKind::Mesh {
                deflection,
                mean_stiffness,
            } => Some((deflection, mean_stiffness)),
            ProbeKind::Bearing { .. } => None,
        })
        .enumerate()
        .map(|(mesh, (d, k))| MeshStatics {
            mesh,
            deflection: out[d],
            force: k * out[d],
        })
        .collect();
    let (mut floating, mut divergent) = (Vec::new(), Vec::new());
    let mut seen = 0;
    for m in &modal.modes {
        if m.index <= seen {
            continue;
        }
        let soft = SoftMode {
            eigenvalue: m.eigenvalue,
            multiplicity: m.multiplicity,
            coordinates: moved(lin, &m.shape),
        };
        if m.rigid {
            floating.push(soft);
        } else if m.eigenvalue < 0.0 {
            divergent.push(soft);
        } else {
            continue;
        }
        seen = m.index + m.multiplicity - 1;
    }
    Statics {
        meshes,
        floating,
        divergent,
    }
}

fn shape_text(c: &[(String, f64)]) -> String {
    c.iter()
        .map(|(n, s)| format!("{n} {:.0} %", s * 100.0))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Statics {
    /// The listing for `gearc check`.
    pub fn describe(&self, lm: &LinearModel) -> String {
        let mut s = String::from("\nstatics (the equilibrium at t = 0, mean mesh stiffness):\n");
        for m in &self.meshes {
            let _ = writeln!(
                s,
                "  {:<18} deflection {:>12.4e} m  force {:>12.4e} N{}",
                lm.model.meshes[m.mesh].name,
                m.deflection,
                m.force,
                if m.deflection < 0.0 {
                    "  (in tension)"
                } else {
                    ""
                }
            );
        }
        if self.floating.is_empty() && self.divergent.is_empty() {
            s.push_str("  no floating mode: every coordinate is held\n");
        }
        for f in &self.floating {
            let _ = writeln!(
                s,
                "  floating mode (zero stiffness{}): {}",
                if f.multiplicity > 1 {
                    format!(", {} of them", f.multiplicity)
                } else {
                    String::new()
                },
                shape_text(&f.coordinates)
            );
        }
        for d in &self.divergent {
            let _ = writeln!(
                s,
                "  divergent mode (omega^2 = {:.4e} 1/s^2, grows as exp({:.4} t)): {}",
                d.eigenvalue,
                (-d.eigenvalue).sqrt(),
                shape_text(&d.coordinates)
            );
        }
        s
    }

    /// The warnings: meshes in tension (W0005) and divergent modes (W0006).
    pub fn warnings(&self, lm: &LinearModel) -> Vec<Diagnostic> {
        let mut out = Vec::new();
        for m in self.meshes.iter().filter(|m| m.deflection < 0.0) {
            let mesh = &lm.model.meshes[m.mesh];
            out.push(
                Diagnostic::warning(
                    codes::MESH_TENSION,
                    format!(
                        "mesh `{}` is in tension at the static equilibrium (deflection {:.3e} m, force {:.3e} N): its teeth would separate, so the loads drive the other flank",
                        mesh.name, m.deflection, m.force
                    ),
                )
                .at(&mesh.span, "loaded on the flank it does not model")
                .hint(format!(
                    "give the mesh `drive_side = {}` (it is {}), or reverse the load that drives it",
                    -mesh.drive_side,
                    mesh.drive_side
                )),
            );
        }
        for d in &self.divergent {
            out.push(Diagnostic::warning(
                codes::DIVERGENT_MODE,
                format!(
                    "the equilibrium is statically unstable: a mode of negative stiffness (omega^2 = {:.3e} 1/s^2) grows as exp({:.3} t), moving {}",
                    d.eigenvalue,
                    (-d.eigenvalue).sqrt(),
                    shape_text(&d.coordinates)
                ),
            ).hint("a body held only by preloaded meshes (negative geometric stiffness) drifts until a bearing or a clearance stops it; give it a bearing, or expect contact"));
        }
        out
    }
}
