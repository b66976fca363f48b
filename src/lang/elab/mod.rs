//! Elaboration: from the parsed files to the instance model.
//!
//! One module per job: [`scope`] (declarations and name resolution), [`overrides`]
//! (cases and `--set`, also of part arguments), [`statements`] (parameters, parts,
//! outputs, loops, `simulation`), [`eval`] (expressions with dimensions), [`builtins`]
//! (function calls, with the table [`crate::model::Func::TABLE`] shared with `assemble`),
//! [`attrs`] (attribute values and checks shared by the components), one module per
//! component ([`frame`], [`body`], [`bearing`], [`mesh`], [`load`], [`joint`]), [`tables`]
//! (stiffness tables), [`csv_input`] (CSV files) and [`checks`] (whole-model warnings).

mod attrs;
mod bearing;
mod body;
mod builtins;
mod checks;
mod consistency;
mod csv_input;
mod element;
mod eval;
mod frame;
mod joint;
mod load;
mod mesh;
mod overrides;
mod scope;
mod statements;
mod tables;

use super::diag::{codes, Diagnostic, Sources};
use super::syntax::{self as ast, Item, ItemKind};
use super::units::Dim;
use crate::mesh_stiffness::{PairSpec, StiffnessCache};
use crate::model::{Expr, Frame, InstanceModel, Span, Table};
use overrides::Override;
use scope::prescan;
use std::collections::{BTreeMap, HashMap};
use std::rc::Rc;

/// Most iterations of `for` loops and `sum`s one elaboration may run in all, nested
/// ones multiplied out (a nested `sum` over 1e5 x 1e5 would take hours).
pub(super) const MAX_ITERATIONS: u64 = 20_000_000;

impl Elab<'_> {
    /// Counts `n` more iterations starting at `span`; past [`MAX_ITERATIONS`] in all,
    /// an error.
    pub(super) fn count_iterations(&mut self, n: i64, span: &Span) -> R<()> {
        self.iterations = self.iterations.saturating_add(n.max(0) as u64);
        if self.iterations > MAX_ITERATIONS {
            return self.fail(
                Diagnostic::error(
                    codes::TOO_MUCH_WORK,
                    format!(
                        "the model's loops and sums run more than {MAX_ITERATIONS} iterations in all"
                    ),
                )
                .at(span, "this one passes the limit")
                .hint("nested loops multiply: is a range larger than meant?"),
            );
        }
        Ok(())
    }
}

/// Longest `for` range and `sum` range.
const MAX_RANGE: i64 = 100_000;
/// Deepest nesting of model instances.
const MAX_INSTANCE_DEPTH: usize = 32;

/// Marks an evaluation that failed; its diagnostic is already recorded.
#[derive(Debug)]
pub(super) struct Fail;
type R<T> = Result<T, Fail>;

/// What an expression may depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Allow {
    Const,
    Time,
    State,
}

/// A declared item a name can refer to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ref {
    Ground,
    Frame(usize),
    Body(usize),
    Bearing(usize),
    Mesh(usize),
    Other(&'static str),
}

/// Arguments of `potential_energy(...)`.
#[derive(Clone, Debug)]
struct PeArgs {
    face_width: f64,
    youngs_modulus: f64,
    poisson: f64,
    crack: f64,
    crack_angle: f64,
    crack_gear: usize,
    fillet_foundation: bool,
}

/// A value during elaboration.
#[derive(Clone, Debug)]
enum Value {
    /// A number (constant when the expression is `Const`) with its dimension.
    Num(Expr, Dim),
    Bool(bool),
    Str(String),
    List(Vec<Value>),
    Ref(Ref),
    Table(Table),
    Pe(PeArgs),
    Instance(Rc<Scope>),
    /// The result of a declaration that failed: uses fail silently.
    Poison,
}

impl Value {
    fn describe(&self) -> String {
        match self {
            Value::Num(_, d) => d.describe(),
            Value::Bool(_) => "a boolean".into(),
            Value::Str(_) => "a string".into(),
            Value::List(_) => "a list".into(),
            Value::Ref(Ref::Ground) => "the ground".into(),
            Value::Ref(Ref::Frame(_)) => "a frame".into(),
            Value::Ref(Ref::Body(_)) => "a body".into(),
            Value::Ref(Ref::Bearing(_)) => "a bearing".into(),
            Value::Ref(Ref::Mesh(_)) => "a mesh".into(),
            Value::Ref(Ref::Other(k)) => format!("a {k}"),
            Value::Table(_) => "a table".into(),
            Value::Pe(_) => "a potential-energy stiffness".into(),
            Value::Instance(s) => format!("a `{}` instance", s.model),
            Value::Poison => "an invalid value".into(),
        }
    }
}

/// A name's binding: one value, or array elements by index.
#[derive(Clone, Debug)]
enum Slot {
    One(Value, Span),
    /// An array's elements, shared: looking a name up clones the slot, which must not
    /// copy the array (that made `for` loops over arrays quadratic).
    Many(std::rc::Rc<BTreeMap<i64, Value>>, Span),
}

/// The names of one model instance.
#[derive(Clone, Debug, Default)]
struct Scope {
    /// Path prefix of its names (`""`, `stage.`).
    prefix: String,
    /// The model it instantiates (`<top>` at the top level).
    model: String,
    /// Declared names.
    slots: HashMap<String, Slot>,
    /// Every name declared anywhere in its body, for "used before its declaration".
    declared: HashMap<String, Span>,
    /// Modifications of its parameters, not yet used: name -> (value, span).
    mods: HashMap<String, (Value, Span)>,
    /// Case and `--set` values of its parameters, evaluated where the part is declared:
    /// name -> (value, span of the value, from the command line).
    preset: HashMap<String, (Value, Span, bool)>,
}

/// The elaborator's state.
pub(super) struct Elab<'s> {
    sources: &'s Sources,
    models: HashMap<String, &'s Item>,
    out: InstanceModel,
    /// Diagnostics so far.
    pub diags: Vec<Diagnostic>,
    overrides: Vec<Override>,
    known_paths: Vec<String>,
    /// Every part instance: (its path, its model, the model's parameters), for the
    /// hints of overrides that name no parameter.
    instances: Vec<(String, String, Vec<String>)>,
    /// Where `simulation(...)` was given, once it was.
    simulation_at: Option<Span>,
    loops: Vec<(String, f64)>,
    /// Iterations of `for` and `sum` so far, against [`MAX_ITERATIONS`].
    iterations: u64,
    depth: usize,
    /// Evaluating an element's physics: ports may be the ground or a frame, and `gap`
    /// is allowed.
    in_element: bool,
    /// Mesh stiffness tables computed by this elaboration (failures too, so that each
    /// is reported once).
    pe_cache: Vec<(PairSpec, Option<Table>)>,
    /// The caller's cache of computed pairs, shared between loads (a sweep's runs).
    stiffness: &'s StiffnessCache,
}

/// Formats a number compactly for messages and listings.
pub(super) fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// `model` or `element`: what a definition is, for messages.
fn definition_kind(item: &Item) -> &'static str {
    match item.kind {
        ItemKind::Element { .. } => "element",
        _ => "model",
    }
}

fn misplaced(what: &str, span: &Span) -> Diagnostic {
    Diagnostic::error(
        codes::MISPLACED,
        format!("{what} is allowed only at the top level of the model file"),
    )
    .at(span, "not allowed here")
}

impl<'s> Elab<'s> {
    /// A new elaborator over parsed files, with the model definitions found in them.
    pub fn new(
        sources: &'s Sources,
        files: &'s [(usize, ast::File)],
        stiffness: &'s StiffnessCache,
    ) -> Self {
        let mut e = Elab {
            sources,
            models: HashMap::new(),
            out: InstanceModel::default(),
            diags: Vec::new(),
            overrides: Vec::new(),
            known_paths: Vec::new(),
            instances: Vec::new(),
            simulation_at: None,
            loops: Vec::new(),
            depth: 0,
            in_element: false,
            pe_cache: Vec::new(),
            iterations: 0,
            stiffness,
        };
        e.out.files = sources.files.iter().map(|f| f.name.clone()).collect();
        for (i, (_, file)) in files.iter().enumerate() {
            for item in &file.items {
                match &item.kind {
                    ItemKind::Model { name, .. } | ItemKind::Element { name, .. } => {
                        if let Some(prev) = e.models.get(&name.name) {
                            let line = prev.span.line;
                            let file = sources.files[prev.span.file].name.clone();
                            e.err(
                                Diagnostic::error(
                                    codes::DUPLICATE,
                                    format!(
                                        "{} `{}` is defined twice",
                                        definition_kind(item),
                                        name.name
                                    ),
                                )
                                .at(&name.span, "second definition")
                                .hint(format!("the first is at {file}:{line}")),
                            );
                        } else {
                            e.models.insert(name.name.clone(), item);
                        }
                        if let ItemKind::Model { body, .. } = &item.kind {
                            e.nested(body);
                        }
                    }
                    ItemKind::Import { .. } => {}
                    _ if i > 0 => e.err(
                        Diagnostic::error(
                            codes::MISPLACED,
                            "an imported file may only define models",
                        )
                        .at(&item.span, "not inside a `model`")
                        .hint("wrap it in `model Name { ... }` and instantiate it with `part`"),
                    ),
                    _ => {}
                }
            }
        }
        e
    }

    /// Reports statements that may appear only at the top level, inside a model body.
    fn nested(&mut self, body: &[Item]) {
        for it in body {
            let what = match &it.kind {
                ItemKind::Import { .. } => "`import`",
                ItemKind::Model { .. } => "a `model` definition",
                ItemKind::Element { .. } => "an `element` definition",
                ItemKind::Case { .. } => "`case`",
                ItemKind::Simulation { .. } => "`simulation`",
                ItemKind::For { body, .. } => {
                    self.nested(body);
                    continue;
                }
                _ => continue,
            };
            self.err(misplaced(what, &it.span));
        }
    }

    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn fail<T>(&mut self, d: Diagnostic) -> R<T> {
        self.diags.push(d);
        Err(Fail)
    }

    /// Elaborates the main file's top level into the instance model.
    pub fn run(
        mut self,
        name: &str,
        main: &'s ast::File,
        sets: Vec<ast::SetEntry>,
        case: Option<&str>,
    ) -> (Option<InstanceModel>, Vec<Diagnostic>) {
        self.out.name = name.to_string();
        self.out.frames.push(Frame {
            name: "ground".into(),
            speed: Expr::Const(0.0),
            span: Span::default(),
        });
        self.cases(main, case);
        self.command_line(sets);
        let mut scope = Scope {
            model: "<top>".into(),
            ..Scope::default()
        };
        prescan(&main.items, &mut scope.declared);
        self.items(&main.items, &mut scope, true);
        self.report_unused_overrides();
        if !self.diags.iter().any(Diagnostic::is_error) {
            self.checks();
            self.consistency();
        }
        let mut seen: Vec<Diagnostic> = Vec::new();
        self.diags.retain(|d| {
            let dup = seen.contains(d);
            if !dup {
                seen.push(d.clone());
            }
            !dup
        });
        if main.items.is_empty() {
            let d = Diagnostic::warning(codes::EMPTY, "the file declares nothing");
            self.err(d);
        }
        let failed = self.diags.iter().any(Diagnostic::is_error);
        (if failed { None } else { Some(self.out) }, self.diags)
    }
}
