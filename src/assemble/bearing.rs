//! Bearings: a body joined to the ground, a frame, or a point of another body at the
//! body's nominal centre. Linear spring-dampers per axis, or, with a radial clearance,
//! a contact that acts only while |r| exceeds it (a latched switch with a root function).

use super::builder::Builder;
use super::error::{AssembleError, AssembleErrorKind};
use super::ContactSwitch;
use crate::model::{Anchor, Bearing, Coord, Span};
use crate::symbolic::{NodeId, Unary};

/// Adds bearing `ki`'s forces; a clearance bearing adds its contact switch to `switches`.
pub(super) fn contribute(
    b: &mut Builder,
    ki: usize,
    br: &Bearing,
    switches: &mut Vec<ContactSwitch>,
) -> Result<(), AssembleError> {
    let what = format!("bearing `{}`", br.name);
    let (rel, rot_rel) = relative_motion(b, br.body, br.anchor, &what, &br.span)?;
    b.bearing_rel.push(rel);
    if br.clearance > 0.0 {
        clearance_contact(b, ki, br, rel, switches)?;
    } else {
        for (axis, &r) in rel.iter().enumerate() {
            if br.stiffness[axis] == 0.0 && br.damping[axis] == 0.0 {
                continue;
            }
            let k = b.g.constant(br.stiffness[axis]);
            let c = b.g.constant(br.damping[axis]);
            let f = b.spring(r, k, c);
            let neg = b.g.neg(f);
            let coord = if axis == 0 { Coord::X } else { Coord::Y };
            b.bearing_force.insert((ki, coord), neg);
        }
    }
    if br.torsional_stiffness != 0.0 || br.torsional_damping != 0.0 {
        let k = b.g.constant(br.torsional_stiffness);
        let c = b.g.constant(br.torsional_damping);
        let f = b.spring(rot_rel, k, c);
        let neg = b.g.neg(f);
        b.bearing_force.insert((ki, Coord::Rot), neg);
    }
    Ok(())
}

/// The body's displacement relative to its support point (x, y in the body's frame
/// axes), and its rotation relative to the anchor's: what a bearing between `body` and
/// `anchor` deflects by (also the `rel_x`, `rel_y`, `rel_rot` signals of elements).
/// `what` names the element in messages (`bearing `b``).
pub(super) fn relative_motion(
    b: &mut Builder,
    body_id: usize,
    anchor: Anchor,
    what: &str,
    span: &Span,
) -> Result<([NodeId; 2], NodeId), AssembleError> {
    let m = b.m;
    let body = &m.bodies[body_id];
    let d = b.bodies[body_id].d;
    match anchor {
        Anchor::Ground | Anchor::Frame(_) => {
            let anchor_frame = match anchor {
                Anchor::Frame(f) => f,
                _ => 0,
            };
            let off_centre = body.position[0].hypot(body.position[1]) > 0.0;
            let moving = m.frames[body.frame].speed.as_const() != Some(0.0);
            if anchor_frame != body.frame && off_centre && moving {
                let support = if anchor_frame == 0 {
                    "the ground".to_string()
                } else {
                    format!("frame `{}`", m.frames[anchor_frame].name)
                };
                return Err(AssembleError::new(
                    AssembleErrorKind::BearingOffCentreAnchor,
                    format!(
                        "{what}: `{}` sits off-centre in rotating frame `{}` but is supported on {support}; support it on that frame or on a body in it",
                        body.name, m.frames[body.frame].name
                    ),
                    span,
                ));
            }
            Ok((d, b.bodies[body_id].rot))
        }
        Anchor::Body(o) => {
            let other = &m.bodies[o];
            if other.frame != body.frame {
                return across_frames(b, body_id, o, what, span);
            }
            // The support point is the point of `other` under `body`'s nominal centre:
            // at p_o + d_o + R(rot_o) (p_b - p_o). The spring acts in `other`'s axes, so
            // the relative displacement is R(-rot_o) (p_b + d_b - p_o - d_o) - (p_b - p_o),
            // exact in rot_o: its preload (geometric) stiffness follows by differentiation
            // (docs/equations.md, "Exact planar kinematics").
            let r = [
                body.position[0] - other.position[0],
                body.position[1] - other.position[1],
            ];
            let od = b.bodies[o].d;
            let orot = b.bodies[o].rot;
            let dx = b.g.sub(d[0], od[0]);
            let dy = b.g.sub(d[1], od[1]);
            let back = b.g.neg(orot);
            let [ax, ay] = b.rotate([dx, dy], back);
            let [ox, oy] = turned_offset(b, r, orot);
            let relx = b.g.add(ax, ox);
            let rely = b.g.add(ay, oy);
            let rr = b.g.sub(b.bodies[body_id].rot, orot);
            Ok(([relx, rely], rr))
        }
    }
}

/// (R(-theta) - I) r: how far the offset r from the anchor's centre moves in the
/// anchor's axes when the anchor turns by theta, written with cos(theta) - 1 =
/// -2 sin^2(theta / 2) so that a small angle loses no precision against |r|.
fn turned_offset(b: &mut Builder, r: [f64; 2], theta: NodeId) -> [NodeId; 2] {
    if b.g.as_const(theta) == Some(0.0) || r == [0.0, 0.0] {
        let zero = b.g.constant(0.0);
        return [zero, zero];
    }
    let half = b.g.scale(0.5, theta);
    let sh = b.g.unary(Unary::Sin, half);
    let sh2 = b.g.powi(sh, 2);
    let cm1 = b.g.scale(-2.0, sh2);
    let s = b.g.unary(Unary::Sin, theta);
    let x1 = b.g.scale(r[0], cm1);
    let x2 = b.g.scale(r[1], s);
    let y1 = b.g.scale(-r[0], s);
    let y2 = b.g.scale(r[1], cm1);
    [b.g.add(x1, x2), b.g.add(y1, y2)]
}

/// Relative motion of two bodies described in different frames: allowed only when both
/// centres are on the axis; the other's displacement is rotated into this body's axes.
fn across_frames(
    b: &mut Builder,
    body_id: usize,
    o: usize,
    what: &str,
    span: &Span,
) -> Result<([NodeId; 2], NodeId), AssembleError> {
    let body = &b.m.bodies[body_id];
    let other = &b.m.bodies[o];
    let centred = |p: [f64; 2]| p[0] == 0.0 && p[1] == 0.0;
    if !(centred(body.position) && centred(other.position)) {
        return Err(AssembleError::new(
            AssembleErrorKind::BearingAcrossFrames,
            format!(
                "{what} joins `{}` and `{}`, which are described in different frames and are not both centred on the axis; off-axis bodies in different frames move relative to each other",
                body.name, other.name
            ),
            span,
        ));
    }
    let (of, bf) = (other.frame, body.frame);
    let d = b.bodies[body_id].d;
    let po = b.frame_angle(of, span)?;
    let pb = b.frame_angle(bf, span)?;
    let rel_angle = b.g.sub(po, pb);
    let od = b.rotate(b.bodies[o].d, rel_angle);
    let relx = b.g.sub(d[0], od[0]);
    let rely = b.g.sub(d[1], od[1]);
    let rr = b.g.sub(b.bodies[body_id].rot, b.bodies[o].rot);
    Ok(([relx, rely], rr))
}

/// A radial clearance: potential 1/2 k (rho - D)^2 and dissipation 1/2 c |r'|^2 while
/// rho > D, gated by a contact switch whose guard rho - D is a root function.
fn clearance_contact(
    b: &mut Builder,
    ki: usize,
    br: &Bearing,
    rel: [NodeId; 2],
    switches: &mut Vec<ContactSwitch>,
) -> Result<(), AssembleError> {
    if br.stiffness[0] != br.stiffness[1] || br.damping[0] != br.damping[1] {
        return Err(AssembleError::new(
            AssembleErrorKind::AnisotropicClearance,
            format!(
                "bearing `{}` has a clearance but different x and y stiffness or damping; a radial clearance needs an isotropic bearing",
                br.name
            ),
            &br.span,
        ));
    }
    let rho = b.norm(rel);
    let cl = b.g.constant(br.clearance);
    let guard = b.g.sub(rho, cl);
    let mode = switches.len();
    switches.push(ContactSwitch {
        bearing: br.name.clone(),
        guard,
    });
    let k = b.g.constant(br.stiffness[0]);
    let zero = b.g.constant(0.0);
    let fr = b.g.mul(k, guard);
    b.distribute(rho, fr, Some((mode, guard)));
    let c = b.g.constant(br.damping[0]);
    for (axis, &r) in rel.iter().enumerate() {
        let rate = b.rate(r);
        let f = b.g.mul(c, rate);
        b.distribute(r, f, Some((mode, guard)));
        // Force on the body along this axis: -(k (rho - D) r/rho + c r').
        let kr = b.g.mul(fr, r);
        let krr = b.g.div(kr, rho);
        let tot = b.g.add(krr, f);
        let neg = b.g.neg(tot);
        let coord = if axis == 0 { Coord::X } else { Coord::Y };
        let comp = b.g.switch(mode, guard, neg, zero);
        b.bearing_force.insert((ki, coord), comp);
    }
    Ok(())
}
