//! `gearc check --json` (and the Python package's model description): the instance
//! model in the `gearc/1` schema of docs/json.md, plain values only. Numbers are SI
//! (the unit is in the field's name in docs/json.md, or beside it as `unit`); a
//! quantity given by an expression is `{"kind": "constant", "value": v}` or
//! `{"kind": "expression", "text": "..."}`; bodies and frames are named, not numbered.

use super::describe::{anchor_name, dofs, expr, speed_from};
use crate::model::{Expr, InstanceModel, LoadKind, MeshKind, SpeedFrom};
use serde_json::{json, Value};

/// An expression as plain values.
fn quantity(m: &InstanceModel, e: &Expr) -> Value {
    match e.as_const() {
        Some(v) => json!({"kind": "constant", "value": v}),
        None => json!({"kind": "expression", "text": expr(m, e)}),
    }
}

/// A DOF set as a list of names.
fn dof_list(d: crate::model::Dofs) -> Value {
    json!(dofs(d).split_whitespace().collect::<Vec<_>>())
}

fn speed_source(s: &SpeedFrom) -> Value {
    let kind = match s {
        SpeedFrom::Stated => "stated",
        SpeedFrom::Derived { .. } => "derived",
        SpeedFrom::Frame => "frame",
    };
    let (via, from) = match s {
        SpeedFrom::Derived { via, from } => (Some(via), Some(from)),
        _ => (None, None),
    };
    json!({"kind": kind, "via": via, "from": from, "text": speed_from(s)})
}

fn bodies(m: &InstanceModel) -> Value {
    m.bodies
        .iter()
        .map(|b| {
            json!({
                "name": b.name,
                "frame": m.frames[b.frame].name,
                "mass": b.mass,
                "inertia": b.inertia,
                "dofs": dof_list(b.dofs),
                "position": b.position,
                "speed": b.speed,
                "speed_source": speed_source(&b.speed_from),
                "base_radius": b.base_radius,
                "line": b.span.line,
            })
        })
        .collect()
}

fn meshes(m: &InstanceModel) -> Value {
    m.meshes
        .iter()
        .map(|g| {
            json!({
                "name": g.name,
                "gear_a": m.bodies[g.gear_a].name,
                "gear_b": m.bodies[g.gear_b].name,
                "kind": match g.kind {
                    MeshKind::External => "external",
                    MeshKind::Internal => "internal",
                },
                "teeth": g.teeth,
                "module": g.module,
                "pressure_angle": g.pressure_angle,
                "base_radius": g.base_radius,
                "drive_side": g.drive_side,
                "stiffness": {
                    "points": g.stiffness.x.len(),
                    "mean": g.stiffness.mean(),
                    "min": g.stiffness.min(),
                    "max": g.stiffness.max(),
                },
                "damping": g.damping,
                "phase": g.phase,
                "phase_shift": g.phase_shift,
                "line": g.span.line,
            })
        })
        .collect()
}

fn bearings(m: &InstanceModel) -> Value {
    m.bearings
        .iter()
        .map(|b| {
            json!({
                "name": b.name,
                "body": m.bodies[b.body].name,
                "anchor": anchor_name(m, b.anchor),
                "stiffness": b.stiffness,
                "damping": b.damping,
                "torsional_stiffness": b.torsional_stiffness,
                "torsional_damping": b.torsional_damping,
                "clearance": b.clearance,
                "line": b.span.line,
            })
        })
        .collect()
}

fn loads(m: &InstanceModel) -> Value {
    m.loads
        .iter()
        .map(|l| {
            let (kind, unit) = match l.kind {
                LoadKind::Torque => ("torque", "N*m"),
                LoadKind::ForceX => ("force_x", "N"),
                LoadKind::ForceY => ("force_y", "N"),
            };
            json!({
                "name": l.name,
                "body": m.bodies[l.body].name,
                "kind": kind,
                "unit": unit,
                "value": quantity(m, &l.value),
                "line": l.span.line,
            })
        })
        .collect()
}

/// The model as a `gearc/1` `check` document.
pub fn describe_value(m: &InstanceModel) -> Value {
    let frames: Vec<Value> = m
        .frames
        .iter()
        .map(|f| json!({"name": f.name, "speed": quantity(m, &f.speed), "line": f.span.line}))
        .collect();
    let joints: Vec<Value> = m
        .joints
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "a": m.bodies[j.a].name,
                "b": m.bodies[j.b].name,
                "dofs": dof_list(j.dofs),
            })
        })
        .collect();
    let elements: Vec<Value> = m
        .elements
        .iter()
        .map(|e| {
            let ports: serde_json::Map<String, Value> = e
                .ports
                .iter()
                .map(|(p, a)| (p.clone(), json!(anchor_name(m, *a))))
                .collect();
            json!({"name": e.name, "definition": e.definition, "ports": ports})
        })
        .collect();
    let outputs: Vec<Value> = m
        .outputs
        .iter()
        .map(|o| {
            json!({
                "name": o.name,
                "unit": o.unit,
                "primary": o.primary,
                "expression": expr(m, &o.expr),
            })
        })
        .collect();
    let parameters: Vec<Value> = m
        .parameters
        .iter()
        .map(|p| json!({"name": p.path, "value": p.value, "unit": p.unit, "doc": p.doc}))
        .collect();
    let s = &m.simulation;
    crate::output::json::document(
        "check",
        json!({
            "model": m.name,
            "files": m.files,
            "case": m.case,
            "cases": m.cases.iter().map(|c| &c.name).collect::<Vec<_>>(),
            "frames": frames,
            "bodies": bodies(m),
            "bearings": bearings(m),
            "joints": joints,
            "meshes": meshes(m),
            "loads": loads(m),
            "elements": elements,
            "outputs": outputs,
            "parameters": parameters,
            "simulation": {"t_end": s.t_end, "rate": s.rate, "rtol": s.rtol, "atol": s.atol},
        }),
    )
}

/// [`describe_value`] as pretty-printed text.
pub fn describe_json(m: &InstanceModel) -> String {
    serde_json::to_string_pretty(&describe_value(m)).unwrap_or_else(|e| {
        crate::output::json::error_document("internal", &e.to_string(), None, None, None)
            .to_string()
    })
}
