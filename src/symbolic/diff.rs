//! Symbolic differentiation over the graph, memoised per (node, variable), and the
//! dependence sets that give the Jacobian's sparsity pattern.

use super::graph::{Binary, Graph, Node, NodeId, Unary};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// One addition of a sum built by [`Graph::sum`], seen from its derivative: how the
/// sum's node combines the partial sum below it with the next term.
#[derive(Clone, Copy)]
enum SumLevel {
    /// `Add(term, below)` (`term_first`) or `Add(below, term)`.
    Add { term: NodeId, term_first: bool },
    /// `Sub(below, x)`: the term was `-x`.
    Sub { x: NodeId },
}

/// What to differentiate with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrt {
    /// State variable y[i].
    Var(u32),
    /// Time (explicit dependence only).
    Time,
}

/// Memoised differentiation of expressions in one graph.
#[derive(Default)]
pub struct Differentiator {
    memo: HashMap<(NodeId, Wrt), NodeId>,
    deps: HashMap<NodeId, BTreeSet<u32>>,
    time_deps: HashMap<NodeId, bool>,
}

impl Differentiator {
    /// A differentiator with empty memo tables.
    pub fn new() -> Self {
        Self::default()
    }

    /// How many derivatives (node, variable) have been taken and memoised: the work
    /// differentiation has done.
    pub fn derivatives(&self) -> usize {
        self.memo.len()
    }

    /// The state variables a node depends on (through any path).
    pub fn vars(&mut self, g: &Graph, id: NodeId) -> BTreeSet<u32> {
        if let Some(s) = self.deps.get(&id) {
            return s.clone();
        }
        let s = match g.node(id) {
            Node::Var(i) => BTreeSet::from([i]),
            _ => {
                let mut s = BTreeSet::new();
                for c in g.children(id) {
                    s.extend(self.vars(g, c));
                }
                s
            }
        };
        self.deps.insert(id, s.clone());
        s
    }

    /// Whether a node depends on variable `i`, without copying its dependence set.
    fn depends_on(&mut self, g: &Graph, id: NodeId, i: u32) -> bool {
        if !self.deps.contains_key(&id) {
            self.vars(g, id);
        }
        self.deps[&id].contains(&i)
    }

    fn depends_on_time(&mut self, g: &Graph, id: NodeId) -> bool {
        if let Some(&b) = self.time_deps.get(&id) {
            return b;
        }
        let b = match g.node(id) {
            Node::Time => true,
            _ => g
                .children(id)
                .into_iter()
                .any(|c| self.depends_on_time(g, c)),
        };
        self.time_deps.insert(id, b);
        b
    }

    /// The sum `Graph::sum(terms)` (which must already be in the graph) and its
    /// derivative with respect to every state variable it depends on, ascending: the
    /// same nodes, created in the same order, as [`Differentiator::diff`] of the sum for
    /// each of its [`Differentiator::vars`], but in time linear in the terms. `diff`
    /// walks the chain of partial sums down to the first term that holds the variable,
    /// so a force summing k terms over k variables (a gear meshing with k others) cost
    /// O(k^2); here each variable visits only the terms that hold it.
    pub fn sum_gradient(
        &mut self,
        g: &mut Graph,
        terms: &[NodeId],
    ) -> (NodeId, Vec<(u32, NodeId)>) {
        // Replay the sum (every node exists, nothing is created) and record each level
        // above the last node that is not a plain addition of a term (the base, whose
        // derivative is taken as a whole).
        let zero = g.constant(0.0);
        let mut sum = zero;
        let mut base = zero;
        let mut levels: Vec<SumLevel> = Vec::new();
        for &t in terms {
            let next = g.add(sum, t);
            if next == sum {
                continue;
            }
            let level = match g.node(next) {
                Node::Binary(Binary::Add, a, b) if a != b && (a, b) == (t, sum) => {
                    Some(SumLevel::Add {
                        term: t,
                        term_first: true,
                    })
                }
                Node::Binary(Binary::Add, a, b) if a != b && (a, b) == (sum, t) => {
                    Some(SumLevel::Add {
                        term: t,
                        term_first: false,
                    })
                }
                Node::Binary(Binary::Sub, a, x)
                    if a == sum && g.node(t) == Node::Unary(Unary::Neg, x) =>
                {
                    Some(SumLevel::Sub { x })
                }
                _ => None,
            };
            match level {
                Some(l) => levels.push(l),
                None => {
                    levels.clear();
                    base = next;
                }
            }
            sum = next;
        }
        // The levels whose term holds each variable, bottom to top.
        let mut by_var: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (m, level) in levels.iter().enumerate() {
            let node = match *level {
                SumLevel::Add { term, .. } => term,
                SumLevel::Sub { x } => x,
            };
            if !self.deps.contains_key(&node) {
                self.vars(g, node);
            }
            for &j in &self.deps[&node] {
                by_var.entry(j).or_default().push(m);
            }
        }
        for j in self.vars(g, base) {
            by_var.entry(j).or_default();
        }
        let mut gradient = Vec::with_capacity(by_var.len());
        let mut early = Vec::new();
        for (j, held) in by_var {
            let wrt = Wrt::Var(j);
            // As `diff` recurses: on the way down (top level first) the terms that come
            // before the partial sum in their node, then the base, then on the way up
            // the other terms and the combinations. Levels whose term does not hold the
            // variable create nothing there (x + 0 = x), so they are skipped.
            early.clear();
            for &m in held.iter().rev() {
                early.push(match levels[m] {
                    SumLevel::Add {
                        term,
                        term_first: true,
                    } => Some(self.diff(g, term, wrt)),
                    _ => None,
                });
            }
            let mut d = self.diff(g, base, wrt);
            for (&m, first) in held.iter().zip(early.iter().rev()) {
                d = match (levels[m], *first) {
                    (SumLevel::Add { .. }, Some(dt)) => g.add(dt, d),
                    (SumLevel::Add { term, .. }, None) => {
                        let dt = self.diff(g, term, wrt);
                        g.add(d, dt)
                    }
                    (SumLevel::Sub { x }, _) => {
                        let dx = self.diff(g, x, wrt);
                        g.sub(d, dx)
                    }
                };
            }
            gradient.push((j, d));
        }
        (sum, gradient)
    }

    /// d(id)/d(wrt), built in the same graph.
    pub fn diff(&mut self, g: &mut Graph, id: NodeId, wrt: Wrt) -> NodeId {
        let relevant = match wrt {
            Wrt::Var(i) => self.depends_on(g, id, i),
            Wrt::Time => self.depends_on_time(g, id),
        };
        if !relevant {
            return g.constant(0.0);
        }
        if let Some(&d) = self.memo.get(&(id, wrt)) {
            return d;
        }
        let d = match g.node(id) {
            Node::Const(_) => g.constant(0.0),
            Node::Var(_) | Node::Time => g.constant(1.0),
            Node::Unary(op, a) => {
                let da = self.diff(g, a, wrt);
                let f = match op {
                    Unary::Neg => g.constant(-1.0),
                    Unary::Sqrt => {
                        let s = g.unary(Unary::Sqrt, a);
                        let two_s = g.scale(2.0, s);
                        let one = g.constant(1.0);
                        g.div(one, two_s)
                    }
                    Unary::Sin => g.unary(Unary::Cos, a),
                    Unary::Cos => {
                        let s = g.unary(Unary::Sin, a);
                        g.neg(s)
                    }
                    Unary::Tan => {
                        let c = g.unary(Unary::Cos, a);
                        let c2 = g.powi(c, 2);
                        let one = g.constant(1.0);
                        g.div(one, c2)
                    }
                    Unary::Exp => id,
                    Unary::Log => {
                        let one = g.constant(1.0);
                        g.div(one, a)
                    }
                    Unary::Abs => g.unary(Unary::Sign, a),
                    Unary::Sign => g.constant(0.0),
                };
                g.mul(f, da)
            }
            Node::Powi(a, n) => {
                let da = self.diff(g, a, wrt);
                let p = g.powi(a, n - 1);
                let f = g.scale(n as f64, p);
                g.mul(f, da)
            }
            Node::Binary(op, a, b) => {
                let da = self.diff(g, a, wrt);
                let db = self.diff(g, b, wrt);
                match op {
                    Binary::Add => g.add(da, db),
                    Binary::Sub => g.sub(da, db),
                    Binary::Mul => {
                        let l = g.mul(da, b);
                        let r = g.mul(a, db);
                        g.add(l, r)
                    }
                    Binary::Div => {
                        // (da b - a db) / b^2
                        let l = g.div(da, b);
                        let ab = g.mul(a, db);
                        let b2 = g.powi(b, 2);
                        let r = g.div(ab, b2);
                        g.sub(l, r)
                    }
                    Binary::Pow if g.as_const(b).is_some() => {
                        // A constant exponent (`(d / d0)^2.5`): b a^(b-1) da, finite at
                        // a = 0 for b > 1, where the general form below is 0 * (0 / 0).
                        let y = g.as_const(b).unwrap_or(1.0);
                        let e = g.constant(y - 1.0);
                        let p = g.binary(Binary::Pow, a, e);
                        let f = g.scale(y, p);
                        g.mul(f, da)
                    }
                    Binary::Pow => {
                        // a^b (db ln a + b da / a)
                        let la = g.unary(Unary::Log, a);
                        let t1 = g.mul(db, la);
                        let bda = g.mul(b, da);
                        let t2 = g.div(bda, a);
                        let s = g.add(t1, t2);
                        g.mul(id, s)
                    }
                    Binary::Atan2 => {
                        // atan2(a, b): (b da - a db) / (a^2 + b^2)
                        let bda = g.mul(b, da);
                        let adb = g.mul(a, db);
                        let num = g.sub(bda, adb);
                        let a2 = g.powi(a, 2);
                        let b2 = g.powi(b, 2);
                        let den = g.add(a2, b2);
                        g.div(num, den)
                    }
                    Binary::Min | Binary::Max => {
                        // Piecewise: the derivative of the branch taken (a - b as guard).
                        let diffab = g.sub(a, b);
                        let (hi, lo) = if op == Binary::Max {
                            (da, db)
                        } else {
                            (db, da)
                        };
                        let s = g.unary(Unary::Sign, diffab);
                        // (1 + s)/2 * hi + (1 - s)/2 * lo
                        let one = g.constant(1.0);
                        let p = g.add(one, s);
                        let m = g.sub(one, s);
                        let ph = g.mul(p, hi);
                        let ml = g.mul(m, lo);
                        let t = g.add(ph, ml);
                        g.scale(0.5, t)
                    }
                }
            }
            Node::Table(t, a) => {
                let da = self.diff(g, a, wrt);
                let s = g.table_slope(t as usize, a);
                g.mul(s, da)
            }
            // Tables are piecewise linear: the slope is constant within a segment.
            Node::TableSlope(..) => g.constant(0.0),
            Node::Switch {
                mode,
                guard,
                on,
                off,
            } => {
                let don = self.diff(g, on, wrt);
                let doff = self.diff(g, off, wrt);
                g.switch(mode as usize, guard, don, doff)
            }
        };
        self.memo.insert((id, wrt), d);
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::tape::Tape;

    fn eval(g: &Graph, id: NodeId, y: &[f64]) -> f64 {
        let tape = Tape::compile(g, &[id]);
        let mut out = [0.0];
        let mut regs = tape.registers();
        tape.eval(0.3, y, &[], &[], &mut regs, &mut out);
        out[0]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut g = Graph::new();
        let x = g.var(0);
        let y = g.var(1);
        let sx = g.unary(Unary::Sin, x);
        let xy = g.mul(x, y);
        let e = g.unary(Unary::Exp, xy);
        let q = g.div(sx, y);
        let r = g.powi(y, 3);
        let at = g.binary(Binary::Atan2, x, y);
        let s1 = g.add(e, q);
        let s2 = g.add(s1, r);
        let sq = g.unary(Unary::Sqrt, s2);
        let f = g.add(sq, at);
        let mut d = Differentiator::new();
        let dfx = d.diff(&mut g, f, Wrt::Var(0));
        let dfy = d.diff(&mut g, f, Wrt::Var(1));
        let p = [0.7, 1.3];
        for (k, df) in [(0, dfx), (1, dfy)] {
            let h = 1e-6;
            let mut pp = p;
            pp[k] += h;
            let mut pm = p;
            pm[k] -= h;
            let fd = (eval(&g, f, &pp) - eval(&g, f, &pm)) / (2.0 * h);
            let an = eval(&g, df, &p);
            assert!(
                (fd - an).abs() < 1e-7 * an.abs().max(1.0),
                "{k}: {fd} vs {an}"
            );
        }
    }

    #[test]
    fn independent_variables_give_structural_zeros() {
        let mut g = Graph::new();
        let x = g.var(0);
        let t = g.time();
        let f = g.mul(x, t);
        let mut d = Differentiator::new();
        let dy = d.diff(&mut g, f, Wrt::Var(1));
        assert_eq!(g.as_const(dy), Some(0.0));
        let dt = d.diff(&mut g, f, Wrt::Time);
        assert_eq!(dt, x);
    }
}
