//! Calls of built-in functions: mathematics (the table [`Func::TABLE`], shared with
//! `assemble`), `polar`, `sum`, the table constructors and the state signals.

use super::eval::fold;
use super::{Allow, Elab, Fail, Ref, Scope, Value, MAX_RANGE, R};
use crate::lang::diag::{codes, did_you_mean, Diagnostic};
use crate::lang::syntax::{self as ast, CallArg};
use crate::lang::units::Dim;
use crate::model::{path, Anchor, Axes, BinOp, Coord, Derivative, Expr, Func, Signal, Span};

/// Built-ins that are not in [`Func::TABLE`]: `polar` and the constructors with their
/// own argument rules.
const SPECIAL: &[&str] = &[
    "polar",
    "sum",
    "table",
    "table_integral",
    "csv",
    "potential_energy",
];

/// The state signals, allowed only in `output`; each takes one component.
const SIGNALS: &[&str] = &[
    "x",
    "y",
    "rot",
    "vx",
    "vy",
    "vrot",
    "ax",
    "ay",
    "arot",
    "fixed_x",
    "fixed_y",
    "fixed_vx",
    "fixed_vy",
    "fixed_ax",
    "fixed_ay",
    "bearing_force_x",
    "bearing_force_y",
    "bearing_torque",
    "bearing_deflection_x",
    "bearing_deflection_y",
    "bearing_deflection",
    "mesh_force",
    "mesh_deflection",
    "mesh_stiffness",
    "rel_x",
    "rel_y",
    "rel_rot",
    "rel_vx",
    "rel_vy",
    "rel_vrot",
    "rel_ax",
    "rel_ay",
    "rel_arot",
];

/// A coordinate signal's name without its `fixed_` or `rel_` prefix (`vx`, `arot`) split
/// into the derivative it reads and the coordinate (`x`, `y`, `rot`).
fn split_derivative(name: &str) -> (Derivative, Coord) {
    let (derivative, rest) = match name.split_at_checked(1) {
        Some(("v", rest)) => (Derivative::Velocity, rest),
        Some(("a", rest)) => (Derivative::Acceleration, rest),
        _ => (Derivative::Value, name),
    };
    let coord = match rest {
        "x" => Coord::X,
        "y" => Coord::Y,
        _ => Coord::Rot,
    };
    (derivative, coord)
}

/// The dimension of a coordinate's value (a length, or a plain angle) differentiated in
/// time as `derivative` says.
fn coordinate_dim(coord: Coord, derivative: Derivative) -> Dim {
    let base = if coord == Coord::Rot {
        Dim::NONE
    } else {
        Dim::LENGTH
    };
    match derivative {
        Derivative::Value => base,
        Derivative::Velocity => base.over(Dim::TIME),
        Derivative::Acceleration => base.over(Dim::TIME).over(Dim::TIME),
    }
}

/// Whether a value is a constant number (a `gap` of constants needs no switch).
fn is_constant(v: &Value) -> bool {
    matches!(v, Value::Num(Expr::Const(_), _))
}

/// Every function name the language knows, in the order of the "did you mean" hints.
fn function_names() -> impl Iterator<Item = &'static str> {
    Func::TABLE
        .iter()
        .map(|f| f.1)
        .chain(SPECIAL.iter().copied())
        .chain(SIGNALS.iter().copied())
}

impl<'s> Elab<'s> {
    /// A call `f(args)`: dispatches to the constructors, checks the name and the number
    /// of arguments, then evaluates a mathematical function, `polar` or a state signal.
    pub(super) fn call(
        &mut self,
        f: &ast::Ident,
        args: &[CallArg],
        e: &ast::Expr,
        scope: &Scope,
        allow: Allow,
    ) -> R<Value> {
        let name = f.name.as_str();
        match name {
            "sum" => return self.sum(args, e, scope, allow),
            "table" | "table_integral" if matches!(args.first(), Some(CallArg::Pos(_))) => {
                return self.coordinate_table(name == "table_integral", args, e, scope, allow)
            }
            "table" | "csv" | "potential_energy" => return self.table_call(name, args, e, scope),
            _ => {}
        }
        let func = Func::from_name(name);
        let two = name == "polar" || name.starts_with("rel_");
        let arity = func.map_or(if two { 2 } else { 1 }, Func::arity);
        if func.is_none() && !function_names().any(|n| n == name) {
            let mut d =
                Diagnostic::error(codes::UNKNOWN_NAME, format!("unknown function `{name}`"))
                    .at(&f.span, "not a function");
            d.hint = did_you_mean(name, function_names());
            return self.fail(d);
        }
        let vals = self.positional(name, args, scope, allow)?;
        if vals.len() != arity {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_KIND,
                    format!("`{name}` takes {arity} argument(s), found {}", vals.len()),
                )
                .at(&e.span, "wrong number of arguments"),
            );
        }
        match func {
            Some(Func::Gap | Func::Engaged)
                if !self.in_element && vals.iter().any(|v| !is_constant(&v.0)) =>
            {
                self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    format!("`{name}(...)` is a contact of an element; it is allowed only in an `element` body"),
                )
                .at(&e.span, "outside an element")
                .hint("write the contact in an `element` (docs/elements.md) and instantiate it with `part`"),
                )
            }
            Some(func) => self.math(func, name, vals, e),
            None if name == "polar" => self.polar(&vals, e),
            None if name.starts_with("rel_") => self.relative(name, &vals, e, allow),
            None => self.signal(name, &vals, e, allow),
        }
    }

    /// Evaluates positional arguments; named arguments and ranges are errors here.
    fn positional(
        &mut self,
        name: &str,
        args: &[CallArg],
        scope: &Scope,
        allow: Allow,
    ) -> R<Vec<(Value, Span)>> {
        let mut vals = Vec::new();
        for a in args {
            match a {
                CallArg::Pos(x) => vals.push((self.eval(x, scope, allow)?, x.span.clone())),
                CallArg::Named(a) => {
                    return self.fail(
                        Diagnostic::error(
                            codes::UNKNOWN_ATTRIBUTE,
                            format!("`{name}` takes no named arguments"),
                        )
                        .at(&a.name.span, "named argument"),
                    )
                }
                CallArg::Range(v, ..) => {
                    return self.fail(
                        Diagnostic::error(
                            codes::SYNTAX,
                            format!("`{} in ...` is allowed only in `sum`", v.name),
                        )
                        .at(&v.span, "here"),
                    )
                }
            }
        }
        Ok(vals)
    }

    /// `polar(r, angle)`: the point `[r cos(angle), r sin(angle)]`.
    fn polar(&mut self, vals: &[(Value, Span)], e: &ast::Expr) -> R<Value> {
        let (r, a) = (&vals[0], &vals[1]);
        let (Value::Num(Expr::Const(r0), dr), Value::Num(Expr::Const(a0), da)) = (&r.0, &a.0)
        else {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_KIND,
                    "`polar(r, angle)` needs two constant numbers",
                )
                .at(&e.span, "here"),
            );
        };
        if *da != Dim::NONE {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_DIMENSION,
                    format!(
                        "the angle of `polar` must be a plain number (rad), found {}",
                        da.describe()
                    ),
                )
                .at(&a.1, "not an angle"),
            );
        }
        Ok(Value::List(vec![
            Value::Num(Expr::Const(r0 * a0.cos()), *dr),
            Value::Num(Expr::Const(r0 * a0.sin()), *dr),
        ]))
    }

    /// A state signal `x(body)`, `mesh_force(mesh)`, ...: allowed only in `output`.
    fn signal(
        &mut self,
        name: &str,
        vals: &[(Value, Span)],
        e: &ast::Expr,
        allow: Allow,
    ) -> R<Value> {
        if allow < Allow::State {
            return self.fail(
                Diagnostic::error(
                    codes::NOT_CONSTANT,
                    format!(
                        "`{name}(...)` reads the simulated state; it is allowed only in `output`"
                    ),
                )
                .at(&e.span, "state-dependent"),
            );
        }
        let (target, span) = (&vals[0].0, vals[0].1.clone());
        let r = match target {
            Value::Ref(r) => *r,
            Value::Poison => return Err(Fail),
            other => {
                let found = other.describe();
                return self.fail(
                    Diagnostic::error(
                        codes::WRONG_KIND,
                        format!("`{name}` expects a component, found {found}"),
                    )
                    .at(&span, "not a component"),
                );
            }
        };
        if self.in_element {
            if let Some(v) = self.port_signal(name, r, &span)? {
                return Ok(v);
            }
        }
        let (sig, dim) = match (name, r) {
            (
                "x" | "y" | "rot" | "vx" | "vy" | "vrot" | "ax" | "ay" | "arot" | "fixed_x"
                | "fixed_y" | "fixed_vx" | "fixed_vy" | "fixed_ax" | "fixed_ay",
                Ref::Body(body),
            ) => {
                let (derivative, c) = split_derivative(name.trim_start_matches("fixed_"));
                let axes = if name.starts_with("fixed_") {
                    Axes::Fixed
                } else {
                    Axes::Body
                };
                (
                    Signal::Coord {
                        body,
                        coord: c,
                        axes,
                        derivative,
                    },
                    coordinate_dim(c, derivative),
                )
            }
            ("bearing_force_x", Ref::Bearing(b)) => (
                Signal::BearingForce {
                    bearing: b,
                    coord: Coord::X,
                },
                Dim::FORCE,
            ),
            ("bearing_force_y", Ref::Bearing(b)) => (
                Signal::BearingForce {
                    bearing: b,
                    coord: Coord::Y,
                },
                Dim::FORCE,
            ),
            ("bearing_torque", Ref::Bearing(b)) => (
                Signal::BearingForce {
                    bearing: b,
                    coord: Coord::Rot,
                },
                Dim::TORQUE,
            ),
            ("bearing_deflection_x", Ref::Bearing(b)) => (
                Signal::BearingDeflection {
                    bearing: b,
                    coord: Some(Coord::X),
                },
                Dim::LENGTH,
            ),
            ("bearing_deflection_y", Ref::Bearing(b)) => (
                Signal::BearingDeflection {
                    bearing: b,
                    coord: Some(Coord::Y),
                },
                Dim::LENGTH,
            ),
            ("bearing_deflection", Ref::Bearing(b)) => (
                Signal::BearingDeflection {
                    bearing: b,
                    coord: None,
                },
                Dim::LENGTH,
            ),
            ("mesh_force", Ref::Mesh(m)) => (Signal::MeshForce { mesh: m }, Dim::FORCE),
            ("mesh_deflection", Ref::Mesh(m)) => (Signal::MeshDeflection { mesh: m }, Dim::LENGTH),
            ("mesh_stiffness", Ref::Mesh(m)) => (Signal::MeshStiffness { mesh: m }, Dim::STIFFNESS),
            _ => {
                let want = if name.starts_with("bearing") {
                    "a bearing"
                } else if name.starts_with("mesh") {
                    "a mesh"
                } else {
                    "a body"
                };
                let found = Value::Ref(r).describe();
                return self.fail(
                    Diagnostic::error(
                        codes::WRONG_KIND,
                        format!("`{name}` expects {want}, found {found}"),
                    )
                    .at(&span, format!("not {want}")),
                );
            }
        };
        Ok(Value::Num(Expr::Signal(sig), dim))
    }

    /// In an element, a coordinate signal of a port bound to the ground or a frame: 0
    /// (such a port does not move against its own axes). None for a body or a signal
    /// elements do not read.
    fn port_signal(&mut self, name: &str, r: Ref, span: &Span) -> R<Option<Value>> {
        let coordinate = matches!(name, "x" | "y" | "rot" | "vx" | "vy" | "vrot");
        if !coordinate {
            return self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    format!("an element reads its ports' coordinates; `{name}` is not one"),
                )
                .at(span, "not a port coordinate")
                .hint("use x, y, rot, vx, vy, vrot or rel_x, rel_y, rel_rot, rel_vx, rel_vy, rel_vrot"),
            );
        }
        if !matches!(r, Ref::Ground | Ref::Frame(_)) {
            return Ok(None);
        }
        let (derivative, coord) = split_derivative(name);
        let dim = coordinate_dim(coord, derivative);
        Ok(Some(Value::Num(Expr::Const(0.0), dim)))
    }

    /// `rel_x(a, b)` and the other relative-motion signals: `a`'s displacement against
    /// the point of `b` under `a`'s nominal centre, in `b`'s axes, as a bearing between
    /// them deflects (`b` a body, a frame or the ground).
    fn relative(
        &mut self,
        name: &str,
        vals: &[(Value, Span)],
        e: &ast::Expr,
        allow: Allow,
    ) -> R<Value> {
        if allow < Allow::State {
            return self.fail(
                Diagnostic::error(
                    codes::NOT_CONSTANT,
                    format!(
                        "`{name}(...)` reads the simulated state; it is allowed only in `output` and elements"
                    ),
                )
                .at(&e.span, "state-dependent"),
            );
        }
        let mut refs = Vec::new();
        for (v, span) in vals {
            match v {
                Value::Ref(r) => refs.push((*r, span.clone())),
                Value::Poison => return Err(Fail),
                other => {
                    let found = other.describe();
                    return self.fail(
                        Diagnostic::error(
                            codes::WRONG_KIND,
                            format!(
                                "`{name}` expects a body and what it moves against, found {found}"
                            ),
                        )
                        .at(span, "not a body, frame or the ground"),
                    );
                }
            }
        }
        let anchor = match refs[1].0 {
            Ref::Ground => Anchor::Ground,
            Ref::Frame(f) => Anchor::Frame(f),
            Ref::Body(o) => Anchor::Body(o),
            other => return self.not_port(name, other, &refs[1].1),
        };
        let (derivative, coord) = split_derivative(name.trim_start_matches("rel_"));
        if self.in_element && derivative == Derivative::Acceleration {
            return self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    format!("an element's physics cannot read an acceleration (`{name}`)"),
                )
                .at(&e.span, "an acceleration")
                .hint("an element's forces depend on coordinates, velocities and time; accelerations are outputs"),
            );
        }
        let dim = coordinate_dim(coord, derivative);
        let body = match refs[0].0 {
            Ref::Body(b) => b,
            // A ground or frame port moving against its anchor: no displacement.
            Ref::Ground | Ref::Frame(_) if self.in_element => {
                return Ok(Value::Num(Expr::Const(0.0), dim))
            }
            other => return self.not_port(name, other, &refs[0].1),
        };
        if anchor == Anchor::Body(body) {
            return self.fail(
                Diagnostic::error(
                    codes::SELF_LINK,
                    format!("`{name}` of a body against itself is always 0"),
                )
                .at(&e.span, "the same body twice"),
            );
        }
        Ok(Value::Num(
            Expr::Signal(Signal::Relative {
                body,
                anchor,
                coord,
                derivative,
            }),
            dim,
        ))
    }

    fn not_port<T>(&mut self, name: &str, r: Ref, span: &Span) -> R<T> {
        let found = Value::Ref(r).describe();
        self.fail(
            Diagnostic::error(
                codes::WRONG_KIND,
                format!("`{name}` expects a body, a frame or the ground, found {found}"),
            )
            .at(span, "not a body, frame or the ground"),
        )
    }

    /// Checks a path function's arguments: an angle and a positive width (or decay
    /// angle), both plain numbers (rad), the width at most one turn for `hann_path`.
    fn path_arguments(&mut self, name: &str, vals: &[(Value, Span)], dims: &[Dim]) -> R<Dim> {
        for (k, d) in dims.iter().enumerate() {
            if *d != Dim::NONE {
                return self.fail(
                    Diagnostic::error(
                        codes::UNIT_MISMATCH,
                        format!(
                            "`{name}` needs angles (plain numbers, rad), found {}",
                            d.describe()
                        ),
                    )
                    .at(&vals[k].1, format!("in {d}")),
                );
            }
        }
        let Value::Num(width, _) = &vals[1].0 else {
            return Ok(Dim::NONE);
        };
        let Some(w) = width.as_const() else {
            return self.fail(
                Diagnostic::error(
                    codes::NOT_CONSTANT,
                    format!("the width of `{name}` must be a constant"),
                )
                .at(&vals[1].1, "depends on time or the state"),
            );
        };
        let turn = 2.0 * std::f64::consts::PI;
        if w.is_nan() || w <= 0.0 || (name == "hann_path" && w > turn) {
            let range = if name == "hann_path" {
                "in (0, 2 pi]"
            } else {
                "positive"
            };
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!("the width of `{name}` is {w} rad; it must be {range}"),
                )
                .at(&vals[1].1, "out of range"),
            );
        }
        Ok(Dim::NONE)
    }

    pub(super) fn math(
        &mut self,
        func: Func,
        name: &str,
        vals: Vec<(Value, Span)>,
        e: &ast::Expr,
    ) -> R<Value> {
        let mut xs = Vec::new();
        let mut dims = Vec::new();
        for (v, s) in &vals {
            match v {
                Value::Num(x, d) => {
                    xs.push(x.clone());
                    dims.push(*d);
                }
                other => return self.not_number(other, s),
            }
        }
        let dim = match func {
            Func::Sqrt => match dims[0].sqrt() {
                Some(d) => d,
                None => {
                    return self.fail(
                        Diagnostic::error(
                            codes::UNIT_MISMATCH,
                            format!("cannot take the square root of {}", dims[0].describe()),
                        )
                        .at(&vals[0].1, format!("in {}", dims[0])),
                    )
                }
            },
            Func::Sin | Func::Cos | Func::Tan | Func::Exp | Func::Log => {
                if dims[0] != Dim::NONE {
                    return self.fail(
                        Diagnostic::error(
                            codes::UNIT_MISMATCH,
                            format!(
                                "`{name}` needs a plain number, found {}",
                                dims[0].describe()
                            ),
                        )
                        .at(&vals[0].1, format!("in {}", dims[0])),
                    );
                }
                Dim::NONE
            }
            Func::Abs => dims[0],
            Func::HannPath | Func::DecayPath => self.path_arguments(name, &vals, &dims)?,
            Func::Atan2 | Func::Min | Func::Max | Func::Gap | Func::Engaged => {
                if dims[0] != dims[1] {
                    return self.fail(
                        Diagnostic::error(
                            codes::UNIT_MISMATCH,
                            format!(
                                "the arguments of `{name}` differ: {} and {}",
                                dims[0].describe(),
                                dims[1].describe()
                            ),
                        )
                        .at(&e.span, format!("{} and {}", dims[0], dims[1])),
                    );
                }
                if func == Func::Atan2 || func == Func::Engaged {
                    Dim::NONE
                } else {
                    dims[0].plus(dims[1])
                }
            }
        };
        let consts: Option<Vec<f64>> = xs.iter().map(Expr::as_const).collect();
        let r = match consts {
            Some(c) => {
                let v = match func {
                    Func::Sqrt => c[0].sqrt(),
                    Func::Sin => c[0].sin(),
                    Func::Cos => c[0].cos(),
                    Func::Tan => c[0].tan(),
                    Func::Atan2 => c[0].atan2(c[1]),
                    Func::Exp => c[0].exp(),
                    Func::Log => c[0].ln(),
                    Func::Abs => c[0].abs(),
                    Func::Min => c[0].min(c[1]),
                    Func::Max => c[0].max(c[1]),
                    Func::Gap => (c[0] - c[1]).max(0.0),
                    Func::Engaged => f64::from(u8::from(c[0] > c[1])),
                    Func::HannPath => path::hann_path(c[0], c[1]),
                    Func::DecayPath => path::decay_path(c[0], c[1]),
                };
                self.finite(v, &e.span)?;
                Expr::Const(v)
            }
            None => Expr::Call(func, xs),
        };
        Ok(Value::Num(r, dim))
    }

    pub(super) fn sum(
        &mut self,
        args: &[CallArg],
        e: &ast::Expr,
        scope: &Scope,
        allow: Allow,
    ) -> R<Value> {
        let [CallArg::Range(var, from, to), CallArg::Pos(body)] = args else {
            return self.fail(
                Diagnostic::error(codes::WRONG_KIND, "`sum` takes a range and an expression")
                    .at(&e.span, "write `sum(i in 1:4, x(gear[i]))`"),
            );
        };
        let a = self.int(from, scope, "the first value of the range")?;
        let b = self.int(to, scope, "the last value of the range")?;
        if b - a >= MAX_RANGE {
            return self.fail(
                Diagnostic::error(codes::OUT_OF_RANGE, "the range is too long")
                    .at(&to.span, format!("at most {MAX_RANGE}")),
            );
        }
        if b < a {
            // Its zero would have no unit to add to the terms around it.
            return self.fail(
                Diagnostic::error(
                    codes::OUT_OF_RANGE,
                    format!("`sum` over the empty range {a}:{b} has no terms"),
                )
                .at(&to.span, format!("{b} is below the first value {a}"))
                .hint("is a count (such as an array's size) zero or negative?"),
            );
        }
        self.count_iterations(b - a + 1, &e.span)?;
        let mut acc: Option<(Expr, Dim)> = None;
        for i in a..=b {
            self.loops.push((var.name.clone(), i as f64));
            let v = self.eval(body, scope, allow);
            self.loops.pop();
            let (x, d) = match v? {
                Value::Num(x, d) => (x, d),
                other => return self.not_number(&other, &body.span),
            };
            acc = Some(match acc {
                None => (x, d),
                Some((s, sd)) => {
                    if sd != d {
                        return self.fail(
                            Diagnostic::error(
                                codes::UNIT_MISMATCH,
                                format!(
                                    "the terms of `sum` differ: {} and {}",
                                    sd.describe(),
                                    d.describe()
                                ),
                            )
                            .at(&body.span, "here"),
                        );
                    }
                    (fold(BinOp::Add, s, x), sd.plus(d))
                }
            });
        }
        let (x, d) = acc.unwrap_or((Expr::Const(0.0), Dim::NONE));
        Ok(Value::Num(x, d))
    }
}
