//! `body`: a rigid body and its checks.

use super::attrs::AttrVal;
use super::{fmt_num, Allow, Elab, Fail, Ref, Scope, Value, R};
use crate::lang::diag::{codes, Diagnostic};
use crate::lang::syntax::Arg;
use crate::lang::units::Dim;
use crate::model::{Body, Dofs, Span, SpeedFrom};
use std::collections::HashMap;

const BODY_ATTRS: &[&str] = &[
    "mass",
    "inertia",
    "dofs",
    "frame",
    "position",
    "speed",
    "base_radius",
    "massless",
];

impl<'s> Elab<'s> {
    pub(super) fn body(&mut self, full: &str, args: &[Arg], span: &Span, scope: &Scope) -> R<Ref> {
        let a = self.attrs("body", full, args, BODY_ATTRS, scope, Allow::Const);
        let frame = self.body_frame(&a)?;
        let massless = match a.get("massless") {
            None => false,
            Some(v) => match v.value {
                Value::Bool(b) => b,
                Value::Poison => return Err(Fail),
                ref other => {
                    let found = other.describe();
                    return self.fail(
                        Diagnostic::error(
                            codes::WRONG_KIND,
                            format!("`massless` expects `true` or `false`, found {found}"),
                        )
                        .at(&v.span, "not a boolean"),
                    );
                }
            },
        };
        let dofs = self.dofs(
            &a,
            args,
            Dofs {
                x: true,
                y: true,
                rot: true,
            },
        )?;
        let mass = self.body_mass(&a, full, span, massless)?;
        let inertia = self.body_inertia(&a, full, span, dofs.rot && !massless)?;
        let position = match a.get("position") {
            None => [0.0, 0.0],
            Some(v) => self.point(v)?,
        };
        let speed = self.body_speed(&a, full, span, frame)?;
        let speed_from = if a.contains_key("speed") {
            SpeedFrom::Stated
        } else {
            SpeedFrom::Frame
        };
        let base_radius = self.cnum(&a, "base_radius", Dim::LENGTH)?;
        if let Some(r) = base_radius {
            if r <= 0.0 {
                return self.fail(
                    Diagnostic::error(codes::OUT_OF_RANGE, "`base_radius` must be positive")
                        .at(&a["base_radius"].span, "not positive"),
                );
            }
        }
        self.out.bodies.push(Body {
            name: full.into(),
            frame,
            mass,
            inertia,
            dofs,
            position,
            speed,
            speed_from,
            base_radius,
            span: span.clone(),
        });
        Ok(Ref::Body(self.out.bodies.len() - 1))
    }

    /// The index of the body's frame (ground when not given).
    fn body_frame(&mut self, a: &HashMap<String, AttrVal>) -> R<usize> {
        match a.get("frame") {
            None => Ok(0),
            Some(v) => match self.refv(v, "frame", "a frame")? {
                Ref::Ground => Ok(0),
                Ref::Frame(f) => Ok(f),
                r => {
                    let found = Value::Ref(r).describe();
                    self.fail(
                        Diagnostic::error(
                            codes::WRONG_KIND,
                            format!("`frame` expects a frame, found {found}"),
                        )
                        .at(&v.span, "not a frame"),
                    )
                }
            },
        }
    }

    /// The mass, checked against `massless`.
    fn body_mass(
        &mut self,
        a: &HashMap<String, AttrVal>,
        full: &str,
        span: &Span,
        massless: bool,
    ) -> R<f64> {
        let mass = match self.cnum(a, "mass", Dim::MASS)? {
            Some(m) => m,
            None if massless => 0.0,
            None => {
                return self.fail(
                    Diagnostic::error(
                        codes::MISSING,
                        format!("`{full}` needs the attribute `mass`"),
                    )
                    .at(span, "missing `mass`")
                    .hint("a body without mass must say so: `massless = true`"),
                )
            }
        };
        if mass < 0.0 {
            let s = &a["mass"].span;
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!("the mass of `{full}` is negative ({} kg)", fmt_num(mass)),
                )
                .at(s, "negative mass"),
            );
        }
        if mass == 0.0 && !massless {
            let s = &a["mass"].span;
            return self.fail(
                Diagnostic::error(codes::MASSLESS, format!("`{full}` has zero mass"))
                    .at(s, "zero mass")
                    .hint("a massless body must say so: add `massless = true`"),
            );
        }
        if massless && mass != 0.0 {
            let s = &a["mass"].span;
            return self.fail(
                Diagnostic::error(
                    codes::MASSLESS,
                    format!("`{full}` is declared massless but has a mass"),
                )
                .at(s, "remove this or `massless = true`"),
            );
        }
        Ok(mass)
    }

    /// The moment of inertia, required when the body rotates and has mass.
    fn body_inertia(
        &mut self,
        a: &HashMap<String, AttrVal>,
        full: &str,
        span: &Span,
        rotates: bool,
    ) -> R<f64> {
        let inertia = match self.cnum(a, "inertia", Dim::INERTIA)? {
            Some(j) => j,
            None if rotates => {
                return self.fail(
                    Diagnostic::error(
                        codes::MISSING,
                        format!("`{full}` rotates (`rot`) and needs the attribute `inertia`"),
                    )
                    .at(span, "missing `inertia`")
                    .hint("for a solid disc write `inertia = mass * r^2 / 2` with its radius r"),
                )
            }
            None => 0.0,
        };
        if inertia < 0.0 {
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!("the inertia of `{full}` is negative"),
                )
                .at(&a["inertia"].span, "negative inertia"),
            );
        }
        Ok(inertia)
    }

    /// The nominal speed: given, or that of a frame with a constant speed.
    fn body_speed(
        &mut self,
        a: &HashMap<String, AttrVal>,
        full: &str,
        span: &Span,
        frame: usize,
    ) -> R<f64> {
        let frame_speed = self.out.frames[frame].speed.clone();
        if let Some(v) = a.get("speed") {
            self.not_in_hz("speed", v)?;
        }
        match self.cnum(a, "speed", Dim::RATE)? {
            Some(s) => Ok(s),
            None => match frame_speed.as_const() {
                Some(s) => Ok(s),
                None => self.fail(
                    Diagnostic::error(
                        codes::MISSING,
                        format!("`{full}` needs `speed`: its frame's speed varies with time"),
                    )
                    .at(span, "missing `speed`"),
                ),
            },
        }
    }
}
