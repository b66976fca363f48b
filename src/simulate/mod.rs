//! The simulation driver: initial state, integration with CVODE across the stiffness
//! tables' breakpoints (stop times) and the clearance contacts (roots), and sampling of
//! the outputs.
//!
//! Discontinuities are never stepped over. At each table breakpoint the integration
//! stops exactly there and CVODE is re-initialised, so BDF history from one tooth-pair
//! regime is not used in the next. Each contact change is located by root finding; the
//! contact mode is latched (the right-hand side stays smooth between events) and CVODE
//! is re-initialised at the event.
//!
//! Chattering guard: when one bearing changes contact more than
//! [`SimOptions::chatter_events`] times within [`SimOptions::chatter_window`] seconds,
//! its latched mode is released (the switch is then decided by the sign of rho - clearance
//! at every evaluation, without events) until the next table breakpoint, where it is
//! latched again. Each release is counted in [`RunStats::chatter_releases`].

pub mod equilibrium;
pub mod runaway;

use crate::compile::{CompiledModel, Evaluator};
use crate::solver::{
    BlockMut, CallbackError, Cvode, DenseMut, NewtonSolver, OdeSystem, SolverError, SolverOptions,
    SparsityPattern, Stats, StepKind, StructuredStorage, Tolerance,
};
use crate::symbolic::MODE_DIRECT;
use serde::Serialize;
use std::collections::VecDeque;
use std::time::Instant;

/// How the initial state is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Init {
    /// Static equilibrium under the applied loads with mean mesh stiffness (least-norm
    /// where the model has zero-stiffness modes), at rest in the rotating frames.
    Equilibrium,
    /// Every coordinate and velocity zero.
    Zero,
}

/// How CVODE solves its Newton systems.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum LinearSolver {
    /// Dense LU of the 2n x 2n matrix I - gamma J.
    Dense,
    /// The second-order structure: LU of the n x n matrix I - gamma A_v - gamma^2 A_q
    /// (needs the analytic Jacobian and no auxiliary states, else falls back to dense),
    /// stored dense or sparse by the model's size and Jacobian density
    /// ([`StructuredStorage::prefers_sparse`]).
    Structured,
    /// [`LinearSolver::Structured`] with dense blocks and dense LU, whatever the size.
    StructuredDense,
    /// [`LinearSolver::Structured`] with sparse blocks (the Jacobian's pattern) and
    /// sparse LU, whatever the size.
    StructuredSparse,
}

impl LinearSolver {
    /// The structured solver's storage, or `None` for the plain dense solver.
    fn structured_storage(self) -> Option<StructuredStorage> {
        match self {
            LinearSolver::Dense => None,
            LinearSolver::Structured => Some(StructuredStorage::Auto),
            LinearSolver::StructuredDense => Some(StructuredStorage::Dense),
            LinearSolver::StructuredSparse => Some(StructuredStorage::Sparse),
        }
    }
}

/// What the integrator does at a stop time (a table jump). The run always stops exactly
/// at the jump; the options differ in what the integrator keeps of its past.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum JumpRestart {
    /// Re-initialise and let the integrator estimate its first step (order 1, a small
    /// step): forgets everything, the reference.
    Cold,
    /// Re-initialise (order 1) but start with the step size the integrator was about
    /// to take before the stop, so it does not climb back from a tiny step.
    KeepStep,
    /// Do not re-initialise: keep the step, order and history across the jump and let
    /// the error test shrink the step where the jump needs it.
    KeepHistory,
}

/// gearc's default relative tolerance: [`SimOptions::default`], and so `gearc simulate`
/// (when the model's `simulation` block gives none), `gearc sweep` and `gearc regress`.
/// Chosen by the work-precision study (BENCHMARKS.md, "Work-precision"): the cheapest
/// setting that keeps every indicator within 0.1 % of a rtol 1e-10 reference in every
/// case measured.
pub const DEFAULT_RTOL: f64 = 1e-4;

/// gearc's default absolute tolerance (m, rad and their rates), 1e-3 of
/// [`DEFAULT_RTOL`] as in the work-precision study; used wherever [`DEFAULT_RTOL`] is.
pub const DEFAULT_ATOL: f64 = 1e-7;

/// Settings of one run.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// End time, s.
    pub t_end: f64,
    /// Output sample rate, Hz.
    pub rate: f64,
    /// Relative tolerance ([`DEFAULT_RTOL`] by default).
    pub rtol: f64,
    /// Absolute tolerance (displacements in m, rotations in rad, and their rates;
    /// [`DEFAULT_ATOL`] by default).
    pub atol: f64,
    /// Initial state.
    pub init: Init,
    /// Use the symbolic Jacobian (else CVODE's finite differences).
    pub analytic_jacobian: bool,
    /// Largest step, s (None: unbounded).
    pub max_step: Option<f64>,
    /// Most CVODE steps between two output samples before the run is abandoned with
    /// CV_TOO_MUCH_WORK (the thesis model needs about 40): a guard against models whose
    /// time scales make the run hopeless (an absurd stiffness), which would otherwise
    /// appear to hang.
    pub max_steps_per_sample: i64,
    /// Chattering guard: events per window that release a bearing's latch.
    pub chatter_events: usize,
    /// Chattering guard: the window, s.
    pub chatter_window: f64,
    /// The Newton linear solver.
    pub linear_solver: LinearSolver,
    /// How the equations are evaluated: used where the model is compiled for the run
    /// ([`crate::pipeline::run`]); a model compiled by the caller keeps its own.
    pub backend: crate::compile::Backend,
    /// Stop a run whose response grows without bound ([`runaway`]); off only when the
    /// user asks to run on (`--allow-growth`).
    pub runaway_guard: bool,
    /// What the integrator keeps across a table jump.
    pub jump_restart: JumpRestart,
    /// A flag another thread sets to stop the run between two solver steps (Ctrl-C in
    /// an embedding such as the Python package); the run then ends with
    /// [`SimError::Interrupted`] and the output up to there.
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            t_end: 3.0,
            rate: 10_000.0,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            init: Init::Equilibrium,
            analytic_jacobian: true,
            max_step: None,
            max_steps_per_sample: 200_000,
            chatter_events: 20,
            chatter_window: 1e-5,
            linear_solver: LinearSolver::Structured,
            backend: crate::compile::Backend::Native,
            runaway_guard: true,
            jump_restart: JumpRestart::Cold,
            interrupt: None,
        }
    }
}

/// Counters of one run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunStats {
    /// CVODE's counters, summed over re-initialisations.
    pub solver: Stats,
    /// Contact events located by root finding.
    pub contact_events: usize,
    /// Table breakpoints used as stop times.
    pub stop_times: usize,
    /// Times the chattering guard released a latch.
    pub chatter_releases: usize,
    /// Wall time of the integration, s.
    pub wall_time: f64,
    /// The integrator and Newton linear solver that ran (`CVODE, structured sparse`, ...).
    pub method: &'static str,
}

/// The sampled outputs of one run, and how it went.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// One column per output, same order as the model's outputs.
    pub columns: Vec<Vec<f64>>,
    /// Output names and units.
    pub outputs: Vec<(String, String)>,
    /// Counters.
    pub stats: RunStats,
    /// The initial state used.
    pub initial_state: Vec<f64>,
    /// Set when the integration failed: the columns hold the output up to that time.
    pub error: Option<SimError>,
}

/// Why a run stopped early.
#[derive(Clone, Debug, thiserror::Error)]
pub enum SimError {
    /// The integrator failed.
    #[error("the integration failed at t = {t:.6} s: {source}")]
    Solver {
        /// Time reached.
        t: f64,
        /// CVODE's error.
        source: SolverError,
    },
    /// The initial state could not be found.
    #[error("no initial state: {0}")]
    Init(String),
    /// Bad settings.
    #[error("{0}")]
    Options(String),
    /// The response grew without bound (the runaway guard stopped the run).
    #[error("{0}")]
    Runaway(runaway::Runaway),
    /// [`SimOptions::interrupt`] was set.
    #[error("interrupted at t = {t:.6} s")]
    Interrupted {
        /// Time reached.
        t: f64,
    },
}

/// The model as CVODE sees it: the compiled tapes plus the latched contact modes.
struct System<'a> {
    model: &'a CompiledModel,
    ev: Evaluator,
    modes: Vec<u8>,
    analytic: bool,
    /// The union pattern of A_q and A_v when the structured solver applies (analytic
    /// Jacobian, no auxiliary states, not forced dense), else `None`.
    pattern: Option<SparsityPattern>,
}

/// The union pattern of A_q and A_v: every structural (force i, state j < 2n) entry of
/// the compiled Jacobian, with q- and v-columns folded onto one n x n pattern.
fn second_order_pattern(model: &CompiledModel) -> Result<SparsityPattern, SolverError> {
    let n = model.n;
    let entries = model
        .force_jacobian_pattern()
        .iter()
        .filter(|&&(_, j)| j < 2 * n)
        .map(|&(i, j)| (i, j % n));
    SparsityPattern::from_entries(n, entries)
}

impl OdeSystem for System<'_> {
    fn size(&self) -> usize {
        self.model.state_len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), CallbackError> {
        self.model.rhs(&mut self.ev, t, y, &self.modes, false, ydot);
        Ok(())
    }

    fn has_jacobian(&self) -> bool {
        self.analytic
    }

    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        _fy: &[f64],
        jac: &mut DenseMut<'_>,
    ) -> Result<(), CallbackError> {
        self.model
            .jacobian(&mut self.ev, t, y, &self.modes, false, |r, c, v| {
                jac.set(r, c, v)
            });
        Ok(())
    }

    fn second_order(&self) -> Option<usize> {
        self.pattern.is_some().then_some(self.model.n)
    }

    fn second_order_pattern(&self) -> Option<SparsityPattern> {
        self.pattern.clone()
    }

    fn second_order_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        _fy: &[f64],
        a_q: &mut BlockMut<'_>,
        a_v: &mut BlockMut<'_>,
    ) -> Result<(), CallbackError> {
        let n = self.model.n;
        self.model
            .jacobian(&mut self.ev, t, y, &self.modes, false, |r, c, v| {
                if r >= n {
                    if c < n {
                        a_q.set(r - n, c, v)
                    } else {
                        a_v.set(r - n, c - n, v)
                    }
                }
            });
        Ok(())
    }

    fn num_roots(&self) -> usize {
        self.model.num_switches()
    }

    fn roots(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), CallbackError> {
        self.model.roots(&mut self.ev, t, y, g);
        Ok(())
    }
}

fn add_stats(acc: &mut Stats, s: &Stats) {
    acc.steps += s.steps;
    acc.rhs_evals += s.rhs_evals;
    acc.jac_evals += s.jac_evals;
    acc.lin_setups += s.lin_setups;
    acc.err_test_fails += s.err_test_fails;
    acc.nonlin_conv_fails += s.nonlin_conv_fails;
    acc.root_evals += s.root_evals;
    acc.last_step = s.last_step;
    acc.current_time = s.current_time;
}

/// The contact modes consistent with a state: 1 where rho > clearance.
pub fn modes_at(model: &CompiledModel, t: f64, y: &[f64]) -> Vec<u8> {
    let mut ev = model.evaluator();
    let mut g = vec![0.0; model.num_switches()];
    model.roots(&mut ev, t, y, &mut g);
    g.iter().map(|&v| u8::from(v > 0.0)).collect()
}

/// Runs one simulation. `breakpoints` are the table jump times in (0, t_end)
/// (see [`crate::assemble::EquationSystem::breakpoints`]); `progress` is called with
/// the fraction of simulated time done.
pub fn simulate(
    model: &CompiledModel,
    breakpoints: &[f64],
    opts: &SimOptions,
    progress: impl FnMut(f64),
) -> SimResult {
    simulate_into(model, breakpoints, opts, progress, None)
}

/// Where each sample goes when it does not go into the [`SimResult`]: its time and the
/// outputs' values, one call per sample in order; false stops the run (the sink could
/// not keep it, and says why itself).
pub type SampleSink<'a> = &'a mut dyn FnMut(f64, &[f64]) -> bool;

/// [`simulate`] with every sample handed to `sink` as it is produced instead of kept
/// in the result (whose `t` and `columns` stay empty): a run too large to hold in
/// memory streams its samples to a file.
pub fn simulate_streamed(
    model: &CompiledModel,
    breakpoints: &[f64],
    opts: &SimOptions,
    progress: impl FnMut(f64),
    sink: SampleSink,
) -> SimResult {
    simulate_into(model, breakpoints, opts, progress, Some(sink))
}

fn simulate_into(
    model: &CompiledModel,
    breakpoints: &[f64],
    opts: &SimOptions,
    mut progress: impl FnMut(f64),
    sink: Option<SampleSink>,
) -> SimResult {
    let outputs = model.outputs.clone();
    let mut result = SimResult {
        t: Vec::new(),
        columns: vec![Vec::new(); outputs.len()],
        outputs,
        stats: RunStats::default(),
        initial_state: Vec::new(),
        error: None,
    };
    if !(opts.t_end > 0.0 && opts.t_end.is_finite()) {
        result.error = Some(SimError::Options(format!(
            "the end time must be positive and finite, got {}",
            opts.t_end
        )));
        return result;
    }
    if !(opts.rate > 0.0 && opts.rate.is_finite()) {
        result.error = Some(SimError::Options(format!(
            "the output rate must be positive and finite, got {}",
            opts.rate
        )));
        return result;
    }
    let started = Instant::now();
    let y0 = match opts.init {
        Init::Zero => vec![0.0; model.state_len()],
        Init::Equilibrium => match equilibrium::static_equilibrium(model) {
            Ok(y) => y,
            Err(e) => {
                result.error = Some(SimError::Init(e));
                return result;
            }
        },
    };
    result.initial_state = y0.clone();
    let modes = modes_at(model, 0.0, &y0);
    let structured = opts.linear_solver.structured_storage();
    let solver_opts = SolverOptions {
        rtol: opts.rtol,
        atol: Tolerance::Scalar(opts.atol),
        max_step: opts.max_step,
        max_steps: Some(opts.max_steps_per_sample),
        structured_storage: structured.unwrap_or_default(),
        ..SolverOptions::default()
    };
    if model.is_dae() {
        match DaeIntegrator::new(model, &y0, modes, opts, &solver_opts) {
            Ok(solver) => integrate(
                solver,
                model,
                breakpoints,
                opts,
                &mut result,
                &mut progress,
                sink,
            ),
            Err(e) => result.error = Some(SimError::Solver { t: 0.0, source: e }),
        }
    } else {
        let pattern = if structured.is_some() && opts.analytic_jacobian && model.aux == 0 {
            match second_order_pattern(model) {
                Ok(p) => Some(p),
                Err(e) => {
                    result.error = Some(SimError::Solver { t: 0.0, source: e });
                    return result;
                }
            }
        } else {
            None
        };
        let system = System {
            model,
            ev: model.evaluator(),
            modes,
            analytic: opts.analytic_jacobian,
            pattern,
        };
        match Cvode::new(system, 0.0, &y0, &solver_opts) {
            Ok(solver) => integrate(
                solver,
                model,
                breakpoints,
                opts,
                &mut result,
                &mut progress,
                sink,
            ),
            Err(e) => result.error = Some(SimError::Solver { t: 0.0, source: e }),
        }
    }
    result.stats.wall_time = started.elapsed().as_secs_f64();
    progress(1.0);
    result
}

/// What the driver needs of an integrator (CVODE for ODEs, IDA for DAEs).
trait Integrator {
    fn step_to(&mut self, t: f64) -> Result<crate::solver::Step, SolverError>;
    fn set_stop_time(&mut self, t: f64) -> Result<(), SolverError>;
    /// Restart at (t, y) after a discontinuity in the equations, with `first_step` as
    /// the first step (None: the integrator estimates it).
    fn restart(&mut self, t: f64, y: &[f64], first_step: Option<f64>) -> Result<(), SolverError>;
    /// The step size the integrator would try next.
    fn current_step(&self) -> f64;
    fn state(&self) -> &[f64];
    fn time(&self) -> f64;
    fn stats(&self) -> Stats;
    fn modes(&self) -> &[u8];
    fn modes_mut(&mut self) -> &mut Vec<u8>;
    /// The integrator and its Newton linear solver, for the run's statistics.
    fn method(&self) -> &'static str;
}

impl Integrator for Cvode<System<'_>> {
    fn method(&self) -> &'static str {
        match self.newton_solver() {
            NewtonSolver::Dense => "CVODE, dense",
            NewtonSolver::StructuredDense => "CVODE, structured dense",
            NewtonSolver::StructuredSparse => "CVODE, structured sparse",
        }
    }
    fn step_to(&mut self, t: f64) -> Result<crate::solver::Step, SolverError> {
        Cvode::step_to(self, t)
    }
    fn set_stop_time(&mut self, t: f64) -> Result<(), SolverError> {
        Cvode::set_stop_time(self, t)
    }
    fn restart(&mut self, t: f64, y: &[f64], first_step: Option<f64>) -> Result<(), SolverError> {
        self.set_init_step(first_step.unwrap_or(0.0))?;
        self.reinit(t, y)
    }
    fn current_step(&self) -> f64 {
        Cvode::current_step(self)
    }
    fn state(&self) -> &[f64] {
        Cvode::state(self)
    }
    fn time(&self) -> f64 {
        Cvode::time(self)
    }
    fn stats(&self) -> Stats {
        Cvode::stats(self)
    }
    fn modes(&self) -> &[u8] {
        &self.system().modes
    }
    fn modes_mut(&mut self) -> &mut Vec<u8> {
        &mut self.system_mut().modes
    }
}

/// The model in residual form for IDA: F = [q' - v, inertia v' - Q, aux' - rates].
struct Dae<'a> {
    model: &'a CompiledModel,
    ev: Evaluator,
    modes: Vec<u8>,
    q: Vec<f64>,
    analytic: bool,
}

impl crate::solver::DaeSystem for Dae<'_> {
    fn size(&self) -> usize {
        self.model.state_len()
    }

    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        r: &mut [f64],
    ) -> Result<(), CallbackError> {
        let n = self.model.n;
        self.model
            .forces(&mut self.ev, t, y, &self.modes, false, &mut self.q);
        for i in 0..n {
            r[i] = yp[i] - y[n + i];
            r[n + i] = self.model.inertia[i] * yp[n + i] - self.q[i];
        }
        for k in 0..self.model.aux {
            r[2 * n + k] = yp[2 * n + k] - self.q[n + k];
        }
        Ok(())
    }

    fn has_jacobian(&self) -> bool {
        self.analytic
    }

    fn jacobian(
        &mut self,
        t: f64,
        c: f64,
        y: &[f64],
        _yp: &[f64],
        _r: &[f64],
        jac: &mut DenseMut<'_>,
    ) -> Result<(), CallbackError> {
        let n = self.model.n;
        for i in 0..n {
            jac.set(i, i, c);
            jac.set(i, n + i, -1.0);
            jac.add(n + i, n + i, c * self.model.inertia[i]);
        }
        for k in 0..self.model.aux {
            jac.set(2 * n + k, 2 * n + k, c);
        }
        self.model
            .force_jacobian(&mut self.ev, t, y, &self.modes, false, |i, j, v| {
                jac.add(n + i, j, -v)
            });
        Ok(())
    }

    fn num_roots(&self) -> usize {
        self.model.num_switches()
    }

    fn roots(
        &mut self,
        t: f64,
        y: &[f64],
        _yp: &[f64],
        g: &mut [f64],
    ) -> Result<(), CallbackError> {
        self.model.roots(&mut self.ev, t, y, g);
        Ok(())
    }
}

/// IDA with consistent initial conditions recomputed at every restart.
struct DaeIntegrator<'a> {
    ida: crate::solver::Ida<Dae<'a>>,
}

impl<'a> DaeIntegrator<'a> {
    fn new(
        model: &'a CompiledModel,
        y0: &[f64],
        modes: Vec<u8>,
        opts: &SimOptions,
        solver_opts: &SolverOptions,
    ) -> Result<Self, SolverError> {
        let n = model.n;
        if let Some(i) =
            (0..n).find(|&i| model.inertia[i] <= 0.0 && !model.force_depends_on_own_velocity[i])
        {
            return Err(SolverError::InvalidInput(format!(
                "coordinate `{}` is massless and has no damping, so its velocity is not determined (an index-2 DAE); give it a mass or a damper",
                model.coord_names[i]
            )));
        }
        let system = Dae {
            model,
            ev: model.evaluator(),
            modes,
            q: vec![0.0; n + model.aux],
            analytic: opts.analytic_jacobian,
        };
        let yp0 = Self::derivative_guess(model, y0, &system.modes);
        let mut ida = crate::solver::Ida::new(system, 0.0, y0, &yp0, solver_opts)?;
        // Velocities of massless coordinates are algebraic; everything else differential.
        let differential: Vec<bool> = (0..model.state_len())
            .map(|k| !(k >= n && k < 2 * n && model.inertia[k - n] <= 0.0))
            .collect();
        ida.set_differential(&differential)?;
        let mut me = Self { ida };
        me.consistent(0.0)?;
        Ok(me)
    }

    /// y' from the ODE part: q' = v, v' = Q / m (0 for massless), aux' = rates.
    fn derivative_guess(model: &CompiledModel, y: &[f64], modes: &[u8]) -> Vec<f64> {
        let mut yp = vec![0.0; model.state_len()];
        let mut ev = model.evaluator();
        model.rhs(&mut ev, 0.0, y, modes, false, &mut yp);
        yp
    }

    fn consistent(&mut self, t: f64) -> Result<(), SolverError> {
        let t_first = t + 1e-9;
        self.ida.calc_ic(t_first)
    }
}

impl Integrator for DaeIntegrator<'_> {
    fn method(&self) -> &'static str {
        "IDA, dense"
    }
    fn step_to(&mut self, t: f64) -> Result<crate::solver::Step, SolverError> {
        self.ida.step_to(t)
    }
    fn set_stop_time(&mut self, t: f64) -> Result<(), SolverError> {
        self.ida.set_stop_time(t)
    }
    fn current_step(&self) -> f64 {
        self.ida.current_step()
    }
    fn restart(&mut self, t: f64, y: &[f64], first_step: Option<f64>) -> Result<(), SolverError> {
        self.ida.set_init_step(first_step.unwrap_or(0.0))?;
        let yp = self.ida.derivative().to_vec();
        self.ida.reinit(t, y, &yp)?;
        self.consistent(t)
    }
    fn state(&self) -> &[f64] {
        self.ida.state()
    }
    fn time(&self) -> f64 {
        self.ida.time()
    }
    fn stats(&self) -> Stats {
        self.ida.stats()
    }
    fn modes(&self) -> &[u8] {
        &self.ida.system().modes
    }
    fn modes_mut(&mut self) -> &mut Vec<u8> {
        &mut self.ida.system_mut().modes
    }
}

/// Switches the contacts whose gap crossed zero at `t` (open <-> closed), counting the
/// events; a contact that switched more than `opts.chatter_events` times within
/// `opts.chatter_window` is released to its direct (smooth) law instead.
fn switch_contacts(
    modes: &mut [u8],
    events: &[crate::solver::RootEvent],
    history: &mut [VecDeque<f64>],
    t: f64,
    opts: &SimOptions,
    stats: &mut RunStats,
) {
    for e in events {
        if modes[e.index] == MODE_DIRECT {
            continue;
        }
        modes[e.index] = u8::from(e.rising);
        stats.contact_events += 1;
        let h = &mut history[e.index];
        h.push_back(t);
        while h.front().is_some_and(|&t0| t - t0 > opts.chatter_window) {
            h.pop_front();
        }
        if h.len() > opts.chatter_events {
            modes[e.index] = MODE_DIRECT;
            stats.chatter_releases += 1;
            h.clear();
        }
    }
}

/// The integration loop shared by both integrators: outputs at the sample times, stop
/// times at breakpoints, contact events, the chattering guard.
fn integrate<I: Integrator>(
    mut solver: I,
    model: &CompiledModel,
    breakpoints: &[f64],
    opts: &SimOptions,
    result: &mut SimResult,
    progress: &mut impl FnMut(f64),
    mut sink: Option<SampleSink>,
) {
    // The run starts from the initial state the caller recorded.
    let y0 = result.initial_state.clone();
    let y0 = y0.as_slice();
    let n_samples = (opts.t_end * opts.rate).round() as usize;
    let sample_time = |k: usize| (k as f64 / opts.rate).min(opts.t_end);
    let mut out = vec![0.0; result.outputs.len()];
    let mut ev = model.evaluator();
    // Keeps a sample (in the result, or through the sink); false when the sink refused it.
    let mut record = |res: &mut SimResult, t: f64, y: &[f64], modes: &[u8]| {
        model.outputs(&mut ev, t, y, modes, &mut out);
        if let Some(sink) = sink.as_mut() {
            return sink(t, &out);
        }
        res.t.push(t);
        for (c, v) in res.columns.iter_mut().zip(&out) {
            c.push(*v);
        }
        true
    };
    result.stats.method = solver.method();
    let m0 = solver.modes().to_vec();
    let kept = record(result, 0.0, y0, &m0);

    let mut k = 1;
    let mut bp = breakpoints
        .iter()
        .copied()
        .filter(|&b| b > 0.0 && b < opts.t_end)
        .peekable();
    let mut history: Vec<VecDeque<f64>> = vec![VecDeque::new(); model.num_switches()];
    let mut stop_set: Option<f64> = None;
    let mut acc = Stats::default();
    let mut last_progress = 0.0;
    let mut y = vec![0.0; model.state_len()];
    let mut modes = vec![0u8; model.num_switches()];
    let mut guard = opts
        .runaway_guard
        .then(|| runaway::RunawayGuard::new(&model.coord_names, y0, opts.t_end));
    while kept && k <= n_samples {
        if let Some(flag) = &opts.interrupt {
            if flag.load(std::sync::atomic::Ordering::Relaxed) {
                result.error = Some(SimError::Interrupted { t: solver.time() });
                break;
            }
        }
        let target = sample_time(k);
        if stop_set.is_none() {
            if let Some(&b) = bp.peek() {
                if let Err(e) = solver.set_stop_time(b) {
                    result.error = Some(SimError::Solver {
                        t: solver.time(),
                        source: e,
                    });
                    break;
                }
                stop_set = Some(b);
            }
        }
        let step = match solver.step_to(target) {
            Ok(s) => s,
            Err(e) => {
                result.error = Some(SimError::Solver {
                    t: solver.time(),
                    source: e,
                });
                break;
            }
        };
        let t = step.t;
        let mut restart = false;
        let mut first_step = None;
        match step.kind {
            StepKind::Reached => {}
            StepKind::StopTime => {
                bp.next();
                stop_set = None;
                result.stats.stop_times += 1;
                // Re-latch any released switch at the breakpoint (a change of the
                // equations beyond the table jump: always a cold restart).
                let relatch = solver.modes().contains(&MODE_DIRECT);
                if relatch {
                    let fresh = modes_at(model, t, solver.state());
                    for (m, f) in solver.modes_mut().iter_mut().zip(fresh) {
                        if *m == MODE_DIRECT {
                            *m = f;
                        }
                    }
                }
                match opts.jump_restart {
                    _ if relatch => restart = true,
                    JumpRestart::Cold => restart = true,
                    JumpRestart::KeepStep => {
                        restart = true;
                        first_step = Some(solver.current_step());
                    }
                    JumpRestart::KeepHistory => {}
                }
            }
            StepKind::Root(events) => {
                switch_contacts(
                    solver.modes_mut(),
                    &events,
                    &mut history,
                    t,
                    opts,
                    &mut result.stats,
                );
                restart = true;
            }
        }
        y.copy_from_slice(solver.state());
        if (t - target).abs() <= 1e-12 * target.abs().max(1.0) {
            modes.copy_from_slice(solver.modes());
            if !record(result, target, &y, &modes) {
                break;
            }
            k += 1;
            if let Some(r) = guard.as_mut().and_then(|g| g.observe(target, &y)) {
                result.error = Some(SimError::Runaway(r));
                break;
            }
        }
        if restart {
            add_stats(&mut acc, &solver.stats());
            if let Err(e) = solver.restart(t, &y, first_step.filter(|h| *h > 0.0)) {
                result.error = Some(SimError::Solver { t, source: e });
                break;
            }
            stop_set = None;
        }
        let frac = t / opts.t_end;
        if frac - last_progress >= 0.002 {
            progress(frac);
            last_progress = frac;
        }
    }
    add_stats(&mut acc, &solver.stats());
    result.stats.solver = acc;
}
