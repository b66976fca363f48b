//! Statements: parameters, part instances, outputs, `simulation`, loops.

use super::scope::prescan;
use super::{
    fmt_num, misplaced, Allow, Elab, Fail, Scope, Value, MAX_INSTANCE_DEPTH, MAX_RANGE, R,
};
use crate::lang::diag::{codes, did_you_mean, Diagnostic};
use crate::lang::syntax::{self as ast, Arg, CompKind, DeclName, Item, ItemKind};
use crate::lang::units::Dim;
use crate::model::{Coord, Expr, Output, ParameterValue, Signal, Span};
use std::rc::Rc;

const SIM_ATTRS: &[&str] = &["t_end", "rate", "rtol", "atol"];

impl<'s> Elab<'s> {
    pub(super) fn items(&mut self, items: &'s [Item], scope: &mut Scope, top: bool) {
        for item in items {
            // A failed statement has already reported; continue with the next one.
            let _ = self.item(item, scope, top);
        }
    }

    pub(super) fn item(&mut self, item: &'s Item, scope: &mut Scope, top: bool) -> R<()> {
        let misplaced = |what: &str| misplaced(what, &item.span);
        match &item.kind {
            ItemKind::Import { .. }
            | ItemKind::Model { .. }
            | ItemKind::Element { .. }
            | ItemKind::Case { .. }
                if top =>
            {
                Ok(())
            }
            ItemKind::Element { .. } => self.fail(misplaced("an `element` definition")),
            ItemKind::Port { .. } | ItemKind::Physics { .. } => self.fail(
                Diagnostic::error(
                    codes::MISPLACED,
                    "`port`, `potential`, `dissipation` and `force` belong in an `element` body",
                )
                .at(&item.span, "not in an element")
                .hint(
                    "define `element Name { ... }` at the top level and instantiate it with `part`",
                ),
            ),
            ItemKind::Import { .. } => self.fail(misplaced("`import`")),
            ItemKind::Model { .. } => self.fail(misplaced("a `model` definition")),
            ItemKind::Case { .. } => self.fail(misplaced("`case`")),
            ItemKind::Simulation { args } => {
                if top && self.loops.is_empty() {
                    self.simulation(args, &item.span, scope)
                } else {
                    self.fail(misplaced("`simulation`"))
                }
            }
            ItemKind::Param { name, value, doc } => self.param(name, value.as_ref(), doc, scope),
            ItemKind::Component {
                kind, name, args, ..
            } => self.component(*kind, name, args, &item.span, scope),
            ItemKind::Part {
                name, model, args, ..
            } => self.part(name, model, args, &item.span, scope),
            ItemKind::Output {
                name,
                value,
                primary,
                ..
            } => self.output(name, value, *primary, &item.span, scope),
            ItemKind::For {
                var,
                from,
                to,
                body,
            } => {
                let a = self.int(from, scope, "the first value of the loop")?;
                let b = self.int(to, scope, "the last value of the loop")?;
                if b - a >= MAX_RANGE {
                    return self.fail(
                        Diagnostic::error(
                            codes::OUT_OF_RANGE,
                            format!("a loop of {} iterations", b - a + 1),
                        )
                        .at(&to.span, format!("at most {MAX_RANGE} iterations")),
                    );
                }
                self.count_iterations(b - a + 1, &item.span)?;
                for v in a..=b {
                    self.loops.push((var.name.clone(), v as f64));
                    self.items(body, scope, false);
                    self.loops.pop();
                }
                Ok(())
            }
        }
    }

    pub(super) fn param(
        &mut self,
        name: &ast::Ident,
        default: Option<&ast::Expr>,
        doc: &Option<String>,
        scope: &mut Scope,
    ) -> R<()> {
        let decl = DeclName {
            name: name.clone(),
            index: None,
        };
        let (key, _, path) = self.decl(&decl, scope)?;
        self.known_paths.push(path.clone());
        // In an element a parameter may name an expression of the ports' motion.
        let allow = if self.in_element {
            Allow::State
        } else {
            Allow::Time
        };
        let default_v = default.map(|e| self.eval(e, scope, allow));
        // A part argument: replaced by an override of the same path, if any.
        let modification = scope.mods.remove(&key);
        let expected = match (&default_v, &modification) {
            (Some(Ok(Value::Num(_, d))), _) => Some(*d),
            (None, Some((Value::Num(x, d), _))) if !(*d == Dim::NONE && *x == Expr::Const(0.0)) => {
                Some(*d)
            }
            _ => None,
        };
        let value = if let Some((v, span, cmdline)) = scope.preset.remove(&key) {
            self.overridden(&path, Ok(v), &span, cmdline, expected)
        } else if let Some((e, cmdline)) = self.take_override(&path) {
            let v = self.eval(&e, scope, Allow::Time);
            self.overridden(&path, v, &e.span, cmdline, expected)
        } else if let Some((v, span)) = modification {
            self.modified(&key, v, &span, expected, scope)
        } else {
            match default_v {
                Some(v) => v,
                None => self.fail(
                    Diagnostic::error(codes::MISSING, format!("parameter `{path}` has no value"))
                        .at(&name.span, "declared without a default")
                        .hint(format!("give it a value where `{}` is instantiated: `part name = {}({} = ...)`", scope.model, scope.model, key)),
                ),
            }
        };
        let value = value.unwrap_or(Value::Poison);
        if let Value::Num(Expr::Const(v), d) = &value {
            self.out.parameters.push(ParameterValue {
                path,
                value: *v,
                unit: d.to_string(),
                doc: doc.clone(),
            });
        }
        self.bind(scope, key, None, value, &name.span);
        Ok(())
    }

    pub(super) fn part(
        &mut self,
        decl: &DeclName,
        model: &ast::Ident,
        args: &[Arg],
        span: &Span,
        scope: &mut Scope,
    ) -> R<()> {
        let (key, index, full) = self.decl(decl, scope)?;
        let Some(def) = self.models.get(&model.name).copied() else {
            let mut d = Diagnostic::error(
                codes::UNKNOWN_NAME,
                format!("there is no model `{}`", model.name),
            )
            .at(&model.span, "unknown model");
            d.hint = did_you_mean(&model.name, self.models.keys().map(String::as_str))
                .or_else(|| Some("is an `import` missing?".into()));
            self.bind(scope, key, index, Value::Poison, span);
            return self.fail(d);
        };
        let body = match &def.kind {
            ItemKind::Model { body, .. } => body,
            ItemKind::Element { .. } => {
                return self.element_instance((key, index, full), def, model, args, span, scope)
            }
            _ => return Err(Fail),
        };
        if self.depth >= MAX_INSTANCE_DEPTH {
            return self.fail(
                Diagnostic::error(
                    codes::RECURSION,
                    format!("models nest deeper than {MAX_INSTANCE_DEPTH} levels"),
                )
                .at(&model.span, "instantiated here")
                .hint("does the model instantiate itself?"),
            );
        }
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
                ItemKind::Param { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect();
        self.preset_overrides(&full, &params, &mut child, scope);
        let saved = std::mem::take(&mut self.loops);
        self.depth += 1;
        self.items(body, &mut child, false);
        self.depth -= 1;
        self.loops = saved;
        self.unused_modifications(&mut child, &format!("model `{}`", model.name), &params);
        self.instances.push((full, model.name.clone(), params));
        self.bind(scope, key, index, Value::Instance(Rc::new(child)), span);
        Ok(())
    }

    /// Evaluates a part's arguments where it is declared, into the child's modifications.
    pub(super) fn modifications(&mut self, args: &[Arg], scope: &Scope, child: &mut Scope) {
        for a in args {
            if child.mods.contains_key(&a.name.name) {
                self.err(
                    Diagnostic::error(
                        codes::DUPLICATE,
                        format!("`{}` is given twice", a.name.name),
                    )
                    .at(&a.name.span, "again here"),
                );
                continue;
            }
            let v = self
                .eval(&a.value, scope, Allow::Time)
                .unwrap_or(Value::Poison);
            child
                .mods
                .insert(a.name.name.clone(), (v, a.name.span.clone()));
        }
    }

    /// Reports the arguments of a part that named no parameter of its model (`what`:
    /// "model `M`" or "element `E`").
    pub(super) fn unused_modifications(
        &mut self,
        child: &mut Scope,
        what: &str,
        params: &[String],
    ) {
        let mut left: Vec<(String, Span)> = child.mods.drain().map(|(k, (_, s))| (k, s)).collect();
        left.sort_by_key(|(_, s)| s.start);
        for (k, s) in left {
            let mut d = Diagnostic::error(
                codes::UNKNOWN_ATTRIBUTE,
                format!("{what} has no parameter `{k}`"),
            )
            .at(&s, "unknown parameter");
            d.hint = did_you_mean(&k, params.iter().map(String::as_str))
                .or_else(|| Some(format!("its parameters are: {}", params.join(", "))));
            self.err(d);
        }
    }

    pub(super) fn output(
        &mut self,
        decl: &DeclName,
        value: &ast::Expr,
        primary: bool,
        span: &Span,
        scope: &mut Scope,
    ) -> R<()> {
        let (key, index, full) = self.decl(decl, scope)?;
        let v = self.eval(value, scope, Allow::State);
        let bound = v.as_ref().map_or(Value::Poison, Clone::clone);
        self.bind(scope, key, index, bound, span);
        let v = v?;
        let Value::Num(expr, dim) = v else {
            return self.fail(
                Diagnostic::error(
                    codes::WRONG_KIND,
                    format!("output `{full}` must be a number, found {}", v.describe()),
                )
                .at(&value.span, "not a number"),
            );
        };
        let unit = if dim == Dim::NONE && has_rot(&expr) {
            "rad".to_string()
        } else {
            dim.to_string()
        };
        self.out.outputs.push(Output {
            name: full,
            unit,
            expr,
            primary,
            span: span.clone(),
        });
        Ok(())
    }

    pub(super) fn simulation(&mut self, args: &[Arg], span: &Span, scope: &Scope) -> R<()> {
        if let Some(first) = &self.simulation_at {
            let line = first.line;
            return self.fail(
                Diagnostic::error(codes::DUPLICATE, "`simulation(...)` is given twice")
                    .at(span, "second `simulation`")
                    .hint(format!(
                        "the first is at line {line}; give every setting in one `simulation(...)`"
                    )),
            );
        }
        self.simulation_at = Some(span.clone());
        let a = self.attrs(
            "simulation",
            "simulation",
            args,
            SIM_ATTRS,
            scope,
            Allow::Const,
        );
        let get = |e: &mut Self, name: &str, dim: Dim| -> R<Option<f64>> {
            let v = e.cnum(&a, name, dim)?;
            if let Some(x) = v {
                if x <= 0.0 {
                    let s = a.get(name).map(|v| v.span.clone()).unwrap_or_default();
                    return e.fail(
                        Diagnostic::error(
                            codes::OUT_OF_RANGE,
                            format!("`{name}` must be positive, found {}", fmt_num(x)),
                        )
                        .at(&s, "not positive"),
                    );
                }
            }
            Ok(v)
        };
        let t_end = get(self, "t_end", Dim::TIME);
        let rate = get(self, "rate", Dim::RATE);
        let rtol = get(self, "rtol", Dim::NONE);
        let atol = get(self, "atol", Dim::NONE);
        self.out.simulation.t_end = t_end?;
        self.out.simulation.rate = rate?;
        self.out.simulation.rtol = rtol?;
        self.out.simulation.atol = atol?;
        Ok(())
    }

    pub(super) fn component(
        &mut self,
        kind: CompKind,
        decl: &DeclName,
        args: &[Arg],
        span: &Span,
        scope: &mut Scope,
    ) -> R<()> {
        let (key, index, full) = self.decl(decl, scope)?;
        let r = match kind {
            CompKind::Frame => self.frame(&full, args, span, scope),
            CompKind::Body => self.body(&full, args, span, scope),
            CompKind::Bearing => self.bearing(&full, args, span, scope),
            CompKind::Mesh => self.mesh(&full, args, span, scope),
            CompKind::Load => self.load(&full, args, span, scope),
            CompKind::Joint => self.joint(&full, args, span, scope),
        };
        let v = match &r {
            Ok(r) => Value::Ref(*r),
            Err(_) => Value::Poison,
        };
        self.bind(scope, key, index, v, &decl.name.span);
        r.map(|_| ())
    }
}

fn has_rot(e: &Expr) -> bool {
    match e {
        Expr::Signal(Signal::Coord {
            coord: Coord::Rot, ..
        }) => true,
        Expr::Neg(a) => has_rot(a),
        Expr::Binary(_, a, b) => has_rot(a) || has_rot(b),
        Expr::Call(_, a) => a.iter().any(has_rot),
        _ => false,
    }
}
