//! `gearc check`: a readable listing of an instance model (its JSON form is in
//! `describe_json`).

use super::elab::fmt_num;
use crate::model::{
    Anchor, Axes, BinOp, Coord, Dofs, Expr, InstanceModel, LoadKind, MeshKind, Signal, SpeedFrom,
    UserElement,
};
use std::fmt::Write;

/// Where a body's speed comes from, for the listing.
pub(super) fn speed_from(s: &SpeedFrom) -> String {
    match s {
        SpeedFrom::Stated => "stated".into(),
        SpeedFrom::Derived { via, from } => format!("derived from `{from}` through {via}"),
        SpeedFrom::Frame => "its frame's".into(),
    }
}

/// The model as text: frames, bodies with DOFs, bearings, joints, meshes, loads,
/// outputs, parameters with units, simulation defaults.
pub fn describe(m: &InstanceModel) -> String {
    let mut s = String::new();
    let case = m
        .case
        .as_deref()
        .map(|c| format!(", case {c}"))
        .unwrap_or_default();
    let _ = writeln!(s, "model {}{case}", m.name);
    let _ = writeln!(s, "frames:");
    for f in &m.frames {
        let _ = writeln!(s, "  {}: speed {} rad/s", f.name, expr(m, &f.speed));
    }
    let _ = writeln!(s, "bodies:");
    for b in &m.bodies {
        let r = b
            .base_radius
            .map(|r| format!(", base radius {} m", fmt_num(r)))
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  {}: dofs [{}] in {}, mass {} kg, inertia {} kg*m^2, at ({}, {}) m, speed {} rad/s ({} rpm, {}){r}",
            b.name,
            dofs(b.dofs),
            m.frames[b.frame].name,
            fmt_num(b.mass),
            fmt_num(b.inertia),
            fmt_num(b.position[0]),
            fmt_num(b.position[1]),
            fmt_num(b.speed),
            fmt_num(b.speed * 30.0 / std::f64::consts::PI),
            speed_from(&b.speed_from),
        );
    }
    let _ = writeln!(s, "bearings:");
    for b in &m.bearings {
        let on = match b.anchor {
            Anchor::Ground => "ground".to_string(),
            Anchor::Frame(f) => m.frames[f].name.clone(),
            Anchor::Body(o) => m.bodies[o].name.clone(),
        };
        let _ = writeln!(
            s,
            "  {}: {} on {on}, k [{}, {}] N/m, c [{}, {}] N*s/m, k_rot {} N*m/rad, c_rot {} N*m*s/rad, clearance {} m",
            b.name,
            m.bodies[b.body].name,
            fmt_num(b.stiffness[0]),
            fmt_num(b.stiffness[1]),
            fmt_num(b.damping[0]),
            fmt_num(b.damping[1]),
            fmt_num(b.torsional_stiffness),
            fmt_num(b.torsional_damping),
            fmt_num(b.clearance),
        );
    }
    if !m.joints.is_empty() {
        let _ = writeln!(s, "joints:");
        for j in &m.joints {
            let _ = writeln!(
                s,
                "  {}: {} = {} in [{}]",
                j.name,
                m.bodies[j.b].name,
                m.bodies[j.a].name,
                dofs(j.dofs)
            );
        }
    }
    if !m.elements.is_empty() {
        let _ = writeln!(s, "elements:");
        for el in &m.elements {
            describe_element(&mut s, m, el);
        }
    }
    let _ = writeln!(s, "meshes:");
    for x in &m.meshes {
        let kind = if x.kind == MeshKind::External {
            "external"
        } else {
            "internal"
        };
        let phase = x.phase.map_or("computed".to_string(), fmt_num);
        let _ = writeln!(
            s,
            "  {}: {kind} {} ({}) - {} ({}), module {} m, pressure angle {} rad, base radii [{}, {}] m, k mean {} N/m (min {}, max {}, period {}), c {} N*s/m, drive side {}, phase {phase} + {}",
            x.name,
            m.bodies[x.gear_a].name,
            x.teeth[0],
            m.bodies[x.gear_b].name,
            x.teeth[1],
            fmt_num(x.module),
            fmt_num(x.pressure_angle),
            fmt_num(x.base_radius[0]),
            fmt_num(x.base_radius[1]),
            fmt_num(x.stiffness.mean()),
            fmt_num(x.stiffness.min()),
            fmt_num(x.stiffness.max()),
            fmt_num(x.stiffness.period),
            fmt_num(x.damping),
            fmt_num(x.drive_side),
            fmt_num(x.phase_shift),
        );
    }
    let _ = writeln!(s, "loads:");
    for l in &m.loads {
        let (what, unit) = match l.kind {
            LoadKind::Torque => ("torque", "N*m"),
            LoadKind::ForceX => ("force x", "N"),
            LoadKind::ForceY => ("force y", "N"),
        };
        let _ = writeln!(
            s,
            "  {}: {what} on {} = {} {unit}",
            l.name,
            m.bodies[l.body].name,
            expr(m, &l.value)
        );
    }
    let _ = writeln!(s, "outputs:");
    for o in &m.outputs {
        let _ = writeln!(s, "  {} [{}] = {}", o.name, o.unit, expr(m, &o.expr));
    }
    let _ = writeln!(s, "parameters:");
    for p in &m.parameters {
        let doc = p
            .doc
            .as_deref()
            .map(|d| format!("  \"{d}\""))
            .unwrap_or_default();
        let _ = writeln!(s, "  {} = {} {}{doc}", p.path, fmt_num(p.value), p.unit);
    }
    let sim = &m.simulation;
    let opt = |v: Option<f64>, u: &str| {
        v.map_or("-".to_string(), |v| {
            format!("{} {u}", fmt_num(v)).trim_end().to_string()
        })
    };
    let _ = writeln!(
        s,
        "simulation: t_end {}, rate {}, rtol {}, atol {}",
        opt(sim.t_end, "s"),
        opt(sim.rate, "Hz"),
        opt(sim.rtol, ""),
        opt(sim.atol, "")
    );
    s
}

pub(super) fn dofs(d: Dofs) -> String {
    let mut v = Vec::new();
    if d.x {
        v.push("x");
    }
    if d.y {
        v.push("y");
    }
    if d.rot {
        v.push("rot");
    }
    v.join(" ")
}

/// An expression as source-like text.
pub(super) fn expr(m: &InstanceModel, e: &Expr) -> String {
    match e {
        Expr::Const(v) => fmt_num(*v),
        Expr::Time => "time".into(),
        Expr::Signal(s) => signal(m, s),
        Expr::Neg(a) => format!("-({})", expr(m, a)),
        Expr::Binary(op, a, b) => {
            let o = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
                BinOp::Pow => "^",
            };
            format!("({} {o} {})", expr(m, a), expr(m, b))
        }
        Expr::Call(f, args) => {
            let name = f.name();
            let a: Vec<String> = args.iter().map(|x| expr(m, x)).collect();
            format!("{name}({})", a.join(", "))
        }
    }
}

/// One element instance: its ports and its physics.
fn describe_element(s: &mut String, m: &InstanceModel, el: &UserElement) {
    let ports: Vec<String> = el
        .ports
        .iter()
        .map(|(p, a)| format!("{p} = {}", anchor_name(m, *a)))
        .collect();
    let _ = writeln!(s, "  {}: {}({})", el.name, el.definition, ports.join(", "));
    if let Some(v) = &el.potential {
        let _ = writeln!(s, "    potential = {} J", expr(m, v));
    }
    if let Some(d) = &el.dissipation {
        let _ = writeln!(s, "    dissipation = {} W", expr(m, d));
    }
    for f in &el.forces {
        let (c, unit) = match f.coord {
            Coord::X => ("x", "N"),
            Coord::Y => ("y", "N"),
            Coord::Rot => ("rot", "N*m"),
        };
        let body = &m.bodies[f.body].name;
        let _ = writeln!(s, "    force {c}({body}) = {} {unit}", expr(m, &f.value));
    }
}

pub(super) fn anchor_name(m: &InstanceModel, a: Anchor) -> String {
    match a {
        Anchor::Ground => "ground".to_string(),
        Anchor::Frame(f) => m.frames[f].name.clone(),
        Anchor::Body(o) => m.bodies[o].name.clone(),
    }
}

fn signal(m: &InstanceModel, s: &Signal) -> String {
    match *s {
        Signal::Relative {
            body,
            anchor,
            coord,
            derivative,
        } => {
            let c = match coord {
                Coord::X => "x",
                Coord::Y => "y",
                Coord::Rot => "rot",
            };
            let v = derivative.prefix();
            format!(
                "rel_{v}{c}({}, {})",
                m.bodies[body].name,
                anchor_name(m, anchor)
            )
        }
        Signal::Coord {
            body,
            coord,
            axes,
            derivative,
        } => {
            let c = match coord {
                Coord::X => "x",
                Coord::Y => "y",
                Coord::Rot => "rot",
            };
            let v = derivative.prefix();
            let f = if axes == Axes::Fixed && coord != Coord::Rot {
                "fixed_"
            } else {
                ""
            };
            format!("{f}{v}{c}({})", m.bodies[body].name)
        }
        Signal::BearingForce { bearing, coord } => {
            let c = match coord {
                Coord::X => "bearing_force_x",
                Coord::Y => "bearing_force_y",
                Coord::Rot => "bearing_torque",
            };
            format!("{c}({})", m.bearings[bearing].name)
        }
        Signal::BearingDeflection { bearing, coord } => {
            let suffix = match coord {
                Some(Coord::X) => "_x",
                Some(Coord::Y) => "_y",
                _ => "",
            };
            format!("bearing_deflection{suffix}({})", m.bearings[bearing].name)
        }
        Signal::MeshForce { mesh } => format!("mesh_force({})", m.meshes[mesh].name),
        Signal::MeshDeflection { mesh } => format!("mesh_deflection({})", m.meshes[mesh].name),
        Signal::MeshStiffness { mesh } => format!("mesh_stiffness({})", m.meshes[mesh].name),
    }
}
