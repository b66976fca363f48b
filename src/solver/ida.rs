//! IDA (BDF, Newton, dense LU) for implicit DAEs `F(t, y, y') = 0`.

use std::ffi::{c_int, c_void};

use sundials_sys as ffi;

use super::common::{
    check_finite, check_finite_matrix, CallbackError, CallbackKind, DenseMut, RootDirection,
    RootEvent, SolverError, SolverOptions, Stats, Step, StepKind, Tolerance,
};
use super::sys::{
    dense_data_mut, flag_error, guard, view, view_mut, Context, DenseLinearSolver, IntegratorMem,
    NVec, UserBox, UserData,
};

/// An implicit DAE system `F(t, y, y') = 0` with optional Jacobian and roots.
pub trait DaeSystem {
    /// Number of unknowns (at least 1).
    fn size(&self) -> usize;

    /// Write the residual `F(t, y, yp)` into `r`.
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        r: &mut [f64],
    ) -> Result<(), CallbackError>;

    /// Whether [`DaeSystem::jacobian`] is implemented; if not, IDA uses
    /// finite differences of `residual`.
    fn has_jacobian(&self) -> bool {
        false
    }

    /// Dense `dF/dy + c dF/dy'` into `jac` (column-major, n x n, zeroed
    /// before the call). `r` is `F(t, y, yp)`.
    #[allow(clippy::too_many_arguments)] // mirrors IDA's Jacobian inputs
    fn jacobian(
        &mut self,
        _t: f64,
        _c: f64,
        _y: &[f64],
        _yp: &[f64],
        _r: &[f64],
        _jac: &mut DenseMut<'_>,
    ) -> Result<(), CallbackError> {
        Err(CallbackError::new(
            "jacobian() called but not implemented (has_jacobian() should return false)",
        ))
    }

    /// Number of root functions; fixed for the solver's lifetime.
    fn num_roots(&self) -> usize {
        0
    }

    /// Write the root functions `g(t, y, yp)` into `g` (length `num_roots()`).
    fn roots(
        &mut self,
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        _g: &mut [f64],
    ) -> Result<(), CallbackError> {
        Ok(())
    }
}

unsafe extern "C" fn res_fn<S: DaeSystem>(
    t: f64,
    y: ffi::N_Vector,
    yp: ffi::N_Vector,
    r: ffi::N_Vector,
    data: *mut c_void,
) -> c_int {
    // SAFETY: `data` is our `UserData<S>`; IDA calls this only inside a call
    // made through `&mut Ida`, so no other reference to it is live.
    let UserData {
        system, n, failure, ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let n = *n;
    guard(failure, CallbackKind::Residual, t, || {
        // SAFETY: distinct length-n serial vectors.
        let (y, yp, r) = unsafe { (view(y, n), view(yp, n), view_mut(r, n)) };
        system
            .residual(t, y, yp, r)
            .map_err(|e| e.at(CallbackKind::Residual, t))?;
        check_finite(CallbackKind::Residual, t, r)
    })
}

#[allow(clippy::too_many_arguments)] // the signature is IDA's
unsafe extern "C" fn jac_fn<S: DaeSystem>(
    t: f64,
    c: f64,
    y: ffi::N_Vector,
    yp: ffi::N_Vector,
    r: ffi::N_Vector,
    jac: ffi::SUNMatrix,
    data: *mut c_void,
    _tmp1: ffi::N_Vector,
    _tmp2: ffi::N_Vector,
    _tmp3: ffi::N_Vector,
) -> c_int {
    // SAFETY: as in `res_fn`.
    let UserData {
        system, n, failure, ..
    } = unsafe { &mut *(data as *mut UserData<S>) };
    let n = *n;
    guard(failure, CallbackKind::Jacobian, t, || {
        // SAFETY: length-n vectors and the n x n dense matrix we attached.
        let (y, yp, r, storage) =
            unsafe { (view(y, n), view(yp, n), view(r, n), dense_data_mut(jac, n)) };
        storage.fill(0.0);
        let mut m = DenseMut::new(storage, n, n);
        system
            .jacobian(t, c, y, yp, r, &mut m)
            .map_err(|e| e.at(CallbackKind::Jacobian, t))?;
        check_finite_matrix(t, &m)
    })
}

unsafe extern "C" fn root_fn<S: DaeSystem>(
    t: f64,
    y: ffi::N_Vector,
    yp: ffi::N_Vector,
    gout: *mut f64,
    data: *mut c_void,
) -> c_int {
    // SAFETY: as in `res_fn`.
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
        let (y, yp, g) = unsafe {
            (
                view(y, n),
                view(yp, n),
                std::slice::from_raw_parts_mut(gout, nroots),
            )
        };
        system
            .roots(t, y, yp, g)
            .map_err(|e| e.at(CallbackKind::Roots, t))?;
        check_finite(CallbackKind::Roots, t, g)
    })
}

/// An IDA integrator that owns its system.
///
/// Field order is drop order: the integrator memory goes first, the context
/// last, so no SUNDIALS object outlives what it refers to.
pub struct Ida<S: DaeSystem> {
    mem: IntegratorMem,
    _linear_solver: DenseLinearSolver,
    y: NVec,
    yp: NVec,
    user: UserBox<UserData<S>>,
    ctx: Context,
    t: f64,
}

// SAFETY: as for `Cvode`: exclusively owned objects, no thread-local state.
unsafe impl<S: DaeSystem + Send> Send for Ida<S> {}

/// Create the Newton linear solver and attach it (with the Jacobian callback,
/// if the system has one) to the IDA memory.
///
/// This is the single place the linear solver is chosen: a custom
/// `SUNLinearSolver` would be created and attached here instead.
fn attach_linear_solver<S: DaeSystem>(
    mem: &IntegratorMem,
    ctx: &Context,
    y: &NVec,
    t0: f64,
    has_jacobian: bool,
) -> Result<DenseLinearSolver, SolverError> {
    let lin = DenseLinearSolver::new(ctx, y)?;
    // SAFETY: valid memory, solver and matrix; they outlive the memory.
    let flag = unsafe { ffi::IDASetLinearSolver(mem.raw(), lin.solver(), lin.matrix()) };
    check_setup("IDASetLinearSolver", flag, t0, ctx)?;
    if has_jacobian {
        // SAFETY: valid memory; `jac_fn::<S>` matches the user data type.
        let flag = unsafe { ffi::IDASetJacFn(mem.raw(), Some(jac_fn::<S>)) };
        check_setup("IDASetJacFn", flag, t0, ctx)?;
    }
    Ok(lin)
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
            ffi::IDAGetReturnFlagName,
            t,
            ctx,
            &mut None,
        ))
    } else {
        Ok(())
    }
}

impl<S: DaeSystem> Ida<S> {
    /// Set up IDA (BDF, Newton, dense LU) for `system` from `(y0, yp0)` at `t0`.
    pub fn new(
        system: S,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        opts: &SolverOptions,
    ) -> Result<Self, SolverError> {
        let n = system.size();
        if n == 0 || y0.len() != n || yp0.len() != n {
            return Err(SolverError::InvalidInput(format!(
                "system size {n} with y0 of length {} and yp0 of length {} (all must be equal and > 0)",
                y0.len(),
                yp0.len()
            )));
        }
        opts.validate(n)?;
        let has_jacobian = system.has_jacobian();
        let nroots = system.num_roots();
        let ctx = Context::new()?;
        let y = NVec::from_slice(&ctx, y0)?;
        let yp = NVec::from_slice(&ctx, yp0)?;
        // SAFETY: valid context.
        let raw = unsafe { ffi::IDACreate(ctx.raw()) };
        let mem = IntegratorMem::new(raw, ffi::IDAFree, "IDA memory")?;
        // SAFETY: valid memory and vectors; `res_fn::<S>` matches the user data.
        let flag = unsafe { ffi::IDAInit(mem.raw(), Some(res_fn::<S>), t0, y.raw(), yp.raw()) };
        check_setup("IDAInit", flag, t0, &ctx)?;
        let linear_solver = attach_linear_solver::<S>(&mem, &ctx, &y, t0, has_jacobian)?;
        let user = UserBox::new(UserData {
            system,
            n,
            nroots,
            failure: None,
            error_weights: None,
        });
        let solver = Ida {
            mem,
            _linear_solver: linear_solver,
            y,
            yp,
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
        // IDA copies the tolerance vector.
        let set = |name, flag| check_setup(name, flag, self.t, &self.ctx);
        set("IDASetUserData", unsafe {
            ffi::IDASetUserData(mem, self.user.as_user_data())
        })?;
        match &opts.atol {
            Tolerance::Scalar(a) => set("IDASStolerances", unsafe {
                ffi::IDASStolerances(mem, opts.rtol, *a)
            })?,
            Tolerance::PerState(v) => {
                let atol = NVec::from_slice(&self.ctx, v)?;
                set("IDASVtolerances", unsafe {
                    ffi::IDASVtolerances(mem, opts.rtol, atol.raw())
                })?
            }
        }
        if let Some(h) = opts.max_step {
            set("IDASetMaxStep", unsafe { ffi::IDASetMaxStep(mem, h) })?;
        }
        if let Some(h) = opts.init_step {
            set("IDASetInitStep", unsafe { ffi::IDASetInitStep(mem, h) })?;
        }
        if let Some(q) = opts.max_order {
            set("IDASetMaxOrd", unsafe { ffi::IDASetMaxOrd(mem, q) })?;
        }
        let max_steps = opts.max_steps.map_or(-1, |m| m.max(1));
        set("IDASetMaxNumSteps", unsafe {
            ffi::IDASetMaxNumSteps(mem, max_steps as _)
        })?;
        if nroots > 0 {
            set("IDARootInit", unsafe {
                ffi::IDARootInit(mem, nroots as c_int, Some(root_fn::<S>))
            })?;
            set("IDASetNoInactiveRootWarn", unsafe {
                ffi::IDASetNoInactiveRootWarn(mem)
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
            ffi::IDAGetReturnFlagName,
            t,
            &self.ctx,
            failure,
        )
    }

    /// Mark each component as differential (`true`, appears with y') or
    /// algebraic (`false`); needed by [`Ida::calc_ic`].
    pub fn set_differential(&mut self, differential: &[bool]) -> Result<(), SolverError> {
        let n = self.y.as_slice().len();
        if differential.len() != n {
            return Err(SolverError::InvalidInput(format!(
                "{} differential flags for a system of size {n}",
                differential.len()
            )));
        }
        let ids: Vec<f64> = differential
            .iter()
            .map(|&d| if d { 1.0 } else { 0.0 })
            .collect();
        let id = NVec::from_slice(&self.ctx, &ids)?;
        // SAFETY: valid memory and vector (IDA copies it).
        let flag = unsafe { ffi::IDASetId(self.mem.raw(), id.raw()) };
        check_setup("IDASetId", flag, self.t, &self.ctx)
    }

    /// Make the initial conditions consistent (IDA_YA_YDP_INIT): given the
    /// differential components of y, compute the algebraic components of y
    /// and all of y'. `t_first` is the first output time (sets the scale).
    /// The corrected values replace [`Ida::state`] and [`Ida::derivative`].
    pub fn calc_ic(&mut self, t_first: f64) -> Result<(), SolverError> {
        self.begin();
        // SAFETY: valid memory; callbacks run only during this `&mut` call.
        let flag = unsafe { ffi::IDACalcIC(self.mem.raw(), ffi::IDA_YA_YDP_INIT, t_first) };
        if flag < 0 {
            return Err(self.fail("IDACalcIC", flag, self.t));
        }
        // SAFETY: valid memory and length-n vectors we own.
        let flag = unsafe { ffi::IDAGetConsistentIC(self.mem.raw(), self.y.raw(), self.yp.raw()) };
        check_setup("IDAGetConsistentIC", flag, self.t, &self.ctx)
    }

    /// Integrate to `tout` (IDA_NORMAL), stopping early at a root or the stop
    /// time. The solution is then available from [`Ida::state`] and
    /// [`Ida::derivative`].
    pub fn step_to(&mut self, tout: f64) -> Result<Step, SolverError> {
        self.begin();
        let mut tret = self.t;
        // SAFETY: valid memory and output vectors; callbacks reach the user
        // data only during this call, while we hold `&mut self`.
        let flag = unsafe {
            ffi::IDASolve(
                self.mem.raw(),
                tout,
                &mut tret,
                self.y.raw(),
                self.yp.raw(),
                ffi::IDA_NORMAL,
            )
        };
        self.t = tret;
        if flag < 0 {
            return Err(self.fail("IDASolve", flag, tret));
        }
        let kind = match flag {
            ffi::IDA_ROOT_RETURN => StepKind::Root(self.root_events()),
            ffi::IDA_TSTOP_RETURN => StepKind::StopTime,
            _ => StepKind::Reached,
        };
        Ok(Step { t: tret, kind })
    }

    /// The roots found by the last step, from `IDAGetRootInfo`.
    fn root_events(&self) -> Vec<RootEvent> {
        let mut info = vec![0 as c_int; self.user.get().nroots];
        // SAFETY: `info` has one entry per root function.
        unsafe { ffi::IDAGetRootInfo(self.mem.raw(), info.as_mut_ptr()) };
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
        // SAFETY: one entry per root function; IDA copies them.
        let flag = unsafe { ffi::IDASetRootDirection(self.mem.raw(), flags.as_mut_ptr()) };
        check_setup("IDASetRootDirection", flag, self.t, &self.ctx)
    }

    /// Never step past `t`; `step_to` returns [`StepKind::StopTime`] there.
    /// Replaces any previous stop time; SUNDIALS clears it once reached.
    pub fn set_stop_time(&mut self, t: f64) -> Result<(), SolverError> {
        self.ctx.clear_message();
        // SAFETY: valid memory.
        let flag = unsafe { ffi::IDASetStopTime(self.mem.raw(), t) };
        check_setup("IDASetStopTime", flag, self.t, &self.ctx)
    }

    /// Remove the stop time, if any.
    pub fn clear_stop_time(&mut self) {
        // SAFETY: valid memory; this can only fail for NULL memory.
        unsafe { ffi::IDAClearStopTime(self.mem.raw()) };
    }

    /// Restart from `(y0, yp0)` at `t0` (after a discrete change). Options,
    /// ids, root functions and any stop time are kept.
    pub fn reinit(&mut self, t0: f64, y0: &[f64], yp0: &[f64]) -> Result<(), SolverError> {
        let n = self.y.as_slice().len();
        if y0.len() != n || yp0.len() != n {
            return Err(SolverError::InvalidInput(format!(
                "reinit with y0 of length {} and yp0 of length {} for a system of size {n}",
                y0.len(),
                yp0.len()
            )));
        }
        self.ctx.clear_message();
        self.y.as_mut_slice().copy_from_slice(y0);
        self.yp.as_mut_slice().copy_from_slice(yp0);
        // SAFETY: valid memory and vectors (IDA copies them).
        let flag = unsafe { ffi::IDAReInit(self.mem.raw(), t0, self.y.raw(), self.yp.raw()) };
        check_setup("IDAReInit", flag, t0, &self.ctx)?;
        self.t = t0;
        Ok(())
    }

    /// The step size the integrator would try next (after a stop, the step it would
    /// have taken had the stop not cut it short).
    pub fn current_step(&self) -> f64 {
        self.mem.real(ffi::IDAGetCurrentStep)
    }

    /// The first step after the next re-initialisation; 0 lets the integrator estimate
    /// it (its default). Kept across re-initialisations until set again.
    pub fn set_init_step(&mut self, h: f64) -> Result<(), SolverError> {
        self.ctx.clear_message();
        // SAFETY: valid memory.
        let flag = unsafe { ffi::IDASetInitStep(self.mem.raw(), h) };
        check_setup("IDASetInitStep", flag, self.t, &self.ctx)
    }

    /// The solution y at [`Ida::time`].
    pub fn state(&self) -> &[f64] {
        self.y.as_slice()
    }

    /// The derivative y' at [`Ida::time`].
    pub fn derivative(&self) -> &[f64] {
        self.yp.as_slice()
    }

    /// The time of the last output (or of the initial/reinit state).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Integrator counters so far (`rhs_evals` counts residual evaluations).
    pub fn stats(&self) -> Stats {
        let m = &self.mem;
        Stats {
            steps: m.counter(ffi::IDAGetNumSteps),
            rhs_evals: m.counter(ffi::IDAGetNumResEvals),
            jac_evals: m.counter(ffi::IDAGetNumJacEvals),
            lin_setups: m.counter(ffi::IDAGetNumLinSolvSetups),
            err_test_fails: m.counter(ffi::IDAGetNumErrTestFails),
            nonlin_conv_fails: m.counter(ffi::IDAGetNumNonlinSolvConvFails),
            root_evals: m.counter(ffi::IDAGetNumGEvals),
            last_step: m.real(ffi::IDAGetLastStep),
            current_time: m.real(ffi::IDAGetCurrentTime),
        }
    }

    /// The user's system.
    pub fn system(&self) -> &S {
        &self.user.get().system
    }

    /// The user's system, mutably (call [`Ida::reinit`] after discrete changes).
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.user.get_mut().system
    }
}
