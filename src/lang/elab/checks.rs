//! Whole-model checks after elaboration (warnings).

use super::{fmt_num, Elab};
use crate::lang::diag::{codes, Diagnostic};

impl<'s> Elab<'s> {
    pub(super) fn checks(&mut self) {
        for (i, b) in self.out.bodies.iter().enumerate() {
            // Held in translation by a bearing (as its body or its anchor) or a joint; a
            // mesh alone does not hold a body's centre (W0002, docs/language.md).
            let translates = b.dofs.x || b.dofs.y;
            let supported = !translates
                || self
                    .out
                    .bearings
                    .iter()
                    .any(|br| br.body == i || br.anchor == crate::model::Anchor::Body(i))
                || self
                    .out
                    .joints
                    .iter()
                    .any(|j| (j.a == i || j.b == i) && (j.dofs.x || j.dofs.y))
                || self.out.elements.iter().any(|el| {
                    el.ports
                        .iter()
                        .any(|p| p.1 == crate::model::Anchor::Body(i))
                });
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
