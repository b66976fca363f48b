//! The shared builder every element contributes into: the expression graph, the
//! generalised-force terms per coordinate, and the symbolic helpers elements need
//! (total time derivative, virtual-work distribution, frame angles, rotations).

use super::coordinates::CoordinateLayout;
use super::error::{AssembleError, AssembleErrorKind};
use super::ContactSwitch;
use crate::model::{Axes, BinOp, Coord, Derivative, Expr, Func, InstanceModel, Signal, Span};
use crate::symbolic::{Binary, Differentiator, Graph, NodeId, Unary, Wrt};
use std::collections::HashMap;

/// The symbolic displacement and rotation of one body (constant 0 for an undeclared DOF).
pub(super) struct BodyNodes {
    /// Translation (x, y) in the body's frame axes.
    pub d: [NodeId; 2],
    /// Rotation on top of the nominal rotation.
    pub rot: NodeId,
}

/// What mesh outputs read: the force, the deflection and the stiffness of each mesh.
pub(super) struct MeshNodes {
    /// F = k delta + c delta'.
    pub force: NodeId,
    /// The deflection along the line of action.
    pub deflection: NodeId,
    /// The table stiffness k(t).
    pub stiffness: NodeId,
}

/// The assembly state shared by all elements.
pub(super) struct Builder<'m> {
    /// The model being assembled.
    pub m: &'m InstanceModel,
    /// The expression graph.
    pub g: Graph,
    /// Memoised symbolic differentiation.
    pub diff: Differentiator,
    /// Number of generalised coordinates.
    pub n: usize,
    /// Where each body DOF lives.
    pub layout: CoordinateLayout,
    /// The velocity variables.
    pub v: Vec<NodeId>,
    /// Auxiliary frame angles: (frame, angle variable, speed expression).
    pub aux: Vec<(usize, NodeId, NodeId)>,
    /// Generalised-force terms of each coordinate, summed at the end.
    pub forces: Vec<Vec<NodeId>>,
    /// Each body's symbolic coordinates.
    pub bodies: Vec<BodyNodes>,
    /// Each bearing's force components on its body, for outputs.
    pub bearing_force: HashMap<(usize, Coord), NodeId>,
    /// Each bearing's relative displacement (x, y), in bearing order.
    pub bearing_rel: Vec<[NodeId; 2]>,
    /// Each mesh's force, deflection and stiffness, in mesh order.
    pub mesh_nodes: Vec<MeshNodes>,
    /// Contact switches of elements' `gap`s, numbered after the bearings' (set by
    /// `assemble` before the elements contribute).
    pub switches: Vec<ContactSwitch>,
    /// The mode of each gap's switching function, so that `gap(d, c)` and
    /// `engaged(d, c)` of one element share one switch.
    pub gap_modes: HashMap<NodeId, usize>,
    /// The element whose expressions are being translated, naming its switches.
    pub owner: String,
    /// Each coordinate's acceleration force_i / inertia_i (None when massless), set by
    /// `assemble` once every element has contributed, before the outputs.
    pub accelerations: Vec<Option<NodeId>>,
}

impl<'m> Builder<'m> {
    /// A builder with the coordinate variables q (0..n) and velocities v (n..2n).
    pub fn new(m: &'m InstanceModel, layout: CoordinateLayout) -> Self {
        let n = layout.coords.len();
        let mut g = Graph::new();
        let q: Vec<NodeId> = (0..n).map(|i| g.var(i)).collect();
        let v: Vec<NodeId> = (0..n).map(|i| g.var(n + i)).collect();
        let zero = g.constant(0.0);
        let bodies = (0..m.bodies.len())
            .map(|bi| {
                let get = |c: Coord| layout.of(bi, c).map(|i| q[i]).unwrap_or(zero);
                BodyNodes {
                    d: [get(Coord::X), get(Coord::Y)],
                    rot: get(Coord::Rot),
                }
            })
            .collect();
        Builder {
            m,
            g,
            diff: Differentiator::new(),
            n,
            layout,
            v,
            aux: Vec::new(),
            forces: vec![Vec::new(); n],
            bodies,
            bearing_force: HashMap::new(),
            bearing_rel: Vec::new(),
            mesh_nodes: Vec::new(),
            switches: Vec::new(),
            gap_modes: HashMap::new(),
            owner: String::new(),
            accelerations: Vec::new(),
        }
    }

    /// Adds a generalised-force term to body `body`'s DOF `coord`; false when the body
    /// does not declare that DOF.
    pub fn add_force(&mut self, body: usize, coord: Coord, term: NodeId) -> bool {
        match self.layout.of(body, coord) {
            Some(i) => {
                self.forces[i].push(term);
                true
            }
            None => false,
        }
    }

    /// The coordinates (not velocities or auxiliary states) an expression depends on,
    /// ascending.
    fn coordinates_of(&mut self, e: NodeId) -> Vec<usize> {
        self.diff
            .vars(&self.g, e)
            .into_iter()
            .map(|i| i as usize)
            .filter(|&i| i < self.n)
            .collect()
    }

    /// Total time derivative of an expression of (q, t): sum dE/dq_i v_i + dE/dt.
    pub fn rate(&mut self, e: NodeId) -> NodeId {
        let mut terms = Vec::new();
        // Only the coordinates `e` depends on (ascending, as 0..n would visit them), so
        // an element costs its own size, not the model's.
        for i in self.coordinates_of(e) {
            let d = self.diff.diff(&mut self.g, e, Wrt::Var(i as u32));
            if self.g.as_const(d) != Some(0.0) {
                let t = self.g.mul(d, self.v[i]);
                terms.push(t);
            }
        }
        self.frame_and_time_rates(e, &mut terms);
        self.g.sum(&terms)
    }

    /// The terms of a total time derivative from the auxiliary frame angles (dE/dphi
    /// phi') and from time itself (dE/dt).
    fn frame_and_time_rates(&mut self, e: NodeId, terms: &mut Vec<NodeId>) {
        for k in 0..self.aux.len() {
            let (var, speed) = (self.aux[k].1, self.aux[k].2);
            let idx = match self.g.node(var) {
                crate::symbolic::Node::Var(i) => i,
                _ => unreachable!("aux angles are variables"),
            };
            let d = self.diff.diff(&mut self.g, e, Wrt::Var(idx));
            if self.g.as_const(d) != Some(0.0) {
                let t = self.g.mul(d, speed);
                terms.push(t);
            }
        }
        let dt = self.diff.diff(&mut self.g, e, Wrt::Time);
        terms.push(dt);
    }

    /// Second total time derivative of an expression of (q, t): the rate of its rate,
    /// whose velocity dependence is carried by the accelerations of the equations of
    /// motion, a_i = force_i / inertia_i (exact at the state, not a difference).
    fn acceleration(&mut self, e: NodeId, span: &Span) -> Result<NodeId, AssembleError> {
        let r = self.rate(e);
        let mut terms = Vec::new();
        let vars = self.diff.vars(&self.g, r);
        for var in vars {
            let i = var as usize;
            if i >= 2 * self.n {
                continue;
            }
            let d = self.diff.diff(&mut self.g, r, Wrt::Var(var));
            if self.g.as_const(d) == Some(0.0) {
                continue;
            }
            let factor = if i < self.n {
                self.v[i]
            } else {
                let c = i - self.n;
                self.accelerations[c].ok_or_else(|| {
                    AssembleError::new(
                        AssembleErrorKind::MasslessAcceleration,
                        format!(
                            "the acceleration of `{}` is not defined: it is massless, so its equation of motion is an algebraic balance",
                            self.layout.coords[c].name
                        ),
                        span,
                    )
                })?
            };
            let t = self.g.mul(d, factor);
            terms.push(t);
        }
        self.frame_and_time_rates(r, &mut terms);
        Ok(self.g.sum(&terms))
    }

    /// Adds the virtual-work generalised forces of `-(k delta + c delta')` along delta.
    /// Returns the scalar force k delta + c delta'.
    pub fn spring(&mut self, delta: NodeId, k: NodeId, c: NodeId) -> NodeId {
        let rate = self.rate(delta);
        let kd = self.g.mul(k, delta);
        let cd = self.g.mul(c, rate);
        let f = self.g.add(kd, cd);
        self.distribute(delta, f, None);
        f
    }

    /// Q_i -= f * d(delta)/d(q_i), optionally gated by a contact switch (mode, guard).
    pub fn distribute(&mut self, delta: NodeId, f: NodeId, gate: Option<(usize, NodeId)>) {
        for i in self.coordinates_of(delta) {
            let d = self.diff.diff(&mut self.g, delta, Wrt::Var(i as u32));
            if self.g.as_const(d) == Some(0.0) {
                continue;
            }
            let fd = self.g.mul(f, d);
            let mut term = self.g.neg(fd);
            if let Some((mode, guard)) = gate {
                let zero = self.g.constant(0.0);
                term = self.g.switch(mode, guard, term, zero);
            }
            self.forces[i].push(term);
        }
    }

    /// The angle of a frame: Omega t for a constant speed; for a time-varying speed an
    /// auxiliary state phi with phi' = Omega(t), phi(0) = 0.
    pub fn frame_angle(&mut self, frame: usize, span: &Span) -> Result<NodeId, AssembleError> {
        if let Some(w) = self.m.frames[frame].speed.as_const() {
            let t = self.g.time();
            return Ok(self.g.scale(w, t));
        }
        if let Some(a) = self.aux.iter().find(|a| a.0 == frame) {
            return Ok(a.1);
        }
        let frame_span = self.m.frames[frame].span.clone();
        let speed = self
            .expr(&self.m.frames[frame].speed.clone(), &frame_span)
            .map_err(|e| AssembleError::new(AssembleErrorKind::FrameSpeed, e.message, span))?;
        let var = self.g.var(2 * self.n + self.aux.len());
        self.aux.push((frame, var, speed));
        Ok(var)
    }

    /// Rotates a vector by angle `phi` (a node).
    pub fn rotate(&mut self, v: [NodeId; 2], phi: NodeId) -> [NodeId; 2] {
        if self.g.as_const(phi) == Some(0.0) {
            return v;
        }
        let c = self.g.unary(Unary::Cos, phi);
        let s = self.g.unary(Unary::Sin, phi);
        let xc = self.g.mul(v[0], c);
        let ys = self.g.mul(v[1], s);
        let xs = self.g.mul(v[0], s);
        let yc = self.g.mul(v[1], c);
        [self.g.sub(xc, ys), self.g.add(xs, yc)]
    }

    /// Translates a model expression (parameters already numeric) into the graph.
    pub fn expr(&mut self, e: &Expr, span: &Span) -> Result<NodeId, AssembleError> {
        Ok(match e {
            Expr::Const(v) => self.g.constant(*v),
            Expr::Time => self.g.time(),
            Expr::Neg(a) => {
                let a = self.expr(a, span)?;
                self.g.neg(a)
            }
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a, span)?, self.expr(b, span)?);
                let op = match op {
                    BinOp::Add => Binary::Add,
                    BinOp::Sub => Binary::Sub,
                    BinOp::Mul => Binary::Mul,
                    BinOp::Div => Binary::Div,
                    BinOp::Pow => Binary::Pow,
                };
                self.g.binary(op, a, b)
            }
            Expr::Call(f, args) => {
                let a: Vec<NodeId> = args
                    .iter()
                    .map(|x| self.expr(x, span))
                    .collect::<Result<_, _>>()?;
                self.call(*f, &a, span)?
            }
            Expr::Signal(s) => self.signal(s, span)?,
        })
    }

    /// A built-in function of already translated arguments.
    fn call(&mut self, f: Func, a: &[NodeId], span: &Span) -> Result<NodeId, AssembleError> {
        let need = f.arity();
        if a.len() != need {
            return Err(AssembleError::new(
                AssembleErrorKind::FunctionArity,
                format!("`{}` takes {need} argument(s)", f.name()),
                span,
            ));
        }
        Ok(match f {
            Func::Sqrt => self.g.unary(Unary::Sqrt, a[0]),
            Func::Sin => self.g.unary(Unary::Sin, a[0]),
            Func::Cos => self.g.unary(Unary::Cos, a[0]),
            Func::Tan => self.g.unary(Unary::Tan, a[0]),
            Func::Exp => self.g.unary(Unary::Exp, a[0]),
            Func::Log => self.g.unary(Unary::Log, a[0]),
            Func::Abs => self.g.unary(Unary::Abs, a[0]),
            Func::Atan2 => self.g.binary(Binary::Atan2, a[0], a[1]),
            Func::Min => self.g.binary(Binary::Min, a[0], a[1]),
            Func::Max => self.g.binary(Binary::Max, a[0], a[1]),
            Func::HannPath => {
                // (1 + cos(2 pi min(|wrap(angle)|, width / 2) / width)) / 2
                let u = self.wrapped_distance(a[0]);
                let half = self.g.scale(0.5, a[1]);
                let u = self.g.binary(Binary::Min, u, half);
                let phase = self.g.div(u, a[1]);
                let phase = self.g.scale(2.0 * std::f64::consts::PI, phase);
                let c = self.g.unary(Unary::Cos, phase);
                let one = self.g.constant(1.0);
                let s = self.g.add(one, c);
                self.g.scale(0.5, s)
            }
            Func::DecayPath => {
                // exp(-|wrap(angle)| / decay)
                let u = self.wrapped_distance(a[0]);
                let r = self.g.div(u, a[1]);
                let r = self.g.neg(r);
                self.g.unary(Unary::Exp, r)
            }
            Func::Gap | Func::Engaged => {
                let guard = self.g.sub(a[0], a[1]);
                let mode = self.gap_mode(guard);
                let on = if f == Func::Gap {
                    guard
                } else {
                    self.g.constant(1.0)
                };
                let off = self.g.constant(0.0);
                self.g.switch(mode, guard, on, off)
            }
        })
    }

    /// |atan2(sin a, cos a)|: the angular distance of angle `a` from 0 the short way
    /// round, in [0, pi].
    fn wrapped_distance(&mut self, a: NodeId) -> NodeId {
        let s = self.g.unary(Unary::Sin, a);
        let c = self.g.unary(Unary::Cos, a);
        let w = self.g.binary(Binary::Atan2, s, c);
        self.g.unary(Unary::Abs, w)
    }

    /// The contact switch whose switching function is `guard` (d - c of a `gap`):
    /// registered once, as the clearance bearing registers its own, so that the
    /// simulation finds its roots and latches its mode.
    fn gap_mode(&mut self, guard: NodeId) -> usize {
        if let Some(&m) = self.gap_modes.get(&guard) {
            return m;
        }
        let mode = self.switches.len();
        let own = self.gap_modes.len();
        let name = if own == 0 {
            self.owner.clone()
        } else {
            format!("{}#{}", self.owner, own + 1)
        };
        self.switches.push(ContactSwitch {
            bearing: name,
            guard,
        });
        self.gap_modes.insert(guard, mode);
        mode
    }

    /// A state-dependent leaf of an output expression.
    fn signal(&mut self, s: &Signal, span: &Span) -> Result<NodeId, AssembleError> {
        Ok(match *s {
            Signal::Coord {
                body,
                coord,
                axes,
                derivative,
            } => {
                let value = self.body_coordinate(body, coord, axes, span)?;
                self.differentiate(value, derivative, span)?
            }
            Signal::Relative {
                body,
                anchor,
                coord,
                derivative,
            } => {
                let what = if self.owner.is_empty() {
                    "a relative-motion signal".to_string()
                } else {
                    format!("element `{}`", self.owner)
                };
                let (d, rot) = super::bearing::relative_motion(self, body, anchor, &what, span)?;
                let value = match coord {
                    Coord::X => d[0],
                    Coord::Y => d[1],
                    Coord::Rot => rot,
                };
                self.differentiate(value, derivative, span)?
            }
            Signal::BearingForce { bearing, coord } => {
                match self.bearing_force.get(&(bearing, coord)) {
                    Some(&n) => n,
                    None => self.g.constant(0.0),
                }
            }
            Signal::BearingDeflection { bearing, coord } => {
                let [x, y] = self.bearing_rel[bearing];
                match coord {
                    Some(Coord::X) => x,
                    Some(Coord::Y) => y,
                    _ => self.norm([x, y]),
                }
            }
            Signal::MeshForce { mesh } => self.mesh_nodes[mesh].force,
            Signal::MeshDeflection { mesh } => self.mesh_nodes[mesh].deflection,
            Signal::MeshStiffness { mesh } => self.mesh_nodes[mesh].stiffness,
        })
    }

    /// An expression of (q, t), or its first or second total time derivative.
    fn differentiate(
        &mut self,
        value: NodeId,
        derivative: Derivative,
        span: &Span,
    ) -> Result<NodeId, AssembleError> {
        match derivative {
            Derivative::Value => Ok(value),
            Derivative::Velocity => Ok(self.rate(value)),
            Derivative::Acceleration => self.acceleration(value, span),
        }
    }

    /// A body's coordinate, its translation read in its frame's or the fixed axes.
    fn body_coordinate(
        &mut self,
        body: usize,
        coord: Coord,
        axes: Axes,
        span: &Span,
    ) -> Result<NodeId, AssembleError> {
        let b = &self.bodies[body];
        Ok(match (coord, axes) {
            (Coord::Rot, _) => b.rot,
            (c, Axes::Body) => b.d[if c == Coord::X { 0 } else { 1 }],
            (c, Axes::Fixed) => {
                let d = b.d;
                let phi = self.frame_angle(self.m.bodies[body].frame, span)?;
                let r = self.rotate(d, phi);
                r[if c == Coord::X { 0 } else { 1 }]
            }
        })
    }

    /// The length sqrt(x^2 + y^2) of a vector.
    pub fn norm(&mut self, v: [NodeId; 2]) -> NodeId {
        let x2 = self.g.powi(v[0], 2);
        let y2 = self.g.powi(v[1], 2);
        let s = self.g.add(x2, y2);
        self.g.unary(Unary::Sqrt, s)
    }
}
