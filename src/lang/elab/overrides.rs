//! Cases and `--set`: the overrides waiting for their parameters and attributes.

use super::{Allow, Elab, Scope, Value, R};
use crate::lang::diag::{codes, did_you_mean, Diagnostic};
use crate::lang::syntax::{self as ast, ItemKind};
use crate::lang::units::Dim;
use crate::model::{Expr, Span};
use std::collections::HashMap;

/// A case entry or `--set` pair waiting for its parameter.
#[derive(Clone, Debug)]
pub(super) struct Override {
    /// Full path.
    pub path: String,
    /// The value expression.
    pub value: ast::Expr,
    /// Span of the path.
    pub span: Span,
    /// From the command line: plain numbers are SI.
    pub cmdline: bool,
    /// Consumed by a parameter or attribute.
    pub used: bool,
}

impl<'s> Elab<'s> {
    pub(super) fn cases(&mut self, main: &'s ast::File, chosen: Option<&str>) {
        let mut cases: Vec<(&ast::Ident, bool, &Vec<ast::SetEntry>, &Option<String>)> = Vec::new();
        for item in &main.items {
            if let ItemKind::Case {
                name,
                default,
                sets,
                doc,
            } = &item.kind
            {
                if let Some(prev) = cases.iter().find(|c| c.0.name == name.name) {
                    let line = prev.0.span.line;
                    self.err(
                        Diagnostic::error(
                            codes::DUPLICATE,
                            format!("case `{}` is declared twice", name.name),
                        )
                        .at(&name.span, "second declaration")
                        .hint(format!("the first is at line {line}")),
                    );
                    continue;
                }
                if *default {
                    if let Some(d) = cases.iter().find(|c| c.1) {
                        let msg = format!("two default cases: `{}` and `{}`", d.0.name, name.name);
                        self.err(
                            Diagnostic::error(codes::DUPLICATE, msg)
                                .at(&name.span, "second default"),
                        );
                    }
                }
                self.repeated_entries(name, sets);
                cases.push((name, *default, sets, doc));
            }
        }
        self.out.cases = cases
            .iter()
            .map(|c| crate::model::CaseDecl {
                name: c.0.name.clone(),
                doc: c.3.clone(),
            })
            .collect();
        let pick = match chosen {
            Some(c) => match cases.iter().find(|k| k.0.name == c) {
                Some(k) => Some(k),
                None => {
                    let names: Vec<&str> = cases.iter().map(|k| k.0.name.as_str()).collect();
                    let mut d = Diagnostic::error(
                        codes::UNKNOWN_CASE,
                        format!("the model has no case `{c}`"),
                    );
                    d.hint = Some(if names.is_empty() {
                        "the model declares no cases".to_string()
                    } else {
                        did_you_mean(c, names.iter().copied())
                            .unwrap_or_else(|| format!("the cases are: {}", names.join(", ")))
                    });
                    self.err(d);
                    None
                }
            },
            None => cases.iter().find(|k| k.1),
        };
        if let Some((name, _, sets, _)) = pick {
            self.out.case = Some(name.name.clone());
            for s in sets.iter() {
                self.overrides.retain(|o| o.path != s.path);
                self.overrides.push(Override {
                    path: s.path.clone(),
                    value: s.value.clone(),
                    span: s.path_span.clone(),
                    cmdline: false,
                    used: false,
                });
            }
        }
    }

    pub(super) fn take_override(&mut self, path: &str) -> Option<(ast::Expr, bool)> {
        let o = self
            .overrides
            .iter_mut()
            .find(|o| o.path == path && !o.used)?;
        o.used = true;
        Some((o.value.clone(), o.cmdline))
    }

    /// The value of a parameter set by a case or `--set`, checked against the dimension
    /// of its default (or of its part argument): a plain number from the command line,
    /// or 0, takes the expected dimension.
    pub(super) fn overridden(
        &mut self,
        path: &str,
        v: R<Value>,
        span: &Span,
        cmdline: bool,
        expected: Option<Dim>,
    ) -> R<Value> {
        match (v, expected) {
            (Ok(Value::Num(x, d)), Some(want)) if d != want => {
                if d == Dim::NONE && (cmdline || x == Expr::Const(0.0)) {
                    Ok(Value::Num(x, want.with_markers_of(d)))
                } else {
                    self.fail(
                        Diagnostic::error(
                            codes::WRONG_DIMENSION,
                            format!(
                                "`{path}` is {} but the new value is {}",
                                want.describe(),
                                d.describe()
                            ),
                        )
                        .at(span, format!("expected {}", want.describe())),
                    )
                }
            }
            (v, _) => v,
        }
    }

    /// The value of a parameter given as an argument of its part, checked against the
    /// dimension of its default.
    pub(super) fn modified(
        &mut self,
        key: &str,
        v: Value,
        span: &Span,
        expected: Option<Dim>,
        scope: &Scope,
    ) -> R<Value> {
        match (&v, expected) {
            (Value::Num(x, d), Some(want))
                if *d != want && !(*d == Dim::NONE && *x == Expr::Const(0.0)) =>
            {
                self.fail(
                    Diagnostic::error(
                        codes::WRONG_DIMENSION,
                        format!(
                            "parameter `{key}` of `{}` is {} but the modification is {}",
                            scope.model,
                            want.describe(),
                            d.describe()
                        ),
                    )
                    .at(span, format!("expected {}", want.describe())),
                )
            }
            (Value::Num(x, d), Some(want)) => Ok(Value::Num(x.clone(), want.with_markers_of(*d))),
            _ => Ok(v),
        }
    }

    /// Adds the `--set` pairs, which replace case entries of the same path.
    pub(super) fn command_line(&mut self, sets: Vec<ast::SetEntry>) {
        for s in sets {
            self.overrides.retain(|o| o.path != s.path);
            self.overrides.push(Override {
                path: s.path,
                value: s.value,
                span: s.path_span,
                cmdline: true,
                used: false,
            });
        }
    }

    /// Reports every override that no parameter or attribute took. One that names a
    /// part instance gets the model's parameters as its hint.
    pub(super) fn report_unused_overrides(&mut self) {
        for o in std::mem::take(&mut self.overrides) {
            if o.used {
                continue;
            }
            let part = self
                .instances
                .iter()
                .filter(|(p, ..)| o.path.starts_with(&format!("{p}.")))
                .max_by_key(|(p, ..)| p.len());
            let message = match part {
                Some((p, model, _)) => format!(
                    "part `{p}` (a `{model}`) has no parameter or attribute `{}`",
                    &o.path[p.len() + 1..]
                ),
                None => format!("there is no parameter or attribute `{}`", o.path),
            };
            let mut d =
                Diagnostic::error(codes::UNKNOWN_OVERRIDE, message).at(&o.span, "not found");
            d.hint = did_you_mean(&o.path, self.known_paths.iter().map(String::as_str));
            if let (None, Some((_, model, params))) = (&d.hint, part) {
                d.hint = Some(format!(
                    "the parameters of `{model}` are: {}",
                    params.join(", ")
                ));
            }
            self.err(d);
        }
    }

    /// Reports a case that sets one path twice.
    fn repeated_entries(&mut self, case: &ast::Ident, sets: &[ast::SetEntry]) {
        let mut seen: HashMap<&str, &Span> = HashMap::new();
        for s in sets {
            if let Some(first) = seen.insert(&s.path, &s.path_span) {
                let line = first.line;
                self.err(
                    Diagnostic::error(
                        codes::DUPLICATE,
                        format!("case `{}` sets `{}` twice", case.name, s.path),
                    )
                    .at(&s.path_span, "set again here")
                    .hint(format!("the first is at line {line}; keep one")),
                );
            }
        }
    }

    /// Takes the overrides of the parameters of part `full` and evaluates them where the
    /// part is declared (in `outer`, like the part's arguments), so that a case entry
    /// `stage.mesh_damping = damping_on` may name the file's parameters. They replace
    /// the arguments when the part's parameters are declared.
    pub(super) fn preset_overrides(
        &mut self,
        full: &str,
        params: &[String],
        child: &mut Scope,
        outer: &Scope,
    ) {
        for p in params {
            let Some((e, cmdline)) = self.take_override(&format!("{full}.{p}")) else {
                continue;
            };
            let v = self.eval(&e, outer, Allow::Time).unwrap_or(Value::Poison);
            child.preset.insert(p.clone(), (v, e.span.clone(), cmdline));
        }
    }
}
