//! gearc: a compiler and simulator for gearbox dynamics.
//!
//! The pipeline, stage by stage (see ARCHITECTURE.md):
//! `lang` (parse, elaborate) -> `model` (the flat instance model) -> `assemble`
//! (residual equations from component semantics) -> `symbolic` (expression graph,
//! Jacobian, compiled tape) -> `solver` (safe CVODE/IDA) -> `simulate` (the run
//! driver) -> `signal`, `plot`, `output` (analysis and files) -> `sweep`, `regress`.
//!
//! `unsafe` is denied everywhere but in the two modules that need it: `solver` (the
//! SUNDIALS FFI) and `symbolic::jit` (calling the machine code it generates); and the
//! counting allocator of the test build. `tests/architecture.rs` holds that list.

#![deny(unsafe_code)]
#![warn(clippy::too_many_lines)]

#[cfg(test)]
#[allow(unsafe_code)]
mod alloc_count;
pub mod analysis;
pub mod assemble;
pub mod cli;
pub mod cluster;
pub mod compile;
pub mod dataset;
pub mod lang;
pub mod linear;
pub mod mesh_stiffness;
pub mod model;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod regress;
pub mod signal;
pub mod simulate;
#[allow(unsafe_code)]
pub mod solver;
pub mod sweep;
pub mod symbolic;
