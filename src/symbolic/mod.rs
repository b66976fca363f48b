//! Expression graph, symbolic differentiation and the compiled evaluator.
//!
//! [`graph::Graph`] stores hash-consed expressions (so common subexpressions are shared),
//! [`diff::Differentiator`] differentiates them symbolically, and [`tape::Tape`] compiles
//! a set of them into a flat register program that evaluates without allocating, and
//! [`jit::NativeTape`] translates such a program to machine code (Cranelift).

pub mod diff;
pub mod graph;
#[allow(unsafe_code)]
pub mod jit;
pub mod print;
pub mod tape;

pub use diff::{Differentiator, Wrt};
pub use graph::{Binary, Graph, Node, NodeId, Unary};
pub use jit::{JitError, NativeTape};
pub use tape::Tape;

/// Mode value meaning "no latched contact state: decide by the sign of the guard".
/// Used by the chattering guard (see `simulate`).
pub const MODE_DIRECT: u8 = 2;
