//! Scopes and name resolution: declarations, bindings, lookups of names and fields.

use super::{Allow, Elab, Ref, Scope, Slot, Value, R};
use crate::lang::diag::{codes, did_you_mean, Diagnostic, Sources};
use crate::lang::syntax::{self as ast, DeclName, ExprKind, Item, ItemKind};
use crate::lang::units::Dim;
use crate::model::{Expr, Span};
use std::collections::HashMap;
use std::f64::consts::PI;

const BUILTINS: &[&str] = &["ground", "pi", "time", "true", "false"];

/// Collects every name declared in a body (through `for` loops), with its first span.
pub(super) fn prescan(items: &[Item], out: &mut HashMap<String, Span>) {
    for it in items {
        let name = match &it.kind {
            ItemKind::Param { name, .. } | ItemKind::Port { name, .. } => Some(name),
            ItemKind::Component { name, .. }
            | ItemKind::Part { name, .. }
            | ItemKind::Output { name, .. } => Some(&name.name),
            ItemKind::For { body, .. } => {
                prescan(body, out);
                None
            }
            _ => None,
        };
        if let Some(n) = name {
            out.entry(n.name.clone()).or_insert_with(|| n.span.clone());
        }
    }
}

impl<'s> Elab<'s> {
    /// The key, index and full path of a declared name; checks duplicates.
    pub(super) fn decl(&mut self, d: &DeclName, scope: &Scope) -> R<(String, Option<i64>, String)> {
        let name = &d.name.name;
        if BUILTINS.contains(&name.as_str()) {
            return self.fail(
                Diagnostic::error(codes::DUPLICATE, format!("`{name}` is a built-in name"))
                    .at(&d.name.span, "choose another name"),
            );
        }
        let index = match &d.index {
            Some(e) => Some(self.int(e, scope, "an array index")?),
            None => None,
        };
        let full = match index {
            Some(i) => format!("{}{name}[{i}]", scope.prefix),
            None => format!("{}{name}", scope.prefix),
        };
        let dup = match (scope.slots.get(name), index) {
            (None, _) => None,
            (Some(Slot::Many(m, s)), Some(i)) => m.contains_key(&i).then(|| s.clone()),
            (Some(Slot::One(_, s)), _) | (Some(Slot::Many(_, s)), None) => Some(s.clone()),
        };
        if let Some(prev) = dup {
            let mut diag =
                Diagnostic::error(codes::DUPLICATE, format!("`{full}` is declared twice"))
                    .at(&d.name.span, "declared again here")
                    .hint(format!("the first declaration is at line {}", prev.line));
            if index.is_none() && !self.loops.is_empty() {
                let var = &self.loops[self.loops.len() - 1].0;
                diag = diag.hint(format!(
                    "inside a `for` loop, give it an index: `{name}[{var}]`"
                ));
            }
            return self.fail(diag);
        }
        Ok((name.clone(), index, full))
    }

    pub(super) fn bind(
        &mut self,
        scope: &mut Scope,
        key: String,
        index: Option<i64>,
        v: Value,
        span: &Span,
    ) {
        match index {
            None => {
                scope.slots.insert(key, Slot::One(v, span.clone()));
            }
            Some(i) => {
                let slot = scope
                    .slots
                    .entry(key)
                    .or_insert_with(|| Slot::Many(Default::default(), span.clone()));
                if let Slot::Many(m, _) = slot {
                    std::rc::Rc::make_mut(m).insert(i, v);
                }
            }
        }
    }

    pub(super) fn lookup_name(
        &mut self,
        name: &str,
        span: &Span,
        scope: &Scope,
        allow: Allow,
    ) -> R<Slot> {
        if let Some((_, v)) = self.loops.iter().rev().find(|(n, _)| n == name) {
            return Ok(Slot::One(
                Value::Num(Expr::Const(*v), Dim::NONE),
                span.clone(),
            ));
        }
        if let Some(s) = scope.slots.get(name) {
            return Ok(s.clone());
        }
        let v = match name {
            "ground" => Value::Ref(Ref::Ground),
            "pi" => Value::Num(Expr::Const(PI), Dim::NONE.with_angle()),
            "true" => Value::Bool(true),
            "false" => Value::Bool(false),
            "time" => {
                if allow < Allow::Time {
                    return self.fail(
                        Diagnostic::error(
                            codes::NOT_CONSTANT,
                            "`time` is not allowed here: this value must be a constant",
                        )
                        .at(span, "depends on time"),
                    );
                }
                Value::Num(Expr::Time, Dim::TIME)
            }
            _ => return self.unknown(name, span, scope),
        };
        Ok(Slot::One(v, span.clone()))
    }

    pub(super) fn unknown<T>(&mut self, name: &str, span: &Span, scope: &Scope) -> R<T> {
        if let Some(decl) = scope.declared.get(name) {
            let line = decl.line;
            return self.fail(
                Diagnostic::error(
                    codes::USED_BEFORE,
                    format!("`{name}` is used before its declaration"),
                )
                .at(span, "used here")
                .hint(format!(
                    "it is declared at line {line}; move the declaration up"
                )),
            );
        }
        let mut d = Diagnostic::error(codes::UNKNOWN_NAME, format!("unknown name `{name}`"))
            .at(span, "not declared");
        if self.models.contains_key(name) {
            d = d.hint(format!(
                "`{name}` is a model: instantiate it with `part p = {name}(...)`"
            ));
        } else if crate::lang::units::lookup(name).is_some() {
            d = d.hint(format!("a unit follows a number directly, as in `1 {name}`; write `a*b` units without spaces"));
        } else {
            let loops: Vec<String> = self.loops.iter().map(|l| l.0.clone()).collect();
            let cands = scope
                .slots
                .keys()
                .map(String::as_str)
                .chain(loops.iter().map(String::as_str))
                .chain(BUILTINS.iter().copied());
            d.hint = did_you_mean(name, cands);
        }
        self.fail(d)
    }

    /// The slot an expression names (`a`, `stage.a`).
    pub(super) fn slot(&mut self, e: &ast::Expr, scope: &Scope, allow: Allow) -> R<Slot> {
        match &e.kind {
            ExprKind::Name(n) => self.lookup_name(n, &e.span, scope, allow),
            ExprKind::Field(base, f) => {
                let b = self.eval(base, scope, allow)?;
                let Value::Instance(child) = b else {
                    let found = b.describe();
                    return self.fail(
                        Diagnostic::error(
                            codes::WRONG_KIND,
                            format!("`.{}` needs a part, found {found}", f.name),
                        )
                        .at(&base.span, "not a part"),
                    );
                };
                match child.slots.get(&f.name) {
                    Some(s) => Ok(s.clone()),
                    None => {
                        let mut d = Diagnostic::error(
                            codes::UNKNOWN_NAME,
                            format!(
                                "`{}` has no `{}`",
                                child.prefix.trim_end_matches('.'),
                                f.name
                            ),
                        )
                        .at(&f.span, format!("not declared in model `{}`", child.model));
                        d.hint = did_you_mean(&f.name, child.slots.keys().map(String::as_str));
                        self.fail(d)
                    }
                }
            }
            _ => {
                let v = self.eval(e, scope, allow)?;
                Ok(Slot::One(v, e.span.clone()))
            }
        }
    }
}

/// `1..4`, or `1..2, 5` for gaps.
pub(super) fn index_ranges(keys: &[i64]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i;
        while j + 1 < keys.len() && keys[j + 1] == keys[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            keys[i].to_string()
        } else {
            format!("{}..{}", keys[i], keys[j])
        });
        i = j + 1;
    }
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

pub(super) fn src_text(sources: &Sources, span: &Span) -> String {
    sources
        .files
        .get(span.file)
        .and_then(|f| f.text.get(span.start..span.end))
        .unwrap_or("")
        .to_string()
}
