//! A hash-consed expression graph: every distinct expression is stored once, so common
//! subexpressions are shared by construction. Constructors fold constants and apply
//! the algebraic identities that matter for the generated equations (x + 0, x * 1,
//! x * 0, --x, constant sub-trees).

use std::collections::HashMap;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub u32);

/// One-argument functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unary {
    /// -a
    Neg,
    /// sqrt(a)
    Sqrt,
    /// sin(a)
    Sin,
    /// cos(a)
    Cos,
    /// tan(a)
    Tan,
    /// exp(a)
    Exp,
    /// ln(a)
    Log,
    /// |a|
    Abs,
    /// sign(a): -1, 0 or 1 (the derivative of |a|).
    Sign,
}

/// Two-argument operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Binary {
    /// a + b
    Add,
    /// a - b
    Sub,
    /// a * b
    Mul,
    /// a / b
    Div,
    /// a ^ b (general power)
    Pow,
    /// atan2(a, b)
    Atan2,
    /// min(a, b)
    Min,
    /// max(a, b)
    Max,
}

/// A node of the graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, stored by its bits so that nodes hash.
    Const(u64),
    /// State variable y[i].
    Var(u32),
    /// Time t.
    Time,
    /// A one-argument function.
    Unary(Unary, NodeId),
    /// A two-argument operation.
    Binary(Binary, NodeId, NodeId),
    /// a ^ n for an integer n.
    Powi(NodeId, i32),
    /// Value of table `table` at position `arg`.
    Table(u32, NodeId),
    /// Slope of table `table` at position `arg`.
    TableSlope(u32, NodeId),
    /// A discrete switch: `on` when mode[`mode`] is 1, `off` when it is 0; when the mode
    /// is [`crate::symbolic::MODE_DIRECT`], chosen by the sign of `guard` (> 0: `on`).
    Switch {
        /// Index into the mode vector.
        mode: u32,
        /// The switching function (contact when positive).
        guard: NodeId,
        /// Value in the on state.
        on: NodeId,
        /// Value in the off state.
        off: NodeId,
    },
}

/// The expression graph.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, NodeId>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// The node behind an id.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id.0 as usize]
    }

    /// Every node, in id order (what a compiled model's cache compares).
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Number of distinct nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn intern(&mut self, n: Node) -> NodeId {
        if let Some(&id) = self.index.get(&n) {
            return id;
        }
        let id = NodeId(self.nodes.len() as u32);
        self.nodes.push(n);
        self.index.insert(n, id);
        id
    }

    /// The constant value of a node, if it is a constant.
    pub fn as_const(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// A constant (-0.0 is normalised to 0.0).
    pub fn constant(&mut self, v: f64) -> NodeId {
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Const(v.to_bits()))
    }

    /// State variable y[i].
    pub fn var(&mut self, i: usize) -> NodeId {
        self.intern(Node::Var(i as u32))
    }

    /// Time.
    pub fn time(&mut self) -> NodeId {
        self.intern(Node::Time)
    }

    /// A one-argument function, folded when the argument is constant.
    pub fn unary(&mut self, op: Unary, a: NodeId) -> NodeId {
        if let Some(v) = self.as_const(a) {
            return self.constant(eval_unary(op, v));
        }
        if op == Unary::Neg {
            if let Node::Unary(Unary::Neg, inner) = self.node(a) {
                return inner;
            }
        }
        self.intern(Node::Unary(op, a))
    }

    /// -a
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.unary(Unary::Neg, a)
    }

    /// a + b
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Add, a, b)
    }

    /// a - b
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Sub, a, b)
    }

    /// a * b
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Mul, a, b)
    }

    /// a / b
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(Binary::Div, a, b)
    }

    /// Sum of many terms.
    pub fn sum(&mut self, terms: &[NodeId]) -> NodeId {
        let mut acc = self.constant(0.0);
        for &t in terms {
            acc = self.add(acc, t);
        }
        acc
    }

    /// c * a for a number c.
    pub fn scale(&mut self, c: f64, a: NodeId) -> NodeId {
        let c = self.constant(c);
        self.mul(c, a)
    }

    /// a ^ n for an integer n.
    pub fn powi(&mut self, a: NodeId, n: i32) -> NodeId {
        if let Some(v) = self.as_const(a) {
            return self.constant(v.powi(n));
        }
        match n {
            0 => self.constant(1.0),
            1 => a,
            _ => self.intern(Node::Powi(a, n)),
        }
    }

    /// A two-argument operation with constant folding and identities.
    pub fn binary(&mut self, op: Binary, a: NodeId, b: NodeId) -> NodeId {
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ca, cb) {
            return self.constant(eval_binary(op, x, y));
        }
        match op {
            Binary::Add => {
                if ca == Some(0.0) {
                    return b;
                }
                if cb == Some(0.0) {
                    return a;
                }
                if let Node::Unary(Unary::Neg, nb) = self.node(b) {
                    return self.sub(a, nb);
                }
                // Canonical order so that a + b and b + a share one node.
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                self.intern(Node::Binary(op, a, b))
            }
            Binary::Sub => {
                if cb == Some(0.0) {
                    return a;
                }
                if ca == Some(0.0) {
                    return self.neg(b);
                }
                if a == b {
                    return self.constant(0.0);
                }
                if let Node::Unary(Unary::Neg, nb) = self.node(b) {
                    return self.add(a, nb);
                }
                self.intern(Node::Binary(op, a, b))
            }
            Binary::Mul => {
                if ca == Some(0.0) || cb == Some(0.0) {
                    return self.constant(0.0);
                }
                if ca == Some(1.0) {
                    return b;
                }
                if cb == Some(1.0) {
                    return a;
                }
                if ca == Some(-1.0) {
                    return self.neg(b);
                }
                if cb == Some(-1.0) {
                    return self.neg(a);
                }
                // Pull negations out: (-x) * y = -(x * y).
                if let Node::Unary(Unary::Neg, na) = self.node(a) {
                    let m = self.mul(na, b);
                    return self.neg(m);
                }
                if let Node::Unary(Unary::Neg, nb) = self.node(b) {
                    let m = self.mul(a, nb);
                    return self.neg(m);
                }
                // Fold c1 * (c2 * x).
                if let Some(x) = ca {
                    if let Node::Binary(Binary::Mul, l, r) = self.node(b) {
                        if let Some(y) = self.as_const(l) {
                            let c = self.constant(x * y);
                            return self.mul(c, r);
                        }
                    }
                }
                let (a, b) = if cb.is_some() || (ca.is_none() && a > b) {
                    (b, a)
                } else {
                    (a, b)
                };
                self.intern(Node::Binary(op, a, b))
            }
            Binary::Div => {
                if ca == Some(0.0) {
                    return self.constant(0.0);
                }
                if cb == Some(1.0) {
                    return a;
                }
                if let Some(y) = cb {
                    return self.scale(1.0 / y, a);
                }
                self.intern(Node::Binary(op, a, b))
            }
            Binary::Pow => {
                if let Some(y) = cb {
                    if y.fract() == 0.0 && y.abs() <= 16.0 {
                        return self.powi(a, y as i32);
                    }
                    if y == 0.5 {
                        return self.unary(Unary::Sqrt, a);
                    }
                }
                self.intern(Node::Binary(op, a, b))
            }
            _ => self.intern(Node::Binary(op, a, b)),
        }
    }

    /// Table value at `arg`.
    pub fn table(&mut self, table: usize, arg: NodeId) -> NodeId {
        self.intern(Node::Table(table as u32, arg))
    }

    /// Table slope at `arg`.
    pub fn table_slope(&mut self, table: usize, arg: NodeId) -> NodeId {
        self.intern(Node::TableSlope(table as u32, arg))
    }

    /// A mode switch; collapses when both branches are the same node.
    pub fn switch(&mut self, mode: usize, guard: NodeId, on: NodeId, off: NodeId) -> NodeId {
        if on == off {
            return on;
        }
        self.intern(Node::Switch {
            mode: mode as u32,
            guard,
            on,
            off,
        })
    }

    /// The direct children of a node.
    pub fn children(&self, id: NodeId) -> Vec<NodeId> {
        match self.node(id) {
            Node::Const(_) | Node::Var(_) | Node::Time => vec![],
            Node::Unary(_, a) | Node::Powi(a, _) | Node::Table(_, a) | Node::TableSlope(_, a) => {
                vec![a]
            }
            Node::Binary(_, a, b) => vec![a, b],
            Node::Switch { guard, on, off, .. } => vec![guard, on, off],
        }
    }
}

/// Evaluates a one-argument function on a number.
pub fn eval_unary(op: Unary, v: f64) -> f64 {
    match op {
        Unary::Neg => -v,
        Unary::Sqrt => v.sqrt(),
        Unary::Sin => v.sin(),
        Unary::Cos => v.cos(),
        Unary::Tan => v.tan(),
        Unary::Exp => v.exp(),
        Unary::Log => v.ln(),
        Unary::Abs => v.abs(),
        Unary::Sign => {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                -1.0
            } else {
                0.0
            }
        }
    }
}

/// Evaluates a two-argument operation on numbers.
pub fn eval_binary(op: Binary, a: f64, b: f64) -> f64 {
    match op {
        Binary::Add => a + b,
        Binary::Sub => a - b,
        Binary::Mul => a * b,
        Binary::Div => a / b,
        Binary::Pow => a.powf(b),
        Binary::Atan2 => a.atan2(b),
        Binary::Min => a.min(b),
        Binary::Max => a.max(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_nodes() {
        let mut g = Graph::new();
        let x = g.var(0);
        let y = g.var(1);
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let n = g.len();
        let _ = g.mul(a, b);
        let _ = g.mul(b, a);
        assert_eq!(g.len(), n + 1);
    }

    #[test]
    fn folds_constants_and_identities() {
        let mut g = Graph::new();
        let x = g.var(0);
        let two = g.constant(2.0);
        let three = g.constant(3.0);
        let s = g.add(two, three);
        assert_eq!(g.as_const(s), Some(5.0));
        let zero = g.constant(0.0);
        assert_eq!(g.add(x, zero), x);
        let one = g.constant(1.0);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.as_const(g.clone().mul(x, zero)), Some(0.0));
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.as_const(g.clone().sub(x, x)), Some(0.0));
    }
}
