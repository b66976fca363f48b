//! CVODE (BDF, Newton, dense LU) for explicit ODEs `y' = f(t, y)`.

use std::ffi::{c_int, c_void};

use sundials_sys as ffi;

use super::common::{
    check_finite, check_finite_matrix, BlockMut, CallbackError, CallbackKind, DenseMut,
    NewtonSolver, RootDirection, RootEvent, SolverError, SolverOptions, SparsityPattern, Stats,
    Step, StepKind, StructuredStorage, Tolerance,
};
use super::structured::{block_mut, StructuredLinearSolver};
use super::sys::{
    dense_data_mut, flag_error, guard, view, view_mut, Context, DenseLinearSolver, ErrorWeights,
    IntegratorMem, NVec, UserBox, UserData,
};

/// An explicit ODE system `y' = f(t, y)` with optional Jacobian and roots.
pub trait OdeSystem {
    /// Number of states (at least 1).
    fn size(&self) -> usize;

    /// Write `f(t, y)` into `ydot`.
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), CallbackError>;

    /// Whether [`OdeSystem::jacobian`] is implemented; if not, CVODE uses
    /// finite differences of `rhs`.
    fn has_jacobian(&self) -> bool {
        false
    }

    /// Dense `df/dy` into `jac` (column-major, n x n, zeroed before the call).
    /// `fy` is `f(t, y)`.
    fn jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        _fy: &[f64],
        _jac: &mut DenseMut<'_>,
    ) -> Result<(), CallbackError> {
        Err(CallbackError::new(
            "jacobian() called but not implemented (has_jacobian() should return false)",
        ))
    }

    /// `Some(n)` when the state is y = [q, v] (size 2n) with q' = v and
    /// [`OdeSystem::second_order_jacobian`] is implemented: CVODE then solves its
    /// Newton systems with the structured n x n solver (see `structured.rs`) instead
    /// of the dense 2n x 2n LU. Fixed for the solver's lifetime.
    fn second_order(&self) -> Option<usize> {
        None
    }

    /// The union sparsity pattern of A_q and A_v (n x n: entry (i, j) when d(v'_i)/dq_j
    /// or d(v'_i)/dv_j may be non-zero), if known; read once, when the solver is
    /// created. With a pattern the structured solver can store the blocks and factor
    /// its Newton matrix sparsely ([`SolverOptions::structured_storage`]); the
    /// Jacobian callback may then only write entries in the pattern (or on the
    /// diagonal).
    fn second_order_pattern(&self) -> Option<SparsityPattern> {
        None
    }

    /// The blocks A_q = d(v')/dq and A_v = d(v')/dv of the Jacobian (n x n each, dense
    /// or over [`OdeSystem::second_order_pattern`], zeroed before the call); used when
    /// [`OdeSystem::second_order`] is `Some(n)`.
    fn second_order_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        _fy: &[f64],
        _a_q: &mut BlockMut<'_>,
        _a_v: &mut BlockMut<'_>,
    ) -> Result<(), CallbackError> {
        Err(CallbackError::new(
            "second_order_jacobian() called but not implemented (second_order() should return None)",
        ))
    }

    /// Number of root functions; fixed for the solver's lifetime.
    fn num_roots(&self) -> usize {
        0
    }

    /// Write the root functions `g(t, y)` into `g` (length `num_roots()`).
    fn roots(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) -> Result<(), CallbackError> {
        Ok(())
    }
}

unsafe extern "C" fn rhs_fn<S: OdeSystem>(
    t: f64,
    y: ffi::N_Vector,
    ydot: ffi::N_Vector,
    data: *mut c_void,
) -> c_int {
    // SAFETY: `data` is our `UserData<S>`; CVODE calls this only inside a
    // call made through `&mut Cvode`, so no other reference to it is live.
    let UserData {
        system, n, failure, ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let n = *n;
    guard(failure, CallbackKind::Rhs, t, || {
        // SAFETY: `y` and `ydot` are distinct length-n serial vectors.
        let (y, ydot) = unsafe { (view(y, n), view_mut(ydot, n)) };
        system
            .rhs(t, y, ydot)
            .map_err(|e| e.at(CallbackKind::Rhs, t))?;
        check_finite(CallbackKind::Rhs, t, ydot)
    })
}

#[allow(clippy::too_many_arguments)] // the signature is CVODE's
unsafe extern "C" fn jac_fn<S: OdeSystem>(
    t: f64,
    y: ffi::N_Vector,
    fy: ffi::N_Vector,
    jac: ffi::SUNMatrix,
    data: *mut c_void,
    _tmp1: ffi::N_Vector,
    _tmp2: ffi::N_Vector,
    _tmp3: ffi::N_Vector,
) -> c_int {
    // SAFETY: as in `rhs_fn`.
    let UserData {
        system, n, failure, ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let n = *n;
    guard(failure, CallbackKind::Jacobian, t, || {
        // SAFETY: length-n vectors and the n x n dense matrix we attached.
        let (y, fy, storage) = unsafe { (view(y, n), view(fy, n), dense_data_mut(jac, n)) };
        storage.fill(0.0);
        let mut m = DenseMut::new(storage, n, n);
        system
            .jacobian(t, y, fy, &mut m)
            .map_err(|e| e.at(CallbackKind::Jacobian, t))?;
        check_finite_matrix(t, &m)
    })
}

#[allow(clippy::too_many_arguments)] // the signature is CVODE's
unsafe extern "C" fn block_jac_fn<S: OdeSystem>(
    t: f64,
    y: ffi::N_Vector,
    fy: ffi::N_Vector,
    jac: ffi::SUNMatrix,
    data: *mut c_void,
    _tmp1: ffi::N_Vector,
    _tmp2: ffi::N_Vector,
    _tmp3: ffi::N_Vector,
) -> c_int {
    // SAFETY: as in `rhs_fn`.
    let UserData {
        system, n, failure, ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let n = *n;
    guard(failure, CallbackKind::Jacobian, t, || {
        // SAFETY: length-n vectors and the block matrix we attached (zeroed by CVODE).
        let (y, fy, blocks) = unsafe { (view(y, n), view(fy, n), block_mut(jac)) };
        let (mut a_q, mut a_v) = blocks.blocks_mut();
        system
            .second_order_jacobian(t, y, fy, &mut a_q, &mut a_v)
            .map_err(|e| e.at(CallbackKind::Jacobian, t))?;
        a_q.check_finite(t)?;
        a_v.check_finite(t)
    })
}

unsafe extern "C" fn root_fn<S: OdeSystem>(
    t: f64,
    y: ffi::N_Vector,
    gout: *mut f64,
    data: *mut c_void,
) -> c_int {
    // SAFETY: as in `rhs_fn`.
    let UserData {
        system,
        n,
        nroots,
        failure,
        ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let (n, nroots) = (*n, *nroots);
    guard(failure, CallbackKind::Roots, t, || {
        // SAFETY: `gout` has room for the `nroots` functions we registered.
        let (y, g) = unsafe { (view(y, n), std::slice::from_raw_parts_mut(gout, nroots)) };
        system
            .roots(t, y, g)
            .map_err(|e| e.at(CallbackKind::Roots, t))?;
        check_finite(CallbackKind::Roots, t, g)
    })
}

/// CVODE's error weights w_i = 1 / (rtol |y_i| + atol_i), in one pass over y. CVODE's own
/// weights (`cvEwtSetSS`, `cvEwtSetSV`), recomputed after every step, take four vector
/// operations (|y|, the scaling, the sum, the inverse) with the same arithmetic per
/// element, so these weights are the same bits. Registered only when every atol_i > 0,
/// where CVODE's own version checks nothing more either.
unsafe extern "C" fn error_weights_fn<S: OdeSystem>(
    y: ffi::N_Vector,
    ewt: ffi::N_Vector,
    data: *mut c_void,
) -> c_int {
    // SAFETY: `data` is our `UserData<S>` (CVODE passes the user data to the error-weight
    // function), only read here, during a call made through `&mut Cvode`.
    let user = unsafe { &*(data as *const UserData<S>) };
    let Some(weights) = &user.error_weights else {
        return -1;
    };
    let n = user.n;
    // SAFETY: `y` and `ewt` are distinct length-n serial vectors.
    let (y, ewt) = unsafe { (view(y, n), view_mut(ewt, n)) };
    for ((w, &yi), &atol) in ewt.iter_mut().zip(y).zip(&weights.atol) {
        *w = 1.0 / (weights.rtol * yi.abs() + atol);
    }
    0
}

/// How CVODE's per-step vector work is done; both choices give the same bits.
#[derive(Clone, Copy, Debug)]
struct VectorWork {
    /// Fused and vector-array `N_Vector` operations ([`NVec::enable_fused_ops`]).
    fused_ops: bool,
    /// Error weights in one pass ([`error_weights_fn`]) where the tolerances allow.
    one_pass_weights: bool,
}

impl VectorWork {
    /// What every solver uses.
    const FEWEST_PASSES: VectorWork = VectorWork {
        fused_ops: true,
        one_pass_weights: true,
    };
}

/// The tolerances for [`error_weights_fn`], or `None` (CVODE's own weights) when an
/// absolute tolerance is zero: CVODE then checks for non-positive weights and says so in
/// its error message.
fn error_weights(opts: &SolverOptions, n: usize) -> Option<ErrorWeights> {
    let atol = match &opts.atol {
        Tolerance::Scalar(a) => vec![*a; n],
        Tolerance::PerState(v) => v.clone(),
    };
    atol.iter().all(|&a| a > 0.0).then_some(ErrorWeights {
        rtol: opts.rtol,
        atol,
    })
}

/// A CVODE integrator that owns its system.
///
/// Field order is drop order: the integrator memory goes first, the context
/// last, so no SUNDIALS object outlives what it refers to.
pub struct Cvode<S: OdeSystem> {
    mem: IntegratorMem,
    linear_solver: LinearSolver,
    y: NVec,
    user: UserBox<UserData<S>>,
    ctx: Context,
    t: f64,
}

// SAFETY: every SUNDIALS object here is owned exclusively by this struct and
// the serial build keeps no thread-local state, so moving the whole solver to
// another thread is sound when the system itself is `Send`.
unsafe impl<S: OdeSystem + Send> Send for Cvode<S> {}

/// The Newton linear solver in use (kept alive for the integrator).
enum LinearSolver {
    Dense { _solver: DenseLinearSolver },
    Structured { solver: StructuredLinearSolver },
}

/// Create the Newton linear solver and attach it (with the Jacobian callback,
/// if the system has one) to the CVODE memory.
///
/// This is the single place the linear solver is chosen: the structured one
/// (`structured.rs`) when the system reports `second_order() == Some(n)` with
/// `2n` states, dense or sparse as `storage` and the system's pattern say, else the
/// dense LU.
fn attachlinear_solver<S: OdeSystem>(
    mem: &IntegratorMem,
    ctx: &Context,
    y: &NVec,
    t0: f64,
    system: &S,
    storage: StructuredStorage,
) -> Result<LinearSolver, SolverError> {
    let second_order = system.second_order();
    if let Some(n) = second_order.filter(|&n| 2 * n == y.as_slice().len()) {
        let pattern = match (storage, system.second_order_pattern()) {
            (StructuredStorage::Dense, _) => None,
            (StructuredStorage::Sparse, None) => {
                return Err(SolverError::InvalidInput(
                    "sparse structured storage needs the system's second_order_pattern()".into(),
                ))
            }
            (StructuredStorage::Sparse, p) => p,
            (StructuredStorage::Auto, p) => p.filter(StructuredStorage::prefers_sparse),
        };
        let lin = StructuredLinearSolver::new(ctx, n, pattern.as_ref())?;
        // SAFETY: valid memory, solver and matrix; they outlive the memory.
        let flag = unsafe { ffi::CVodeSetLinearSolver(mem.raw(), lin.solver(), lin.matrix()) };
        check_setup("CVodeSetLinearSolver", flag, t0, ctx)?;
        // SAFETY: valid memory; `block_jac_fn::<S>` matches the user data type.
        let flag = unsafe { ffi::CVodeSetJacFn(mem.raw(), Some(block_jac_fn::<S>)) };
        check_setup("CVodeSetJacFn", flag, t0, ctx)?;
        return Ok(LinearSolver::Structured { solver: lin });
    }
    let lin = DenseLinearSolver::new(ctx, y)?;
    // SAFETY: valid memory, solver and matrix; they outlive the memory (see
    // the field order of `Cvode`).
    let flag = unsafe { ffi::CVodeSetLinearSolver(mem.raw(), lin.solver(), lin.matrix()) };
    check_setup("CVodeSetLinearSolver", flag, t0, ctx)?;
    if system.has_jacobian() {
        // SAFETY: valid memory; `jac_fn::<S>` matches the user data type.
        let flag = unsafe { ffi::CVodeSetJacFn(mem.raw(), Some(jac_fn::<S>)) };
        check_setup("CVodeSetJacFn", flag, t0, ctx)?;
    }
    Ok(LinearSolver::Dense { _solver: lin })
}

/// Map a negative flag from a setup call (no callbacks involved) to an error.
fn check_setup(
    function: &'static str,
    flag: c_int,
    t: f64,
    ctx: &Context,
) -> Result<(), SolverError> {
    if flag < 0 {
        Err(flag_error(
            function,
            flag,
            ffi::CVodeGetReturnFlagName,
            t,
            ctx,
            &mut None,
        ))
    } else {
        Ok(())
    }
}

impl<S: OdeSystem> Cvode<S> {
    /// Set up CVODE (BDF, Newton, dense LU) for `system` from `y0` at `t0`.
    pub fn new(system: S, t0: f64, y0: &[f64], opts: &SolverOptions) -> Result<Self, SolverError> {
        Self::with_vector_work(system, t0, y0, opts, VectorWork::FEWEST_PASSES)
    }

    /// As [`Cvode::new`], choosing how CVODE's vector work is done (the tests compare
    /// both ways).
    fn with_vector_work(
        system: S,
        t0: f64,
        y0: &[f64],
        opts: &SolverOptions,
        work: VectorWork,
    ) -> Result<Self, SolverError> {
        let n = system.size();
        if n == 0 || y0.len() != n {
            return Err(SolverError::InvalidInput(format!(
                "system size {n} with an initial state of length {} (both must be equal and > 0)",
                y0.len()
            )));
        }
        opts.validate(n)?;
        let nroots = system.num_roots();
        let ctx = Context::new()?;
        let mut y = NVec::from_slice(&ctx, y0)?;
        if work.fused_ops {
            y.enable_fused_ops()?;
        }
        // SAFETY: valid context.
        let raw = unsafe { ffi::CVodeCreate(ffi::CV_BDF, ctx.raw()) };
        let mem = IntegratorMem::new(raw, ffi::CVodeFree, "CVODE memory")?;
        // SAFETY: valid memory and vector; `rhs_fn::<S>` matches the user data.
        let flag = unsafe { ffi::CVodeInit(mem.raw(), Some(rhs_fn::<S>), t0, y.raw()) };
        check_setup("CVodeInit", flag, t0, &ctx)?;
        let linear_solver =
            attachlinear_solver(&mem, &ctx, &y, t0, &system, opts.structured_storage)?;
        let user = UserBox::new(UserData {
            system,
            n,
            nroots,
            failure: None,
            error_weights: error_weights(opts, n).filter(|_| work.one_pass_weights),
        });
        let solver = Cvode {
            mem,
            linear_solver,
            y,
            user,
            ctx,
            t: t0,
        };
        solver.configure(opts, nroots)?;
        Ok(solver)
    }

    /// Apply user data, tolerances, limits and root functions.
    fn configure(&self, opts: &SolverOptions, nroots: usize) -> Result<(), SolverError> {
        let mem = self.mem.raw();
        // SAFETY (all calls below): valid memory; the user data outlives it;
        // CVODE copies the tolerance vector.
        let set = |name, flag| check_setup(name, flag, self.t, &self.ctx);
        set("CVodeSetUserData", unsafe {
            ffi::CVodeSetUserData(mem, self.user.as_user_data())
        })?;
        if self.user.get().error_weights.is_some() {
            // The error weights' data is the user data (set above).
            set("CVodeWFtolerances", unsafe {
                ffi::CVodeWFtolerances(mem, Some(error_weights_fn::<S>))
            })?;
        } else {
            match &opts.atol {
                Tolerance::Scalar(a) => set("CVodeSStolerances", unsafe {
                    ffi::CVodeSStolerances(mem, opts.rtol, *a)
                })?,
                Tolerance::PerState(v) => {
                    let atol = NVec::from_slice(&self.ctx, v)?;
                    set("CVodeSVtolerances", unsafe {
                        ffi::CVodeSVtolerances(mem, opts.rtol, atol.raw())
                    })?
                }
            }
        }
        if let Some(h) = opts.max_step {
            set("CVodeSetMaxStep", unsafe { ffi::CVodeSetMaxStep(mem, h) })?;
        }
        if let Some(h) = opts.init_step {
            set("CVodeSetInitStep", unsafe { ffi::CVodeSetInitStep(mem, h) })?;
        }
        if let Some(q) = opts.max_order {
            set("CVodeSetMaxOrd", unsafe { ffi::CVodeSetMaxOrd(mem, q) })?;
        }
        let max_steps = opts.max_steps.map_or(-1, |m| m.max(1));
        set("CVodeSetMaxNumSteps", unsafe {
            ffi::CVodeSetMaxNumSteps(mem, max_steps as _)
        })?;
        if nroots > 0 {
            set("CVodeRootInit", unsafe {
                ffi::CVodeRootInit(mem, nroots as c_int, Some(root_fn::<S>))
            })?;
            set("CVodeSetNoInactiveRootWarn", unsafe {
                ffi::CVodeSetNoInactiveRootWarn(mem)
            })?;
        }
        Ok(())
    }

    /// Prepare a call that may run callbacks.
    fn begin(&mut self) {
        self.ctx.clear_message();
        self.user.get_mut().failure = None;
    }

    /// Turn a negative flag from a call that may have run callbacks into an error.
    fn fail(&mut self, function: &'static str, flag: c_int, t: f64) -> SolverError {
        let failure = &mut self.user.get_mut().failure;
        flag_error(
            function,
            flag,
            ffi::CVodeGetReturnFlagName,
            t,
            &self.ctx,
            failure,
        )
    }

    /// Integrate to `tout` (CV_NORMAL), stopping early at a root or the stop
    /// time. The state is then available from [`Cvode::state`].
    pub fn step_to(&mut self, tout: f64) -> Result<Step, SolverError> {
        self.begin();
        let mut tret = self.t;
        // SAFETY: valid memory and output vector; callbacks reach the user
        // data only during this call, while we hold `&mut self`.
        let flag = unsafe {
            ffi::CVode(
                self.mem.raw(),
                tout,
                self.y.raw(),
                &mut tret,
                ffi::CV_NORMAL,
            )
        };
        self.t = tret;
        if flag < 0 {
            return Err(self.fail("CVode", flag, tret));
        }
        let kind = match flag {
            ffi::CV_ROOT_RETURN => StepKind::Root(self.root_events()),
            ffi::CV_TSTOP_RETURN => StepKind::StopTime,
            _ => StepKind::Reached,
        };
        Ok(Step { t: tret, kind })
    }

    /// The roots found by the last step, from `CVodeGetRootInfo`.
    fn root_events(&self) -> Vec<RootEvent> {
        let mut info = vec![0 as c_int; self.user.get().nroots];
        // SAFETY: `info` has one entry per root function.
        unsafe { ffi::CVodeGetRootInfo(self.mem.raw(), info.as_mut_ptr()) };
        info.iter()
            .enumerate()
            .filter(|(_, &d)| d != 0)
            .map(|(index, &d)| RootEvent {
                index,
                rising: d > 0,
            })
            .collect()
    }

    /// Report only the root crossings in the given directions (one entry per
    /// root function).
    pub fn set_root_directions(&mut self, dirs: &[RootDirection]) -> Result<(), SolverError> {
        let nroots = self.user.get().nroots;
        if dirs.len() != nroots {
            return Err(SolverError::InvalidInput(format!(
                "{} root directions for {nroots} root functions",
                dirs.len()
            )));
        }
        let mut flags: Vec<c_int> = dirs.iter().map(|d| d.flag()).collect();
        // SAFETY: one entry per root function; CVODE copies them.
        let flag = unsafe { ffi::CVodeSetRootDirection(self.mem.raw(), flags.as_mut_ptr()) };
        check_setup("CVodeSetRootDirection", flag, self.t, &self.ctx)
    }

    /// Never step past `t`; `step_to` returns [`StepKind::StopTime`] there.
    /// Replaces any previous stop time; SUNDIALS clears it once reached.
    pub fn set_stop_time(&mut self, t: f64) -> Result<(), SolverError> {
        self.ctx.clear_message();
        // SAFETY: valid memory.
        let flag = unsafe { ffi::CVodeSetStopTime(self.mem.raw(), t) };
        check_setup("CVodeSetStopTime", flag, self.t, &self.ctx)
    }

    /// Remove the stop time, if any.
    pub fn clear_stop_time(&mut self) {
        // SAFETY: valid memory; this can only fail for NULL memory.
        unsafe { ffi::CVodeClearStopTime(self.mem.raw()) };
    }

    /// Restart from state `y0` at `t0` (after a discrete change). Tolerances,
    /// options, root functions and any stop time are kept.
    pub fn reinit(&mut self, t0: f64, y0: &[f64]) -> Result<(), SolverError> {
        if y0.len() != self.y.as_slice().len() {
            return Err(SolverError::InvalidInput(format!(
                "reinit with a state of length {} for a system of size {}",
                y0.len(),
                self.y.as_slice().len()
            )));
        }
        self.ctx.clear_message();
        self.y.as_mut_slice().copy_from_slice(y0);
        // SAFETY: valid memory and vector (CVODE copies it).
        let flag = unsafe { ffi::CVodeReInit(self.mem.raw(), t0, self.y.raw()) };
        check_setup("CVodeReInit", flag, t0, &self.ctx)?;
        self.t = t0;
        Ok(())
    }

    /// The step size the integrator would try next (after a stop, the step it would
    /// have taken had the stop not cut it short).
    pub fn current_step(&self) -> f64 {
        self.mem.real(ffi::CVodeGetCurrentStep)
    }

    /// The first step after the next re-initialisation; 0 lets the integrator estimate
    /// it (its default). Kept across re-initialisations until set again.
    pub fn set_init_step(&mut self, h: f64) -> Result<(), SolverError> {
        self.ctx.clear_message();
        // SAFETY: valid memory.
        let flag = unsafe { ffi::CVodeSetInitStep(self.mem.raw(), h) };
        check_setup("CVodeSetInitStep", flag, self.t, &self.ctx)
    }

    /// The state at [`Cvode::time`].
    pub fn state(&self) -> &[f64] {
        self.y.as_slice()
    }

    /// The time of the last output (or of the initial/reinit state).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Integrator counters so far.
    pub fn stats(&self) -> Stats {
        let m = &self.mem;
        Stats {
            steps: m.counter(ffi::CVodeGetNumSteps),
            rhs_evals: m.counter(ffi::CVodeGetNumRhsEvals),
            jac_evals: m.counter(ffi::CVodeGetNumJacEvals),
            lin_setups: m.counter(ffi::CVodeGetNumLinSolvSetups),
            err_test_fails: m.counter(ffi::CVodeGetNumErrTestFails),
            nonlin_conv_fails: m.counter(ffi::CVodeGetNumNonlinSolvConvFails),
            root_evals: m.counter(ffi::CVodeGetNumGEvals),
            last_step: m.real(ffi::CVodeGetLastStep),
            current_time: m.real(ffi::CVodeGetCurrentTime),
        }
    }

    /// The Newton linear solver chosen at construction.
    pub fn newton_solver(&self) -> NewtonSolver {
        match &self.linear_solver {
            LinearSolver::Dense { .. } => NewtonSolver::Dense,
            LinearSolver::Structured { solver } => match solver.storage() {
                StructuredStorage::Sparse => NewtonSolver::StructuredSparse,
                _ => NewtonSolver::StructuredDense,
            },
        }
    }

    /// The user's system.
    pub fn system(&self) -> &S {
        &self.user.get().system
    }

    /// The user's system, mutably (e.g. to change parameters between steps;
    /// call [`Cvode::reinit`] if that makes the solution discontinuous).
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.user.get_mut().system
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Robertson kinetics (stiff; components of very different sizes, so the error
    /// weights differ per state), with its analytic Jacobian.
    struct Roberts;

    impl OdeSystem for Roberts {
        fn size(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), CallbackError> {
            ydot[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
            ydot[2] = 3e7 * y[1] * y[1];
            ydot[1] = -ydot[0] - ydot[2];
            Ok(())
        }
        fn has_jacobian(&self) -> bool {
            true
        }
        fn jacobian(
            &mut self,
            _t: f64,
            y: &[f64],
            _fy: &[f64],
            jac: &mut DenseMut<'_>,
        ) -> Result<(), CallbackError> {
            jac.set(0, 0, -0.04);
            jac.set(0, 1, 1e4 * y[2]);
            jac.set(0, 2, 1e4 * y[1]);
            jac.set(2, 1, 6e7 * y[1]);
            jac.set(1, 0, 0.04);
            jac.set(1, 1, -1e4 * y[2] - 6e7 * y[1]);
            jac.set(1, 2, -1e4 * y[1]);
            Ok(())
        }
    }

    /// Every output (interpolated at 200 times, some of them stop times that cut a step short),
    /// the step statistics and the error weights of a Robertson run, as bits.
    fn roberts_run(atol: Tolerance, work: VectorWork) -> (Vec<u64>, Stats, Vec<u64>) {
        let opts = SolverOptions {
            rtol: 1e-6,
            atol,
            ..SolverOptions::default()
        };
        let mut cv = Cvode::with_vector_work(Roberts, 0.0, &[1.0, 0.0, 0.0], &opts, work).unwrap();
        let mut bits = Vec::new();
        for k in 1..=200 {
            let t = 1e-3 * 1.07f64.powi(k);
            if k % 25 == 0 && t > cv.stats().current_time {
                cv.set_stop_time(t).unwrap();
            }
            let step = cv.step_to(t).unwrap();
            bits.push(step.t.to_bits());
            bits.extend(cv.state().iter().map(|v| v.to_bits()));
        }
        let ewt = NVec::from_slice(&cv.ctx, &[0.0; 3]).unwrap();
        // SAFETY: valid memory and a vector of the system's length.
        let flag = unsafe { ffi::CVodeGetErrWeights(cv.mem.raw(), ewt.raw()) };
        assert_eq!(flag, 0);
        let weights = ewt.as_slice().iter().map(|v| v.to_bits()).collect();
        (bits, cv.stats(), weights)
    }

    #[test]
    fn fused_operations_and_one_pass_weights_change_no_bit() {
        let plain = VectorWork {
            fused_ops: false,
            one_pass_weights: false,
        };
        for atol in [
            Tolerance::Scalar(1e-10),
            Tolerance::PerState(vec![1e-8, 1e-14, 1e-6]),
        ] {
            let reference = roberts_run(atol.clone(), plain);
            assert!(reference.1.steps > 100, "{:?}", reference.1);
            for work in [
                VectorWork::FEWEST_PASSES,
                VectorWork {
                    fused_ops: true,
                    one_pass_weights: false,
                },
                VectorWork {
                    fused_ops: false,
                    one_pass_weights: true,
                },
            ] {
                let run = roberts_run(atol.clone(), work);
                assert!(run.0 == reference.0, "{work:?}, {atol:?}: outputs differ");
                assert_eq!(run.1, reference.1, "{work:?}, {atol:?}");
                assert_eq!(run.2, reference.2, "{work:?}, {atol:?}: error weights");
            }
        }
    }

    #[test]
    fn one_pass_weights_only_with_positive_absolute_tolerances() {
        let opts = |atol| SolverOptions {
            atol,
            ..SolverOptions::default()
        };
        let w = error_weights(&opts(Tolerance::Scalar(1e-9)), 3).unwrap();
        assert_eq!((w.rtol, w.atol), (1e-6, vec![1e-9; 3]));
        assert!(error_weights(&opts(Tolerance::Scalar(0.0)), 3).is_none());
        assert!(error_weights(&opts(Tolerance::PerState(vec![1e-9, 0.0])), 2).is_none());
    }
}
