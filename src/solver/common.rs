//! Types shared by the CVODE and IDA wrappers: options, step results,
//! statistics, errors and the dense Jacobian view. No unsafe code here.

use std::fmt;

/// Default per-call step limit. Gearbox runs take about 1e6 steps, often
/// between two output times, so CVODE's default of 500 is far too small.
pub const DEFAULT_MAX_STEPS: i64 = 100_000_000;

/// Absolute tolerance: one value for all states or one per state.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same absolute tolerance for every component.
    Scalar(f64),
    /// One absolute tolerance per component (length must equal the system size).
    PerState(Vec<f64>),
}

/// Integrator settings common to CVODE and IDA.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance(s).
    pub atol: Tolerance,
    /// Largest allowed step size (`None`: unbounded).
    pub max_step: Option<f64>,
    /// First step size to try (`None`: estimated by SUNDIALS).
    pub init_step: Option<f64>,
    /// Largest BDF order, 1..=5 (`None`: 5).
    pub max_order: Option<i32>,
    /// Most internal steps per call to `step_to` (`None`: no limit).
    pub max_steps: Option<i64>,
    /// How the structured Newton solver stores A_q, A_v and factors the n x n Newton
    /// matrix, when CVODE uses it (see [`crate::solver::OdeSystem::second_order`]);
    /// ignored otherwise, and by IDA.
    pub structured_storage: StructuredStorage,
}

/// Storage and factorisation of the structured solver's n x n Newton matrix
/// beta^2 I + alpha beta A_v - alpha^2 A_q.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StructuredStorage {
    /// Sparse when the system gives a pattern
    /// ([`crate::solver::OdeSystem::second_order_pattern`]) and
    /// [`StructuredStorage::prefers_sparse`] says so, else dense.
    #[default]
    Auto,
    /// Dense n x n blocks and dense LU with partial pivoting.
    Dense,
    /// Blocks in compressed sparse columns over the system's pattern (plus the
    /// diagonal), sparse LU with partial pivoting; needs a pattern.
    Sparse,
}

impl StructuredStorage {
    /// Smallest n for which [`StructuredStorage::Auto`] picks sparse storage.
    pub const SPARSE_MIN_N: usize = 40;
    /// Largest fraction of non-zero entries in the pattern for which
    /// [`StructuredStorage::Auto`] picks sparse storage.
    pub const SPARSE_MAX_DENSITY: f64 = 0.35;

    /// The automatic choice for an n x n pattern: sparse from
    /// [`StructuredStorage::SPARSE_MIN_N`] coordinates on, unless more than
    /// [`StructuredStorage::SPARSE_MAX_DENSITY`] of the entries are non-zero (the
    /// crossover measured with `cargo bench --bench perf -- scaling`, BENCHMARKS.md).
    pub fn prefers_sparse(pattern: &SparsityPattern) -> bool {
        pattern.n() >= Self::SPARSE_MIN_N && pattern.density() <= Self::SPARSE_MAX_DENSITY
    }
}

/// The Newton linear solver a [`crate::solver::Cvode`] integrator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NewtonSolver {
    /// Dense LU of the full matrix I - gamma J.
    Dense,
    /// The structured n x n solver with dense blocks and dense LU.
    StructuredDense,
    /// The structured n x n solver with sparse blocks and sparse LU.
    StructuredSparse,
}

/// The sparsity pattern of an n x n matrix in compressed sparse column form: the row
/// indices of column j are `row_indices()[col_ptr()[j]..col_ptr()[j + 1]]`, sorted and
/// distinct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsityPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SparsityPattern {
    /// The pattern of the (row, column) entries, in any order, duplicates merged.
    /// Fails if an entry lies outside the n x n matrix.
    pub fn from_entries(
        n: usize,
        entries: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, SolverError> {
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, j) in entries {
            if i >= n || j >= n {
                return Err(SolverError::InvalidInput(format!(
                    "pattern entry ({i}, {j}) outside a {n} x {n} matrix"
                )));
            }
            cols[j].push(i);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for mut c in cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend(c);
            col_ptr.push(row_idx.len());
        }
        Ok(SparsityPattern {
            n,
            col_ptr,
            row_idx,
        })
    }

    /// The same pattern with the diagonal added.
    pub(crate) fn with_diagonal(&self) -> Self {
        let mut col_ptr = Vec::with_capacity(self.n + 1);
        let mut row_idx = Vec::with_capacity(self.nnz() + self.n);
        col_ptr.push(0);
        for j in 0..self.n {
            let col = &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]];
            let k = col.partition_point(|&i| i < j);
            row_idx.extend_from_slice(&col[..k]);
            if col.get(k) != Some(&j) {
                row_idx.push(j);
            }
            row_idx.extend_from_slice(&col[k..]);
            col_ptr.push(row_idx.len());
        }
        SparsityPattern {
            n: self.n,
            col_ptr,
            row_idx,
        }
    }

    /// Number of rows and columns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of entries in the pattern.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Fraction of the n^2 entries in the pattern (0 for n = 0).
    pub fn density(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.nnz() as f64 / (self.n * self.n) as f64
        }
    }

    /// Column pointers (length n + 1).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices, column after column.
    pub fn row_indices(&self) -> &[usize] {
        &self.row_idx
    }

    /// Index of entry (i, j) in the value array, if it is in the pattern.
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        if j >= self.n {
            return None;
        }
        let (a, b) = (self.col_ptr[j], self.col_ptr[j + 1]);
        self.row_idx[a..b].binary_search(&i).ok().map(|k| a + k)
    }
}

/// Mutable view of an n x n Jacobian block (A_q or A_v) handed to
/// [`crate::solver::OdeSystem::second_order_jacobian`]: dense column-major, or compressed
/// sparse columns over the system's pattern. Zeroed before the call.
#[derive(Debug)]
pub struct BlockMut<'a> {
    data: &'a mut [f64],
    n: usize,
    pattern: Option<&'a SparsityPattern>,
}

impl<'a> BlockMut<'a> {
    /// Wrap dense column-major storage (`data.len() == n * n`) or sparse values
    /// (`data.len() == pattern.nnz()`).
    pub(crate) fn new(data: &'a mut [f64], n: usize, pattern: Option<&'a SparsityPattern>) -> Self {
        let len = pattern.map_or(n * n, SparsityPattern::nnz);
        assert_eq!(data.len(), len, "block storage size");
        BlockMut { data, n, pattern }
    }

    /// Number of rows (and columns).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The sparsity pattern, when stored sparse.
    pub fn pattern(&self) -> Option<&SparsityPattern> {
        self.pattern
    }

    fn idx(&self, i: usize, j: usize) -> usize {
        assert!(
            i < self.n && j < self.n,
            "entry ({i}, {j}) outside a {0}x{0} block",
            self.n
        );
        match self.pattern {
            None => j * self.n + i,
            Some(p) => p
                .position(i, j)
                .unwrap_or_else(|| panic!("entry ({i}, {j}) is not in the block's pattern")),
        }
    }

    /// Entry (i, j) (0 outside the pattern). Panics outside the block.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(
            i < self.n && j < self.n,
            "entry ({i}, {j}) outside a {0}x{0} block",
            self.n
        );
        match self.pattern {
            None => self.data[j * self.n + i],
            Some(p) => p.position(i, j).map_or(0.0, |k| self.data[k]),
        }
    }

    /// Set entry (i, j) to `v`.
    ///
    /// # Panics
    /// If (i, j) is outside the block or, when sparse, outside its pattern (a panic in
    /// a callback becomes [`SolverError::Panic`]).
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] = v;
    }

    /// Add `v` to entry (i, j). Panics as [`BlockMut::set`].
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// The stored values: n^2 column-major, or one per pattern entry in pattern order.
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.data
    }

    /// Fail with [`SolverError::NonFinite`] at the first NaN or infinity.
    pub(crate) fn check_finite(&self, t: f64) -> Result<(), SolverError> {
        let Some(k) = self.data.iter().position(|x| !x.is_finite()) else {
            return Ok(());
        };
        let (index, column) = match self.pattern {
            None => (k % self.n, k / self.n),
            Some(p) => (p.row_idx[k], p.col_ptr.partition_point(|&c| c <= k) - 1),
        };
        Err(SolverError::NonFinite {
            kind: CallbackKind::Jacobian,
            t,
            index,
            column: Some(column),
            value: self.data[k],
        })
    }
}

impl Default for SolverOptions {
    /// `rtol = 1e-6`, `atol = 1e-8`, at most [`DEFAULT_MAX_STEPS`] steps per call.
    fn default() -> Self {
        SolverOptions {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            max_step: None,
            init_step: None,
            max_order: None,
            max_steps: Some(DEFAULT_MAX_STEPS),
            structured_storage: StructuredStorage::Auto,
        }
    }
}

impl SolverOptions {
    /// Check what SUNDIALS cannot check for us (vector lengths, signs).
    pub(crate) fn validate(&self, n: usize) -> Result<(), SolverError> {
        let bad = |msg: String| Err(SolverError::InvalidInput(msg));
        if !(self.rtol >= 0.0 && self.rtol.is_finite()) {
            return bad(format!("rtol must be finite and >= 0, got {}", self.rtol));
        }
        match &self.atol {
            Tolerance::Scalar(a) if !(*a >= 0.0 && a.is_finite()) => {
                bad(format!("atol must be finite and >= 0, got {a}"))
            }
            Tolerance::PerState(v) if v.len() != n => bad(format!(
                "per-state atol has {} entries for a system of size {n}",
                v.len()
            )),
            Tolerance::PerState(v) if v.iter().any(|a| !(*a >= 0.0 && a.is_finite())) => {
                bad("per-state atol entries must be finite and >= 0".into())
            }
            _ => Ok(()),
        }
    }
}

/// Which way a root function must cross zero to be reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RootDirection {
    /// Only crossings where g increases.
    Rising,
    /// Only crossings where g decreases.
    Falling,
    /// Crossings in either direction (the default).
    Both,
}

impl RootDirection {
    /// SUNDIALS' encoding: +1 rising, -1 falling, 0 both.
    pub(crate) fn flag(self) -> i32 {
        match self {
            RootDirection::Rising => 1,
            RootDirection::Falling => -1,
            RootDirection::Both => 0,
        }
    }
}

/// One root function that crossed zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RootEvent {
    /// Index of the root function (0-based, as in `roots`' output slice).
    pub index: usize,
    /// True if g was increasing through zero, false if decreasing.
    pub rising: bool,
}

/// Why `step_to` returned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StepKind {
    /// The requested output time was reached.
    Reached,
    /// One or more root functions crossed zero; the state is at the root.
    Root(Vec<RootEvent>),
    /// The stop time was reached exactly (it is then cleared by SUNDIALS).
    StopTime,
}

/// The result of one `step_to` call.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The time the returned state belongs to.
    pub t: f64,
    /// Why the call returned.
    pub kind: StepKind,
}

/// Integrator counters, for reports and performance checks.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Internal steps taken.
    pub steps: i64,
    /// Right-hand-side (CVODE) or residual (IDA) evaluations by the integrator,
    /// not counting those for finite-difference Jacobians.
    pub rhs_evals: i64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jac_evals: i64,
    /// Linear-solver setups (matrix factorisations).
    pub lin_setups: i64,
    /// Local error test failures.
    pub err_test_fails: i64,
    /// Nonlinear (Newton) convergence failures.
    pub nonlin_conv_fails: i64,
    /// Root function evaluations.
    pub root_evals: i64,
    /// Size of the last internal step.
    pub last_step: f64,
    /// The integrator's internal time (may lie beyond the last output time).
    pub current_time: f64,
}

/// An error returned by a user callback; it stops the integration.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct CallbackError {
    /// What went wrong, for the user.
    pub message: String,
}

impl CallbackError {
    /// An error with the given message.
    pub fn new(message: impl Into<String>) -> Self {
        CallbackError {
            message: message.into(),
        }
    }
}

/// Which user callback an error came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CallbackKind {
    /// The ODE right-hand side.
    Rhs,
    /// A Jacobian (ODE or DAE).
    Jacobian,
    /// The root functions.
    Roots,
    /// The DAE residual.
    Residual,
}

impl fmt::Display for CallbackKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CallbackKind::Rhs => "right-hand side",
            CallbackKind::Jacobian => "Jacobian",
            CallbackKind::Roots => "root function",
            CallbackKind::Residual => "residual",
        })
    }
}

fn column_suffix(column: &Option<usize>) -> String {
    column.map(|c| format!(", column {c}")).unwrap_or_default()
}

/// Everything that can go wrong in the solver layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A SUNDIALS function returned a negative flag.
    #[error("{function} failed with {name} ({flag}) at t = {t}: {message}")]
    Sundials {
        /// The SUNDIALS function that failed, e.g. "CVode".
        function: &'static str,
        /// The raw flag value.
        flag: i32,
        /// The flag's name, e.g. "CV_TOO_MUCH_WORK".
        name: String,
        /// The time reached when the failure happened.
        t: f64,
        /// SUNDIALS' own message, captured by the context's error handler.
        message: String,
    },
    /// A user callback returned an error.
    #[error("{kind} callback failed at t = {t}: {message}")]
    Callback {
        /// Which callback.
        kind: CallbackKind,
        /// The time it was called at.
        t: f64,
        /// The callback's message.
        message: String,
    },
    /// A user callback panicked; the panic was caught at the FFI boundary.
    #[error("{kind} callback panicked at t = {t}: {message}")]
    Panic {
        /// Which callback.
        kind: CallbackKind,
        /// The time it was called at.
        t: f64,
        /// The panic payload, if it was a string.
        message: String,
    },
    /// A callback wrote NaN or infinity.
    #[error("{kind} callback produced {value} at t = {t}, index {index}{}", column_suffix(.column))]
    NonFinite {
        /// Which callback.
        kind: CallbackKind,
        /// The time it was called at.
        t: f64,
        /// The output index (state, equation or root; the row for Jacobians).
        index: usize,
        /// The Jacobian column, for Jacobian output.
        column: Option<usize>,
        /// The offending value.
        value: f64,
    },
    /// Arguments the layer rejects before reaching SUNDIALS.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A SUNDIALS constructor returned NULL.
    #[error("SUNDIALS could not create {0}")]
    Allocation(&'static str),
}

/// Mutable view of a dense, column-major `rows x cols` matrix owned by
/// SUNDIALS, handed to Jacobian callbacks.
#[derive(Debug)]
pub struct DenseMut<'a> {
    data: &'a mut [f64],
    rows: usize,
    cols: usize,
}

impl<'a> DenseMut<'a> {
    /// Wrap column-major storage; `data.len()` must be `rows * cols`.
    pub(crate) fn new(data: &'a mut [f64], rows: usize, cols: usize) -> Self {
        assert_eq!(data.len(), rows * cols, "dense matrix storage size");
        DenseMut { data, rows, cols }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    fn idx(&self, i: usize, j: usize) -> usize {
        assert!(
            i < self.rows && j < self.cols,
            "entry ({i}, {j}) outside a {}x{} matrix",
            self.rows,
            self.cols
        );
        j * self.rows + i
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[self.idx(i, j)]
    }

    /// Set entry (i, j) to `v`.
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] = v;
    }

    /// Add `v` to entry (i, j), for assembling sums of contributions.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// Column `j` as a mutable slice of length `rows`.
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        assert!(
            j < self.cols,
            "column {j} outside a matrix with {} columns",
            self.cols
        );
        &mut self.data[j * self.rows..(j + 1) * self.rows]
    }

    /// The whole column-major storage.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        self.data
    }
}

impl CallbackError {
    /// The solver error for this callback error, tagged with where it happened.
    pub(crate) fn at(self, kind: CallbackKind, t: f64) -> SolverError {
        SolverError::Callback {
            kind,
            t,
            message: self.message,
        }
    }
}

/// Fail with [`SolverError::NonFinite`] at the first NaN or infinity in `v`.
pub(crate) fn check_finite(kind: CallbackKind, t: f64, v: &[f64]) -> Result<(), SolverError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(SolverError::NonFinite {
            kind,
            t,
            index,
            column: None,
            value: v[index],
        }),
    }
}

/// Fail with [`SolverError::NonFinite`] at the first NaN or infinity in `m`.
pub(crate) fn check_finite_matrix(t: f64, m: &DenseMut<'_>) -> Result<(), SolverError> {
    match m.data.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => Err(SolverError::NonFinite {
            kind: CallbackKind::Jacobian,
            t,
            index: k % m.rows,
            column: Some(k / m.rows),
            value: m.data[k],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_is_column_major() {
        let mut store = vec![0.0; 6];
        let mut m = DenseMut::new(&mut store, 2, 3);
        m.set(1, 2, 5.0);
        m.add(1, 2, 1.0);
        m.col_mut(0)[1] = 7.0;
        assert_eq!(m.get(1, 2), 6.0);
        assert_eq!(store, vec![0.0, 7.0, 0.0, 0.0, 0.0, 6.0]);
    }

    #[test]
    fn sparse_blocks_write_in_pattern_order_and_report_non_finite_entries() {
        let p = SparsityPattern::from_entries(3, [(0, 0), (2, 0), (1, 1), (0, 2)]).unwrap();
        let mut store = vec![0.0; p.nnz()];
        let mut b = BlockMut::new(&mut store, 3, Some(&p));
        b.set(2, 0, 4.0);
        b.add(2, 0, 1.0);
        b.set(0, 2, f64::NAN);
        assert_eq!(b.get(2, 0), 5.0);
        assert_eq!(b.get(1, 0), 0.0);
        assert!(matches!(
            b.check_finite(0.5),
            Err(SolverError::NonFinite {
                index: 0,
                column: Some(2),
                ..
            })
        ));
        let outside = std::panic::catch_unwind(move || {
            let mut store = vec![0.0; p.nnz()];
            BlockMut::new(&mut store, 3, Some(&p)).set(1, 0, 1.0)
        });
        assert!(outside.is_err());
        assert_eq!(&store[..3], &[0.0, 5.0, 0.0]);
        assert!(store[3].is_nan());
    }

    #[test]
    fn options_reject_wrong_atol_length() {
        let opts = SolverOptions {
            atol: Tolerance::PerState(vec![1e-8; 2]),
            ..SolverOptions::default()
        };
        assert!(matches!(
            opts.validate(3),
            Err(SolverError::InvalidInput(_))
        ));
        assert!(opts.validate(2).is_ok());
    }
}
