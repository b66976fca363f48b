//! The syntax tree of a `.gear` file. Every node keeps its [`Span`].

use crate::model::{BinOp, Span};

/// An identifier with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// One parsed file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct File {
    /// Its top-level items, in order.
    pub items: Vec<Item>,
}

/// The component kinds declared with `KIND name(args)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompKind {
    /// `frame`: a rotating reference frame.
    Frame,
    /// `body`: a rigid body.
    Body,
    /// `bearing`: a spring-damper support.
    Bearing,
    /// `mesh`: a gear pair.
    Mesh,
    /// `load`: a torque or force.
    Load,
    /// `joint`: a rigid tie of DOFs.
    Joint,
}

impl CompKind {
    /// The keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            CompKind::Frame => "frame",
            CompKind::Body => "body",
            CompKind::Bearing => "bearing",
            CompKind::Mesh => "mesh",
            CompKind::Load => "load",
            CompKind::Joint => "joint",
        }
    }
}

/// A named argument `name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The name.
    pub name: Ident,
    /// The value.
    pub value: Expr,
}

/// A declared name, optionally indexed (`planet[n]`).
#[derive(Clone, Debug, PartialEq)]
pub struct DeclName {
    /// The base name.
    pub name: Ident,
    /// The index expression, for array elements.
    pub index: Option<Expr>,
}

/// A statement of a file or model body.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// What it is.
    pub kind: ItemKind,
    /// From its keyword to its end.
    pub span: Span,
}

/// The statements.
#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    /// `import "file.gear"`.
    Import {
        /// The path as written.
        path: String,
        /// The span of the string.
        path_span: Span,
    },
    /// `model Name "doc" { ... }`.
    Model {
        /// Its name.
        name: Ident,
        /// Doc string.
        doc: Option<String>,
        /// Its statements.
        body: Vec<Item>,
    },
    /// `element Name "doc" { port ... param ... potential = ... }`: a user-defined
    /// element (docs/elements.md), instantiated with `part`.
    Element {
        /// Its name.
        name: Ident,
        /// Doc string.
        doc: Option<String>,
        /// Its statements: ports, parameters and physics.
        body: Vec<Item>,
    },
    /// `port name [= default] "doc"` in an element: the body or frame it connects.
    Port {
        /// Its name.
        name: Ident,
        /// Default binding (`ground`), if any.
        value: Option<Expr>,
        /// Doc string.
        doc: Option<String>,
    },
    /// `potential = e`, `dissipation = e` or `force x(a) = e` in an element.
    Physics {
        /// Which law.
        kind: PhysicsKind,
        /// For `force`: the coordinate it acts on (`x(a)`, `rot(b)`).
        target: Option<Expr>,
        /// The expression.
        value: Expr,
        /// Doc string.
        doc: Option<String>,
    },
    /// `param name = default "doc"`.
    Param {
        /// Its name.
        name: Ident,
        /// Default value, if any.
        value: Option<Expr>,
        /// Doc string.
        doc: Option<String>,
    },
    /// `frame|body|bearing|mesh|load|joint name(args) "doc"`.
    Component {
        /// Which kind.
        kind: CompKind,
        /// Its name.
        name: DeclName,
        /// Attributes.
        args: Vec<Arg>,
        /// Doc string.
        doc: Option<String>,
    },
    /// `part name = Model(mods) "doc"`.
    Part {
        /// Its name.
        name: DeclName,
        /// The model instantiated.
        model: Ident,
        /// Modifications of its parameters.
        args: Vec<Arg>,
        /// Doc string.
        doc: Option<String>,
    },
    /// `output name = expr [primary] "doc"`.
    Output {
        /// Its name.
        name: DeclName,
        /// The signal.
        value: Expr,
        /// Marked `primary`: one of the model's main signals.
        primary: bool,
        /// Doc string.
        doc: Option<String>,
    },
    /// `for var in a:b { ... }`.
    For {
        /// Loop variable.
        var: Ident,
        /// First value.
        from: Expr,
        /// Last value (inclusive).
        to: Expr,
        /// Body.
        body: Vec<Item>,
    },
    /// `default? case name "doc" { path = value ... }`.
    Case {
        /// Its name (`8`, `healthy`).
        name: Ident,
        /// Whether it is the default case.
        default: bool,
        /// Doc string.
        doc: Option<String>,
        /// The parameter settings.
        sets: Vec<SetEntry>,
    },
    /// `simulation(t_end = ..., rate = ...)`.
    Simulation {
        /// Its settings.
        args: Vec<Arg>,
    },
}

/// The physics statements of an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhysicsKind {
    /// `potential = V`: potential energy (J) of the ports' coordinates and time.
    Potential,
    /// `dissipation = D`: Rayleigh dissipation function (W) of the velocities.
    Dissipation,
    /// `force x(a) = F`: a generalised force on one coordinate of a port.
    Force,
}

impl PhysicsKind {
    /// The keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            PhysicsKind::Potential => "potential",
            PhysicsKind::Dissipation => "dissipation",
            PhysicsKind::Force => "force",
        }
    }
}

/// One `path = value` setting of a case or of `--set`.
#[derive(Clone, Debug, PartialEq)]
pub struct SetEntry {
    /// Dotted path (`sun_bearing.clearance`, `planet[2].mass`).
    pub path: String,
    /// Span of the path.
    pub path_span: Span,
    /// The value.
    pub value: Expr,
}

/// An expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// A unit written after a number or list: factor to SI and dimension.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitSpec {
    /// The unit as written.
    pub text: String,
    /// Multiply by this to get SI.
    pub factor: f64,
    /// Its dimension.
    pub dim: super::units::Dim,
}

/// Kinds of expressions.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number, with its unit if written.
    Number(f64, Option<UnitSpec>),
    /// A string literal.
    Str(String),
    /// A name.
    Name(String),
    /// `-a`.
    Neg(Box<Expr>),
    /// `a op b` (the same operators as the instance model's expressions).
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `a[i]`.
    Index(Box<Expr>, Box<Expr>),
    /// `a.b`.
    Field(Box<Expr>, Ident),
    /// `f(args)`.
    Call(Ident, Vec<CallArg>),
    /// `[a, b, c]`, with a unit applying to every element if written.
    List(Vec<Expr>, Option<UnitSpec>),
}

/// An argument of a call.
#[derive(Clone, Debug, PartialEq)]
pub enum CallArg {
    /// A positional argument.
    Pos(Expr),
    /// `name = value`.
    Named(Arg),
    /// `i in a:b` (in `sum`).
    Range(Ident, Expr, Expr),
}
