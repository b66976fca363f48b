//! Floquet stability of the linearised periodic system y' = A(t) y over one period of
//! the mesh stiffness, A(t) = df/dy at the static equilibrium with the stiffness tables
//! as they are (not their mean).
//!
//! The monodromy matrix Phi(T) is the product of fourth-order Magnus propagators
//! exp(Omega_k) (two Gauss points per step, Blanes et al. 2009) over steps that never
//! straddle a table jump, so jumps are exact; a step over which A does not change is
//! exact at any length. Magnus is exact for constant A whatever its frequencies, which
//! a gear train's 10 kHz modes over a 100 ms mesh period need; the step count is
//! doubled until the exponents stop changing. A shape without stiffness at every instant
//! (a rigid rotation of the train: an exact symmetry) has multiplier exactly 1; its
//! subspace is taken out of the spectrum at the start of the period before the verdict
//! and reported as rigid. Taking it out matters: along the quasi-static orbit the shape
//! turns with the displaced bodies, and the small coupling this leaves in Phi would
//! otherwise split the rigid Jordan block into a spurious pair 1 +- sqrt(eps T).

use super::linearise::{force_jacobian_blocks, LinearSystem};
use super::modes::{eigenvalues, undamped};
use super::period::Period;
use crate::compile::CompiledModel;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Step counts per period tried, each double the last, before giving up refining.
const MAX_REFINEMENTS: usize = 6;
/// Steps per period of the first pass.
const INITIAL_STEPS: usize = 256;
/// Converged when the sorted exponents change by less than this times 1/T, absolute,
/// between two passes (a multiplier modulus to ~1e-7).
const CONVERGENCE: f64 = 1e-7;
/// Singular value of M^-1/2 K M^-1/2, relative to its largest, at or below which a
/// direction counts as free of stiffness: rounding level of a static state found by
/// Newton, so a slightly negative stiffness (a growing rigid rotation) is analysed, not
/// taken out.
const RIGID_NULL: f64 = 1e-9;

/// The result of a Floquet analysis.
#[derive(Clone, Debug)]
pub struct Floquet {
    /// The period used.
    pub period: Period,
    /// The multipliers [re, im], largest modulus first; those of the rigid modes last
    /// (exactly 1 for a rotation, exp(-gamma T) for its rate under damping gamma).
    pub multipliers: Vec<[f64; 2]>,
    /// How many of them belong to rigid modes (2 per rigid shape: its angle and rate).
    pub rigid: usize,
    /// ln |mu| / T of every non-rigid multiplier, 1/s, largest first.
    pub exponents: Vec<f64>,
    /// The largest non-rigid exponent, 1/s.
    pub max_exponent_per_s: f64,
    /// With rigid modes: the largest exponent of the whole monodromy matrix, before they
    /// are taken out, 1/s. Along the quasi-static orbit the rigid Jordan block is split
    /// into a pair 1 +- sqrt(eps T); this is the size of that error, not used in the
    /// verdict.
    pub undeflated_max_exponent_per_s: Option<f64>,
    /// Exponents within this of 0 are neutral (numerical resolution), 1/s.
    pub tolerance_per_s: f64,
    /// Shape of the fastest-growing solution: sqrt(m_i) |q_i| per coordinate, largest 1.
    pub growth_shape: Vec<f64>,
    /// Dominant frequency of the fastest-growing solution, Hz: the frequency consistent
    /// with its multiplier's angle nearest to the natural frequency its shape matches.
    pub dominant_frequency_hz: f64,
    /// Magnus steps per period of the accepted pass.
    pub steps: usize,
}

impl Floquet {
    /// "stable", "neutral" (some exponent within the tolerance of 0, none above) or
    /// "unstable".
    pub fn verdict(&self) -> &'static str {
        if self.max_exponent_per_s > self.tolerance_per_s {
            "unstable"
        } else if self.max_exponent_per_s >= -self.tolerance_per_s {
            "neutral"
        } else {
            "stable"
        }
    }

    /// Whether no solution grows (beyond the tolerance).
    pub fn stable(&self) -> bool {
        self.max_exponent_per_s <= self.tolerance_per_s
    }
}

/// A(t) of the system linearised about its quasi-static orbit: at each instant, the
/// static equilibrium under that instant's stiffness (Newton from the mean-stiffness
/// equilibrium). Linearising about the mean-stiffness state instead would unbalance
/// the mesh preloads whenever k(t) differs from its mean, and their geometric
/// stiffness would then turn a neutral rigid rotation into a spurious instability.
struct StateMatrix<'a> {
    model: &'a CompiledModel,
    lin: &'a LinearSystem,
    ev: crate::compile::Evaluator,
    forces: Vec<f64>,
    /// The last quasi-static state, the next Newton start.
    last: Vec<f64>,
}

/// Newton iterations for the quasi-static state at one instant.
const QUASI_STATIC_ITERATIONS: usize = 8;

impl StateMatrix<'_> {
    fn at(&mut self, t: f64) -> DMatrix<f64> {
        let (k, d) = self.blocks(t);
        self.lin.state_matrix(&k, &d)
    }

    /// The quasi-static state at t: Newton on Q(t, q) = 0 with least-norm steps (the
    /// zero-stiffness directions are left as they are at the mean equilibrium).
    fn quasi_static(&mut self, t: f64) -> Vec<f64> {
        let (model, lin) = (self.model, self.lin);
        let n = model.n;
        let mut y = self.last.clone();
        let modes = &lin.contact_modes;
        for _ in 0..QUASI_STATIC_ITERATIONS {
            model.forces(&mut self.ev, t, &y, modes, false, &mut self.forces);
            let (k, _) = force_jacobian_blocks(model, &mut self.ev, t, &y, modes, false);
            let d: Vec<f64> = (0..n)
                .map(|i| k[(i, i)].abs().sqrt())
                .map(|v| if v > 0.0 { 1.0 / v } else { 1.0 })
                .collect();
            let ks = DMatrix::from_fn(n, n, |i, j| k[(i, j)] * d[i] * d[j]);
            let qs = nalgebra::DVector::from_fn(n, |i, _| self.forces[i] * d[i]);
            let svd = ks.svd(true, true);
            let cut = 1e-9 * svd.singular_values.max();
            let Ok(z) = svd.solve(&qs, cut) else { break };
            let mut step = 0.0_f64;
            for i in 0..n {
                y[i] += z[i] * d[i];
                step = step.max((z[i] * d[i]).abs());
            }
            if step <= 1e-15 * y[..n].iter().fold(1e-12_f64, |a, v| a.max(v.abs())) {
                break;
            }
        }
        self.last.clone_from(&y);
        y
    }

    fn blocks(&mut self, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let y = self.quasi_static(t);
        let lin = self.lin;
        force_jacobian_blocks(self.model, &mut self.ev, t, &y, &lin.contact_modes, false)
    }
}

/// Phi(t0 + T, t0) with `steps` Magnus steps per period, never straddling a breakpoint
/// (`breakpoints` in [0, T), repeated with period T).
fn monodromy(
    a: &mut StateMatrix<'_>,
    t0: f64,
    period: f64,
    breakpoints: &[f64],
    steps: usize,
) -> DMatrix<f64> {
    let dim = 2 * a.lin.n();
    let mut phi = DMatrix::<f64>::identity(dim, dim);
    let mut edges = vec![t0];
    let mut inner: Vec<f64> = breakpoints
        .iter()
        .flat_map(|&b| [b, b + period])
        .filter(|&b| b > t0 && b < t0 + period)
        .collect();
    inner.sort_by(f64::total_cmp);
    edges.extend(inner);
    edges.push(t0 + period);
    let h_target = period / steps as f64;
    let c = 3f64.sqrt() / 6.0;
    for w in edges.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        let m = ((t1 - t0) / h_target).ceil().max(1.0) as usize;
        let h = (t1 - t0) / m as f64;
        for s in 0..m {
            let mid = t0 + (s as f64 + 0.5) * h;
            let a1 = a.at(mid - c * h);
            let a2 = a.at(mid + c * h);
            if a1 == a2 && s == 0 {
                // Constant over the whole segment: one exact exponential.
                phi = (a1 * (t1 - t0)).exp() * phi;
                break;
            }
            let comm = &a2 * &a1 - &a1 * &a2;
            let omega = (&a1 + &a2) * (0.5 * h) + comm * (3f64.sqrt() * h * h / 12.0);
            phi = omega.exp() * phi;
        }
    }
    phi
}

/// The start of the monodromy: the middle of the longest interval between table jumps,
/// so the rigid shapes taken there are those of one side of no jump.
fn start_time(period: f64, breakpoints: &[f64]) -> f64 {
    let mut b: Vec<f64> = breakpoints.iter().map(|t| t.rem_euclid(period)).collect();
    if b.is_empty() {
        return 0.0;
    }
    b.sort_by(f64::total_cmp);
    b.push(b[0] + period);
    let (mut best, mut at) = (-1.0, 0.0);
    for w in b.windows(2) {
        if w[1] - w[0] > best {
            best = w[1] - w[0];
            at = 0.5 * (w[0] + w[1]);
        }
    }
    at
}

/// The rigid modes of a periodic system: shapes r with no stiffness at every sampled
/// instant of its quasi-static orbit (a rotation the whole train may make freely).
struct Rigid {
    /// Orthonormal basis (columns) of the deflated state-space subspace: [r; 0] and
    /// [d; r] for every shape (a rate with the steady deflection d it causes).
    basis: DMatrix<f64>,
    /// The multipliers of the deflated subspace, from the symmetry: 1 per shape (a
    /// constant rotation) and the eigenvalues of exp(-Gamma T) for the rates, decaying
    /// under the damping that acts on the rigid motion, Gamma = (R^T M R)^-1 R^T D R.
    multipliers: Vec<[f64; 2]>,
}

/// Finds the rigid shapes at `t0`: the null space of M^-1/2 K(t0) M^-1/2 at the
/// quasi-static state (singular values at rounding level), kept only when the same
/// number of such directions exists at 8 instants over the period. Along the
/// quasi-static orbit the shape turns with the state (a rotation moves with the
/// displaced bodies), so one fixed shape is not rigid at every instant; the symmetry
/// that makes it rigid is exact, and its subspace is deflated at `t0` as invariant.
fn rigid_subspace(a: &mut StateMatrix<'_>, t0: f64, period: f64) -> Option<Rigid> {
    let lin = a.lin;
    let n = lin.n();
    let inv_sqrt: Vec<f64> = (0..n).map(|i| 1.0 / lin.mass[(i, i)].sqrt()).collect();
    let mut shapes: Option<DMatrix<f64>> = None;
    let mut damping = DMatrix::zeros(n, n);
    let mut stiffness = DMatrix::zeros(n, n);
    for k in 0..8 {
        let t = t0 + period * k as f64 / 8.0;
        let (kq, d) = a.blocks(t);
        let ks = DMatrix::from_fn(n, n, |i, j| kq[(i, j)] * inv_sqrt[i] * inv_sqrt[j]);
        let svd = ks.svd(false, true);
        let top = svd.singular_values.max();
        let v_t = svd.v_t.as_ref()?;
        let null: Vec<usize> = (0..n)
            .filter(|&i| svd.singular_values[i] <= RIGID_NULL * top)
            .collect();
        if k == 0 {
            if null.is_empty() {
                return None;
            }
            // r = M^-1/2 u for the orthonormal null vectors u of the scaled matrix.
            shapes = Some(DMatrix::from_fn(n, null.len(), |i, j| {
                v_t[(null[j], i)] * inv_sqrt[i]
            }));
            damping = d;
            stiffness = kq;
        } else if Some(null.len()) != shapes.as_ref().map(|s| s.ncols()) {
            return None;
        }
    }
    let r = shapes?;
    let nr = r.ncols();
    // The rates' decay under the damping acting on the rigid motion,
    // Gamma = (R^T M R)^-1 R^T D R (D = C + G; the skew part does no work, R^T G R = 0
    // for one shape).
    let rmr = r.transpose() * &lin.mass * &r;
    let gamma = rmr.try_inverse()? * (r.transpose() * &damping * &r);
    // A rigid rate is not free of elastic motion: Coriolis and damping forces D r of a
    // steady rate deflect the train by d, K d = -(D r - M r Gamma). The invariant
    // subspace is spanned by [r; 0] and [d; r], not [0; r]: leaving out d would leave
    // the steady deflection in the spectrum as a spurious multiplier.
    let rhs = -(&damping * &r - &lin.mass * &r * &gamma);
    // Least-norm solution in mass-scaled coordinates, so metres and radians compare.
    let scaled = DMatrix::from_fn(n, n, |i, j| stiffness[(i, j)] * inv_sqrt[i] * inv_sqrt[j]);
    let svd = scaled.svd(true, true);
    let cut = RIGID_NULL * svd.singular_values.max();
    let scaled_rhs = DMatrix::from_fn(n, nr, |i, j| rhs[(i, j)] * inv_sqrt[i]);
    let z = svd.solve(&scaled_rhs, cut).ok()?;
    let deflection = DMatrix::from_fn(n, nr, |i, j| z[(i, j)] * inv_sqrt[i]);
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for j in 0..nr {
        let mut q = vec![0.0; 2 * n];
        q[..n].copy_from_slice(r.column(j).as_slice());
        cols.push(q);
        let mut v = vec![0.0; 2 * n];
        v[..n].copy_from_slice(deflection.column(j).as_slice());
        v[n..].copy_from_slice(r.column(j).as_slice());
        cols.push(v);
    }
    let mut multipliers = vec![[1.0, 0.0]; nr];
    multipliers.extend(eigenvalues(&(gamma * (-period)).exp()));
    let m = DMatrix::from_fn(2 * n, cols.len(), |i, j| cols[j][i]);
    Some(Rigid {
        basis: m.qr().q(),
        multipliers,
    })
}

/// The spectrum of `phi` without the multipliers of the rigid subspace (orthonormal
/// columns of `rigid`), or all of it without one. The rigid multipliers are those of
/// `phi` nearest the eigenvalues of its compression onto the subspace (the quasi-static
/// orbit leaves the subspace only nearly invariant, so this names them; the rest stay
/// exact eigenvalues of `phi`, never those of a projection, which would mix a trace of
/// the rigid pair into them).
fn deflated_multipliers(phi: &DMatrix<f64>, rigid: Option<&DMatrix<f64>>) -> Vec<[f64; 2]> {
    let mut all = eigenvalues(phi);
    let Some(r) = rigid else {
        return all;
    };
    for z in eigenvalues(&(r.transpose() * phi * r)) {
        let nearest = all
            .iter()
            .enumerate()
            .min_by(|(_, a), (_, b)| {
                let d = |w: &[f64; 2]| (w[0] - z[0]).hypot(w[1] - z[1]);
                d(a).total_cmp(&d(b))
            })
            .map(|(i, _)| i);
        if let Some(i) = nearest {
            all.swap_remove(i);
        }
    }
    all
}

fn sorted_exponents(mults: &[[f64; 2]], period: f64) -> Vec<f64> {
    let mut e: Vec<f64> = mults
        .iter()
        .map(|z| z[0].hypot(z[1]).ln() / period)
        .collect();
    e.sort_by(|a, b| b.total_cmp(a));
    e
}

/// Floquet analysis of a linearised model over `period`, with the table jump times
/// `breakpoints` in (0, T).
pub fn floquet(
    model: &CompiledModel,
    lin: &LinearSystem,
    period: &Period,
    breakpoints: &[f64],
) -> Result<Floquet, String> {
    let t = period.seconds;
    let mut a = StateMatrix {
        model,
        lin,
        ev: model.evaluator(),
        forces: vec![0.0; model.n + model.aux],
        last: lin.equilibrium.clone(),
    };
    let t0 = start_time(t, breakpoints);
    let rigid = rigid_subspace(&mut a, t0, t);
    let basis = rigid.as_ref().map(|r| &r.basis);
    let mut steps = INITIAL_STEPS;
    let mut phi = monodromy(&mut a, t0, t, breakpoints, steps);
    let mut mults = deflated_multipliers(&phi, basis);
    let mut change = f64::INFINITY;
    for _ in 0..MAX_REFINEMENTS {
        steps *= 2;
        let finer = monodromy(&mut a, t0, t, breakpoints, steps);
        let finer_mults = deflated_multipliers(&finer, basis);
        change = sorted_exponents(&mults, t)
            .iter()
            .zip(sorted_exponents(&finer_mults, t))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        phi = finer;
        mults = finer_mults;
        if change * t <= CONVERGENCE {
            break;
        }
    }
    if !phi.iter().all(|v| v.is_finite()) {
        return Err("the monodromy matrix is not finite".into());
    }
    mults.sort_by(|x, y| y[0].hypot(y[1]).total_cmp(&x[0].hypot(x[1])));
    let exponents = sorted_exponents(&mults, t);
    let max_exponent_per_s = exponents.first().copied().unwrap_or(f64::NEG_INFINITY);
    let undeflated_max_exponent_per_s = rigid
        .as_ref()
        .and_then(|_| sorted_exponents(&eigenvalues(&phi), t).first().copied());
    let rigid_multipliers = rigid.map_or_else(Vec::new, |r| r.multipliers);
    let n_rigid = rigid_multipliers.len();
    let (growth_shape, dominant_frequency_hz) = fastest_growing(&phi, &mults, lin, t);
    let mut multipliers = mults;
    multipliers.extend(rigid_multipliers);
    Ok(Floquet {
        period: period.clone(),
        multipliers,
        rigid: n_rigid,
        exponents,
        max_exponent_per_s,
        undeflated_max_exponent_per_s,
        tolerance_per_s: (10.0 * change).max(CONVERGENCE / t),
        growth_shape,
        dominant_frequency_hz,
        steps,
    })
}

/// The coordinate magnitudes of the eigenvector of the largest multiplier, and the
/// solution's dominant frequency (see [`Floquet::dominant_frequency_hz`]).
fn fastest_growing(
    phi: &DMatrix<f64>,
    mults: &[[f64; 2]],
    lin: &LinearSystem,
    t: f64,
) -> (Vec<f64>, f64) {
    let n = lin.n();
    let Some(&[re, im]) = mults.first() else {
        return (vec![0.0; n], 0.0);
    };
    let weights: Vec<f64> = (0..n).map(|i| lin.mass[(i, i)].sqrt()).collect();
    let shape = eigenvector_magnitudes(phi, re, im, &weights);
    let (values, shapes) = undamped(lin);
    // The undamped mode whose shape (mass-normalised, so sqrt(m) phi has unit norm)
    // best matches the weighted magnitudes.
    let mut best = (0.0, 0.0);
    let norm: f64 = shape.iter().map(|s| s * s).sum::<f64>().sqrt();
    for (i, &v) in values.iter().enumerate() {
        let dot: f64 = (0..n)
            .map(|r| weights[r] * shapes[(r, i)].abs() * shape[r])
            .sum();
        let mac = dot / norm.max(f64::MIN_POSITIVE);
        if mac > best.0 {
            best = (mac, v.max(0.0).sqrt() / (2.0 * PI));
        }
    }
    let base = im.atan2(re).abs() / (2.0 * PI) / t;
    let f_mode = best.1;
    let k = ((f_mode - base) * t).round();
    let candidates = [
        base + k / t,
        (1.0 / t) * (k + 1.0) - base,
        (1.0 / t) * k - base,
    ];
    let f = candidates
        .iter()
        .copied()
        .filter(|f| *f >= 0.0)
        .min_by(|a, b| (a - f_mode).abs().total_cmp(&(b - f_mode).abs()))
        .unwrap_or(base);
    (shape, f)
}

/// sqrt(m_i) |v_i| (kinetic-energy weighted, so metres and radians compare) for the
/// coordinate entries of an eigenvector of `phi` for eigenvalue re + i im, by inverse
/// iteration in complex arithmetic; largest 1.
fn eigenvector_magnitudes(phi: &DMatrix<f64>, re: f64, im: f64, weights: &[f64]) -> Vec<f64> {
    let n = weights.len();
    use nalgebra::Complex;
    let dim = phi.nrows();
    let shift = Complex::new(re, im) * (1.0 + 1e-10) + Complex::new(1e-14, 0.0);
    let a = DMatrix::from_fn(dim, dim, |i, j| {
        Complex::new(phi[(i, j)], 0.0)
            - if i == j {
                shift
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let lu = a.lu();
    let mut x = nalgebra::DVector::from_element(dim, Complex::new(1.0, 0.0));
    for _ in 0..3 {
        if let Some(y) = lu.solve(&x) {
            let norm = y.norm();
            if norm > 0.0 && norm.is_finite() {
                x = y / Complex::new(norm, 0.0);
            }
        }
    }
    let mags: Vec<f64> = (0..n).map(|i| weights[i] * x[i].norm()).collect();
    let top = mags.iter().fold(0.0_f64, |a, v| a.max(*v));
    mags.iter()
        .map(|m| if top > 0.0 { m / top } else { 0.0 })
        .collect()
}
