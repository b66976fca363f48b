//! Whole-model checks after elaboration (warnings).

use super::{fmt_num, Elab};
use crate::lang::diag::{codes, Diagnostic};

impl<'s> Elab<'s> {
    pub(super) fn checks(&mut self) {
        // Held in translation by a bearing (as its body or its anchor) or a joint; a
        // mesh alone does not hold a body's centre (W0002, docs/language.md). One pass
        // over the supports, so the check is linear in the model's size.
        let mut held = vec![false; self.out.bodies.len()];
        for br in &self.out.bearings {
            held[br.body] = true;
            if let crate::model::Anchor::Body(o) = br.anchor {
                held[o] = true;
            }
        }
        for j in self.out.joints.iter().filter(|j| j.dofs.x || j.dofs.y) {
            held[j.a] = true;
            held[j.b] = true;
        }
        for el in &self.out.elements {
            for p in &el.ports {
                if let crate::model::Anchor::Body(b) = p.1 {
                    held[b] = true;
                }
            }
        }
        for (i, b) in self.out.bodies.iter().enumerate() {
            let supported = !(b.dofs.x || b.dofs.y) || held[i];
            if !supported {
                let d = Diagnostic::warning(
                    codes::UNSUPPORTED,
                    format!(
                        "body `{}` has no bearing or joint: nothing holds its centre",
                        b.name
                    ),
                )
                .at(&b.span, "floats freely")
                .hint("add a `bearing` on it, unless it is meant to float");
                self.diags.push(d);
            }
        }
        for m in &self.out.meshes {
            for (k, &g) in [m.gear_a, m.gear_b].iter().enumerate() {
                let b = &self.out.bodies[g];
                if let Some(r) = b.base_radius {
                    if (r - m.base_radius[k]).abs() > 0.01 * m.base_radius[k] {
                        let d = Diagnostic::warning(
                            codes::BASE_RADIUS,
                            format!(
                                "`{}` has base radius {} m but mesh `{}` gives {} m",
                                b.name,
                                fmt_num(r),
                                m.name,
                                fmt_num(m.base_radius[k])
                            ),
                        )
                        .at(
                            &m.span,
                            "module * teeth * cos(pressure angle) / 2 disagrees",
                        );
                        self.diags.push(d);
                    }
                }
            }
        }
    }
}
