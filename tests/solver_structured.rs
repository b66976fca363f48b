//! The structured Newton solver through the public CVODE layer: dense and sparse storage
//! give the dense solver's answer, the automatic choice follows the size, and bad
//! patterns are errors, not panics.

use gearc::solver::{
    BlockMut, CallbackError, CallbackKind, Cvode, CvodeOptions, NewtonSolver, OdeSystem,
    SolverError, SparsityPattern, StructuredStorage, Tolerance,
};

/// A chain of n unit masses between springs (stiffening: k (1 + d^2)), with damping on
/// each mass and a velocity coupling to the next one, driven at the first mass:
/// y = [x, v].
struct Chain {
    n: usize,
    /// Offer the second-order structure (else CVODE uses the dense 2n x 2n LU).
    structured: bool,
    /// The pattern to report (`None`: no pattern).
    pattern: Option<SparsityPattern>,
    /// Write one entry outside the pattern (a faulty system).
    stray_entry: bool,
}

const K: f64 = 400.0;
const C: f64 = 0.5;
const B: f64 = 0.2;

impl Chain {
    fn new(n: usize, structured: bool) -> Self {
        Chain {
            n,
            structured,
            pattern: Some(Self::pattern(n)),
            stray_entry: false,
        }
    }

    /// Tridiagonal in q, diagonal and superdiagonal in v.
    fn pattern(n: usize) -> SparsityPattern {
        let entries = (0..n)
            .flat_map(|i| [(i, i), (i, i.saturating_sub(1)), (i, (i + 1).min(n - 1))].into_iter());
        SparsityPattern::from_entries(n, entries).unwrap()
    }

    fn x(&self, y: &[f64], i: isize) -> f64 {
        if i < 0 || i as usize >= self.n {
            0.0
        } else {
            y[i as usize]
        }
    }

    /// Spring force on the right of the link with extension d, and its slope.
    fn spring(d: f64) -> (f64, f64) {
        (K * d * (1.0 + d * d), K * (1.0 + 3.0 * d * d))
    }
}

impl OdeSystem for Chain {
    fn size(&self) -> usize {
        2 * self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), CallbackError> {
        let n = self.n;
        for i in 0..n {
            let ii = i as isize;
            let (left, _) = Self::spring(self.x(y, ii) - self.x(y, ii - 1));
            let (right, _) = Self::spring(self.x(y, ii + 1) - self.x(y, ii));
            let v = y[n + i];
            let v_next = if i + 1 < n { y[n + i + 1] } else { 0.0 };
            let drive = if i == 0 { (20.0 * t).sin() } else { 0.0 };
            ydot[i] = v;
            ydot[n + i] = right - left - C * v + B * (v_next - v) + drive;
        }
        Ok(())
    }

    fn second_order(&self) -> Option<usize> {
        self.structured.then_some(self.n)
    }

    fn second_order_pattern(&self) -> Option<SparsityPattern> {
        self.pattern.clone()
    }

    fn second_order_jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        _fy: &[f64],
        a_q: &mut BlockMut<'_>,
        a_v: &mut BlockMut<'_>,
    ) -> Result<(), CallbackError> {
        let n = self.n;
        for i in 0..n {
            let ii = i as isize;
            let (_, kl) = Self::spring(self.x(y, ii) - self.x(y, ii - 1));
            let (_, kr) = Self::spring(self.x(y, ii + 1) - self.x(y, ii));
            a_q.add(i, i, -kl - kr);
            if i > 0 {
                a_q.add(i, i - 1, kl);
            }
            if i + 1 < n {
                a_q.add(i, i + 1, kr);
                a_v.add(i, i + 1, B);
            }
            a_v.add(i, i, -C - B);
        }
        if self.stray_entry {
            a_q.set(n - 1, 0, 1.0);
        }
        Ok(())
    }
}

fn opts(storage: StructuredStorage) -> CvodeOptions {
    CvodeOptions {
        rtol: 1e-8,
        atol: Tolerance::Scalar(1e-10),
        structured_storage: storage,
        ..CvodeOptions::default()
    }
}

/// Integrate to t = 1; the final state and the solver used.
fn run(system: Chain, storage: StructuredStorage) -> (Vec<f64>, NewtonSolver) {
    let y0 = vec![0.0; system.size()];
    let mut cv = Cvode::new(system, 0.0, &y0, &opts(storage)).unwrap();
    cv.step_to(1.0).unwrap();
    (cv.state().to_vec(), cv.newton_solver())
}

#[test]
fn dense_and_sparse_structured_storage_match_the_dense_solver() {
    for n in [8, 60] {
        let (reference, used) = run(Chain::new(n, false), StructuredStorage::Auto);
        assert_eq!(used, NewtonSolver::Dense);
        let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 1e-3, "the chain moves: {scale}");
        let auto = if n >= StructuredStorage::SPARSE_MIN_N {
            NewtonSolver::StructuredSparse
        } else {
            NewtonSolver::StructuredDense
        };
        for (storage, expected) in [
            (StructuredStorage::Dense, NewtonSolver::StructuredDense),
            (StructuredStorage::Sparse, NewtonSolver::StructuredSparse),
            (StructuredStorage::Auto, auto),
        ] {
            let (y, used) = run(Chain::new(n, true), storage);
            assert_eq!(used, expected, "n = {n}, {storage:?}");
            let err = y
                .iter()
                .zip(&reference)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err < 1e-5 * scale, "n = {n}, {storage:?}: error {err:e}");
        }
    }
}

#[test]
fn without_a_pattern_auto_is_dense_and_forced_sparse_is_an_error() {
    let system = |pattern| Chain {
        pattern,
        ..Chain::new(60, true)
    };
    let (_, used) = run(system(None), StructuredStorage::Auto);
    assert_eq!(used, NewtonSolver::StructuredDense);
    let y0 = vec![0.0; 120];
    let e = Cvode::new(system(None), 0.0, &y0, &opts(StructuredStorage::Sparse)).err();
    assert!(matches!(e, Some(SolverError::InvalidInput(_))), "{e:?}");
    let wrong_size = Some(Chain::pattern(59));
    let e = Cvode::new(
        system(wrong_size),
        0.0,
        &y0,
        &opts(StructuredStorage::Sparse),
    )
    .err();
    assert!(matches!(e, Some(SolverError::InvalidInput(_))), "{e:?}");
    let bad = SparsityPattern::from_entries(60, [(60, 0)]);
    assert!(matches!(bad, Err(SolverError::InvalidInput(_))));
}

#[test]
fn an_entry_outside_the_pattern_fails_the_run_without_unwinding() {
    let system = Chain {
        stray_entry: true,
        ..Chain::new(60, true)
    };
    let y0 = vec![0.0; 120];
    let mut cv = Cvode::new(system, 0.0, &y0, &opts(StructuredStorage::Sparse)).unwrap();
    let e = cv.step_to(1.0).unwrap_err();
    assert!(
        matches!(
            &e,
            SolverError::Panic {
                kind: CallbackKind::Jacobian,
                message,
                ..
            } if message.contains("not in the block's pattern")
        ),
        "{e}"
    );
}

/// Without the second-order structure the storage option is ignored (dense 2n x 2n LU).
#[test]
fn structured_storage_is_ignored_without_second_order_structure() {
    let (_, used) = run(Chain::new(60, false), StructuredStorage::Sparse);
    assert_eq!(used, NewtonSolver::Dense);
}
