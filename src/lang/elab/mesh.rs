//! `mesh`: a gear pair, its tooth counts and its stiffness.

use super::attrs::AttrVal;
use super::{fmt_num, Allow, Elab, Fail, Ref, Scope, Value, R};
use crate::lang::diag::{codes, Diagnostic};
use crate::lang::syntax::Arg;
use crate::lang::units::Dim;
use crate::mesh_stiffness::{Crack, GearSpec, PairSpec};
use crate::model::{Expr, Mesh, MeshKind, Span, Table};

const MESH_ATTRS: &[&str] = &[
    "a",
    "b",
    "kind",
    "teeth",
    "module",
    "pressure_angle",
    "stiffness",
    "damping",
    "drive_side",
    "phase",
    "phase_shift",
];

impl<'s> Elab<'s> {
    pub(super) fn mesh(&mut self, full: &str, args: &[Arg], span: &Span, scope: &Scope) -> R<Ref> {
        let a = self.attrs("mesh", full, args, MESH_ATTRS, scope, Allow::Const);
        let ga = self.body_attr(&a, "a", full, span);
        let gb = self.body_attr(&a, "b", full, span);
        let (ga, gb) = (ga?, gb?);
        if ga == gb {
            return self.fail(
                Diagnostic::error(
                    codes::SELF_LINK,
                    format!("`{full}` meshes `{}` with itself", self.out.bodies[ga].name),
                )
                .at(&a["b"].span, "the same gear as `a`"),
            );
        }
        let kind = match self
            .word(args, "kind", &["external", "internal"])?
            .as_deref()
        {
            Some("internal") => MeshKind::Internal,
            _ => MeshKind::External,
        };
        let tv = self.required(&a, "teeth", full, span)?;
        let teeth = self.teeth(tv, kind)?;
        let module = self.cnum(&a, "module", Dim::LENGTH)?;
        let Some(module) = module else {
            self.required(&a, "module", full, span)?;
            return Err(Fail);
        };
        if module <= 0.0 {
            return self.fail(
                Diagnostic::error(codes::OUT_OF_RANGE, "`module` must be positive")
                    .at(&a["module"].span, "not positive"),
            );
        }
        let pa = self.angle(&a, "pressure_angle", 20f64.to_radians())?;
        if pa <= 0.0 {
            return self.fail(
                Diagnostic::error(codes::OUT_OF_RANGE, "`pressure_angle` must be positive")
                    .at(&a["pressure_angle"].span, "not positive"),
            );
        }
        let base_radius = [
            module * f64::from(teeth[0]) * pa.cos() / 2.0,
            module * f64::from(teeth[1]) * pa.cos() / 2.0,
        ];
        let damping = self.nonneg(&a, "damping", Dim::DAMPING, 0.0)?;
        let drive_side = self.cnum(&a, "drive_side", Dim::NONE)?.unwrap_or(1.0);
        if drive_side != 1.0 && drive_side != -1.0 {
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!(
                        "`drive_side` must be +1 or -1, found {}",
                        fmt_num(drive_side)
                    ),
                )
                .at(&a["drive_side"].span, "not +1 or -1"),
            );
        }
        let phase = self.cnum(&a, "phase", Dim::NONE)?;
        let phase_shift = self.cnum(&a, "phase_shift", Dim::NONE)?.unwrap_or(0.0);
        let kv = self.required(&a, "stiffness", full, span)?;
        let stiffness = match &kv.value {
            Value::Table(t) => t.clone(),
            Value::Pe(pe) => {
                let spec = PairSpec {
                    kind,
                    a: GearSpec {
                        teeth: teeth[0],
                        module,
                        pressure_angle: pa,
                        face_width: pe.face_width,
                        youngs_modulus: pe.youngs_modulus,
                        poisson: pe.poisson,
                    },
                    b: GearSpec {
                        teeth: teeth[1],
                        module,
                        pressure_angle: pa,
                        face_width: pe.face_width,
                        youngs_modulus: pe.youngs_modulus,
                        poisson: pe.poisson,
                    },
                    crack: (pe.crack > 0.0).then_some(Crack {
                        gear: pe.crack_gear,
                        level: pe.crack,
                        angle: pe.crack_angle,
                    }),
                    fillet_foundation: pe.fillet_foundation,
                };
                let span = kv.span.clone();
                self.pair_table(spec, full, &span)?
            }
            Value::Num(Expr::Const(k), d) if *d == Dim::STIFFNESS => {
                Table::new(1.0, vec![0.0, 1.0], vec![*k, *k]).map_err(|_| Fail)?
            }
            Value::Poison => return Err(Fail),
            other => {
                let found = other.describe();
                return self.fail(
                    Diagnostic::error(codes::WRONG_KIND, format!("`stiffness` of a mesh expects a table, found {found}"))
                        .at(&kv.span, "not a stiffness")
                        .hint("use `table(...)`, `csv(\"file.csv\")`, `potential_energy(...)` or a constant in N/m"),
                );
            }
        };
        if stiffness.min() < 0.0 {
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!("the stiffness of `{full}` is negative somewhere"),
                )
                .at(&kv.span, "negative stiffness"),
            );
        }
        self.out.meshes.push(Mesh {
            name: full.into(),
            gear_a: ga,
            gear_b: gb,
            kind,
            teeth,
            module,
            pressure_angle: pa,
            base_radius,
            drive_side,
            stiffness,
            damping,
            phase,
            phase_shift,
            span: span.clone(),
        });
        Ok(Ref::Mesh(self.out.meshes.len() - 1))
    }

    pub(super) fn teeth(&mut self, v: &AttrVal, kind: MeshKind) -> R<[u32; 2]> {
        let items = match &v.value {
            Value::List(items) if items.len() == 2 => items.clone(),
            Value::Poison => return Err(Fail),
            other => {
                let found = other.describe();
                return self.fail(
                    Diagnostic::error(
                        codes::WRONG_KIND,
                        format!("`teeth` expects `[teeth_a, teeth_b]`, found {found}"),
                    )
                    .at(&v.span, "write e.g. `teeth = [19, 31]`"),
                );
            }
        };
        let mut t = [0u32; 2];
        for (k, it) in items.iter().enumerate() {
            let gear = ["a", "b"][k];
            let n = match it {
                Value::Num(Expr::Const(x), d)
                    if *d == Dim::NONE && x.fract() == 0.0 && *x >= 0.0 && *x < 1e6 =>
                {
                    *x as u32
                }
                Value::Num(Expr::Const(x), d) if *d == Dim::NONE && x.fract() == 0.0 => {
                    let message = if *x < 0.0 {
                        format!("gear `{gear}` has a negative tooth count ({x:.0})")
                    } else {
                        format!("gear `{gear}` has {x:.0} teeth; gearc allows at most 999999")
                    };
                    return self.fail(
                        Diagnostic::error(codes::TEETH, message)
                            .at(&v.span, "not a tooth count")
                            .hint("write the number of teeth of each gear: `teeth = [teeth_a, teeth_b]`"),
                    );
                }
                _ => {
                    return self.fail(
                        Diagnostic::error(codes::NOT_INTEGER, "tooth counts must be whole numbers")
                            .at(&v.span, "not a whole number"),
                    )
                }
            };
            t[k] = n;
        }
        for (k, &n) in t.iter().enumerate() {
            if n < 12 {
                let gear = ["a", "b"][k];
                return self.fail(
                    Diagnostic::error(
                        codes::TEETH,
                        format!("gear `{gear}` has {n} teeth; at least 12 are needed"),
                    )
                    .at(&v.span, "too few teeth")
                    .hint(
                        "standard 20 deg teeth with fewer than about 12 teeth cannot mesh properly",
                    ),
                );
            }
        }
        if kind == MeshKind::Internal && t[0] <= t[1] + 2 {
            return self.fail(
                Diagnostic::error(codes::TEETH, format!("the internal gear (`a`, {} teeth) must have more teeth than the gear inside it ({})", t[0], t[1]))
                    .at(&v.span, "internal gear too small")
                    .hint("for an internal mesh, `a` is the internal (ring) gear"),
            );
        }
        Ok(t)
    }

    pub(super) fn pair_table(&mut self, spec: PairSpec, full: &str, span: &Span) -> R<Table> {
        if let Some((_, t)) = self.pe_cache.iter().find(|(s, _)| *s == spec) {
            return t.clone().ok_or(Fail);
        }
        match self.stiffness.get(&spec) {
            Ok(p) => {
                self.pe_cache.push((spec, Some(p.table.clone())));
                Ok(p.table.clone())
            }
            Err(e) => {
                self.pe_cache.push((spec, None));
                self.fail(
                    Diagnostic::error(
                        codes::STIFFNESS,
                        format!("cannot compute the mesh stiffness of `{full}`: {e}"),
                    )
                    .at(span, "computed here"),
                )
            }
        }
    }
}
