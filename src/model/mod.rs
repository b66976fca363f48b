//! The elaborated instance model: the contract between the language front end and the
//! equation compiler.
//!
//! Everything here is flat and fully numeric (SI units, radians, seconds): parameters
//! are evaluated, arrays and loops expanded, components inlined. Names are the full
//! dotted paths the user would write (`planet[2]`, `stage2.sun`). Only expressions of
//! time (frame speeds, loads) and of the state (outputs) stay symbolic, as [`Expr`].
//! Every item keeps the [`Span`] of the declaration it came from, so that a problem
//! found late (a singular static solve, an inconsistent mesh) still points at the
//! user's text.

pub mod kinematics;
pub mod path;
pub mod table;

pub use table::Table;

use serde::Serialize;

/// A byte range in one source file, with the 1-based line and column of its start.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Span {
    /// Index into [`InstanceModel::files`].
    pub file: usize,
    /// Byte offset of the first byte.
    pub start: usize,
    /// Byte offset one past the last byte.
    pub end: usize,
    /// 1-based line of `start`.
    pub line: usize,
    /// 1-based column (in characters) of `start`.
    pub col: usize,
}

/// Index of a frame in [`InstanceModel::frames`]; frame 0 is always the ground.
pub type FrameId = usize;
/// Index of a body in [`InstanceModel::bodies`].
pub type BodyId = usize;
/// Index of a bearing in [`InstanceModel::bearings`].
pub type BearingId = usize;
/// Index of a mesh in [`InstanceModel::meshes`].
pub type MeshId = usize;

/// The flat model the equation compiler consumes.
#[derive(Clone, Debug, Default, Serialize)]
pub struct InstanceModel {
    /// Name of the top-level model.
    pub name: String,
    /// Source files that contributed (the model file first, then imports), for spans.
    pub files: Vec<String>,
    /// Reference frames; index 0 is the ground (fixed, speed 0).
    pub frames: Vec<Frame>,
    /// Rigid bodies with their degrees of freedom.
    pub bodies: Vec<Body>,
    /// Spring-damper supports, with optional radial clearance.
    pub bearings: Vec<Bearing>,
    /// Rigid ties between two bodies' DOFs (a shared shaft), eliminated by aliasing.
    pub joints: Vec<Joint>,
    /// Gear mesh pairs.
    pub meshes: Vec<Mesh>,
    /// Applied torques and forces.
    pub loads: Vec<Load>,
    /// Instances of elements written in the language (`element ... { potential = ... }`).
    pub elements: Vec<UserElement>,
    /// Named output signals.
    pub outputs: Vec<Output>,
    /// Every parameter with its final value (after case and `--set` overrides).
    pub parameters: Vec<ParameterValue>,
    /// The case chosen (`--case`), if any.
    pub case: Option<String>,
    /// Every case the model file declares, in order.
    pub cases: Vec<CaseDecl>,
    /// Simulation defaults the model file states (CLI flags override them).
    pub simulation: SimulationDefaults,
}

/// A case the model file declares: its name and doc string (`case 2 "planet bearings"`).
#[derive(Clone, Debug, Serialize)]
pub struct CaseDecl {
    /// Its name (`2`, `healthy`).
    pub name: String,
    /// Its doc string, if any.
    pub doc: Option<String>,
}

impl InstanceModel {
    /// The chosen case's name and doc string, `2 (planet bearings)`, for titles and
    /// legends; `None` when no case is chosen.
    pub fn case_label(&self) -> Option<String> {
        let name = self.case.as_deref()?;
        let doc = self
            .cases
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| c.doc.as_deref());
        Some(match doc {
            Some(d) => format!("{name} ({d})"),
            None => name.to_string(),
        })
    }
}

/// A reference frame: the ground or a frame rotating about the z axis.
#[derive(Clone, Debug, Serialize)]
pub struct Frame {
    /// Full name (`ground`, `carrier_frame`).
    pub name: String,
    /// Angular speed in rad/s as an expression of time (`Expr::Const(0.0)` for the ground).
    pub speed: Expr,
    /// Where it was declared.
    pub span: Span,
}

/// Which degrees of freedom a body has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Dofs {
    /// Translation along the frame's x axis.
    pub x: bool,
    /// Translation along the frame's y axis.
    pub y: bool,
    /// Rotation about z (radians, relative to the body's nominal rotation).
    pub rot: bool,
}

/// A rigid body described in a frame. Its coordinates are small displacements from its
/// nominal position, expressed in the axes of its frame; its rotation is the deviation
/// from its nominal rotation at `speed`.
#[derive(Clone, Debug, Serialize)]
pub struct Body {
    /// Full name (`sun`, `planet[3]`).
    pub name: String,
    /// The frame its coordinates are expressed in.
    pub frame: FrameId,
    /// Mass in kg (0 marks a massless body: its translations become algebraic).
    pub mass: f64,
    /// Polar moment of inertia in kg m^2 (0 with `rot`: an algebraic rotation).
    pub inertia: f64,
    /// The DOFs it has; the others are held at zero.
    pub dofs: Dofs,
    /// Nominal position of its centre in its frame, m.
    pub position: [f64; 2],
    /// Nominal absolute angular speed in rad/s (defaults to its frame's speed).
    pub speed: f64,
    /// Where `speed` comes from: stated, derived through the drive train, or its frame's.
    pub speed_from: SpeedFrom,
    /// Base radius in m when the body is a gear (for reporting u = r_b theta), else None.
    pub base_radius: Option<f64>,
    /// Where it was declared.
    pub span: Span,
}

/// Where a body's nominal speed comes from (`gearc check` prints it).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedFrom {
    /// The model states it (`speed = ...`).
    Stated,
    /// Derived from a body of known speed through a mesh or a joint (the element's name).
    Derived {
        /// The mesh or joint the speed was derived through.
        via: String,
        /// The body whose speed it follows.
        from: String,
    },
    /// Not stated and not fixed by any mesh or joint: its frame's speed.
    Frame,
}

/// What the other side of a bearing is attached to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Anchor {
    /// Fixed in space.
    Ground,
    /// A point fixed in a (rotating) frame, at the body's nominal position.
    Frame(FrameId),
    /// A point of another body that coincides with the bearing body's nominal centre.
    Body(BodyId),
}

/// A support between a body and an anchor: linear spring-dampers in x, y and rotation,
/// with an optional radial clearance on the translational part.
#[derive(Clone, Debug, Serialize)]
pub struct Bearing {
    /// Full name (`sun_bearing`, `planet_bearing[2]`).
    pub name: String,
    /// The supported body.
    pub body: BodyId,
    /// What it is supported on.
    pub anchor: Anchor,
    /// Translational stiffness [k_x, k_y] in N/m.
    pub stiffness: [f64; 2],
    /// Translational damping [c_x, c_y] in N s/m.
    pub damping: [f64; 2],
    /// Torsional stiffness in N m/rad (0: none).
    pub torsional_stiffness: f64,
    /// Torsional damping in N m s/rad (0: none).
    pub torsional_damping: f64,
    /// Radial clearance in m; 0 means none, exactly as a bearing without the attribute.
    pub clearance: f64,
    /// Where it was declared.
    pub span: Span,
}

/// A rigid tie: `b`'s listed DOFs equal `a`'s (a shaft shared by two stages).
#[derive(Clone, Debug, Serialize)]
pub struct Joint {
    /// Full name.
    pub name: String,
    /// The body whose coordinates are kept.
    pub a: BodyId,
    /// The body whose coordinates become aliases of `a`'s.
    pub b: BodyId,
    /// Which DOFs are tied.
    pub dofs: Dofs,
    /// Where it was declared.
    pub span: Span,
}

/// External (both gears' teeth outside) or internal (gear `a` is a ring).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum MeshKind {
    /// Two external gears.
    External,
    /// `a` is an internal (ring) gear, `b` an external gear inside it.
    Internal,
}

/// A gear mesh pair. Forces act along the line of action; see `docs/equations.md`.
#[derive(Clone, Debug, Serialize)]
pub struct Mesh {
    /// Full name (`sun_planet[1]`).
    pub name: String,
    /// First gear (sun for sun-planet, ring for ring-planet). Its tooth passing sets the
    /// mesh frequency and the table position.
    pub gear_a: BodyId,
    /// Second gear.
    pub gear_b: BodyId,
    /// External or internal.
    pub kind: MeshKind,
    /// Tooth counts of `a` and `b`.
    pub teeth: [u32; 2],
    /// Module in m.
    pub module: f64,
    /// Pressure angle in rad.
    pub pressure_angle: f64,
    /// Base radii of `a` and `b` in m.
    pub base_radius: [f64; 2],
    /// Which of the two lines of action carries the load: +1 or -1 (see docs/equations.md).
    pub drive_side: f64,
    /// Stiffness k (N/m) against mesh position in tooth cycles.
    pub stiffness: Table,
    /// Mesh damping in N s/m.
    pub damping: f64,
    /// Table position at t = 0, in cycles. `None`: computed from the kinematics
    /// (see [`kinematics::mesh_kinematics`]).
    pub phase: Option<f64>,
    /// Added to the phase (computed or given), in cycles.
    pub phase_shift: f64,
    /// Where it was declared.
    pub span: Span,
}

/// What a load acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum LoadKind {
    /// A torque about z, N m.
    Torque,
    /// A force along the body frame's x axis, N.
    ForceX,
    /// A force along the body frame's y axis, N.
    ForceY,
}

/// An applied torque or force, as an expression of time.
#[derive(Clone, Debug, Serialize)]
pub struct Load {
    /// Full name.
    pub name: String,
    /// The body it acts on.
    pub body: BodyId,
    /// Torque or force component.
    pub kind: LoadKind,
    /// Its value (N m or N) as an expression of time only.
    pub value: Expr,
    /// Where it was declared.
    pub span: Span,
}

/// An instance of an element written in the language: its physics as expressions of its
/// ports' coordinates ([`Signal::Coord`], [`Signal::Relative`]) and time, parameters
/// already numbers. `assemble` derives its generalised forces by virtual work
/// (docs/elements.md).
#[derive(Clone, Debug, Serialize)]
pub struct UserElement {
    /// Full instance name (`coupling`, `isolator[2]`).
    pub name: String,
    /// The element definition it instantiates.
    pub definition: String,
    /// Each port's name and what it is bound to (a body, a frame or the ground).
    pub ports: Vec<(String, Anchor)>,
    /// Potential energy V(q, t) in J, if given: adds -dV/dq_i to coordinate i.
    pub potential: Option<Expr>,
    /// Rayleigh dissipation D(q, v, t) in W, if given: adds -dD/dv_i to coordinate i.
    pub dissipation: Option<Expr>,
    /// Generalised forces stated directly.
    pub forces: Vec<ElementForce>,
    /// Where it was instantiated.
    pub span: Span,
}

/// A generalised force an element states on one coordinate of a body.
#[derive(Clone, Debug, Serialize)]
pub struct ElementForce {
    /// The body.
    pub body: BodyId,
    /// The coordinate (a force in N for x, y; a torque in N m for rot).
    pub coord: Coord,
    /// Its value, an expression of the state and time.
    pub value: Expr,
    /// Where the `force` statement is.
    pub span: Span,
}

/// A named output signal.
#[derive(Clone, Debug, Serialize)]
pub struct Output {
    /// Its name (`x_signal`).
    pub name: String,
    /// Unit for column headers (`m`, `N`, `rad`).
    pub unit: String,
    /// Its value as an expression of time and [`Signal`]s.
    pub expr: Expr,
    /// Declared `primary` (`output x_signal = ... primary`): one of the model's main
    /// signals, which `gearc simulate` prints and `gearc sweep` plots trends of.
    pub primary: bool,
    /// Where it was declared.
    pub span: Span,
}

/// A coordinate of a body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Coord {
    /// x translation.
    X,
    /// y translation.
    Y,
    /// Rotation (rad).
    Rot,
}

/// The axes a body coordinate is read in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Axes {
    /// The axes of the body's own frame.
    Body,
    /// The fixed (ground) axes: the displacement rotated by the frame angle (eq. 3.33).
    Fixed,
}

/// Which time derivative of a coordinate a signal reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Derivative {
    /// The displacement or rotation itself.
    Value,
    /// Its first time derivative.
    Velocity,
    /// Its second time derivative, exact from the equations of motion (the forces over
    /// the inertia at the sample), not a difference of samples.
    Acceleration,
}

impl Derivative {
    /// The letter a signal's name carries for it (`vx`, `ax`): none, `v` or `a`.
    pub fn prefix(self) -> &'static str {
        match self {
            Derivative::Value => "",
            Derivative::Velocity => "v",
            Derivative::Acceleration => "a",
        }
    }
}

/// A leaf of an output expression that depends on the state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Signal {
    /// A body displacement or rotation, or one of its time derivatives.
    Coord {
        /// Which body.
        body: BodyId,
        /// Which coordinate.
        coord: Coord,
        /// Read in which axes (ignored for `Rot`).
        axes: Axes,
        /// The value, its velocity or its acceleration.
        derivative: Derivative,
    },
    /// A body's displacement relative to an anchor point, as a bearing sees it: x, y in
    /// the anchor's axes (exact in the anchor's rotation, docs/equations.md), or the
    /// rotation difference (`Rot`); or one of its time derivatives.
    Relative {
        /// The body.
        body: BodyId,
        /// What it moves against (the ground, a frame, or the point of another body under
        /// its nominal centre).
        anchor: Anchor,
        /// Which component.
        coord: Coord,
        /// The value, its velocity or its acceleration.
        derivative: Derivative,
    },
    /// The force a bearing exerts on its body, component `coord` in the body frame
    /// (`Rot`: the torque).
    BearingForce {
        /// Which bearing.
        bearing: BearingId,
        /// Which component.
        coord: Coord,
    },
    /// The relative displacement of a bearing's body against its anchor point (body
    /// frame axes): component x or y, or its magnitude rho when `coord` is None.
    BearingDeflection {
        /// Which bearing.
        bearing: BearingId,
        /// X or Y, or None for the magnitude.
        coord: Option<Coord>,
    },
    /// The scalar mesh force F = k delta + c delta' along the line of action.
    MeshForce {
        /// Which mesh.
        mesh: MeshId,
    },
    /// The mesh deflection delta along the line of action.
    MeshDeflection {
        /// Which mesh.
        mesh: MeshId,
    },
    /// The mesh stiffness k(t).
    MeshStiffness {
        /// Which mesh.
        mesh: MeshId,
    },
}

/// Built-in functions of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Func {
    /// Square root.
    Sqrt,
    /// Sine.
    Sin,
    /// Cosine.
    Cos,
    /// Tangent.
    Tan,
    /// Two-argument arctangent atan2(y, x).
    Atan2,
    /// Exponential.
    Exp,
    /// Natural logarithm.
    Log,
    /// Absolute value.
    Abs,
    /// Minimum of two.
    Min,
    /// Maximum of two.
    Max,
    /// `gap(d, c)` = max(0, d - c): an opening contact whose switching function d - c
    /// becomes a root function (only in elements).
    Gap,
    /// `engaged(d, c)` = 1 while d > c, else 0: the same switch as `gap(d, c)`.
    Engaged,
    /// `hann_path(angle, width)`: the Hann-window transmission-path weight of a source at
    /// `angle` from a fixed sensor ([`path::hann_path`]).
    HannPath,
    /// `decay_path(angle, decay)`: the attenuation path weight exp(-|angle| / decay)
    /// ([`path::decay_path`]).
    DecayPath,
}

impl Func {
    /// Every built-in mathematical function with its name in the language and its number
    /// of arguments: the one table read by the elaborator (names, argument counts) and by
    /// `assemble` (argument counts).
    pub const TABLE: [(Func, &'static str, usize); 14] = [
        (Func::Sqrt, "sqrt", 1),
        (Func::Sin, "sin", 1),
        (Func::Cos, "cos", 1),
        (Func::Tan, "tan", 1),
        (Func::Atan2, "atan2", 2),
        (Func::Exp, "exp", 1),
        (Func::Log, "log", 1),
        (Func::Abs, "abs", 1),
        (Func::Min, "min", 2),
        (Func::Max, "max", 2),
        (Func::Gap, "gap", 2),
        (Func::Engaged, "engaged", 2),
        (Func::HannPath, "hann_path", 2),
        (Func::DecayPath, "decay_path", 2),
    ];

    /// The function called `name` in the language, if any.
    pub fn from_name(name: &str) -> Option<Func> {
        Func::TABLE.iter().find(|f| f.1 == name).map(|f| f.0)
    }

    /// Its name in the language.
    pub fn name(self) -> &'static str {
        Func::TABLE.iter().find(|f| f.0 == self).map_or("", |f| f.1)
    }

    /// Its number of arguments.
    pub fn arity(self) -> usize {
        Func::TABLE.iter().find(|f| f.0 == self).map_or(0, |f| f.2)
    }
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum BinOp {
    /// a + b
    Add,
    /// a - b
    Sub,
    /// a * b
    Mul,
    /// a / b
    Div,
    /// a ^ b
    Pow,
}

/// A numeric expression left symbolic after elaboration: of time, and (in outputs) of
/// the state through [`Signal`]s. Parameters are already numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Expr {
    /// A number (SI).
    Const(f64),
    /// Time t in s.
    Time,
    /// A state-dependent signal.
    Signal(Signal),
    /// -a
    Neg(Box<Expr>),
    /// a op b
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// f(args)
    Call(Func, Vec<Expr>),
}

impl Expr {
    /// The value when the expression is a constant, else None.
    pub fn as_const(&self) -> Option<f64> {
        match self {
            Expr::Const(v) => Some(*v),
            _ => None,
        }
    }
}

/// A parameter's final value, for `gearc check` and `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ParameterValue {
    /// Full dotted path (`sun_bearing.clearance`).
    pub path: String,
    /// Value in SI units.
    pub value: f64,
    /// The SI unit, printed (`m`, `kg*m^2`, `1`).
    pub unit: String,
    /// The doc string, if any.
    pub doc: Option<String>,
}

/// Simulation settings a model file may state; command-line flags take precedence.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SimulationDefaults {
    /// End time in s.
    pub t_end: Option<f64>,
    /// Output sample rate in Hz.
    pub rate: Option<f64>,
    /// Relative tolerance.
    pub rtol: Option<f64>,
    /// Absolute tolerance.
    pub atol: Option<f64>,
}
