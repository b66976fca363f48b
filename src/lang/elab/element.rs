//! Elements written in the language: `element Name { port ...; param ...; potential = ...;
//! dissipation = ...; force x(a) = ... }`, instantiated with `part`. Each instance
//! becomes one [`UserElement`] of the instance model: its ports bound, its parameters
//! numbers, its physics expressions of the ports' coordinates with their units checked
//! (a potential is an energy, a dissipation a power, a force N or N m).

use super::eval::fold;
use super::scope::prescan;
use super::{Allow, Elab, Ref, Scope, Slot, Value, R};
use crate::lang::diag::{codes, Diagnostic};
use crate::lang::syntax::{self as ast, Arg, ExprKind, Item, ItemKind, PhysicsKind};
use crate::lang::units::Dim;
use crate::model::{
    Anchor, BinOp, Coord, Derivative, ElementForce, Expr, Func, Signal, Span, UserElement,
};
use std::rc::Rc;

/// Energy, J = N m.
const ENERGY: Dim = Dim::TORQUE;

/// The declaration of a part: its key in the scope, its index and its full path.
pub(super) type PartDecl = (String, Option<i64>, String);

impl<'s> Elab<'s> {
    /// Elaborates one instance of element `def` (`part name = Def(args)`).
    pub(super) fn element_instance(
        &mut self,
        (key, index, full): PartDecl,
        def: &'s Item,
        model: &ast::Ident,
        args: &[Arg],
        span: &Span,
        scope: &mut Scope,
    ) -> R<()> {
        let ItemKind::Element { body, .. } = &def.kind else {
            return Err(super::Fail);
        };
        let mut child = Scope {
            prefix: format!("{full}."),
            model: model.name.clone(),
            ..Scope::default()
        };
        prescan(body, &mut child.declared);
        self.modifications(args, scope, &mut child);
        let params: Vec<String> = body
            .iter()
            .filter_map(|i| match &i.kind {
                ItemKind::Param { name, .. } | ItemKind::Port { name, .. } => {
                    Some(name.name.clone())
                }
                _ => None,
            })
            .collect();
        self.preset_overrides(&full, &params, &mut child, scope);
        let saved = std::mem::take(&mut self.loops);
        let mut el = UserElement {
            name: full.clone(),
            definition: model.name.clone(),
            ports: Vec::new(),
            potential: None,
            dissipation: None,
            forces: Vec::new(),
            span: span.clone(),
        };
        let mut ok = true;
        for item in body {
            ok &= self.element_item(item, &mut child, &mut el).is_ok();
        }
        self.loops = saved;
        self.unused_modifications(&mut child, &format!("element `{}`", model.name), &params);
        self.instances.push((full, model.name.clone(), params));
        self.bind(scope, key, index, Value::Instance(Rc::new(child)), span);
        if ok {
            self.out.elements.push(el);
        }
        Ok(())
    }

    /// One statement of an element body.
    fn element_item(&mut self, item: &'s Item, child: &mut Scope, el: &mut UserElement) -> R<()> {
        match &item.kind {
            ItemKind::Param { name, value, doc } => {
                self.in_element = true;
                let r = self.param(name, value.as_ref(), doc, child);
                self.in_element = false;
                r
            }
            ItemKind::Port { name, value, doc } => {
                let given_at = child.mods.get(&name.name).map(|m| m.1.clone());
                self.param(name, value.as_ref(), doc, child)?;
                match self.port_binding(name, given_at.as_ref(), child) {
                    Ok(anchor) => {
                        el.ports.push((name.name.clone(), anchor));
                        Ok(())
                    }
                    Err(f) => {
                        // Later uses of the port fail silently.
                        self.bind(child, name.name.clone(), None, Value::Poison, &name.span);
                        Err(f)
                    }
                }
            }
            ItemKind::Physics {
                kind,
                target,
                value,
                ..
            } => {
                self.in_element = true;
                let r = self.physics(*kind, target.as_ref(), value, &item.span, child, el);
                self.in_element = false;
                r
            }
            _ => self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    "an element body holds only `port`, `param`, `potential`, `dissipation` and `force`",
                )
                .at(&item.span, "not allowed in an element")
                .hint("build bodies, bearings and meshes in a `model`; an element connects them"),
            ),
        }
    }

    /// What a port was bound to: a body, a frame or the ground.
    fn port_binding(
        &mut self,
        name: &ast::Ident,
        given_at: Option<&Span>,
        child: &Scope,
    ) -> R<Anchor> {
        let v = match child.slots.get(&name.name) {
            Some(Slot::One(v, _)) => v.clone(),
            _ => Value::Poison,
        };
        match v {
            Value::Ref(Ref::Ground) => Ok(Anchor::Ground),
            Value::Ref(Ref::Frame(f)) => Ok(Anchor::Frame(f)),
            Value::Ref(Ref::Body(b)) => Ok(Anchor::Body(b)),
            Value::Poison => Err(super::Fail),
            other => {
                let found = other.describe();
                self.fail(
                    Diagnostic::error(
                        codes::WRONG_KIND,
                        format!(
                            "port `{}{}` connects a body, a frame or the ground, found {found}",
                            child.prefix, name.name
                        ),
                    )
                    .at(
                        given_at.unwrap_or(&name.span),
                        "not a body, frame or the ground",
                    )
                    .hint(format!(
                        "bind it where the element is instantiated: `{} = some_body`",
                        name.name
                    )),
                )
            }
        }
    }

    /// `potential = V`, `dissipation = D` or `force x(a) = F`, with its unit checked.
    fn physics(
        &mut self,
        kind: PhysicsKind,
        target: Option<&ast::Expr>,
        value: &ast::Expr,
        span: &Span,
        child: &Scope,
        el: &mut UserElement,
    ) -> R<()> {
        let v = self.eval(value, child, Allow::State)?;
        let Value::Num(expr, dim) = v else {
            return self.not_number(&v, &value.span);
        };
        if kind == PhysicsKind::Force && expr == Expr::Const(0.0) {
            // A zero force adds nothing, also on a DOF the body does not have (an element
            // with optional force components).
            return Ok(());
        }
        let (want, what) = match kind {
            PhysicsKind::Potential => (ENERGY, "a potential is an energy (J = N*m)"),
            PhysicsKind::Dissipation => (
                ENERGY.over(Dim::TIME),
                "a dissipation function is a power (W = N*m/s)",
            ),
            PhysicsKind::Force => match self.force_target(target, child, span)? {
                (_, Coord::Rot) => (Dim::TORQUE, "a force on a rotation is a torque (N*m)"),
                _ => (Dim::FORCE, "a force on a translation is in N"),
            },
        };
        if dim != want {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_DIMENSION,
                    format!(
                        "the {} of element `{}` has the wrong unit: {what}, found {}",
                        kind.keyword(),
                        el.name,
                        dim.describe()
                    ),
                )
                .at(&value.span, format!("in {dim}, expected {want}")),
            );
        }
        match kind {
            PhysicsKind::Potential => {
                if reads_velocity(&expr) {
                    return self.fail(
                        Diagnostic::error(
                            codes::ELEMENT,
                            format!("the potential of element `{}` reads a velocity", el.name),
                        )
                        .at(&value.span, "depends on a velocity")
                        .hint("a potential depends on coordinates and time; write velocity terms in `dissipation` or `force`"),
                    );
                }
                self.once(&mut el.potential, expr, kind, span)
            }
            PhysicsKind::Dissipation => self.once(&mut el.dissipation, expr, kind, span),
            PhysicsKind::Force => {
                let (body, coord) = self.force_target(target, child, span)?;
                el.forces.push(ElementForce {
                    body,
                    coord,
                    value: expr,
                    span: span.clone(),
                });
                Ok(())
            }
        }
    }

    /// Stores a potential or dissipation, refusing a second one.
    fn once(&mut self, slot: &mut Option<Expr>, e: Expr, kind: PhysicsKind, span: &Span) -> R<()> {
        if slot.is_some() {
            return self.fail(
                Diagnostic::error(
                    codes::DUPLICATE,
                    format!("an element has one `{}`", kind.keyword()),
                )
                .at(span, "second one")
                .hint("add the terms in one expression"),
            );
        }
        *slot = Some(e);
        Ok(())
    }

    /// The coordinate `x(a)`, `y(a)` or `rot(a)` a `force` acts on (a body's DOF).
    fn force_target(
        &mut self,
        target: Option<&ast::Expr>,
        child: &Scope,
        span: &Span,
    ) -> R<(usize, Coord)> {
        let bad = |e: &mut Self, at: &Span| {
            e.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    "a `force` acts on one coordinate of a port: `force x(a) = ...`, `y(a)` or `rot(a)`",
                )
                .at(at, "not a port coordinate"),
            )
        };
        let Some(t) = target else {
            return bad(self, span);
        };
        let ExprKind::Call(f, args) = &t.kind else {
            return bad(self, &t.span);
        };
        let coord = match f.name.as_str() {
            "x" => Coord::X,
            "y" => Coord::Y,
            "rot" => Coord::Rot,
            _ => return bad(self, &t.span),
        };
        let [ast::CallArg::Pos(port)] = args.as_slice() else {
            return bad(self, &t.span);
        };
        let body = match self.eval(port, child, Allow::Const)? {
            Value::Ref(Ref::Body(b)) => b,
            other => {
                let found = other.describe();
                return self.fail(
                    Diagnostic::error(
                        codes::ELEMENT,
                        format!("a `force` acts on a body, found {found}"),
                    )
                    .at(&port.span, "not a body")
                    .hint("a port bound to the ground or a frame does not move; its reaction needs no force"),
                );
            }
        };
        let dofs = self.out.bodies[body].dofs;
        let has = match coord {
            Coord::X => dofs.x,
            Coord::Y => dofs.y,
            Coord::Rot => dofs.rot,
        };
        if !has {
            return self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    format!(
                        "`{}` has no `{}` DOF for this force",
                        self.out.bodies[body].name, f.name
                    ),
                )
                .at(&t.span, "DOF not declared"),
            );
        }
        Ok((body, coord))
    }
}

impl<'s> Elab<'s> {
    /// `table(u, x = [...], y = [...])` in an element: the piecewise-linear function of
    /// `u` through the points (x_i, y_i), extended linearly past both ends, written as
    /// y_0 + s_0 (u - x_0) + sum_i (s_i - s_(i-1)) gap(u, x_i) so that each breakpoint is
    /// a contact switch whose crossing the integrator locates (docs/elements.md). With
    /// `integral` (`table_integral`), its integral from x_0: y_0 (u - x_0) +
    /// s_0 (u - x_0)^2 / 2 + sum_i (s_i - s_(i-1)) gap(u, x_i)^2 / 2, a potential whose
    /// force is the table.
    pub(super) fn coordinate_table(
        &mut self,
        integral: bool,
        args: &[ast::CallArg],
        e: &ast::Expr,
        scope: &Scope,
        allow: Allow,
    ) -> R<Value> {
        let usage = "write `table(u, x = [...], y = [...])`";
        let [ast::CallArg::Pos(arg), ast::CallArg::Named(xa), ast::CallArg::Named(ya)] = args
        else {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_KIND,
                    "a table of a coordinate takes `u, x = [...], y = [...]`",
                )
                .at(&e.span, usage),
            );
        };
        if xa.name.name != "x" || ya.name.name != "y" {
            return self.fail(
                Diagnostic::error(
                    codes::UNKNOWN_ATTRIBUTE,
                    "a table of a coordinate takes `x` then `y`",
                )
                .at(&xa.name.span, usage),
            );
        }
        if !self.in_element {
            return self.fail(
                Diagnostic::error(
                    codes::ELEMENT,
                    "a table of a coordinate is allowed only in an `element` body",
                )
                .at(&e.span, "outside an element")
                .hint("tables of time take named arguments only: `table(period = 1, x = [...], y = [...])`"),
            );
        }
        let Value::Num(u, du) = self.eval(arg, scope, allow)? else {
            return self.fail(
                Diagnostic::error(codes::WRONG_KIND, "the argument of a table is a number")
                    .at(&arg.span, "not a number"),
            );
        };
        let (xs, dx) = self.constant_list(&xa.value, scope)?;
        let (ys, dy) = self.constant_list(&ya.value, scope)?;
        if dx != du {
            return self.fail(
                Diagnostic::error(
                    codes::UNIT_MISMATCH,
                    format!(
                        "the table's x are {}, its argument {}",
                        dx.describe(),
                        du.describe()
                    ),
                )
                .at(&xa.value.span, format!("in {dx}, expected {du}")),
            );
        }
        let sorted = xs.windows(2).all(|w| w[0] < w[1]);
        if xs.len() < 2 || xs.len() != ys.len() || !sorted {
            return self.fail(
                Diagnostic::error(
                    codes::TABLE,
                    "a table of a coordinate needs at least two points, as many y as x, and strictly increasing x",
                )
                .at(&e.span, "bad table"),
            );
        }
        let slope = |i: usize| (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
        // A ramp r of the kink at x_i (or of the start): r in the table, r^2 / 2 in its
        // integral.
        let ramp = |r: Expr| {
            if integral {
                fold(
                    BinOp::Mul,
                    Expr::Const(0.5),
                    fold(BinOp::Pow, r, Expr::Const(2.0)),
                )
            } else {
                r
            }
        };
        let from_start = fold(BinOp::Sub, u.clone(), Expr::Const(xs[0]));
        let level = if integral {
            fold(BinOp::Mul, Expr::Const(ys[0]), from_start.clone())
        } else {
            Expr::Const(ys[0])
        };
        let mut f = fold(
            BinOp::Add,
            level,
            fold(BinOp::Mul, Expr::Const(slope(0)), ramp(from_start)),
        );
        for (i, &at) in xs.iter().enumerate().take(xs.len() - 1).skip(1) {
            let kink = slope(i) - slope(i - 1);
            if kink == 0.0 {
                continue;
            }
            let g = Expr::Call(Func::Gap, vec![u.clone(), Expr::Const(at)]);
            f = fold(BinOp::Add, f, fold(BinOp::Mul, Expr::Const(kink), ramp(g)));
        }
        let dim = if integral { dy.times(dx) } else { dy };
        Ok(Value::Num(f, dim))
    }

    /// A list of constant numbers of one dimension (a table's x or y).
    fn constant_list(&mut self, e: &ast::Expr, scope: &Scope) -> R<(Vec<f64>, Dim)> {
        let v = self.eval(e, scope, Allow::Const)?;
        let Value::List(items) = v else {
            return self.fail(
                Diagnostic::error(codes::WRONG_KIND, "expected a list of numbers")
                    .at(&e.span, "not a list"),
            );
        };
        let mut out = Vec::new();
        let mut dim = None;
        for it in items {
            match it {
                Value::Num(Expr::Const(x), d) if dim.is_none_or(|k| k == d) => {
                    dim = Some(d);
                    out.push(x);
                }
                _ => {
                    return self.fail(
                        Diagnostic::error(
                            codes::TABLE,
                            "a table's points are constant numbers of one unit",
                        )
                        .at(&e.span, "here"),
                    )
                }
            }
        }
        Ok((out, dim.unwrap_or(Dim::NONE)))
    }
}

/// Whether an expression reads a velocity signal.
fn reads_velocity(e: &Expr) -> bool {
    match e {
        Expr::Signal(Signal::Coord { derivative, .. } | Signal::Relative { derivative, .. }) => {
            *derivative != Derivative::Value
        }
        Expr::Neg(a) => reads_velocity(a),
        Expr::Binary(_, a, b) => reads_velocity(a) || reads_velocity(b),
        Expr::Call(_, a) => a.iter().any(reads_velocity),
        _ => false,
    }
}
