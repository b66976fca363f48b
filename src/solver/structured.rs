//! A linear solver for second-order systems: y = [q, v] with q' = v, so that
//! J = df/dy = [[0, I], [A_q, A_v]] and CVODE's Newton matrix I - gamma J reduces to the
//! n x n matrix I - gamma A_v - gamma^2 A_q instead of a 2n x 2n one.
//!
//! Two SUNDIALS objects with our own operations:
//!
//! - a `SUNMatrix` ([`BlockMatrix`]) that stores A_q and A_v and represents
//!   alpha J + beta I; CVODE's matrix-based interface only copies, zeroes and
//!   scale-adds the identity to it, which changes (alpha, beta) and never touches the
//!   implicit blocks;
//! - a direct `SUNLinearSolver` ([`Factor`]) whose setup forms
//!   M = beta^2 I + alpha beta A_v - alpha^2 A_q and factors it, and whose solve (two
//!   triangular substitutions on the factors) recovers
//!   x_v = M^-1 (beta b_v - alpha A_q b_q), x_q = (b_q - alpha x_v) / beta.
//!
//! Two storages ([`StructuredStorage`]):
//!
//! - dense: A_q, A_v column-major n x n, M factored in place by faer's dense LU with
//!   partial pivoting;
//! - sparse: A_q, A_v as values over one compressed-sparse-column pattern (the union of
//!   their patterns plus the diagonal, fixed at construction), so M is formed in that
//!   pattern by one pass over the values. The fill-reducing column order (faer's AMD on
//!   the pattern of M + M^T) is computed once. faer's sparse LU with partial pivoting
//!   (simplicial, left-looking) chooses the row pivots and the structure of L and U;
//!   each setup then refactors M numerically in that structure with the same pivots
//!   ([`SparseLu`]) and falls back to faer's pivoting LU when a pivot fails the
//!   threshold test; each solve is two sparse substitutions.
//!
//! Setup and solve allocate nothing after construction: the dense LU workspace is a
//! preallocated `PodStack`, the sparse refactorisation works in the kept structure, and
//! a sparse re-pivot reuses faer's L and U storage from the last factorisation (sized
//! at construction by a factorisation with diagonal pivots), which grows only if the
//! new pivots produce more fill than any before.
//!
//! CVODE keeps its own heuristics: the Jacobian is re-evaluated only when it decides
//! (and is otherwise copied from its saved copy), and a factorisation is reused until
//! gamma changes enough or the step count says so. For alpha = -gamma, beta = 1 this is
//! exactly the Newton matrix of the dense solver, so both give the same iterates up to
//! rounding.

use std::ffi::{c_int, c_long, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::sync::Arc;

use faer::dyn_stack::{GlobalPodBuffer, PodStack};
use faer::linalg::lu::partial_pivoting::compute;
use faer::perm::PermRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::lu::simplicial::{
    factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_req, SimplicialLu,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::Parallelism;
use sundials_sys as ffi;

use super::common::{BlockMut, SolverError, SparsityPattern, StructuredStorage};
use super::sys::{view, view_mut, Context};

/// Content of the block matrix: alpha [[0, I], [A_q, A_v]] + beta I.
pub(super) struct BlockMatrix {
    /// Number of coordinates (the matrix is 2n x 2n).
    pub(super) n: usize,
    /// `None`: the blocks are dense column-major; else their common sparsity pattern
    /// (with the diagonal).
    pattern: Option<Arc<SparsityPattern>>,
    /// d(v')/dq: n^2 values, or one per pattern entry.
    a_q: Vec<f64>,
    /// d(v')/dv, stored as `a_q`.
    a_v: Vec<f64>,
    alpha: f64,
    beta: f64,
}

impl BlockMatrix {
    fn new(n: usize, pattern: Option<Arc<SparsityPattern>>) -> Self {
        let len = pattern.as_deref().map_or(n * n, SparsityPattern::nnz);
        BlockMatrix {
            n,
            pattern,
            a_q: vec![0.0; len],
            a_v: vec![0.0; len],
            alpha: 1.0,
            beta: 0.0,
        }
    }

    /// Views of A_q and A_v for the Jacobian callback.
    pub(super) fn blocks_mut(&mut self) -> (BlockMut<'_>, BlockMut<'_>) {
        let p = self.pattern.as_deref();
        (
            BlockMut::new(&mut self.a_q, self.n, p),
            BlockMut::new(&mut self.a_v, self.n, p),
        )
    }
}

/// The block matrix behind a `SUNMatrix` created by [`new_block_matrix_raw`].
///
/// # Safety
/// `m` must be such a matrix, with no other live reference to its content.
pub(super) unsafe fn block_mut<'a>(m: ffi::SUNMatrix) -> &'a mut BlockMatrix {
    // SAFETY: guaranteed by the caller.
    unsafe { &mut *((*m).content as *mut BlockMatrix) }
}

unsafe extern "C" fn mat_getid(_m: ffi::SUNMatrix) -> ffi::SUNMatrix_ID {
    ffi::SUNMatrix_ID_SUNMATRIX_CUSTOM
}

unsafe extern "C" fn mat_clone(m: ffi::SUNMatrix) -> ffi::SUNMatrix {
    // SAFETY: `m` is a block matrix; the clone gets its own content (sharing the
    // immutable pattern).
    unsafe {
        let b = block_mut(m);
        new_block_matrix_raw((*m).sunctx, b.n, b.pattern.clone())
    }
}

unsafe extern "C" fn mat_destroy(m: ffi::SUNMatrix) {
    if m.is_null() {
        return;
    }
    // SAFETY: the content was made by `Box::into_raw` in `new_block_matrix_raw`.
    unsafe {
        if !(*m).content.is_null() {
            drop(Box::from_raw((*m).content as *mut BlockMatrix));
            (*m).content = ptr::null_mut();
        }
        ffi::SUNMatFreeEmpty(m);
    }
}

unsafe extern "C" fn mat_zero(m: ffi::SUNMatrix) -> ffi::SUNErrCode {
    // SAFETY: `m` is a block matrix.
    let b = unsafe { block_mut(m) };
    b.a_q.fill(0.0);
    b.a_v.fill(0.0);
    b.alpha = 1.0;
    b.beta = 0.0;
    0
}

unsafe extern "C" fn mat_copy(src: ffi::SUNMatrix, dst: ffi::SUNMatrix) -> ffi::SUNErrCode {
    if src == dst {
        return 0;
    }
    // SAFETY: two distinct block matrices.
    let (s, d) = unsafe { (block_mut(src), block_mut(dst)) };
    let same_pattern = match (&s.pattern, &d.pattern) {
        (None, None) => true,
        (Some(a), Some(b)) => Arc::ptr_eq(a, b) || a == b,
        _ => false,
    };
    if s.n != d.n || !same_pattern {
        return ffi::SUN_ERR_ARG_DIMSMISMATCH;
    }
    d.a_q.copy_from_slice(&s.a_q);
    d.a_v.copy_from_slice(&s.a_v);
    d.alpha = s.alpha;
    d.beta = s.beta;
    0
}

/// A = c A + I.
unsafe extern "C" fn mat_scaleaddi(c: f64, m: ffi::SUNMatrix) -> ffi::SUNErrCode {
    // SAFETY: `m` is a block matrix.
    let b = unsafe { block_mut(m) };
    b.alpha *= c;
    b.beta = c * b.beta + 1.0;
    0
}

unsafe extern "C" fn mat_space(
    m: ffi::SUNMatrix,
    lrw: *mut c_long,
    liw: *mut c_long,
) -> ffi::SUNErrCode {
    // SAFETY: `m` is a block matrix; SUNDIALS passes valid out-pointers.
    unsafe {
        let b = block_mut(m);
        *lrw = (2 * b.a_q.len() + 2) as c_long;
        *liw = b.pattern.as_deref().map_or(1, |p| p.nnz() + p.n() + 2) as c_long;
    }
    0
}

/// Create a block matrix, dense or over `pattern` (NULL on failure).
///
/// # Safety
/// `ctx` must be a valid context.
unsafe fn new_block_matrix_raw(
    ctx: ffi::SUNContext,
    n: usize,
    pattern: Option<Arc<SparsityPattern>>,
) -> ffi::SUNMatrix {
    // SAFETY: constructor with a valid context; we fill in the ops table it allocated.
    unsafe {
        let m = ffi::SUNMatNewEmpty(ctx);
        if m.is_null() {
            return m;
        }
        let ops = (*m).ops;
        (*ops).getid = Some(mat_getid);
        (*ops).clone = Some(mat_clone);
        (*ops).destroy = Some(mat_destroy);
        (*ops).zero = Some(mat_zero);
        (*ops).copy = Some(mat_copy);
        (*ops).scaleaddi = Some(mat_scaleaddi);
        (*ops).space = Some(mat_space);
        (*m).content = Box::into_raw(Box::new(BlockMatrix::new(n, pattern))) as *mut c_void;
        m
    }
}

/// Content of the linear solver: the LU factors of the reduced matrix and scratch.
struct Factor {
    n: usize,
    lu: Lu,
    rhs: Vec<f64>,
    work: Vec<f64>,
    alpha: f64,
    beta: f64,
    /// Whether the last setup succeeded (solves need its factors).
    factored: bool,
    last_flag: c_int,
}

/// The factorisation of M, dense or sparse.
enum Lu {
    Dense(DenseLu),
    Sparse(Box<SparseLu>),
}

/// Dense LU with partial pivoting, in place: P M = L U.
struct DenseLu {
    lu: Vec<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: GlobalPodBuffer,
}

/// Relative pivot threshold of a refactorisation: a pivot at least this fraction of the
/// largest entry below it in its column is kept (threshold partial pivoting, as
/// UMFPACK's default); a smaller one makes the setup re-pivot with faer.
const PIVOT_THRESHOLD: f64 = 0.1;

/// Sparse LU with partial pivoting: P M Q = L U, Q the fill-reducing column order.
///
/// faer's simplicial LU chooses the row pivots P (and so the structure of L and U); the
/// structure is then copied, sorted, into our own arrays, and later setups refactor M
/// numerically in it with the same P (no graph search), as long as every pivot passes
/// [`PIVOT_THRESHOLD`]; otherwise faer factors again with fresh pivots.
struct SparseLu {
    /// The pattern of the blocks and of M (the same `Arc` as the block matrix's).
    pattern: Arc<SparsityPattern>,
    /// Position of each diagonal entry in the values.
    diag: Vec<usize>,
    /// The values of M.
    values: Vec<f64>,
    /// Q: column k of M Q is column `col_perm[k]` of M.
    col_perm: Vec<usize>,
    col_perm_inv: Vec<usize>,
    /// P: row k of P M is row `row_perm[k]` of M.
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    /// faer's factorisation, for choosing pivots.
    pivoting: SimplicialLu<usize, f64>,
    stack: GlobalPodBuffer,
    /// Strictly lower part of L (unit diagonal) by columns, in permuted indices.
    l_ptr: Vec<usize>,
    l_idx: Vec<usize>,
    l_val: Vec<f64>,
    /// Strictly upper part of U by columns, rows ascending, in permuted indices.
    u_ptr: Vec<usize>,
    u_idx: Vec<usize>,
    u_val: Vec<f64>,
    /// Diagonal of U.
    u_diag: Vec<f64>,
    /// Dense scratch column, all zero between uses.
    x: Vec<f64>,
    /// Whether `row_perm` and the L, U structure come from a successful factorisation.
    have_pivots: bool,
}

impl SparseLu {
    /// Order the pattern (AMD) and size the factors with one factorisation of a
    /// diagonally dominant matrix on the pattern.
    fn new(pattern: Arc<SparsityPattern>) -> Result<Self, SolverError> {
        let n = pattern.n();
        let nnz = pattern.nnz();
        let diag = (0..n)
            .map(|i| pattern.position(i, i))
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| {
                SolverError::InvalidInput("sparse pattern without its diagonal".into())
            })?;
        let mut col_perm = vec![0; n];
        let mut col_perm_inv = vec![0; n];
        let order_req = amd::order_req::<usize>(n, nnz)
            .map_err(|_| SolverError::Allocation("sparse LU ordering workspace"))?;
        let mut order_stack = GlobalPodBuffer::try_new(order_req)
            .map_err(|_| SolverError::Allocation("sparse LU ordering workspace"))?;
        amd::order(
            &mut col_perm,
            &mut col_perm_inv,
            symbolic(&pattern),
            amd::Control::default(),
            PodStack::new(&mut order_stack),
        )
        .map_err(|_| SolverError::Allocation("sparse LU ordering"))?;
        let req = factorize_simplicial_numeric_lu_req::<usize, f64>(n, n)
            .map_err(|_| SolverError::Allocation("sparse LU workspace"))?;
        let stack = GlobalPodBuffer::try_new(req)
            .map_err(|_| SolverError::Allocation("sparse LU workspace"))?;
        let mut values = vec![1.0; nnz];
        for &d in &diag {
            values[d] = (n + 1) as f64;
        }
        let mut lu = SparseLu {
            pattern,
            diag,
            values,
            col_perm,
            col_perm_inv,
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            pivoting: SimplicialLu::new(),
            stack,
            l_ptr: Vec::with_capacity(n + 1),
            l_idx: Vec::new(),
            l_val: Vec::new(),
            u_ptr: Vec::with_capacity(n + 1),
            u_idx: Vec::new(),
            u_val: Vec::new(),
            u_diag: vec![0.0; n],
            x: vec![0.0; n],
            have_pivots: false,
        };
        if !lu.factor() {
            return Err(SolverError::Allocation("sparse LU factors"));
        }
        Ok(lu)
    }

    /// Factor `values`: refactor with the current pivots if they still pass the
    /// threshold, else choose new ones. False if M is singular or not finite.
    fn factor(&mut self) -> bool {
        if self.have_pivots && self.refactor() {
            return true;
        }
        self.have_pivots = self.factor_with_new_pivots() && self.refactor();
        self.have_pivots
    }

    /// faer's LU with partial pivoting; on success its pivots and the structure of its
    /// factors are kept (the values are recomputed by `refactor`).
    fn factor_with_new_pivots(&mut self) -> bool {
        let n = self.pattern.n();
        let a = SparseColMatRef::<'_, usize, f64>::new(symbolic(&self.pattern), &self.values);
        let col_perm = PermRef::new_checked(&self.col_perm, &self.col_perm_inv, n);
        // faer panics on an exactly zero pivot (a numerically singular M): contain it and
        // report a recoverable failure.
        let done = catch_unwind(AssertUnwindSafe(|| {
            factorize_simplicial_numeric_lu(
                &mut self.row_perm,
                &mut self.row_perm_inv,
                &mut self.pivoting,
                a,
                col_perm,
                PodStack::new(&mut self.stack),
            )
        }));
        if !matches!(done, Ok(Ok(()))) {
            return false;
        }
        let (l, u) = (
            self.pivoting.l_factor_unsorted(),
            self.pivoting.u_factor_unsorted(),
        );
        self.l_ptr.clear();
        self.l_idx.clear();
        self.u_ptr.clear();
        self.u_idx.clear();
        self.l_ptr.push(0);
        self.u_ptr.push(0);
        for j in 0..n {
            let below = l.row_indices_of_col_raw(j).iter().filter(|&&r| r != j);
            self.l_idx.extend(below);
            self.l_ptr.push(self.l_idx.len());
            let start = self.u_idx.len();
            let above = u.row_indices_of_col_raw(j).iter().filter(|&&r| r != j);
            self.u_idx.extend(above);
            self.u_idx[start..].sort_unstable();
            self.u_ptr.push(self.u_idx.len());
        }
        self.l_val.resize(self.l_idx.len(), 0.0);
        self.u_val.resize(self.u_idx.len(), 0.0);
        true
    }

    /// Left-looking numeric LU of P M Q in the kept structure; false (factors invalid)
    /// if a pivot is zero, not finite or below the threshold.
    fn refactor(&mut self) -> bool {
        let n = self.pattern.n();
        let (cp, ri) = (self.pattern.col_ptr(), self.pattern.row_indices());
        let x = &mut self.x;
        for j in 0..n {
            let pj = self.col_perm[j];
            for k in cp[pj]..cp[pj + 1] {
                x[self.row_perm_inv[ri[k]]] = self.values[k];
            }
            for p in self.u_ptr[j]..self.u_ptr[j + 1] {
                let k = self.u_idx[p];
                let ukj = x[k];
                x[k] = 0.0;
                self.u_val[p] = ukj;
                if ukj != 0.0 {
                    for q in self.l_ptr[k]..self.l_ptr[k + 1] {
                        x[self.l_idx[q]] -= self.l_val[q] * ukj;
                    }
                }
            }
            let pivot = x[j];
            x[j] = 0.0;
            let below = &self.l_idx[self.l_ptr[j]..self.l_ptr[j + 1]];
            let (mut largest, mut finite) = (0.0f64, true);
            for &r in below {
                let a = x[r].abs();
                finite &= a.is_finite();
                largest = largest.max(a);
            }
            if !(finite
                && pivot.is_finite()
                && pivot != 0.0
                && pivot.abs() >= PIVOT_THRESHOLD * largest)
            {
                for &r in below {
                    x[r] = 0.0;
                }
                return false;
            }
            self.u_diag[j] = pivot;
            for (&r, l) in below
                .iter()
                .zip(&mut self.l_val[self.l_ptr[j]..self.l_ptr[j + 1]])
            {
                *l = x[r] / pivot;
                x[r] = 0.0;
            }
        }
        true
    }

    /// Solve M x = rhs in place (`work`: scratch of length n).
    fn solve(&self, rhs: &mut [f64], work: &mut [f64]) {
        let n = self.pattern.n();
        for (y, &p) in work.iter_mut().zip(&self.row_perm) {
            *y = rhs[p];
        }
        for k in 0..n {
            let yk = work[k];
            if yk != 0.0 {
                for q in self.l_ptr[k]..self.l_ptr[k + 1] {
                    work[self.l_idx[q]] -= self.l_val[q] * yk;
                }
            }
        }
        for k in (0..n).rev() {
            work[k] /= self.u_diag[k];
            let yk = work[k];
            if yk != 0.0 {
                for p in self.u_ptr[k]..self.u_ptr[k + 1] {
                    work[self.u_idx[p]] -= self.u_val[p] * yk;
                }
            }
        }
        for (&y, &c) in work.iter().zip(&self.col_perm) {
            rhs[c] = y;
        }
    }
}

/// faer's view of a pattern (sorted, distinct, in range by construction).
fn symbolic(p: &SparsityPattern) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(p.n(), p.n(), p.col_ptr(), None, p.row_indices())
}

/// # Safety
/// `s` must be a solver made by [`StructuredLinearSolver::new`], not otherwise borrowed.
unsafe fn factor_mut<'a>(s: ffi::SUNLinearSolver) -> &'a mut Factor {
    // SAFETY: guaranteed by the caller.
    unsafe { &mut *((*s).content as *mut Factor) }
}

unsafe extern "C" fn ls_gettype(_s: ffi::SUNLinearSolver) -> ffi::SUNLinearSolver_Type {
    ffi::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

unsafe extern "C" fn ls_getid(_s: ffi::SUNLinearSolver) -> ffi::SUNLinearSolver_ID {
    ffi::SUNLinearSolver_ID_SUNLINEARSOLVER_CUSTOM
}

unsafe extern "C" fn ls_initialize(_s: ffi::SUNLinearSolver) -> ffi::SUNErrCode {
    0
}

/// Form M = beta^2 I + alpha beta A_v - alpha^2 A_q and factor it.
unsafe extern "C" fn ls_setup(s: ffi::SUNLinearSolver, a: ffi::SUNMatrix) -> c_int {
    // SAFETY: our solver and our block matrix (CVODE passes the matrix we attached).
    let (f, m) = unsafe { (factor_mut(s), block_mut(a)) };
    f.factored = false;
    let n = f.n;
    let (alpha, beta) = (m.alpha, m.beta);
    let same_storage = match (&f.lu, &m.pattern) {
        (Lu::Dense(_), None) => true,
        (Lu::Sparse(sp), Some(p)) => Arc::ptr_eq(&sp.pattern, p),
        _ => false,
    };
    if beta == 0.0 || m.n != n || !same_storage {
        f.last_flag = -1;
        return -1;
    }
    let (cv, cq) = (alpha * beta, -alpha * alpha);
    let ok = match &mut f.lu {
        Lu::Dense(d) => {
            for ((l, &q), &v) in d.lu.iter_mut().zip(&m.a_q).zip(&m.a_v) {
                *l = cq * q + cv * v;
            }
            for i in 0..n {
                d.lu[i * n + i] += beta * beta;
            }
            let mat = faer::mat::from_column_major_slice_mut::<f64, usize, usize>(&mut d.lu, n, n);
            compute::lu_in_place(
                mat,
                &mut d.perm,
                &mut d.perm_inv,
                Parallelism::None,
                PodStack::new(&mut d.stack),
                Default::default(),
            );
            (0..n).all(|i| {
                let u = d.lu[i * n + i];
                u != 0.0 && u.is_finite()
            })
        }
        Lu::Sparse(sp) => {
            for ((l, &q), &v) in sp.values.iter_mut().zip(&m.a_q).zip(&m.a_v) {
                *l = cq * q + cv * v;
            }
            for &k in &sp.diag {
                sp.values[k] += beta * beta;
            }
            sp.factor()
        }
    };
    if !ok {
        // Recoverable: CVODE retries with a smaller step.
        f.last_flag = ffi::SUNLS_LUFACT_FAIL as c_int;
        return f.last_flag;
    }
    f.alpha = alpha;
    f.beta = beta;
    f.factored = true;
    f.last_flag = 0;
    0
}

/// Solve (alpha J + beta I) x = b with the factors of the last setup.
unsafe extern "C" fn ls_solve(
    s: ffi::SUNLinearSolver,
    a: ffi::SUNMatrix,
    x: ffi::N_Vector,
    b: ffi::N_Vector,
    _tol: f64,
) -> c_int {
    // SAFETY: our solver, our block matrix, and two distinct length-2n serial vectors
    // (CVODE's correction and right-hand side).
    let (f, m) = unsafe { (factor_mut(s), block_mut(a)) };
    let n = f.n;
    if !f.factored || m.n != n || m.a_q.len() != f.lu.values_len(n) {
        f.last_flag = -1;
        return -1;
    }
    let (b, x) = unsafe { (view(b, 2 * n), view_mut(x, 2 * n)) };
    let (bq, bv) = b.split_at(n);
    let (alpha, beta) = (f.alpha, f.beta);
    // rhs = beta b_v - alpha A_q b_q. CVODE's Newton matrix I - gamma J has beta = 1:
    // multiplying and dividing by it are exact, so they are skipped.
    if beta == 1.0 {
        f.rhs.copy_from_slice(bv);
    } else {
        for (r, &v) in f.rhs.iter_mut().zip(bv) {
            *r = beta * v;
        }
    }
    match &m.pattern {
        None => {
            for (j, &bj) in bq.iter().enumerate() {
                let c = -alpha * bj;
                if c != 0.0 {
                    for (r, &aij) in f.rhs.iter_mut().zip(&m.a_q[j * n..(j + 1) * n]) {
                        *r += c * aij;
                    }
                }
            }
        }
        Some(p) => {
            let (cp, ri) = (p.col_ptr(), p.row_indices());
            for (j, &bj) in bq.iter().enumerate() {
                let c = -alpha * bj;
                if c != 0.0 {
                    let col = cp[j]..cp[j + 1];
                    for (&i, &aij) in ri[col.clone()].iter().zip(&m.a_q[col]) {
                        f.rhs[i] += c * aij;
                    }
                }
            }
        }
    }
    let xv_solved: &[f64] = match &f.lu {
        Lu::Dense(d) => {
            // P M = L U (faer: row i of P M is row perm[i] of M). For n of a few tens,
            // plain column-oriented substitutions beat the general blocked solve.
            let y = &mut f.work;
            for (yi, &pi) in y.iter_mut().zip(&d.perm) {
                *yi = f.rhs[pi];
            }
            for j in 0..n {
                let yj = y[j];
                if yj != 0.0 {
                    for (yi, &l) in y[j + 1..].iter_mut().zip(&d.lu[j * n + j + 1..(j + 1) * n]) {
                        *yi -= l * yj;
                    }
                }
            }
            for j in (0..n).rev() {
                y[j] /= d.lu[j * n + j];
                let yj = y[j];
                if yj != 0.0 {
                    for (yi, &u) in y[..j].iter_mut().zip(&d.lu[j * n..j * n + j]) {
                        *yi -= u * yj;
                    }
                }
            }
            &f.work
        }
        Lu::Sparse(sp) => {
            sp.solve(&mut f.rhs, &mut f.work);
            &f.rhs
        }
    };
    let (xq, xv) = x.split_at_mut(n);
    xv.copy_from_slice(xv_solved);
    if beta == 1.0 {
        for ((q, &b), &v) in xq.iter_mut().zip(bq).zip(xv.iter()) {
            *q = b - alpha * v;
        }
    } else {
        for ((q, &b), &v) in xq.iter_mut().zip(bq).zip(xv.iter()) {
            *q = (b - alpha * v) / beta;
        }
    }
    f.last_flag = 0;
    0
}

impl Lu {
    /// Number of stored values per block this factorisation expects.
    fn values_len(&self, n: usize) -> usize {
        match self {
            Lu::Dense(_) => n * n,
            Lu::Sparse(sp) => sp.pattern.nnz(),
        }
    }
}

unsafe extern "C" fn ls_lastflag(s: ffi::SUNLinearSolver) -> ffi::sunindextype {
    // SAFETY: our solver.
    unsafe { factor_mut(s).last_flag as ffi::sunindextype }
}

unsafe extern "C" fn ls_space(
    s: ffi::SUNLinearSolver,
    lrw: *mut c_long,
    liw: *mut c_long,
) -> ffi::SUNErrCode {
    // SAFETY: our solver; valid out-pointers.
    unsafe {
        let f = factor_mut(s);
        let n = f.n;
        let (r, i) = match &f.lu {
            Lu::Dense(_) => (n * n + 3 * n, 2 * n),
            Lu::Sparse(sp) => {
                let factors = sp.l_idx.len() + sp.u_idx.len();
                (sp.values.len() + factors + 3 * n, factors + 6 * n + 2)
            }
        };
        *lrw = r as c_long;
        *liw = i as c_long;
    }
    0
}

unsafe extern "C" fn ls_free(s: ffi::SUNLinearSolver) -> ffi::SUNErrCode {
    if s.is_null() {
        return 0;
    }
    // SAFETY: the content was made by `Box::into_raw` in `StructuredLinearSolver::new`.
    unsafe {
        if !(*s).content.is_null() {
            drop(Box::from_raw((*s).content as *mut Factor));
            (*s).content = ptr::null_mut();
        }
        ffi::SUNLinSolFreeEmpty(s);
    }
    0
}

/// The structured Newton solver: a block matrix and its reduced LU solver, owned
/// together and freed on drop (after the integrator that uses them).
pub(super) struct StructuredLinearSolver {
    matrix: ffi::SUNMatrix,
    solver: ffi::SUNLinearSolver,
}

impl StructuredLinearSolver {
    /// A solver for a system of 2n states, y = [q, v]: dense n x n blocks, or blocks
    /// over `pattern` (the union pattern of A_q and A_v; the diagonal is added) and a
    /// sparse LU.
    pub(super) fn new(
        ctx: &Context,
        n: usize,
        pattern: Option<&SparsityPattern>,
    ) -> Result<Self, SolverError> {
        if let Some(p) = pattern.filter(|p| p.n() != n) {
            return Err(SolverError::InvalidInput(format!(
                "a {0} x {0} sparsity pattern for {n} coordinates",
                p.n()
            )));
        }
        let pattern = pattern.map(|p| Arc::new(p.with_diagonal()));
        let lu = match &pattern {
            None => {
                let req = compute::lu_in_place_req::<usize, f64>(
                    n,
                    n,
                    Parallelism::None,
                    Default::default(),
                )
                .map_err(|_| SolverError::Allocation("LU workspace"))?;
                Lu::Dense(DenseLu {
                    lu: vec![0.0; n * n],
                    perm: vec![0; n],
                    perm_inv: vec![0; n],
                    stack: GlobalPodBuffer::try_new(req)
                        .map_err(|_| SolverError::Allocation("LU workspace"))?,
                })
            }
            Some(p) => Lu::Sparse(Box::new(SparseLu::new(p.clone())?)),
        };
        let factor = Factor {
            n,
            lu,
            rhs: vec![0.0; n],
            work: vec![0.0; n],
            alpha: 1.0,
            beta: 1.0,
            factored: false,
            last_flag: 0,
        };
        // SAFETY: valid context.
        let matrix = unsafe { new_block_matrix_raw(ctx.raw(), n, pattern) };
        if matrix.is_null() {
            return Err(SolverError::Allocation("block SUNMatrix"));
        }
        // SAFETY: valid context; on failure the matrix is freed here.
        let solver = unsafe { ffi::SUNLinSolNewEmpty(ctx.raw()) };
        if solver.is_null() {
            // SAFETY: we own `matrix`.
            unsafe { ffi::SUNMatDestroy(matrix) };
            return Err(SolverError::Allocation("structured SUNLinearSolver"));
        }
        // SAFETY: we fill in the ops table SUNLinSolNewEmpty allocated, and own the content.
        unsafe {
            let ops = (*solver).ops;
            (*ops).gettype = Some(ls_gettype);
            (*ops).getid = Some(ls_getid);
            (*ops).initialize = Some(ls_initialize);
            (*ops).setup = Some(ls_setup);
            (*ops).solve = Some(ls_solve);
            (*ops).lastflag = Some(ls_lastflag);
            (*ops).space = Some(ls_space);
            (*ops).free = Some(ls_free);
            (*solver).content = Box::into_raw(Box::new(factor)) as *mut c_void;
        }
        Ok(StructuredLinearSolver { matrix, solver })
    }

    /// Which storage this solver uses.
    pub(super) fn storage(&self) -> StructuredStorage {
        // SAFETY: our solver, not borrowed elsewhere during this call.
        match unsafe { &factor_mut(self.solver).lu } {
            Lu::Dense(_) => StructuredStorage::Dense,
            Lu::Sparse(_) => StructuredStorage::Sparse,
        }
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

impl Drop for StructuredLinearSolver {
    fn drop(&mut self) {
        // SAFETY: we own both; the integrator using them is freed first.
        unsafe {
            ffi::SUNLinSolFree(self.solver);
            ffi::SUNMatDestroy(self.matrix);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alloc_count::allocations;

    /// Solves (I - gamma J) x = b through the SUNDIALS ops, with the blocks stored dense
    /// or over `pattern`, and checks the residual against the explicit 2n x 2n matrix;
    /// then the same for c (I - gamma J) + I (beta = 1 + c, not CVODE's beta = 1).
    fn check_reduced_solve(n: usize, aq: &[f64], av: &[f64], pattern: Option<&SparsityPattern>) {
        check_reduced_solve_scaled(n, aq, av, pattern, None);
        check_reduced_solve_scaled(n, aq, av, pattern, Some(0.6));
    }

    fn check_reduced_solve_scaled(
        n: usize,
        aq: &[f64],
        av: &[f64],
        pattern: Option<&SparsityPattern>,
        rescale: Option<f64>,
    ) {
        let ctx = Context::new().unwrap();
        let ls = StructuredLinearSolver::new(&ctx, n, pattern).unwrap();
        let expected = if pattern.is_some() {
            StructuredStorage::Sparse
        } else {
            StructuredStorage::Dense
        };
        assert_eq!(ls.storage(), expected);
        let gamma = 0.37;
        let b: Vec<f64> = (0..2 * n)
            .map(|k| ((k * 7 + 3) % 11) as f64 - 5.0)
            .collect();
        let bv = super::super::sys::NVec::from_slice(&ctx, &b).unwrap();
        let xv = super::super::sys::NVec::from_slice(&ctx, &vec![0.0; 2 * n]).unwrap();
        // SAFETY: our matrix and solver, used as CVODE would.
        unsafe {
            let m = ls.matrix();
            assert_eq!(mat_zero(m), 0);
            {
                let (mut q, mut v) = block_mut(m).blocks_mut();
                for j in 0..n {
                    for i in 0..n {
                        let k = j * n + i;
                        if aq[k] != 0.0 || av[k] != 0.0 {
                            q.set(i, j, aq[k]);
                            v.set(i, j, av[k]);
                        }
                    }
                }
            }
            let saved = mat_clone(m);
            assert_eq!(mat_copy(m, saved), 0);
            assert_eq!(mat_copy(saved, m), 0);
            assert_eq!(mat_scaleaddi(-gamma, m), 0);
            if let Some(c) = rescale {
                assert_eq!(mat_scaleaddi(c, m), 0);
            }
            assert_eq!(ls_setup(ls.solver(), m), 0);
            assert_eq!(ls_solve(ls.solver(), m, xv.raw(), bv.raw(), 0.0), 0);
            mat_destroy(saved);
        }
        let x = xv.as_slice();
        // scale (I - gamma [[0, I], [aq, av]]) + shift I times x: (1, 0) as CVODE forms it,
        // (c, 1) after the rescale.
        let (scale, shift) = rescale.map_or((1.0, 0.0), |c| (c, 1.0));
        for r in 0..2 * n {
            let mut s = (scale + shift) * x[r];
            for col in 0..2 * n {
                let j = match (r < n, col < n) {
                    (true, true) => 0.0,
                    (true, false) => f64::from(u8::from(col - n == r)),
                    (false, true) => aq[(r - n) + n * col],
                    (false, false) => av[(r - n) + n * (col - n)],
                };
                s -= scale * gamma * j * x[col];
            }
            assert!((s - b[r]).abs() < 1e-11, "row {r}: {s} vs {}", b[r]);
        }
    }

    /// The pattern of the non-zeros of two column-major n x n blocks.
    fn pattern_of(n: usize, aq: &[f64], av: &[f64]) -> SparsityPattern {
        let nz = (0..n * n).filter(|&k| aq[k] != 0.0 || av[k] != 0.0);
        SparsityPattern::from_entries(n, nz.map(|k| (k % n, k / n))).unwrap()
    }

    #[test]
    fn reduced_solve_matches_the_full_newton_matrix() {
        let n = 3;
        let aq = [-4.0, 1.0, 0.5, 1.0, -3.0, 0.2, 0.0, 0.7, -5.0];
        let av = [-0.1, 0.05, 0.0, 0.02, -0.2, 0.1, 0.0, 0.03, -0.3];
        check_reduced_solve(n, &aq, &av, None);
        check_reduced_solve(n, &aq, &av, Some(&pattern_of(n, &aq, &av)));
    }

    /// A sparse, unsymmetric 12 x 12 case whose Newton matrix needs row pivoting (a zero
    /// diagonal in A_q cancels the identity), with a pattern missing part of the
    /// diagonal (the solver adds it).
    #[test]
    fn sparse_reduced_solve_matches_the_full_newton_matrix() {
        let (n, aq, av) = sparse_case();
        check_reduced_solve(n, &aq, &av, None);
        check_reduced_solve(n, &aq, &av, Some(&pattern_of(n, &aq, &av)));
    }

    /// The 12 x 12 blocks of the sparse test (column-major).
    fn sparse_case() -> (usize, Vec<f64>, Vec<f64>) {
        let n = 12;
        let gamma: f64 = 0.37;
        let mut aq = vec![0.0; n * n];
        let mut av = vec![0.0; n * n];
        for i in 0..n {
            let j = (i * 5 + 2) % n;
            aq[j * n + i] = 2.0 + i as f64;
            aq[((i + 1) % n) * n + i] = -1.5;
            av[((i + 3) % n) * n + i] = 0.25 * i as f64 - 1.0;
        }
        // Row 4: 1 - gamma^2 aq[4,4] = 0 on the diagonal.
        aq[4 * n + 4] = 1.0 / (gamma * gamma);
        (n, aq, av)
    }

    /// After the first setup, setups (matrix copy, scale-add, factorisation) and solves
    /// allocate nothing, dense or sparse, over a range of gamma in which the sparse
    /// pivots stay valid (a re-pivot may grow faer's storage, see the module docs).
    #[test]
    fn setups_and_solves_allocate_nothing() {
        let (n, aq, av) = sparse_case();
        let ctx = Context::new().unwrap();
        let b = super::super::sys::NVec::from_slice(&ctx, &vec![1.0; 2 * n]).unwrap();
        let x = super::super::sys::NVec::from_slice(&ctx, &vec![0.0; 2 * n]).unwrap();
        let pattern = pattern_of(n, &aq, &av);
        for p in [None, Some(&pattern)] {
            let ls = StructuredLinearSolver::new(&ctx, n, p).unwrap();
            // SAFETY: our matrix and solver, used as CVODE would.
            unsafe {
                let m = ls.matrix();
                {
                    let (mut q, mut v) = block_mut(m).blocks_mut();
                    for j in 0..n {
                        for i in 0..n {
                            if aq[j * n + i] != 0.0 || av[j * n + i] != 0.0 {
                                q.set(i, j, aq[j * n + i]);
                                v.set(i, j, av[j * n + i]);
                            }
                        }
                    }
                }
                let saved = mat_clone(m);
                assert_eq!(mat_copy(m, saved), 0);
                let setup_solve = |gamma: f64| {
                    assert_eq!(mat_copy(saved, m), 0);
                    assert_eq!(mat_scaleaddi(-gamma, m), 0);
                    assert_eq!(ls_setup(ls.solver(), m), 0);
                    assert_eq!(ls_solve(ls.solver(), m, x.raw(), b.raw(), 0.0), 0);
                };
                setup_solve(0.1);
                let before = allocations();
                for k in 1..50 {
                    setup_solve(0.1 * (1.0 + 0.01 * k as f64));
                }
                let allocated = allocations() - before;
                assert_eq!(allocated, 0, "sparse: {}", p.is_some());
                mat_destroy(saved);
            }
        }
    }

    #[test]
    fn patterns_merge_duplicates_add_the_diagonal_and_reject_bad_entries() {
        let p = SparsityPattern::from_entries(3, [(2, 0), (0, 0), (2, 0), (1, 2)]).unwrap();
        assert_eq!(p.col_ptr(), &[0, 2, 2, 3]);
        assert_eq!(p.row_indices(), &[0, 2, 1]);
        assert_eq!(p.position(1, 2), Some(2));
        assert_eq!(p.position(1, 1), None);
        let d = p.with_diagonal();
        assert_eq!(d.col_ptr(), &[0, 2, 3, 5]);
        assert_eq!(d.row_indices(), &[0, 2, 1, 1, 2]);
        assert!(SparsityPattern::from_entries(3, [(3, 0)]).is_err());
        let ctx = Context::new().unwrap();
        assert!(StructuredLinearSolver::new(&ctx, 4, Some(&p)).is_err());
    }
}
