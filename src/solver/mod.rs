//! A safe layer over SUNDIALS CVODE and IDA: the only module with unsafe code.
//!
//! [`Cvode`] integrates explicit ODEs `y' = f(t, y)` described by an
//! [`OdeSystem`]; [`Ida`] integrates implicit DAEs `F(t, y, y') = 0` described
//! by a [`DaeSystem`]. Both use BDF with Newton iteration and a direct linear
//! solver (dense LU; for second-order ODE systems CVODE can use the structured n x n
//! solver, with dense or sparse storage), support output at requested times, stop times, root finding
//! and re-initialisation, and turn every SUNDIALS failure, callback error,
//! callback panic and non-finite callback output into a [`SolverError`].
//!
//! SUNDIALS 7 details handled here: every object is created against a
//! `SUNContext` (built with `SUN_COMM_NULL`, no MPI); `sunrealtype` is `f64`
//! and `sunindextype` is `i64`; error messages reach us through an error
//! handler pushed onto the context (replacing the default one that prints to
//! stderr).

#![warn(missing_docs)]

mod common;
mod cvode;
mod ida;
mod structured;
mod sys;

pub use common::{
    BlockMut, CallbackError, CallbackKind, DenseMut, NewtonSolver, RootDirection, RootEvent,
    SolverError, SolverOptions, SparsityPattern, Stats, Step, StepKind, StructuredStorage,
    Tolerance, DEFAULT_MAX_STEPS,
};
pub use cvode::{Cvode, OdeSystem};
pub use ida::{DaeSystem, Ida};

/// Options for [`Cvode`]; the same fields as for [`Ida`].
pub type CvodeOptions = SolverOptions;
/// Options for [`Ida`]; the same fields as for [`Cvode`].
pub type IdaOptions = SolverOptions;
