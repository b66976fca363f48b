//! Elements written in the language (`element ... { potential = ...; dissipation = ... }`):
//! their generalised forces by virtual work, derived symbolically in the same graph as the
//! built-ins. A potential V(q, t) adds -dV/dq_i to coordinate i, a Rayleigh dissipation
//! D(q, v, t) adds -dD/dv_i, and a stated `force` adds itself to its coordinate. A `gap`
//! in any of them registers its switching function as a contact switch (see
//! `Builder::call`), exactly as a clearance bearing does.

use super::builder::Builder;
use super::error::{AssembleError, AssembleErrorKind};
use crate::model::UserElement;
use crate::symbolic::{NodeId, Wrt};

/// Adds one element's generalised forces; returns them per coordinate (index, term) for
/// `gearc equations`.
pub(super) fn contribute(
    b: &mut Builder,
    el: &UserElement,
) -> Result<Vec<(usize, NodeId)>, AssembleError> {
    b.owner = el.name.clone();
    b.gap_modes.clear();
    let mut terms: Vec<Vec<NodeId>> = vec![Vec::new(); b.n];
    if let Some(v) = &el.potential {
        let v = b.expr(v, &el.span)?;
        gradient_forces(b, v, 0, &mut terms);
    }
    if let Some(d) = &el.dissipation {
        let d = b.expr(d, &el.span)?;
        gradient_forces(b, d, b.n, &mut terms);
    }
    for f in &el.forces {
        let value = b.expr(&f.value, &f.span)?;
        let Some(i) = b.layout.of(f.body, f.coord) else {
            return Err(AssembleError::new(
                AssembleErrorKind::ElementMissingDof,
                format!(
                    "element `{}` states a force on a DOF that `{}` does not have",
                    el.name, b.m.bodies[f.body].name
                ),
                &f.span,
            ));
        };
        terms[i].push(value);
    }
    b.owner.clear();
    let mut out = Vec::new();
    for (i, t) in terms.into_iter().enumerate() {
        if t.is_empty() {
            continue;
        }
        b.forces[i].extend_from_slice(&t);
        let sum = b.g.sum(&t);
        out.push((i, sum));
    }
    Ok(out)
}

/// Q_i -= d f / d y_(offset + i) for every coordinate i: the potential's gradient in the
/// coordinates (offset 0) or the dissipation's in the velocities (offset n).
fn gradient_forces(b: &mut Builder, f: NodeId, offset: usize, terms: &mut [Vec<NodeId>]) {
    for (i, t) in terms.iter_mut().enumerate() {
        let d = b.diff.diff(&mut b.g, f, Wrt::Var((offset + i) as u32));
        if b.g.as_const(d) == Some(0.0) {
            continue;
        }
        t.push(b.g.neg(d));
    }
}
