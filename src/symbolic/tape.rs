//! The compiled evaluator: a flat register tape. Every reachable node gets one register,
//! in topological order (hash-consing creates children before parents, so ascending node
//! ids are already topological); constants are written once when the register file is
//! made, so an evaluation is one pass over the instructions with no allocation.
//!
//! Two specialisations keep the interpreter close to hand-written code:
//!
//! - linear fusion: a tree of additions, subtractions, negations and products or
//!   quotients by constants whose inner nodes have a single use becomes one `Lin`
//!   instruction, c0 + sum_k c_k r_k (a deflection along a line of action, a generalised
//!   force, ...), so the tape has one dispatch per linear form instead of one per node;
//! - table lookups remember their last segment (in a slot after the registers), so the
//!   search is O(1) while the position moves slowly, as it does between steps.

use super::graph::{eval_binary, eval_unary, Binary, Graph, Node, NodeId, Unary};
use super::MODE_DIRECT;
use crate::model::Table;
use std::collections::HashMap;

/// One tape instruction (registers are indices into the register file).
#[derive(Clone, Copy, Debug)]
pub(super) enum Instr {
    Time {
        dst: u32,
    },
    Unary {
        op: Unary,
        dst: u32,
        a: u32,
    },
    Add {
        dst: u32,
        a: u32,
        b: u32,
    },
    Sub {
        dst: u32,
        a: u32,
        b: u32,
    },
    Mul {
        dst: u32,
        a: u32,
        b: u32,
    },
    Div {
        dst: u32,
        a: u32,
        b: u32,
    },
    Binary {
        op: Binary,
        dst: u32,
        a: u32,
        b: u32,
    },
    Powi {
        dst: u32,
        a: u32,
        n: i32,
    },
    Lin {
        dst: u32,
        c0: f64,
        start: u32,
        len: u32,
    },
    Table {
        dst: u32,
        table: u32,
        a: u32,
        hint: u32,
    },
    TableSlope {
        dst: u32,
        table: u32,
        a: u32,
        hint: u32,
    },
    Switch {
        dst: u32,
        mode: u32,
        guard: u32,
        on: u32,
        off: u32,
    },
}

impl Instr {
    /// Calls `f` with every register the instruction reads (the terms of a `Lin` are
    /// in `terms`).
    pub(super) fn operands(&self, terms: &[(f64, u32)], mut f: impl FnMut(u32)) {
        match *self {
            Instr::Time { .. } => {}
            Instr::Unary { a, .. }
            | Instr::Powi { a, .. }
            | Instr::Table { a, .. }
            | Instr::TableSlope { a, .. } => f(a),
            Instr::Add { a, b, .. }
            | Instr::Sub { a, b, .. }
            | Instr::Mul { a, b, .. }
            | Instr::Div { a, b, .. }
            | Instr::Binary { a, b, .. } => {
                f(a);
                f(b);
            }
            Instr::Lin { start, len, .. } => {
                for &(_, r) in &terms[start as usize..(start + len) as usize] {
                    f(r);
                }
            }
            Instr::Switch { guard, on, off, .. } => {
                f(guard);
                f(on);
                f(off);
            }
        }
    }
}

/// A compiled list of expressions, evaluated together.
#[derive(Clone, Debug)]
pub struct Tape {
    pub(super) instrs: Vec<Instr>,
    /// (register, state index) of every variable, loaded before the instructions.
    pub(super) vars: Vec<(u32, u32)>,
    /// Terms (coefficient, register) of the `Lin` instructions.
    pub(super) terms: Vec<(f64, u32)>,
    pub(super) constants: Vec<(u32, f64)>,
    pub(super) outputs: Vec<u32>,
    pub(super) n_regs: usize,
    /// Table-segment hints, stored after the registers.
    pub(super) n_hints: usize,
}

/// A linear form c0 + sum c_k node_k over materialised nodes.
#[derive(Clone, Debug, Default)]
struct LinForm {
    c0: f64,
    terms: Vec<(f64, u32)>,
}

impl LinForm {
    fn scale(mut self, c: f64) -> Self {
        self.c0 *= c;
        for t in &mut self.terms {
            t.0 *= c;
        }
        self
    }

    fn add(mut self, other: LinForm, sign: f64) -> Self {
        self.c0 += sign * other.c0;
        for (c, n) in other.terms {
            self.terms.push((sign * c, n));
        }
        self
    }
}

/// Whether a node is linear in its children (with constant coefficients).
fn is_linear(g: &Graph, id: u32) -> bool {
    match g.node(NodeId(id)) {
        Node::Unary(Unary::Neg, _) => true,
        Node::Binary(Binary::Add | Binary::Sub, _, _) => true,
        Node::Binary(Binary::Mul, a, b) => g.as_const(a).is_some() || g.as_const(b).is_some(),
        Node::Binary(Binary::Div, _, b) => g.as_const(b).is_some_and(|c| c != 0.0),
        _ => false,
    }
}

/// The linear form of `id` in terms of materialised nodes (`inline[n]` false) and
/// constants, expanding inlined linear children.
fn expand(g: &Graph, id: u32, inline: &[bool], top: bool) -> LinForm {
    if let Some(c) = g.as_const(NodeId(id)) {
        return LinForm {
            c0: c,
            terms: Vec::new(),
        };
    }
    if !top && !inline[id as usize] {
        return LinForm {
            c0: 0.0,
            terms: vec![(1.0, id)],
        };
    }
    let e = |n: NodeId| expand(g, n.0, inline, false);
    match g.node(NodeId(id)) {
        Node::Unary(Unary::Neg, a) => e(a).scale(-1.0),
        Node::Binary(Binary::Add, a, b) => e(a).add(e(b), 1.0),
        Node::Binary(Binary::Sub, a, b) => e(a).add(e(b), -1.0),
        Node::Binary(Binary::Mul, a, b) => match (g.as_const(a), g.as_const(b)) {
            (Some(c), _) => e(b).scale(c),
            (_, Some(c)) => e(a).scale(c),
            _ => unreachable!("only linear nodes are expanded"),
        },
        Node::Binary(Binary::Div, a, b) => {
            let c = g.as_const(b).expect("only linear nodes are expanded");
            e(a).scale(1.0 / c)
        }
        _ => unreachable!("only linear nodes are expanded"),
    }
}

impl Tape {
    /// Compiles the expressions `roots` (evaluated into `out[k]` in this order).
    pub fn compile(g: &Graph, roots: &[NodeId]) -> Self {
        // Collect reachable nodes.
        let mut seen = vec![false; g.len()];
        let mut stack: Vec<NodeId> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if seen[id.0 as usize] {
                continue;
            }
            seen[id.0 as usize] = true;
            stack.extend(g.children(id));
        }
        // Uses of each node by reachable nodes and as an output.
        let mut uses = vec![0u32; g.len()];
        let mut used_by_linear = vec![true; g.len()];
        for (idx, _) in seen.iter().enumerate().filter(|(_, s)| **s) {
            let lin = is_linear(g, idx as u32);
            for c in g.children(NodeId(idx as u32)) {
                uses[c.0 as usize] += 1;
                used_by_linear[c.0 as usize] &= lin;
            }
        }
        for r in roots {
            uses[r.0 as usize] += 2;
            used_by_linear[r.0 as usize] = false;
        }
        // A linear node is folded into its users when they are all linear and it has a
        // single use, or it is just a multiple of one other node (nothing is duplicated
        // but a coefficient).
        let mut inline = vec![false; g.len()];
        for i in 0..g.len() {
            if !(seen[i] && used_by_linear[i] && is_linear(g, i as u32))
                || uses[i] > 1 && {
                    let f = expand(g, i as u32, &inline, true);
                    !(f.c0 == 0.0 && f.terms.len() == 1)
                }
            {
                continue;
            }
            inline[i] = true;
        }
        let mut reg_of: HashMap<u32, u32> = HashMap::new();
        let mut instrs = Vec::new();
        let mut terms: Vec<(f64, u32)> = Vec::new();
        let mut constants = Vec::new();
        let mut n_hints = 0u32;
        let mut vars = Vec::new();
        for (idx, _) in seen.iter().enumerate().filter(|(_, s)| **s) {
            if inline[idx] {
                continue;
            }
            let dst = reg_of.len() as u32;
            reg_of.insert(idx as u32, dst);
            let r = |n: NodeId| reg_of[&n.0];
            if is_linear(g, idx as u32) {
                let form = expand(g, idx as u32, &inline, true);
                // Merge repeated nodes, keeping first-appearance order.
                let start = terms.len();
                for (c, n) in form.terms {
                    let reg = reg_of[&n];
                    match terms[start..].iter_mut().find(|t| t.1 == reg) {
                        Some(t) => t.0 += c,
                        None => terms.push((c, reg)),
                    }
                }
                instrs.push(Instr::Lin {
                    dst,
                    c0: form.c0,
                    start: start as u32,
                    len: (terms.len() - start) as u32,
                });
                continue;
            }
            let ins = match g.node(NodeId(idx as u32)) {
                Node::Const(bits) => {
                    constants.push((dst, f64::from_bits(bits)));
                    continue;
                }
                Node::Var(i) => {
                    vars.push((dst, i));
                    continue;
                }
                Node::Time => Instr::Time { dst },
                Node::Unary(op, a) => Instr::Unary { op, dst, a: r(a) },
                Node::Binary(op, a, b) => {
                    let (a, b) = (r(a), r(b));
                    match op {
                        Binary::Add => Instr::Add { dst, a, b },
                        Binary::Sub => Instr::Sub { dst, a, b },
                        Binary::Mul => Instr::Mul { dst, a, b },
                        Binary::Div => Instr::Div { dst, a, b },
                        _ => Instr::Binary { op, dst, a, b },
                    }
                }
                Node::Powi(a, n) => Instr::Powi { dst, a: r(a), n },
                Node::Table(table, a) => {
                    n_hints += 1;
                    Instr::Table {
                        dst,
                        table,
                        a: r(a),
                        hint: n_hints - 1,
                    }
                }
                Node::TableSlope(table, a) => {
                    n_hints += 1;
                    Instr::TableSlope {
                        dst,
                        table,
                        a: r(a),
                        hint: n_hints - 1,
                    }
                }
                Node::Switch {
                    mode,
                    guard,
                    on,
                    off,
                } => Instr::Switch {
                    dst,
                    mode,
                    guard: r(guard),
                    on: r(on),
                    off: r(off),
                },
            };
            instrs.push(ins);
        }
        let outputs = roots.iter().map(|n| reg_of[&n.0]).collect();
        let n_regs = reg_of.len();
        // Hint slots are addressed after the registers.
        for ins in &mut instrs {
            if let Instr::Table { hint, .. } | Instr::TableSlope { hint, .. } = ins {
                *hint += n_regs as u32;
            }
        }
        Self {
            instrs,
            vars,
            terms,
            constants,
            outputs,
            n_regs,
            n_hints: n_hints as usize,
        }
    }

    /// A register file for this tape, with its constants filled in. Reuse it across
    /// calls: [`Tape::eval`] never allocates.
    pub fn registers(&self) -> Vec<f64> {
        let mut regs = vec![0.0; self.n_regs + self.n_hints];
        for &(r, v) in &self.constants {
            regs[r as usize] = v;
        }
        regs
    }

    /// Number of instructions (excluding constants).
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    /// Whether the tape has no instructions.
    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    /// Number of expressions it evaluates.
    pub fn num_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates every expression at time `t`, state `y` and contact `modes`, into `out`.
    /// Note: a branch of a switch is evaluated whether taken or not; every value the
    /// model builds is finite in both branches (the clearance force divides by rho only
    /// through `max(rho, tiny)`).
    pub fn eval(
        &self,
        t: f64,
        y: &[f64],
        modes: &[u8],
        tables: &[Table],
        regs: &mut [f64],
        out: &mut [f64],
    ) {
        for &(dst, i) in &self.vars {
            regs[dst as usize] = y[i as usize];
        }
        for ins in &self.instrs {
            match *ins {
                Instr::Time { dst } => regs[dst as usize] = t,
                Instr::Unary { op, dst, a } => {
                    regs[dst as usize] = eval_unary(op, regs[a as usize])
                }
                Instr::Add { dst, a, b } => {
                    regs[dst as usize] = regs[a as usize] + regs[b as usize]
                }
                Instr::Sub { dst, a, b } => {
                    regs[dst as usize] = regs[a as usize] - regs[b as usize]
                }
                Instr::Mul { dst, a, b } => {
                    regs[dst as usize] = regs[a as usize] * regs[b as usize]
                }
                Instr::Div { dst, a, b } => {
                    regs[dst as usize] = regs[a as usize] / regs[b as usize]
                }
                Instr::Binary { op, dst, a, b } => {
                    regs[dst as usize] = eval_binary(op, regs[a as usize], regs[b as usize])
                }
                Instr::Powi { dst, a, n } => regs[dst as usize] = regs[a as usize].powi(n),
                Instr::Lin {
                    dst,
                    c0,
                    start,
                    len,
                } => {
                    // Four partial sums: the additions do not wait on each other.
                    let terms = &self.terms[start as usize..(start + len) as usize];
                    let mut chunks = terms.chunks_exact(4);
                    let mut acc = [c0, 0.0, 0.0, 0.0];
                    for ch in &mut chunks {
                        for (a, &(c, r)) in acc.iter_mut().zip(ch) {
                            *a += c * regs[r as usize];
                        }
                    }
                    for (a, &(c, r)) in acc.iter_mut().zip(chunks.remainder()) {
                        *a += c * regs[r as usize];
                    }
                    regs[dst as usize] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
                }
                Instr::Table {
                    dst,
                    table,
                    a,
                    hint,
                } => {
                    let pos = regs[a as usize];
                    regs[dst as usize] = tables[table as usize]
                        .eval_in_slot(pos, &mut regs[hint as usize])
                        .0;
                }
                Instr::TableSlope {
                    dst,
                    table,
                    a,
                    hint,
                } => {
                    let pos = regs[a as usize];
                    regs[dst as usize] = tables[table as usize]
                        .eval_in_slot(pos, &mut regs[hint as usize])
                        .1;
                }
                Instr::Switch {
                    dst,
                    mode,
                    guard,
                    on,
                    off,
                } => {
                    let m = modes[mode as usize];
                    let take_on = if m == MODE_DIRECT {
                        regs[guard as usize] > 0.0
                    } else {
                        m == 1
                    };
                    regs[dst as usize] = if take_on {
                        regs[on as usize]
                    } else {
                        regs[off as usize]
                    };
                }
            }
        }
        for (o, &r) in out.iter_mut().zip(&self.outputs) {
            *o = regs[r as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_shared_subexpressions_once_and_in_order() {
        let mut g = Graph::new();
        let x = g.var(0);
        let t = g.time();
        let s = g.add(x, t);
        let sq = g.powi(s, 2);
        let c = g.unary(Unary::Cos, s);
        let f = g.mul(sq, c);
        let tape = Tape::compile(&g, &[f, s]);
        let mut regs = tape.registers();
        let mut out = [0.0; 2];
        tape.eval(0.5, &[1.0], &[], &[], &mut regs, &mut out);
        assert!((out[0] - 2.25 * 1.5f64.cos()).abs() < 1e-15);
        assert_eq!(out[1], 1.5);
        // t, s = x + t (linear), s^2, cos s, f: five instructions (x is loaded), no
        // duplicates.
        assert_eq!(tape.len(), 5);
    }

    #[test]
    fn switch_follows_the_mode_or_the_guard() {
        let mut g = Graph::new();
        let x = g.var(0);
        let one = g.constant(1.0);
        let two = g.constant(2.0);
        let f = g.switch(0, x, one, two);
        let tape = Tape::compile(&g, &[f]);
        let mut regs = tape.registers();
        let mut out = [0.0];
        tape.eval(0.0, &[-1.0], &[1], &[], &mut regs, &mut out);
        assert_eq!(out[0], 1.0);
        tape.eval(0.0, &[-1.0], &[0], &[], &mut regs, &mut out);
        assert_eq!(out[0], 2.0);
        tape.eval(0.0, &[-1.0], &[MODE_DIRECT], &[], &mut regs, &mut out);
        assert_eq!(out[0], 2.0);
        tape.eval(0.0, &[3.0], &[MODE_DIRECT], &[], &mut regs, &mut out);
        assert_eq!(out[0], 1.0);
    }
}
