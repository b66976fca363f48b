//! Whole-model consistency of the drive train, after elaboration: speeds that the
//! meshes and joints contradict, gears that cannot engage where they are placed, gears
//! on two coaxial mates that cannot be assembled at their angles, and neighbours whose
//! tip circles overlap. Every rule is about meshes, gears and joints in general: none
//! knows what a planetary gearbox is.

use super::{fmt_num, Elab};
use crate::lang::diag::{codes, Diagnostic};
use crate::model::{InstanceModel, Mesh, MeshKind, SpeedFrom};
use std::f64::consts::PI;

/// Relative tolerance of a speed or distance check.
const REL_TOL: f64 = 1e-6;

/// A body's nominal speed relative to a frame, in rad/s, and the frame's speed.
fn relative_speed(m: &InstanceModel, body: usize, frame: usize) -> Option<(f64, f64)> {
    let w = m.frames[frame].speed.as_const()?;
    Some((m.bodies[body].speed - w, w))
}

/// The frame in which both gears' centres are fixed (where the mesh's line of centres
/// lives), from the mesh kinematics; None when the geometry is not fixed (assembly
/// reports that).
fn mesh_frame(m: &InstanceModel, mesh: &Mesh) -> Option<usize> {
    crate::model::kinematics::mesh_kinematics(m, mesh)
        .ok()
        .map(|k| k.frame)
}

/// Radians per second as rad/s and rpm, for messages.
fn speed_text(w: f64) -> String {
    format!("{} rad/s ({} rpm)", fmt_num(w), fmt_num(w * 30.0 / PI))
}

impl Elab<'_> {
    /// Runs every consistency rule, pushing errors and warnings.
    pub(super) fn consistency(&mut self) {
        derive_speeds(&mut self.out);
        let m = &self.out;
        let mut diags = Vec::new();
        for mesh in &m.meshes {
            if let Some(f) = mesh_frame(m, mesh) {
                diags.extend(mesh_speeds(m, mesh, f));
                diags.extend(mesh_distance(m, mesh));
            }
        }
        diags.extend(joint_speeds(m));
        diags.extend(assembly(m));
        diags.extend(tip_overlaps(m));
        self.diags.extend(diags);
    }
}

/// A speed relation between two bodies: w_b - W = ratio (w_a - W), with W the speed of
/// the frame it holds in (a mesh's line of centres; 0 and ratio 1 for a joint).
struct SpeedLink {
    a: usize,
    b: usize,
    ratio: f64,
    frame_speed: f64,
    via: String,
}

/// The speed relations of the meshes (in frames of constant speed) and of the joints
/// that tie rotations.
fn speed_links(m: &InstanceModel) -> Vec<SpeedLink> {
    let meshes = m.meshes.iter().filter_map(|mesh| {
        let w = m.frames[mesh_frame(m, mesh)?].speed.as_const()?;
        let sign = match mesh.kind {
            MeshKind::External => -1.0,
            MeshKind::Internal => 1.0,
        };
        Some(SpeedLink {
            a: mesh.gear_a,
            b: mesh.gear_b,
            ratio: sign * mesh.teeth[0] as f64 / mesh.teeth[1] as f64,
            frame_speed: w,
            via: format!("mesh `{}`", mesh.name),
        })
    });
    let joints = m.joints.iter().filter(|j| j.dofs.rot).map(|j| SpeedLink {
        a: j.a,
        b: j.b,
        ratio: 1.0,
        frame_speed: 0.0,
        via: format!("joint `{}`", j.name),
    });
    meshes.chain(joints).collect()
}

/// Derives the speed of every body the model does not state from the meshes and joints
/// that connect it to a body of known speed (stated, or one without a rotation of its
/// own, which turns with its frame), pass after pass until nothing changes. A body no
/// relation reaches keeps its frame's speed. Contradictions among the stated speeds are
/// then reported by the speed checks.
fn derive_speeds(m: &mut InstanceModel) {
    let links = speed_links(m);
    let mut known: Vec<bool> = m
        .bodies
        .iter()
        .map(|b| b.speed_from != SpeedFrom::Frame || !b.dofs.rot)
        .collect();
    loop {
        let mut changed = false;
        for l in &links {
            let (from, to, speed) = match (known[l.a], known[l.b]) {
                (true, false) => {
                    let w = l.frame_speed + l.ratio * (m.bodies[l.a].speed - l.frame_speed);
                    (l.a, l.b, w)
                }
                (false, true) => {
                    let w = l.frame_speed + (m.bodies[l.b].speed - l.frame_speed) / l.ratio;
                    (l.b, l.a, w)
                }
                _ => continue,
            };
            let source = m.bodies[from].name.clone();
            let body = &mut m.bodies[to];
            body.speed = speed;
            body.speed_from = SpeedFrom::Derived {
                via: l.via.clone(),
                from: source,
            };
            known[to] = true;
            changed = true;
        }
        if !changed {
            return;
        }
    }
}

/// A mesh's speed ratio: (w_a - W) Z_a = -(w_b - W) Z_b (external) or +(w_b - W) Z_b
/// (internal), in the frame W of its line of centres.
fn mesh_speeds(m: &InstanceModel, mesh: &Mesh, frame: usize) -> Option<Diagnostic> {
    let (ra, w) = relative_speed(m, mesh.gear_a, frame)?;
    let (rb, _) = relative_speed(m, mesh.gear_b, frame)?;
    let (za, zb) = (mesh.teeth[0] as f64, mesh.teeth[1] as f64);
    let sign = match mesh.kind {
        MeshKind::External => -1.0,
        MeshKind::Internal => 1.0,
    };
    let want_b = sign * ra * za / zb;
    let scale = ra.abs().max(rb.abs()).max(want_b.abs());
    if scale == 0.0 || (rb - want_b).abs() <= REL_TOL * scale {
        return None;
    }
    let (a, b) = (&m.bodies[mesh.gear_a], &m.bodies[mesh.gear_b]);
    let frame_note = if w != 0.0 {
        format!(
            " (relative to frame `{}` at {})",
            m.frames[frame].name,
            speed_text(w)
        )
    } else {
        String::new()
    };
    Some(
        Diagnostic::error(
            codes::SPEED_CONTRADICTION,
            format!(
                "mesh `{}`: `{}` turns at {}{frame_note}, so with {} : {} teeth `{}` must turn at {}, but its speed is {}",
                mesh.name,
                a.name,
                speed_text(ra + w),
                mesh.teeth[0],
                mesh.teeth[1],
                b.name,
                speed_text(want_b + w),
                speed_text(rb + w)
            ),
        )
        .at(&mesh.span, "the teeth fix this speed ratio")
        .hint(format!(
            "give `{}` speed = {} rad/s, or leave its `speed` out and gearc derives it from `{}`'s",
            b.name,
            fmt_num(want_b + w),
            a.name
        )),
    )
}

/// A joint that ties rotations of bodies with different nominal speeds.
fn joint_speeds(m: &InstanceModel) -> Vec<Diagnostic> {
    m.joints
        .iter()
        .filter(|j| j.dofs.rot)
        .filter_map(|j| {
            let (wa, wb) = (m.bodies[j.a].speed, m.bodies[j.b].speed);
            let scale = wa.abs().max(wb.abs());
            if scale == 0.0 || (wa - wb).abs() <= REL_TOL * scale {
                return None;
            }
            Some(
                Diagnostic::error(
                    codes::SPEED_CONTRADICTION,
                    format!(
                        "joint `{}` ties the rotations of `{}` ({}) and `{}` ({}); tied bodies turn at one speed",
                        j.name,
                        m.bodies[j.a].name,
                        speed_text(wa),
                        m.bodies[j.b].name,
                        speed_text(wb)
                    ),
                )
                .at(&j.span, "a rigid tie")
                .hint("give both bodies the same speed"),
            )
        })
        .collect()
}

/// The centre distance against the standard one, m (Z_a +- Z_b) / 2.
fn mesh_distance(m: &InstanceModel, mesh: &Mesh) -> Option<Diagnostic> {
    let (pa, pb) = (
        m.bodies[mesh.gear_a].position,
        m.bodies[mesh.gear_b].position,
    );
    let l = (pb[0] - pa[0]).hypot(pb[1] - pa[1]);
    let (za, zb) = (mesh.teeth[0] as f64, mesh.teeth[1] as f64);
    let md = mesh.module;
    let (standard, base, reach_ok) = match mesh.kind {
        MeshKind::External => {
            let tips = md * (za + zb) / 2.0 + 2.0 * md;
            (
                md * (za + zb) / 2.0,
                mesh.base_radius[0] + mesh.base_radius[1],
                l < tips,
            )
        }
        MeshKind::Internal => {
            // The ring's tip circle is r_a - m, the gear's r_b + m: they must cross.
            let gap = (md * za / 2.0 - md) - (md * zb / 2.0 + md);
            (
                md * (za - zb) / 2.0,
                mesh.base_radius[0] - mesh.base_radius[1],
                l > gap,
            )
        }
    };
    if (l - standard).abs() <= REL_TOL * standard {
        return None;
    }
    let names = format!(
        "`{}` and `{}`",
        m.bodies[mesh.gear_a].name, m.bodies[mesh.gear_b].name
    );
    if !reach_ok || l <= base {
        let why = if l <= base {
            "closer than their base circles allow (no involute contact)"
        } else {
            "too far apart for their teeth to reach"
        };
        return Some(
            Diagnostic::error(
                codes::CANNOT_ENGAGE,
                format!(
                    "mesh `{}`: {names} are {} m apart, {why}; with module {} m and {} : {} teeth the centre distance is {} m",
                    mesh.name,
                    fmt_num(l),
                    fmt_num(md),
                    mesh.teeth[0],
                    mesh.teeth[1],
                    fmt_num(standard)
                ),
            )
            .at(&mesh.span, "these gears cannot engage")
            .hint(format!("place the gears {} m apart", fmt_num(standard))),
        );
    }
    let operating = (base / l).acos();
    Some(
        Diagnostic::warning(
            codes::OFF_STANDARD_DISTANCE,
            format!(
                "mesh `{}`: {names} are {} m apart, not the standard {} m; they mesh at an operating pressure angle of {} deg (not {} deg)",
                mesh.name,
                fmt_num(l),
                fmt_num(standard),
                fmt_num(operating.to_degrees()),
                fmt_num(mesh.pressure_angle.to_degrees())
            ),
        )
        .at(&mesh.span, "off the standard centre distance")
        .hint("if this is not meant (profile-shifted gears), place the gears at the standard distance"),
    )
}

/// Gears between one pair of coaxial mates: ((inner, outer), [(gear, angle, internal mesh)]).
type MateGroup = ((usize, usize), Vec<(usize, f64, usize)>);

/// A gear meshing externally with `a` and internally with `c` (coaxial with `a`): each
/// such gear sits at an angle psi; two of them at psi_1 and psi_2 can both mesh only if
/// (Z_a + Z_c) (psi_2 - psi_1) / 2 pi is whole.
fn assembly(m: &InstanceModel) -> Vec<Diagnostic> {
    let mut groups: Vec<MateGroup> = Vec::new();
    for ext in m.meshes.iter().filter(|x| x.kind == MeshKind::External) {
        for (k, int) in m
            .meshes
            .iter()
            .enumerate()
            .filter(|(_, x)| x.kind == MeshKind::Internal)
        {
            let (inner, outer, gear) = (ext.gear_a, int.gear_a, ext.gear_b);
            if int.gear_b != gear || m.bodies[inner].position != m.bodies[outer].position {
                continue;
            }
            let p = m.bodies[gear].position;
            let c = m.bodies[inner].position;
            let psi = (p[1] - c[1]).atan2(p[0] - c[0]);
            match groups.iter_mut().find(|g| g.0 == (inner, outer)) {
                Some(g) => g.1.push((gear, psi, k)),
                None => groups.push(((inner, outer), vec![(gear, psi, k)])),
            }
        }
    }
    let mut out = Vec::new();
    for ((inner, outer), gears) in groups {
        let ext = m
            .meshes
            .iter()
            .find(|x| x.gear_a == inner && x.gear_b == gears[0].0);
        let int = &m.meshes[gears[0].2];
        let Some(ext) = ext else { continue };
        let sum = (ext.teeth[0] + int.teeth[0]) as f64;
        let (g0, psi0, _) = gears[0];
        for &(g, psi, k) in &gears[1..] {
            let turns = sum * (psi - psi0).rem_euclid(2.0 * PI) / (2.0 * PI);
            if (turns - turns.round()).abs() <= 1e-6 * sum {
                continue;
            }
            let n = gears.len();
            let mut hint = format!(
                "equally spaced, {n} gears need {} + {} a multiple of {n}",
                ext.teeth[0], int.teeth[0]
            );
            let fits: Vec<String> = (2..=12)
                .filter(|d| (ext.teeth[0] + int.teeth[0]).is_multiple_of(*d))
                .map(|d| d.to_string())
                .collect();
            hint += &format!(
                "; {} teeth assemble {} equally spaced gears",
                sum,
                fits.join(", ")
            );
            // Changing both mates by d teeth keeps the gear's size and adds 2 d.
            let total = ext.teeth[0] + int.teeth[0];
            let more = (1..n as u32).find(|d| (total + 2 * d).is_multiple_of(n as u32));
            if let Some(d) = more {
                hint += &format!(
                    "; or give `{}` and `{}` {d} more teeth each (sum {})",
                    m.bodies[inner].name,
                    m.bodies[outer].name,
                    total + 2 * d
                );
            }
            out.push(
                Diagnostic::error(
                    codes::ASSEMBLY,
                    format!(
                        "`{}` and `{}` cannot both mesh with `{}` and `{}`: {} deg apart, (Z {} + Z {}) x {} / 360 = {} is not whole",
                        m.bodies[g0].name,
                        m.bodies[g].name,
                        m.bodies[inner].name,
                        m.bodies[outer].name,
                        fmt_num(((psi - psi0).rem_euclid(2.0 * PI)).to_degrees()),
                        ext.teeth[0],
                        int.teeth[0],
                        fmt_num(((psi - psi0).rem_euclid(2.0 * PI)).to_degrees()),
                        fmt_num(turns)
                    ),
                )
                .at(&m.meshes[k].span, "this gear's teeth fall between its mates' teeth")
                .hint(hint),
            );
            break;
        }
    }
    out
}

/// Gears meshing with one common gear whose tip circles overlap each other.
fn tip_overlaps(m: &InstanceModel) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for (i, x) in m.meshes.iter().enumerate() {
        for y in &m.meshes[i + 1..] {
            if x.gear_a != y.gear_a || x.gear_b == y.gear_b || x.kind != y.kind {
                continue;
            }
            let (b1, b2) = (&m.bodies[x.gear_b], &m.bodies[y.gear_b]);
            if b1.frame != b2.frame {
                continue;
            }
            let d = (b1.position[0] - b2.position[0]).hypot(b1.position[1] - b2.position[1]);
            let tips = x.module * (x.teeth[1] as f64 / 2.0 + 1.0)
                + y.module * (y.teeth[1] as f64 / 2.0 + 1.0);
            if d < tips {
                out.push(
                    Diagnostic::error(
                        codes::TIPS_OVERLAP,
                        format!(
                            "`{}` and `{}` are {} m apart but their tip circles need {} m: the gears would collide",
                            b1.name,
                            b2.name,
                            fmt_num(d),
                            fmt_num(tips)
                        ),
                    )
                    .at(&y.span, "overlaps a neighbour")
                    .hint("use fewer or smaller gears around the common one"),
                );
            }
        }
    }
    out
}
