//! Owning wrappers around SUNDIALS objects and the FFI-boundary helpers
//! shared by the CVODE and IDA wrappers.
//!
//! Each wrapper frees its object on Drop. Objects created from a [`Context`]
//! must be dropped before it; the solver structs guarantee that by freeing
//! the integrator memory in their own `Drop` and declaring the context as
//! their last field.

use std::ffi::{c_char, c_int, c_long, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use sundials_sys as ffi;

use super::common::{CallbackKind, SolverError};

/// Messages captured by the context's error handler since the last clear.
#[derive(Default)]
struct ErrorLog {
    message: String,
}

/// A `SUNContext` whose error handler records SUNDIALS' messages instead of
/// printing them to stderr.
pub(super) struct Context {
    raw: ffi::SUNContext,
    log: *mut ErrorLog,
}

/// Called by SUNDIALS for every error it reports; appends the message.
unsafe extern "C" fn record_error(
    _line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    _code: ffi::SUNErrCode,
    data: *mut c_void,
    _ctx: ffi::SUNContext,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: SUNDIALS passes NUL-terminated strings valid for the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let entry = format!("{}: {}", text(func), text(msg));
    // SAFETY: `data` is the `ErrorLog` registered in `Context::new`, alive
    // until the context is freed; SUNDIALS calls this on the solver's thread.
    let log = unsafe { &mut *(data as *mut ErrorLog) };
    if !log.message.is_empty() {
        log.message.push_str("; ");
    }
    log.message.push_str(&entry);
}

impl Context {
    /// Create a context (no MPI) with our error handler as its only handler.
    pub(super) fn new() -> Result<Self, SolverError> {
        let mut raw: ffi::SUNContext = ptr::null_mut();
        // SAFETY: plain constructor call with a valid out-pointer.
        let code = unsafe { ffi::SUNContext_Create(ffi::comm_no_mpi(), &mut raw) };
        if code != 0 || raw.is_null() {
            return Err(SolverError::Allocation("SUNContext"));
        }
        let log = Box::into_raw(Box::default());
        let ctx = Context { raw, log };
        // SAFETY: `raw` is a valid context; `log` outlives it (freed in Drop
        // after the context).
        let code = unsafe {
            let c1 = ffi::SUNContext_ClearErrHandlers(raw);
            let c2 = ffi::SUNContext_PushErrHandler(raw, Some(record_error), log as *mut c_void);
            c1 | c2
        };
        if code != 0 {
            return Err(SolverError::Allocation("SUNContext error handler"));
        }
        Ok(ctx)
    }

    /// The raw context, for SUNDIALS constructors.
    pub(super) fn raw(&self) -> ffi::SUNContext {
        self.raw
    }

    /// Forget previously captured messages (call before each solver call).
    pub(super) fn clear_message(&self) {
        // SAFETY: `log` is valid while `self` lives; no other reference to it
        // exists outside SUNDIALS calls, and none is in progress here.
        unsafe { (*self.log).message.clear() }
    }

    /// The messages captured since the last clear, emptying the log.
    pub(super) fn take_message(&self) -> String {
        // SAFETY: as in `clear_message`.
        unsafe { std::mem::take(&mut (*self.log).message) }
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: every object created from this context has been freed by
        // now (see the module docs); the log is freed after the context.
        unsafe {
            ffi::SUNContext_Free(&mut self.raw);
            drop(Box::from_raw(self.log));
        }
    }
}

/// An owned serial `N_Vector`.
pub(super) struct NVec {
    raw: ffi::N_Vector,
    len: usize,
}

impl NVec {
    /// A new vector holding a copy of `data` (which must be non-empty).
    pub(super) fn from_slice(ctx: &Context, data: &[f64]) -> Result<Self, SolverError> {
        debug_assert!(!data.is_empty());
        let len = data.len();
        // SAFETY: constructor with a valid context.
        let raw = unsafe { ffi::N_VNew_Serial(len as ffi::sunindextype, ctx.raw()) };
        if raw.is_null() {
            return Err(SolverError::Allocation("N_Vector"));
        }
        let mut v = NVec { raw, len };
        v.as_mut_slice().copy_from_slice(data);
        Ok(v)
    }

    /// Turn on the serial vector's fused and vector-array operations
    /// (`N_VEnableFusedOps_Serial`), which vectors cloned from this one inherit: CVODE then
    /// updates its whole history array in one call (`N_VScaleAddMulti` after each step,
    /// `N_VScaleVectorArray` at a step-size change) instead of one `N_VLinearSum` or
    /// `N_VScale` call per history vector. Each element gets the same operations in the same
    /// order (`y += a x`, `x *= c`), so results are unchanged.
    pub(super) fn enable_fused_ops(&mut self) -> Result<(), SolverError> {
        // SAFETY: a valid serial vector we own.
        let code = unsafe { ffi::N_VEnableFusedOps_Serial(self.raw, 1) };
        if code != 0 {
            return Err(SolverError::Allocation("N_Vector fused operations"));
        }
        Ok(())
    }

    /// The raw vector, for SUNDIALS calls.
    pub(super) fn raw(&self) -> ffi::N_Vector {
        self.raw
    }

    /// The vector's data.
    pub(super) fn as_slice(&self) -> &[f64] {
        // SAFETY: a serial vector owns `len` contiguous reals.
        unsafe { view(self.raw, self.len) }
    }

    /// The vector's data, mutably.
    pub(super) fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: as in `as_slice`; `&mut self` makes the borrow unique.
        unsafe { view_mut(self.raw, self.len) }
    }
}

impl Drop for NVec {
    fn drop(&mut self) {
        // SAFETY: we own the vector.
        unsafe { ffi::N_VDestroy(self.raw) }
    }
}

/// Borrow a serial vector's data.
///
/// # Safety
/// `v` must be a valid serial `N_Vector` of length `n >= 1`, and its data
/// must not be written through another pointer while the slice lives.
pub(super) unsafe fn view<'a>(v: ffi::N_Vector, n: usize) -> &'a [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts(ffi::N_VGetArrayPointer(v), n) }
}

/// Borrow a serial vector's data mutably.
///
/// # Safety
/// As for [`view`], and no other reference to the data may exist.
pub(super) unsafe fn view_mut<'a>(v: ffi::N_Vector, n: usize) -> &'a mut [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts_mut(ffi::N_VGetArrayPointer(v), n) }
}

/// Borrow a dense `SUNMatrix`' column-major data.
///
/// # Safety
/// `m` must be a valid dense `n x n` matrix with no other live reference.
pub(super) unsafe fn dense_data_mut<'a>(m: ffi::SUNMatrix, n: usize) -> &'a mut [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts_mut(ffi::SUNDenseMatrix_Data(m), n * n) }
}

/// The Newton iteration's linear solver: a dense `n x n` matrix factored by
/// SUNDIALS' dense LU (`SUNLinSol_Dense`).
pub(super) struct DenseLinearSolver {
    matrix: ffi::SUNMatrix,
    solver: ffi::SUNLinearSolver,
}

impl DenseLinearSolver {
    /// Create the matrix and solver for vectors shaped like `y`.
    pub(super) fn new(ctx: &Context, y: &NVec) -> Result<Self, SolverError> {
        let n = y.len as ffi::sunindextype;
        // SAFETY: constructors with a valid context and template vector.
        let matrix = unsafe { ffi::SUNDenseMatrix(n, n, ctx.raw()) };
        if matrix.is_null() {
            return Err(SolverError::Allocation("SUNDenseMatrix"));
        }
        // SAFETY: as above; on failure the matrix is freed here.
        let solver = unsafe { ffi::SUNLinSol_Dense(y.raw(), matrix, ctx.raw()) };
        if solver.is_null() {
            // SAFETY: we own `matrix` and nothing refers to it.
            unsafe { ffi::SUNMatDestroy(matrix) };
            return Err(SolverError::Allocation("SUNLinSol_Dense"));
        }
        Ok(DenseLinearSolver { matrix, solver })
    }

    /// The raw matrix, to attach to an integrator.
    pub(super) fn matrix(&self) -> ffi::SUNMatrix {
        self.matrix
    }

    /// The raw solver, to attach to an integrator.
    pub(super) fn solver(&self) -> ffi::SUNLinearSolver {
        self.solver
    }
}

impl Drop for DenseLinearSolver {
    fn drop(&mut self) {
        // SAFETY: we own both; the integrator using them is freed first.
        unsafe {
            ffi::SUNLinSolFree(self.solver);
            ffi::SUNMatDestroy(self.matrix);
        }
    }
}

/// Run a user callback at the FFI boundary: catch panics, turn errors into a
/// recorded [`SolverError`] and return SUNDIALS' flag (0 ok, -1 unrecoverable).
///
/// Only the first failure is kept: later ones are consequences of it.
pub(super) fn guard(
    failure: &mut Option<SolverError>,
    kind: CallbackKind,
    t: f64,
    f: impl FnOnce() -> Result<(), SolverError>,
) -> c_int {
    let outcome = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(SolverError::Panic {
            kind,
            t,
            message: payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-string panic payload".into()),
        }),
    };
    match outcome {
        Ok(()) => 0,
        Err(e) => {
            failure.get_or_insert(e);
            -1
        }
    }
}

/// A SUNDIALS return flag's name, from `CVodeGetReturnFlagName` or
/// `IDAGetReturnFlagName` (which return a malloc'd string we must free).
pub(super) fn flag_name(namer: unsafe extern "C" fn(c_long) -> *mut c_char, flag: c_int) -> String {
    // SAFETY: the namer returns NULL or a malloc'd NUL-terminated string.
    unsafe {
        let p = namer(flag as c_long);
        if p.is_null() {
            return format!("flag {flag}");
        }
        let name = CStr::from_ptr(p).to_string_lossy().into_owned();
        ffi::free(p as *mut c_void);
        name
    }
}

/// Owned CVODE or IDA integrator memory, freed by the matching `*Free`.
pub(super) struct IntegratorMem {
    raw: *mut c_void,
    free: unsafe extern "C" fn(*mut *mut c_void),
}

impl IntegratorMem {
    /// Take ownership of `raw` (NULL means the constructor failed).
    pub(super) fn new(
        raw: *mut c_void,
        free: unsafe extern "C" fn(*mut *mut c_void),
        what: &'static str,
    ) -> Result<Self, SolverError> {
        if raw.is_null() {
            return Err(SolverError::Allocation(what));
        }
        Ok(IntegratorMem { raw, free })
    }

    /// The raw memory pointer, for SUNDIALS calls.
    pub(super) fn raw(&self) -> *mut c_void {
        self.raw
    }

    /// Read one `long` counter through a SUNDIALS getter.
    pub(super) fn counter(
        &self,
        getter: unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int,
    ) -> i64 {
        let mut v: c_long = 0;
        // SAFETY: valid memory and out-pointer; getters only fail on NULL memory.
        unsafe { getter(self.raw, &mut v) };
        v as i64
    }

    /// Read one real through a SUNDIALS getter.
    pub(super) fn real(&self, getter: unsafe extern "C" fn(*mut c_void, *mut f64) -> c_int) -> f64 {
        let mut v = 0.0;
        // SAFETY: as in `counter`.
        unsafe { getter(self.raw, &mut v) };
        v
    }
}

impl Drop for IntegratorMem {
    fn drop(&mut self) {
        // SAFETY: we own the memory; the free function nulls the pointer.
        unsafe { (self.free)(&mut self.raw) }
    }
}

/// A heap value whose address is handed to SUNDIALS as `user_data`.
///
/// Kept as a raw pointer (not a `Box` field) so the references the callbacks
/// create from `user_data` never alias a live `Box`; SUNDIALS only uses the
/// pointer inside calls we make through `&mut self` of the solver.
pub(super) struct UserBox<T>(*mut T);

impl<T> UserBox<T> {
    /// Move `value` to the heap.
    pub(super) fn new(value: T) -> Self {
        UserBox(Box::into_raw(Box::new(value)))
    }

    /// The pointer to register with SUNDIALS.
    pub(super) fn as_user_data(&self) -> *mut c_void {
        self.0 as *mut c_void
    }

    /// Shared access (no SUNDIALS call can run while it lives).
    pub(super) fn get(&self) -> &T {
        // SAFETY: valid until Drop; callbacks only run during `&mut` calls.
        unsafe { &*self.0 }
    }

    /// Unique access (no SUNDIALS call can run while it lives).
    pub(super) fn get_mut(&mut self) -> &mut T {
        // SAFETY: as in `get`.
        unsafe { &mut *self.0 }
    }
}

impl<T> Drop for UserBox<T> {
    fn drop(&mut self) {
        // SAFETY: created by `Box::into_raw` in `new`, freed once.
        drop(unsafe { Box::from_raw(self.0) })
    }
}

/// Data behind `user_data`: the user's system and the first callback failure.
pub(super) struct UserData<S> {
    /// The user's system.
    pub(super) system: S,
    /// System size.
    pub(super) n: usize,
    /// Number of root functions.
    pub(super) nroots: usize,
    /// The first failure recorded by a callback since the last solver call.
    pub(super) failure: Option<SolverError>,
    /// The tolerances of CVODE's error-weight callback, when it has one.
    pub(super) error_weights: Option<ErrorWeights>,
}

/// The tolerances behind CVODE's error weights w_i = 1 / (rtol |y_i| + atol_i), for an
/// error-weight callback that computes them in one pass over y.
pub(super) struct ErrorWeights {
    /// Relative tolerance.
    pub(super) rtol: f64,
    /// Absolute tolerance per state (all positive).
    pub(super) atol: Vec<f64>,
}

/// Turn a negative SUNDIALS flag into an error: a recorded callback failure
/// if there is one (it is the cause), else the flag with SUNDIALS' message.
pub(super) fn flag_error(
    function: &'static str,
    flag: c_int,
    namer: unsafe extern "C" fn(c_long) -> *mut c_char,
    t: f64,
    ctx: &Context,
    failure: &mut Option<SolverError>,
) -> SolverError {
    let message = ctx.take_message();
    failure.take().unwrap_or_else(|| SolverError::Sundials {
        function,
        flag,
        name: flag_name(namer, flag),
        t,
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_turns_a_panic_into_the_first_recorded_failure() {
        let mut failure = None;
        let flag = guard(&mut failure, CallbackKind::Rhs, 1.5, || panic!("boom"));
        assert_eq!(flag, -1);
        // A later failure does not overwrite the first.
        let flag = guard(&mut failure, CallbackKind::Roots, 2.0, || {
            Err(SolverError::InvalidInput("later".into()))
        });
        assert_eq!(flag, -1);
        assert_eq!(
            failure,
            Some(SolverError::Panic {
                kind: CallbackKind::Rhs,
                t: 1.5,
                message: "boom".into()
            })
        );
        assert_eq!(guard(&mut None, CallbackKind::Rhs, 0.0, || Ok(())), 0);
    }

    #[test]
    fn flag_names_come_from_sundials() {
        assert_eq!(
            flag_name(ffi::CVodeGetReturnFlagName, ffi::CV_TOO_MUCH_WORK),
            "CV_TOO_MUCH_WORK"
        );
        assert_eq!(
            flag_name(ffi::IDAGetReturnFlagName, ffi::IDA_CONV_FAIL),
            "IDA_CONV_FAIL"
        );
    }

    #[test]
    fn context_captures_messages_instead_of_printing() {
        let ctx = Context::new().unwrap();
        // SAFETY: valid context; CVodeCreate succeeds, CVodeInit with a NULL
        // vector fails and reports through the context's handler.
        let flag = unsafe {
            let mut mem = ffi::CVodeCreate(ffi::CV_BDF, ctx.raw());
            let flag = ffi::CVodeInit(mem, None, 0.0, ptr::null_mut());
            ffi::CVodeFree(&mut mem);
            flag
        };
        assert!(flag < 0);
        let message = ctx.take_message();
        assert!(message.starts_with("CVodeInit: "), "{message}");
        assert!(ctx.take_message().is_empty());
    }
}
