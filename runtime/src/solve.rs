//! Integration of a [`Model`] with diffsol, with the activity of every bond integrated
//! by the solver itself.
//!
//! [`simulate`] runs one of diffsol's methods ([`Method`]) from `t = 0` to
//! `SolveOptions::t_end`, records samples ([`Output`]) and measures every bond over the
//! window `[from, to]`: the activity `A_b = integral |e_b f_b| dt` and the signed work
//! `W_b = integral e_b f_b dt`.
//!
//! Guarantees:
//! - The stiff methods get the model's exact Jacobian ([`Model::jacobian`]; above
//!   `eqn::COMPRESSED_ABOVE` states, when the model has a sparsity pattern, the
//!   compressed one: one forward pass per group of structurally orthogonal columns).
//!   Their linear solves are dense (nalgebra LU) unless the model is large and sparse
//!   ([`LinearAlgebra::choose`]: at least [`SPARSE_FROM`] states and at most
//!   [`SPARSE_MAX_DENSITY`] of the Jacobian structurally nonzero), then sparse (faer's
//!   sparse LU). The environment variable `BGC_LINEAR_ALGEBRA=dense|sparse` overrides
//!   the choice.
//! - The error control is scale-aware: a state's absolute tolerance is `atol` times the
//!   state's scale (see `tolerance_scales`: at least 1, more for a state that is or
//!   soon becomes large), so a model in large units integrates as it would in small ones.
//! - Activity and work are integrated over every accepted step, never summed from the
//!   output samples. The implicit methods integrate them with 3-point Gauss-Legendre
//!   quadrature on the method's own interpolant of the step (`Quadrature`): exact for
//!   a power polynomial of degree 5 over the step, so on the steps the state's error
//!   control chooses its error is far below `rtol`; where the power changes sign inside
//!   a step, `|e f|` is integrated exactly on the quadratic through the nodes, piece
//!   by piece between its roots, so the kink costs no order of accuracy. Keeping
//!   them out of diffsol's output integration spares its history of `2 x bonds` rows,
//!   which cost the BDF method most of its time on the bench models. The explicit
//!   method integrates them as diffsol outputs inside the same error control as the
//!   state (same `rtol`, and `atol` itself), at no extra model evaluation (its stages
//!   evaluate the model instrumented). The solver is stopped exactly at `from` and
//!   `to`, and the window values are the differences of the running integrals there.
//! - A run that fails (a non-finite state or derivative, step size collapse, too many
//!   steps, any error inside the solver) is not an `Err`: the [`Simulation`] carries the
//!   samples computed up to the last good step, then that step's state itself, and a
//!   [`Failure`] with the time, a message and the offending state by name. Only invalid
//!   options or a failed equilibrium are an `Err`, before anything is integrated. A panic
//!   in model code or the solver is caught and reported as a failure.

mod cost;
mod eqn;

use std::panic::{catch_unwind, AssertUnwindSafe};

use diffsol::{
    FaerSparseLU, NalgebraLU, OdeBuilder, OdeEquations, OdeSolverConfig, OdeSolverMethod,
    OdeSolverStopReason,
};
use serde::{Deserialize, Serialize};

use crate::activity::BondMeasurement;
use crate::equilibrium::{equilibrium, EquilibriumError, EquilibriumOptions};
use crate::model::Model;
use crate::sparsity::CompressedJacobian;
pub use cost::{evaluation_cost, EvaluationCost, JacobianKind, Stopwatch, Timing};
use eqn::{Backend, Counters, DenseBackend, ModelEqn, SparseBackend};

/// The integration method (command-line names `tsit45`, `bdf`, `esdirk`, `tr-bdf2`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum Method {
    /// Tsitouras 5(4), explicit, adaptive. For non-stiff models.
    Tsit45,
    /// Variable-order BDF (orders 1-5), implicit, with the exact Jacobian.
    Bdf,
    /// ESDIRK 3(4), L-stable singly diagonally implicit Runge-Kutta, exact Jacobian.
    #[value(name = "esdirk", alias = "esdirk34")]
    Esdirk34,
    /// TR-BDF2, the L-stable second-order SDIRK, exact Jacobian.
    #[value(name = "tr-bdf2")]
    TrBdf2,
}

impl Method {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Tsit45 => "tsit45",
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk",
            Method::TrBdf2 => "tr-bdf2",
        }
    }
}

/// Which samples a run records.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Output {
    /// `0, dt, 2 dt, ...` and `t_end` (interpolated by the method, to its order).
    Grid(f64),
    /// Every accepted step, and `t = 0`.
    EveryStep,
}

/// Where the run starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Initial {
    /// [`Model::initial_state`].
    Default,
    /// Static equilibrium ([`crate::equilibrium`]) from the default initial state.
    Equilibrium,
    /// This state vector.
    Given(Vec<f64>),
}

/// Everything a run needs besides the model and its parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveOptions {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    pub t_end: f64,
    pub output: Output,
    /// Accepted steps before the run is stopped as a failure.
    pub max_steps: usize,
    /// The longest step the solver may take (`None`: no limit). An implicit method on a
    /// model at rest takes steps as long as the run and steps over a short input (a
    /// road bump, a pulse) without seeing it; a limit makes it look.
    pub max_step: Option<f64>,
    /// The activity window `(from, to)`; `None` is the whole run.
    pub window: Option<(f64, f64)>,
    pub initial: Initial,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            method: Method::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            t_end: 1.0,
            output: Output::Grid(0.01),
            max_steps: 10_000_000,
            max_step: None,
            window: None,
            initial: Initial::Default,
        }
    }
}

/// Work the solver did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (local error too large).
    pub rejected_steps: usize,
    /// Evaluations of the right-hand side ([`Model::derivatives`], or
    /// [`Model::instrumented`] for the explicit method, whose bond power then serves the
    /// activity integrand at the same point).
    pub rhs_evals: usize,
    /// Further evaluations of [`Model::instrumented`] for the activity integrand.
    pub power_evals: usize,
    /// Evaluations of the Jacobian (dense, or compressed: see [`evaluation_cost`]).
    pub jacobian_evals: usize,
    /// LU factorisations of the implicit methods' Newton matrix (0 for the explicit one).
    #[serde(default)]
    pub lu_factorisations: usize,
    /// Newton iterations of the implicit methods (0 for the explicit one).
    #[serde(default)]
    pub newton_iterations: usize,
}

/// Why and where a run stopped early.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Time of the last good state (the end of the samples).
    pub time: f64,
    pub message: String,
    /// The offending state (index into `ModelInfo::states`).
    pub state: Option<usize>,
    /// Its name.
    pub state_name: Option<String>,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "run failed at t = {}: {}", self.time, self.message)?;
        if let Some(name) = &self.state_name {
            write!(f, " (state `{name}`)")?;
        }
        Ok(())
    }
}

/// The result of a run, complete or not.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    pub times: Vec<f64>,
    /// One state vector per sample, aligned with `ModelInfo::states`.
    pub states: Vec<Vec<f64>>,
    /// One output vector per sample, aligned with `ModelInfo::outputs`.
    pub outputs: Vec<Vec<f64>>,
    /// Activity and work over the window; after a failure the window ends at the last
    /// good state (`t_to` says where).
    pub measurement: BondMeasurement,
    pub stats: SolveStats,
    pub failure: Option<Failure>,
}

/// Options that make no run, or an equilibrium that does not exist.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    InvalidOptions(String),
    Equilibrium(EquilibriumError),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::InvalidOptions(m) => write!(f, "invalid options: {m}"),
            SolveError::Equilibrium(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SolveError {}

/// The initial state a run with these options starts from.
pub fn initial_state(
    model: &dyn Model,
    k: &[f64],
    initial: &Initial,
) -> Result<Vec<f64>, SolveError> {
    let n = model.info().states.len();
    let mut x0 = vec![0.0; n];
    model.initial_state(k, &mut x0);
    match initial {
        Initial::Default => Ok(x0),
        Initial::Given(x) => {
            if x.len() != n {
                return Err(SolveError::InvalidOptions(format!(
                    "the given initial state has {} entries, the model has {n} states",
                    x.len()
                )));
            }
            Ok(x.clone())
        }
        Initial::Equilibrium => equilibrium(model, k, &x0, &EquilibriumOptions::default())
            .map(|e| e.x)
            .map_err(SolveError::Equilibrium),
    }
}

/// The checks [`simulate`] makes of its options before it integrates anything.
pub fn check_options(o: &SolveOptions) -> Result<(f64, f64), SolveError> {
    let bad = |m: String| Err(SolveError::InvalidOptions(m));
    if !(o.t_end.is_finite() && o.t_end > 0.0) {
        return bad(format!(
            "the end time (--t-end) must be a positive number, got {}",
            o.t_end
        ));
    }
    if !(o.rtol.is_finite() && o.rtol > 0.0) {
        return bad(format!("rtol must be positive, got {}", o.rtol));
    }
    if !(o.atol.is_finite() && o.atol > 0.0) {
        return bad(format!("atol must be positive, got {}", o.atol));
    }
    if let Output::Grid(dt) = o.output {
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("the output interval must be positive, got {dt}"));
        }
    }
    if let Some(h) = o.max_step {
        if !(h.is_finite() && h > 0.0) {
            return bad(format!(
                "the longest step (--max-step) must be positive, got {h}"
            ));
        }
        // Every multiple of the longest step is a stop: refuse a run that cannot end
        // within the step budget before it starts, rather than after hours.
        let steps = (o.t_end / h).ceil();
        if steps > o.max_steps as f64 {
            return bad(format!(
                "a longest step of {h} over t_end = {} takes at least {steps:e} steps, more \
                 than the step limit {} (take a longer --max-step or raise --max-steps)",
                o.t_end, o.max_steps
            ));
        }
    }
    let (from, to) = o.window.unwrap_or((0.0, o.t_end));
    if !(from.is_finite() && to.is_finite() && 0.0 <= from && from < to && to <= o.t_end) {
        return bad(format!(
            "the activity window [{from}, {to}] must satisfy 0 <= from < to <= t_end = {}",
            o.t_end
        ));
    }
    Ok((from, to))
}

/// The most numbers (times, states and outputs of all samples) a run keeps in memory:
/// 1e8 (800 MB). A grid that would make more is refused before the run; a run writing
/// every step stops as a failure when it reaches the limit, with what it has.
pub const MAX_SAMPLE_VALUES: usize = 100_000_000;

/// Runs the model with parameter vector `k` (from [`Model::prepare`]). See the module
/// documentation for what is guaranteed.
pub fn simulate(
    model: &dyn Model,
    k: &[f64],
    options: &SolveOptions,
) -> Result<Simulation, SolveError> {
    simulate_with(model, k, options, requested_linear_algebra()?)
}

/// [`simulate`] with the implicit methods' linear algebra given (`None`: chosen by
/// [`LinearAlgebra::choose`]); `Sparse` applies only to a model with a pattern.
pub fn simulate_with(
    model: &dyn Model,
    k: &[f64],
    options: &SolveOptions,
    requested: Option<LinearAlgebra>,
) -> Result<Simulation, SolveError> {
    let (from, to) = check_options(options)?;
    let info = model.info();
    let n = info.states.len();
    if n == 0 {
        return Err(SolveError::InvalidOptions(
            "the model has no states to integrate".into(),
        ));
    }
    let per_sample = 1 + n + info.outputs.len();
    let max_samples = (MAX_SAMPLE_VALUES / per_sample).max(2);
    if let Output::Grid(dt) = options.output {
        let samples = (options.t_end / dt).ceil() + 1.0;
        if samples > max_samples as f64 {
            return Err(SolveError::InvalidOptions(format!(
                "an output interval of {dt} over t_end = {} makes {samples:e} samples of \
                 {per_sample} numbers, more than the {max_samples} this model may keep \
                 ({MAX_SAMPLE_VALUES:e} numbers in all): take a longer --dt",
                options.t_end
            )));
        }
    }
    let x0 = initial_state(model, k, &options.initial)?;
    let mut run = Run::new(model, k, options, from, to, &x0);
    run.max_samples = max_samples;

    // A model that is not finite at the start cannot be handed to the solver (its
    // initial step estimate would be meaningless).
    let mut dx0 = vec![0.0; n];
    model.derivatives(0.0, &x0, k, &mut dx0);
    if let Some(bad) = first_nonfinite(&x0, &dx0) {
        run.fail_at_start(bad);
        return Ok(run.finish(Counters::default(), None));
    }

    let mut compressed = compressed_jacobian(model, requested);
    let scales = tolerance_scales(model, k, options, &x0, &dx0, compressed.as_mut());
    run.state_atol = scales.iter().map(|s| options.atol * s).collect();
    let algebra = LinearAlgebra::choose(options.method, n, compressed.as_ref(), requested);
    let explicit = options.method == Method::Tsit45;
    let mut counters = Counters::default();
    let result = catch_unwind(AssertUnwindSafe(|| match algebra {
        LinearAlgebra::Dense => {
            let eqn = ModelEqn::<DenseBackend>::new(model, k, x0, explicit, compressed);
            integrate_dense(&mut run, eqn, &scales, &mut counters)
        }
        LinearAlgebra::Sparse => {
            let eqn = ModelEqn::<SparseBackend>::new(model, k, x0, explicit, compressed);
            integrate_sparse(&mut run, eqn, &scales, &mut counters)
        }
    }));
    let solver_steps = match result {
        Ok(steps) => steps,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            run.fail(
                format!("internal error in the model or the solver: {what}"),
                None,
            );
            None
        }
    };
    Ok(run.finish(counters, solver_steps))
}

/// The compressed Jacobian the solver uses instead of the dense one: above
/// `eqn::COMPRESSED_ABOVE` states, or with sparse solves asked for, when the model has
/// a pattern.
fn compressed_jacobian(
    model: &dyn Model,
    requested: Option<LinearAlgebra>,
) -> Option<CompressedJacobian> {
    let n = model.info().states.len();
    if n > eqn::COMPRESSED_ABOVE || requested == Some(LinearAlgebra::Sparse) {
        CompressedJacobian::for_model(model)
    } else {
        None
    }
}

/// The smallest model (in states) whose implicit solves go sparse by default: below
/// it a dense LU is faster (see BENCHMARKS.md, the crossover).
pub const SPARSE_FROM: usize = 200;

/// The largest structurally nonzero fraction of the Jacobian for which sparse solves
/// are chosen by default.
pub const SPARSE_MAX_DENSITY: f64 = 0.1;

/// The linear algebra of the implicit methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinearAlgebra {
    /// nalgebra's dense matrices and LU.
    Dense,
    /// faer's sparse matrices (the model's pattern) and sparse LU.
    Sparse,
}

impl LinearAlgebra {
    /// Sparse for an implicit method on a model with a pattern when asked, or, by
    /// default, from [`SPARSE_FROM`] states at most [`SPARSE_MAX_DENSITY`] full;
    /// dense otherwise (always for the explicit method, which solves nothing).
    pub fn choose(
        method: Method,
        n: usize,
        compressed: Option<&CompressedJacobian>,
        requested: Option<LinearAlgebra>,
    ) -> LinearAlgebra {
        let Some(c) = compressed else {
            return LinearAlgebra::Dense;
        };
        if method == Method::Tsit45 {
            return LinearAlgebra::Dense;
        }
        match requested {
            Some(r) => r,
            None => {
                let density = c.pattern.columns.len() as f64 / (n as f64 * n as f64);
                if n >= SPARSE_FROM && density <= SPARSE_MAX_DENSITY {
                    LinearAlgebra::Sparse
                } else {
                    LinearAlgebra::Dense
                }
            }
        }
    }
}

/// `BGC_LINEAR_ALGEBRA`, when set: `dense` or `sparse`.
pub(crate) fn requested_linear_algebra() -> Result<Option<LinearAlgebra>, SolveError> {
    match std::env::var("BGC_LINEAR_ALGEBRA") {
        Err(_) => Ok(None),
        Ok(v) => match v.as_str() {
            "dense" => Ok(Some(LinearAlgebra::Dense)),
            "sparse" => Ok(Some(LinearAlgebra::Sparse)),
            "" | "auto" => Ok(None),
            other => Err(SolveError::InvalidOptions(format!(
                "BGC_LINEAR_ALGEBRA is `{other}`; it takes `dense`, `sparse` or `auto`"
            ))),
        },
    }
}

/// Whether every number is finite: without a branch per number (checked on every
/// step, for every state and bond integral, where the answer is nearly always yes).
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |finite, x| finite & x.is_finite())
}

/// Which number went non-finite: `(state, in_state, value)`.
fn first_nonfinite(x: &[f64], dx: &[f64]) -> Option<(usize, bool, f64)> {
    if all_finite(x) && all_finite(dx) {
        return None;
    }
    x.iter()
        .position(|v| !v.is_finite())
        .map(|i| (i, true, x[i]))
        .or_else(|| {
            dx.iter()
                .position(|v| !v.is_finite())
                .map(|i| (i, false, dx[i]))
        })
}

/// The bookkeeping of one run, shared by all methods.
struct Run<'a> {
    model: &'a dyn Model,
    k: &'a [f64],
    o: &'a SolveOptions,
    from: f64,
    to: f64,
    /// Sample times still to come (grid output).
    grid: Vec<f64>,
    next_grid: usize,
    /// Where the solver must land: `from` (if inside the run), `to`, `t_end` and every
    /// multiple of the longest step.
    stops: Stops,
    /// The sample limit ([`MAX_SAMPLE_VALUES`] over the numbers of one sample).
    max_samples: usize,
    /// Each state's absolute tolerance ([`tolerance_scales`] times `atol`).
    state_atol: Vec<f64>,
    times: Vec<f64>,
    states: Vec<Vec<f64>>,
    outputs: Vec<Vec<f64>>,
    /// Running integrals `[A..., W...]` and state at `from`, once reached.
    g_from: Option<(Vec<f64>, Vec<f64>)>,
    /// ... and at `to`.
    g_to: Option<(Vec<f64>, Vec<f64>)>,
    /// The last accepted step: time, state, running integrals.
    last: (f64, Vec<f64>, Vec<f64>),
    /// Model evaluations of the bond power by `Quadrature`.
    quadrature_evals: usize,
    failure: Option<Failure>,
    steps: usize,
}

/// The stop times of a run, made one at a time (a short longest step over a long run
/// makes many): the fixed stops in order, and between them every multiple of the
/// longest step, except those within `close` of a fixed stop (kept exact, since they
/// are compared by value).
struct Stops {
    fixed: Vec<f64>,
    next_fixed: usize,
    step: Option<f64>,
    next_multiple: f64,
    close: f64,
    t_end: f64,
}

impl Stops {
    fn next(&mut self) -> Option<f64> {
        if let Some(h) = self.step {
            let near_fixed = |t: f64, s: &Stops| {
                let ahead = s
                    .fixed
                    .get(s.next_fixed)
                    .is_some_and(|f| (f - t).abs() <= s.close);
                let behind = s.next_fixed > 0 && (s.fixed[s.next_fixed - 1] - t).abs() <= s.close;
                ahead || behind
            };
            loop {
                let t = self.next_multiple * h;
                if t >= self.t_end - self.close {
                    break;
                }
                if near_fixed(t, self) {
                    self.next_multiple += 1.0;
                    continue;
                }
                match self.fixed.get(self.next_fixed) {
                    Some(&f) if t > f => break,
                    _ => {
                        self.next_multiple += 1.0;
                        return Some(t);
                    }
                }
            }
        }
        let f = self.fixed.get(self.next_fixed).copied();
        self.next_fixed += 1;
        f
    }
}

impl<'a> Run<'a> {
    fn new(
        model: &'a dyn Model,
        k: &'a [f64],
        o: &'a SolveOptions,
        from: f64,
        to: f64,
        x0: &[f64],
    ) -> Self {
        let nb = model.info().bonds.len();
        let grid = match o.output {
            Output::Grid(dt) => {
                let mut g = Vec::new();
                let mut i = 1.0;
                // Multiples of dt, not a running sum: no drift; the last point is t_end
                // itself, without a near-duplicate just before it.
                while i * dt < o.t_end * (1.0 - 1e-12) {
                    g.push(i * dt);
                    i += 1.0;
                }
                g.push(o.t_end);
                g
            }
            Output::EveryStep => Vec::new(),
        };
        let mut fixed = vec![];
        if from > 0.0 {
            fixed.push(from);
        }
        if to < o.t_end {
            fixed.push(to);
        }
        fixed.push(o.t_end);
        let stops = Stops {
            fixed,
            next_fixed: 0,
            step: o.max_step.filter(|h| h.is_finite() && *h > 0.0),
            next_multiple: 1.0,
            close: 1e-9 * o.t_end.max(1.0),
            t_end: o.t_end,
        };
        let zeros = vec![0.0; 2 * nb];
        let mut run = Run {
            model,
            k,
            o,
            from,
            to,
            grid,
            next_grid: 0,
            stops,
            max_samples: usize::MAX,
            state_atol: vec![o.atol; x0.len()],
            times: vec![],
            states: vec![],
            outputs: vec![],
            g_from: (from == 0.0).then(|| (zeros.clone(), x0.to_vec())),
            g_to: None,
            last: (0.0, x0.to_vec(), zeros),
            quadrature_evals: 0,
            failure: None,
            steps: 0,
        };
        run.push(0.0, x0.to_vec());
        run
    }

    fn push(&mut self, t: f64, x: Vec<f64>) {
        let mut y = vec![0.0; self.model.info().outputs.len()];
        self.model.outputs(t, &x, self.k, &mut y);
        self.times.push(t);
        self.states.push(x);
        self.outputs.push(y);
    }

    fn state_name(&self, i: usize) -> String {
        self.model.info().states[i].name.clone()
    }

    fn fail(&mut self, message: String, state: Option<usize>) {
        self.failure = Some(Failure {
            time: self.last.0,
            message,
            state,
            state_name: state.map(|i| self.state_name(i)),
        });
    }

    fn fail_at_start(&mut self, (i, in_state, value): (usize, bool, f64)) {
        let what = if in_state {
            format!("the initial value of `{}` is {value}", self.state_name(i))
        } else {
            format!(
                "the derivative of `{}` is {value} at the initial state",
                self.state_name(i)
            )
        };
        self.fail(what, Some(i));
    }

    /// The state changing fastest against its tolerance: the likeliest culprit when the
    /// step size collapses or the step budget runs out.
    fn fastest_state(&self) -> Option<usize> {
        let (t, x, _) = &self.last;
        let mut dx = vec![0.0; x.len()];
        self.model.derivatives(*t, x, self.k, &mut dx);
        let mut best: Option<(usize, f64)> = None;
        for (i, (xi, di)) in x.iter().zip(&dx).enumerate() {
            let r = if di.is_finite() {
                di.abs() / (self.state_atol[i] + self.o.rtol * xi.abs())
            } else {
                f64::INFINITY
            };
            if best.is_none_or(|(_, b)| r > b) {
                best = Some((i, r));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The samples of the step that ended at `t`.
    fn emit<'s, B: Backend, E, S>(&mut self, solver: &S, t: f64, x: &[f64]) -> Result<(), String>
    where
        E: OdeEquations<T = f64, V = B::V, M = B::M> + 's,
        S: OdeSolverMethod<'s, E>,
    {
        match self.o.output {
            Output::EveryStep => self.push(t, x.to_vec()),
            Output::Grid(_) => {
                while self.next_grid < self.grid.len() && self.grid[self.next_grid] <= t {
                    let tg = self.grid[self.next_grid];
                    let xg = if tg == t {
                        x.to_vec()
                    } else {
                        let v = solver
                            .interpolate(tg)
                            .map_err(|e| format!("interpolation at t = {tg} failed: {e}"))?;
                        B::slice(&v).to_vec()
                    };
                    self.push(tg, xg);
                    self.next_grid += 1;
                }
            }
        }
        Ok(())
    }

    fn finish(self, c: Counters, solver_stats: Option<SolverCounts>) -> Simulation {
        let info = self.model.info();
        let nb = info.bonds.len();
        let n = info.states.len();
        // The window's end: `to`, or the last good state when the run stopped early.
        let (t_to, g_to, x_to) = match &self.g_to {
            Some((g, x)) => (self.to, g.clone(), x.clone()),
            None => (
                self.last.0.max(self.from),
                self.last.2.clone(),
                self.last.1.clone(),
            ),
        };
        let (g_from, x_from) = match &self.g_from {
            Some((g, x)) => (g.clone(), x.clone()),
            None => (g_to.clone(), x_to.clone()),
        };
        let diff = |lo: usize| -> Vec<f64> { (lo..lo + nb).map(|b| g_to[b] - g_from[b]).collect() };
        let mut e_from = vec![0.0; n];
        let mut e_to = vec![0.0; n];
        self.model.stored_energy(&x_from, self.k, &mut e_from);
        self.model.stored_energy(&x_to, self.k, &mut e_to);
        let measurement = BondMeasurement {
            t_from: self.from,
            t_to,
            activity: diff(0),
            work: diff(nb),
            stored_energy_change: e_to.iter().zip(&e_from).map(|(a, b)| a - b).collect(),
        };
        let solver = solver_stats.unwrap_or(SolverCounts {
            steps: self.steps,
            ..SolverCounts::default()
        });
        Simulation {
            times: self.times,
            states: self.states,
            outputs: self.outputs,
            measurement,
            stats: SolveStats {
                steps: solver.steps,
                rejected_steps: solver.rejected,
                rhs_evals: c.rhs,
                power_evals: c.instrumented + self.quadrature_evals,
                jacobian_evals: c.jacobian,
                lu_factorisations: solver.lu_factorisations,
                newton_iterations: solver.newton_iterations,
            },
            failure: self.failure,
        }
    }
}

/// The scale of each state, which its absolute tolerance is relative to: the error
/// allowed in a state `x_i` is `rtol |x_i| + atol s_i`, where `s_i` is the largest of
/// 1, `|x_i(0)|`, `|dx_i/dt(0)| h` and `|(J dx/dt)_i(0)| h^2 / 2`: how far the state's
/// initial rate (and the rate of that rate) carries it over `h`, the shorter of one
/// output interval (the grid's, or t_end / 1000 when every step is written) and the
/// model's fastest time scale `1 / ||J(0)||_inf`. A model in megavolts is
/// then integrated as the same model in volts would be, where an absolute tolerance
/// fixed in the model's units asks for digits below rounding (the run then creeps or
/// stops), while a model whose numbers are of order one keeps `atol` as it is. The
/// running bond-power integrals keep `atol` itself: their scale is not known before
/// the run, and `rtol` governs them once they have grown.
fn tolerance_scales(
    model: &dyn Model,
    k: &[f64],
    o: &SolveOptions,
    x0: &[f64],
    dx0: &[f64],
    compressed: Option<&mut CompressedJacobian>,
) -> Vec<f64> {
    let h = match o.output {
        Output::Grid(dt) => dt,
        Output::EveryStep => o.t_end / 1000.0,
    }
    .min(o.t_end);
    let scale = |v: f64| if v.is_finite() { v.max(1.0) } else { 1.0 };
    // The second-order term `J f h^2 / 2` reaches the states that start at rest and
    // are driven through others (a capacitor charged through an inductor).
    let n = x0.len();
    // Row i of J(0) as (column, value) pairs: the pattern's entries of a compressed
    // Jacobian (the others are zero), else every entry of the dense one.
    let (jac, compressed) = match compressed {
        Some(c) => {
            c.evaluate(model, 0.0, x0, k);
            (Vec::new(), Some(&*c))
        }
        None => {
            let mut jac = vec![0.0; n * n];
            model.jacobian(0.0, x0, k, &mut jac);
            (jac, None)
        }
    };
    let row = |i: usize| -> Vec<(usize, f64)> {
        match compressed {
            Some(c) => {
                let p = c.pattern.as_ref();
                (p.row_starts[i]..p.row_starts[i + 1])
                    .map(|idx| (p.columns[idx], c.values[idx]))
                    .collect()
            }
            None => (0..n).map(|j| (j, jac[i * n + j])).collect(),
        }
    };
    // Extrapolate no further than the model's fastest time scale, 1 / ||J||_inf: a fast
    // mode decays (or turns) within it, and a stiff model would otherwise be given the
    // scale of a transient that never happens.
    let rate: f64 = (0..n)
        .map(|i| row(i).iter().map(|(_, a)| a.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let h = if rate.is_finite() && rate > 0.0 {
        h.min(1.0 / rate)
    } else {
        h
    };
    (0..n)
        .map(|i| {
            let second: f64 = row(i).iter().map(|&(j, a)| a * dx0[j]).sum();
            scale(
                x0[i]
                    .abs()
                    .max(dx0[i].abs() * h)
                    .max(second.abs() * h * h / 2.0),
            )
        })
        .collect()
}

/// Drives a freshly made solver, or records why it could not be made.
macro_rules! start {
    ($run:expr, $eqn:expr, $B:ty, $make:expr) => {
        match $make {
            Ok(solver) => Some(drive::<$B, _, _>($run, $eqn, solver)),
            Err(e) => {
                $run.fail(
                    format!("the solver could not start: {e}"),
                    $run.fastest_state(),
                );
                None
            }
        }
    };
}

/// `integrate_dense` and `integrate_sparse`: one per linear-algebra backend (diffsol's
/// method constructors want concrete types). Each builds the problem, runs the chosen
/// method and returns diffsol's counts when a solver was made.
macro_rules! integrate_with {
    ($name:ident, $B:ty, $LS:ty) => {
        fn $name(
            run: &mut Run,
            eqn: ModelEqn<$B>,
            state_scale: &[f64],
            counters: &mut Counters,
        ) -> Option<SolverCounts> {
            let o = run.o;
            let nb = run.model.info().bonds.len();
            let mut builder = OdeBuilder::<<$B as Backend>::M>::new()
                .t0(0.0)
                .rtol(o.rtol)
                .atol(state_scale.iter().map(|s| o.atol * s).collect::<Vec<_>>());
            if eqn.solver_integrates_power() {
                builder = builder
                    .integrate_out(true)
                    .out_rtol(o.rtol)
                    .out_atol(vec![o.atol; 2 * nb]);
            }
            let mut problem = match builder.build_from_eqn(eqn) {
                Ok(p) => p,
                Err(e) => {
                    run.fail(format!("the solver could not be set up: {e}"), None);
                    return None;
                }
            };
            // Our own step budget is checked first, with a clearer message; diffsol's must not
            // end the run before it.
            problem.ode_options.max_number_timesteps = o.max_steps.saturating_add(16);
            problem.ode_options.min_timestep = min_step_at(0.0);
            let problem = &problem;
            let eqn = &problem.eqn;
            let steps = match o.method {
                Method::Tsit45 => start!(run, eqn, $B, problem.tsit45()),
                Method::Bdf => start!(run, eqn, $B, problem.bdf::<$LS>()),
                Method::Esdirk34 => start!(run, eqn, $B, problem.esdirk34::<$LS>()),
                Method::TrBdf2 => start!(run, eqn, $B, problem.tr_bdf2::<$LS>()),
            };
            *counters = eqn.counters.get();
            steps
        }
    };
}
integrate_with!(integrate_dense, DenseBackend, NalgebraLU<f64>);
integrate_with!(integrate_sparse, SparseBackend, FaerSparseLU<f64>);

/// The shortest step the solver may take at time `t`: a few units of rounding of `t`,
/// and at the start a step far below any time scale of a physical model.
fn min_step_at(t: f64) -> f64 {
    (16.0 * f64::EPSILON * t.abs()).max(1e-200)
}

/// The bond power `[|e f|..., e f...]` integrated over one accepted step of an implicit
/// method: 3-point Gauss-Legendre on the method's interpolant of the step (the
/// polynomial its error control accepted), one instrumented model evaluation per node;
/// `|e f|` across a sign change integrated exactly ([`gauss_3_fast`],
/// [`abs_integral_across_roots`]).
struct Quadrature<B: Backend> {
    /// The interpolated state at a node.
    x: B::V,
    dx: Vec<f64>,
    effort: Vec<f64>,
    flow: Vec<f64>,
    /// Each bond's power at each node of the step (one vector per node, so that the
    /// loop over the bonds reads them in order).
    power: [Vec<f64>; 3],
    /// Each bond's `(integral p, integral |p|)` over the step on [-1, 1]
    /// ([`gauss_3_fast`]), NaN in the second where the exact integration across
    /// roots is still to be done.
    signed_step: Vec<f64>,
    abs_step: Vec<f64>,
    /// Instrumented evaluations made.
    evals: usize,
}

/// Gauss-Legendre nodes on [-1, 1] and their weights (3 points: exact to degree 5).
const GAUSS_3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

impl<B: Backend> Quadrature<B> {
    fn new(model: &dyn Model, x: B::V) -> Self {
        let nb = model.info().bonds.len();
        Quadrature {
            dx: vec![0.0; B::slice(&x).len()],
            x,
            effort: vec![0.0; nb],
            flow: vec![0.0; nb],
            power: [vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]],
            signed_step: vec![0.0; nb],
            abs_step: vec![0.0; nb],
            evals: 0,
        }
    }

    /// Adds the integrals over `[t0, t1]` (the step just accepted) to `g`.
    fn add_step<'s, E, S>(
        &mut self,
        solver: &S,
        model: &dyn Model,
        k: &[f64],
        t0: f64,
        t1: f64,
        g: &mut [f64],
    ) -> Result<(), String>
    where
        E: OdeEquations<T = f64, V = B::V, M = B::M> + 's,
        S: OdeSolverMethod<'s, E>,
    {
        let (mid, half) = ((t0 + t1) / 2.0, (t1 - t0) / 2.0);
        let nb = self.effort.len();
        let (abs, signed) = g.split_at_mut(nb);
        for (i, (node, _)) in GAUSS_3.into_iter().enumerate() {
            let t = mid + node * half;
            solver
                .interpolate_inplace(t, &mut self.x)
                .map_err(|e| format!("interpolation at t = {t} failed: {e}"))?;
            model.instrumented(
                t,
                B::slice(&self.x),
                k,
                &mut self.dx,
                &mut self.effort,
                &mut self.flow,
            );
            self.evals += 1;
            for ((p, e), f) in self.power[i].iter_mut().zip(&self.effort).zip(&self.flow) {
                *p = e * f;
            }
        }
        // Three passes, so that the first (every bond, every step) has no branch and
        // runs on vectors: the Gauss sums and the sign test; then the rare bonds whose
        // power changes sign inside the step; then the running integrals.
        let [p0, p1, p2] = &self.power;
        gauss_3_pass([p0, p1, p2], &mut self.signed_step, &mut self.abs_step);
        let any_exact = self.abs_step.iter().fold(false, |any, v| any | v.is_nan());
        for (bond, abs_step) in self.abs_step.iter_mut().enumerate() {
            if any_exact && abs_step.is_nan() {
                let (a, b, c) = quadratic_through_nodes(&[p0[bond], p1[bond], p2[bond]]);
                *abs_step = abs_integral_across_roots(a, b, c, self.signed_step[bond]);
            }
        }
        for (signed, signed_step) in signed.iter_mut().zip(&self.signed_step) {
            *signed += half * signed_step;
        }
        for (abs, abs_step) in abs.iter_mut().zip(&self.abs_step) {
            *abs += half * abs_step;
        }
        Ok(())
    }
}

/// `(integral p, integral |p|)` over `[-1, 1]` of the quadratic `q` through the power
/// at the three Gauss nodes. The first is the Gauss sum (exact for a power polynomial
/// of degree 5). The second is the same where `q` keeps its sign; where the power
/// changes sign inside the step, `|p|` has a kink that no quadrature rule
/// integrates to its order, so `|q|` is integrated exactly, piece by piece between
/// its roots ([`abs_integral_across_roots`]): the error at a sign change is then that
/// of the quadratic, not of the rule across the kink.
#[cfg(test)]
fn gauss_3_integrals(p: &[f64; 3]) -> (f64, f64) {
    let (signed, abs) = gauss_3_fast(p);
    if abs.is_nan() {
        let (a, b, c) = quadratic_through_nodes(p);
        (signed, abs_integral_across_roots(a, b, c, signed))
    } else {
        (signed, abs)
    }
}

/// [`gauss_3_fast`] for every bond: `p[node][bond]` in, the two integrals out. With
/// AVX2 where the processor has it (four bonds at a time instead of two; the same
/// operations, so the same bits: Rust never fuses a product and a sum).
fn gauss_3_pass(p: [&[f64]; 3], signed: &mut [f64], abs: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { gauss_3_pass_avx2(p, signed, abs) };
    }
    gauss_3_pass_inline(p, signed, abs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gauss_3_pass_avx2(p: [&[f64]; 3], signed: &mut [f64], abs: &mut [f64]) {
    gauss_3_pass_inline(p, signed, abs)
}

#[inline(always)]
fn gauss_3_pass_inline(p: [&[f64]; 3], signed: &mut [f64], abs: &mut [f64]) {
    let nodes = p[0].iter().zip(p[1]).zip(p[2]);
    for (((p0, p1), p2), (signed, abs)) in nodes.zip(signed.iter_mut().zip(abs)) {
        (*signed, *abs) = gauss_3_fast(&[*p0, *p1, *p2]);
    }
}

/// `q(x) = a x^2 + b x + c` through the power at the Gauss nodes `-s, 0, s`: `(a, b, c)`.
#[inline(always)]
fn quadratic_through_nodes(p: &[f64; 3]) -> (f64, f64, f64) {
    let s = GAUSS_3[2].0;
    (
        (p[0] + p[2] - 2.0 * p[1]) / (2.0 * s * s),
        (p[2] - p[0]) / (2.0 * s),
        p[1],
    )
}

/// `gauss_3_integrals` (the tests' reference: the two below combined) where `q` keeps
/// its sign over the step; the second value is
/// NaN where it may not (then [`abs_integral_across_roots`] decides).
///
/// Called for every bond on every step, so it has no branch (comparisons combined
/// with `&` and `|`, the result chosen by a select), and a loop of it over the bonds
/// runs on vectors.
#[inline(always)]
fn gauss_3_fast(p: &[f64; 3]) -> (f64, f64) {
    let (w_outer, w_centre) = (GAUSS_3[0].1, GAUSS_3[1].1);
    let signed = w_outer * (p[0] + p[2]) + w_centre * p[1];
    let (a, b, c) = quadratic_through_nodes(p);
    // The common case: the ends and the nodes agree in sign and the vertex, when
    // inside, does not cross zero. With all five values of one sign, q can only cross
    // zero at a vertex that bulges towards it (a > 0 above zero, a < 0 below) inside
    // the step (|vertex| = |b| / 2|a| < 1) and beyond zero (q(vertex) = c - b^2 / 4a of
    // the other sign, i.e. b^2 > 4 a c for either sign of a). A NaN anywhere fails
    // both sign tests, so it takes the exact path too.
    let (left, right) = (a - b + c, a + b + c);
    let above = (p[0] >= 0.0) & (p[1] >= 0.0) & (p[2] >= 0.0) & (left >= 0.0) & (right >= 0.0);
    let below = (p[0] <= 0.0) & (p[1] <= 0.0) & (p[2] <= 0.0) & (left <= 0.0) & (right <= 0.0);
    let dips = (above & (a > 0.0)) | (below & (a < 0.0));
    let crosses = dips & (b.abs() < 2.0 * a.abs()) & (b * b > 4.0 * a * c);
    let keeps_sign = (above | below) & !crosses;
    (signed, if keeps_sign { signed.abs() } else { f64::NAN })
}

/// `integral |q|` over `[-1, 1]` of `q(x) = a x^2 + b x + c`, exactly, piece by piece
/// between its roots inside the interval (`|signed|`, the Gauss sum, when it has
/// none): the rare case of [`gauss_3_fast`], kept out of its way.
#[cold]
#[inline(never)]
fn abs_integral_across_roots(a: f64, b: f64, c: f64, signed: f64) -> f64 {
    // The roots of q inside (-1, 1), in order.
    let mut roots = [0.0f64; 2];
    let mut n = 0;
    let mut push = |r: f64| {
        if r > -1.0 && r < 1.0 {
            roots[n] = r;
            n += 1;
        }
    };
    let scale = a.abs() + b.abs() + c.abs();
    if a.abs() <= 1e-12 * scale {
        if b != 0.0 {
            push(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc > 0.0 {
            // The stable form: no cancellation between -b and the root.
            let qq = -0.5 * (b + b.signum() * disc.sqrt());
            let (r1, r2) = (qq / a, if qq != 0.0 { c / qq } else { 0.0 });
            push(r1.min(r2));
            push(r1.max(r2));
        }
    }
    if n == 0 {
        return signed.abs();
    }
    let antiderivative = |x: f64| ((a / 3.0 * x + b / 2.0) * x + c) * x;
    let mut total = 0.0;
    let mut lo = -1.0;
    for &r in roots[..n].iter().chain([1.0].iter()) {
        total += (antiderivative(r) - antiderivative(lo)).abs();
        lo = r;
    }
    total
}

/// What diffsol's statistics say of a run.
#[derive(Clone, Copy, Debug, Default)]
struct SolverCounts {
    steps: usize,
    rejected: usize,
    lu_factorisations: usize,
    newton_iterations: usize,
}

fn drive<'s, B: Backend, E, S>(run: &mut Run, eqn: &ModelEqn<B>, mut solver: S) -> SolverCounts
where
    E: OdeEquations<T = f64, V = B::V, M = B::M> + 's,
    S: OdeSolverMethod<'s, E>,
{
    let stats = |s: &S| {
        let st = s.get_statistics();
        SolverCounts {
            steps: st.number_of_steps,
            rejected: st.number_of_error_test_failures,
            lu_factorisations: st.number_of_linear_solver_setups,
            newton_iterations: st.number_of_nonlinear_solver_iterations,
        }
    };
    let Some(mut tstop) = run.stops.next() else {
        return stats(&solver);
    };
    // The step's state and running integrals, reused from step to step.
    let mut x = run.last.1.clone();
    let mut g = run.last.2.clone();
    let mut quadrature = (!eqn.solver_integrates_power() && !g.is_empty())
        .then(|| Quadrature::<B>::new(run.model, solver.state().y.clone()));
    if let Err(e) = solver.set_stop_time(tstop) {
        run.fail(format!("the solver rejected the end time: {e}"), None);
        return stats(&solver);
    }
    loop {
        // A step too short to move t by more than rounding is a collapse, not progress:
        // the floor follows t itself (not t_end, so that a long run may still take the
        // short steps its start needs).
        let t_now = solver.state().t;
        *solver.config_mut().as_base_mut().minimum_timestep = min_step_at(t_now);
        if run.steps >= run.o.max_steps {
            let culprit = run.fastest_state();
            run.fail(
                format!(
                    "gave up after {} steps (the step limit; raise it with --max-steps)",
                    run.steps
                ),
                culprit,
            );
            break;
        }
        let reason = match solver.step() {
            Ok(r) => r,
            Err(e) => {
                let (message, state) = match eqn.nonfinite.get() {
                    Some(nf) => (
                        format!(
                            "{e}; {} of `{}` became {} at t = {} during a step",
                            if nf.in_state {
                                "the value"
                            } else {
                                "the derivative"
                            },
                            run.state_name(nf.state),
                            nf.value,
                            nf.t
                        ),
                        Some(nf.state),
                    ),
                    None => (format!("{e}"), run.fastest_state()),
                };
                run.fail(message, state);
                break;
            }
        };
        run.steps += 1;
        let (t_start, t) = (run.last.0, solver.state().t);
        x.copy_from_slice(B::slice(solver.state().y));
        match &mut quadrature {
            Some(q) => {
                g.copy_from_slice(&run.last.2);
                if let Err(message) = q.add_step(&solver, run.model, run.k, t_start, t, &mut g) {
                    run.fail(message, None);
                    break;
                }
            }
            None if !g.is_empty() => g.copy_from_slice(B::slice(solver.state().g)),
            None => {}
        }
        // The solver's own derivative at the new point: no extra model evaluation.
        if let Some((i, in_state, value)) = first_nonfinite(&x, B::slice(solver.state().dy)) {
            let message = if in_state {
                format!(
                    "the value of `{}` became {value} in the step to t = {t}",
                    run.state_name(i)
                )
            } else {
                // The solver's derivative is its own arithmetic: ask the model before
                // blaming it.
                let mut dx = vec![0.0; x.len()];
                run.model.derivatives(t, &x, run.k, &mut dx);
                if dx[i].is_finite() {
                    format!(
                        "the solver's arithmetic overflowed in the step to t = {t}: its \
                         derivative of `{}` is {value}, the model's is {:e} (numbers this \
                         large need a larger --atol, or the model in larger units)",
                        run.state_name(i),
                        dx[i]
                    )
                } else {
                    format!(
                        "the derivative of `{}` became {} in the step to t = {t}",
                        run.state_name(i),
                        dx[i]
                    )
                }
            };
            run.fail(message, Some(i));
            break;
        }
        if let Some(b) = (!all_finite(&g))
            .then(|| g.iter().position(|v| !v.is_finite()))
            .flatten()
        {
            let nb = g.len() / 2;
            let bond = &run.model.info().bonds[b % nb].name;
            let message = format!("the power on bond `{bond}` became non-finite by t = {t}");
            let culprit = run.fastest_state();
            run.fail(message, culprit);
            break;
        }
        if let Err(message) = run.emit::<B, E, S>(&solver, t, &x) {
            run.fail(message, None);
            break;
        }
        // The new step becomes the last good one; its buffers take the old one's.
        run.last.0 = t;
        std::mem::swap(&mut run.last.1, &mut x);
        std::mem::swap(&mut run.last.2, &mut g);
        if run.times.len() >= run.max_samples && run.o.output == Output::EveryStep {
            run.fail(
                format!(
                    "the sample limit was reached: {} samples ({MAX_SAMPLE_VALUES:e} numbers); \
                     write a grid with --dt, or a shorter run",
                    run.times.len()
                ),
                None,
            );
            break;
        }
        if matches!(reason, OdeSolverStopReason::TstopReached) {
            let (_, x, g) = &run.last;
            if tstop == run.from {
                run.g_from = Some((g.clone(), x.clone()));
            }
            if tstop == run.to {
                run.g_to = Some((g.clone(), x.clone()));
            }
            match run.stops.next() {
                Some(t) => tstop = t,
                None => break,
            }
            if let Err(e) = solver.set_stop_time(tstop) {
                run.fail(format!("the solver rejected a stop time: {e}"), None);
                break;
            }
        }
    }
    run.quadrature_evals = quadrature.map_or(0, |q| q.evals);
    // After a failure, the last good state ends the samples.
    if run.failure.is_some() {
        let (t, x, _) = run.last.clone();
        if run.times.last().is_none_or(|&tl| tl < t) {
            run.push(t, x);
        }
    }
    stats(&solver)
}

#[cfg(test)]
mod tests {
    use super::gauss_3_integrals;

    /// The power at the Gauss nodes of `p(x)` on [-1, 1].
    /// A small deterministic generator (xorshift64) of numbers in [-1, 1).
    fn uniform_in_minus_one_one(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn at_nodes(p: impl Fn(f64) -> f64) -> [f64; 3] {
        let s = (0.6f64).sqrt();
        [p(-s), p(0.0), p(s)]
    }

    #[test]
    fn the_activity_of_a_step_agrees_with_a_fine_midpoint_sum_of_the_quadratic() {
        // Node values of every sign pattern and curvature: the fast sign test must
        // never take a crossing for none.
        let mut next = uniform_in_minus_one_one(0x2545_f491_4f6c_dd1d);
        let s = (0.6f64).sqrt();
        for _ in 0..2000 {
            let p = [next(), next() + 0.5 * next(), next()];
            let (c, b, a) = (
                p[1],
                (p[2] - p[0]) / (2.0 * s),
                (p[0] + p[2] - 2.0 * p[1]) / (1.2),
            );
            let cells = 20_000;
            let fine: f64 = (0..cells)
                .map(|i| {
                    let x = -1.0 + (i as f64 + 0.5) * 2.0 / cells as f64;
                    ((a * x + b) * x + c).abs() * 2.0 / cells as f64
                })
                .sum();
            let (_, abs) = super::gauss_3_integrals(&p);
            assert!((abs - fine).abs() < 1e-6, "{p:?}: {abs} against {fine}");
        }
    }

    #[test]
    fn the_vectorised_pass_over_the_bonds_gives_the_scalar_results_to_the_bit() {
        // Node values of every sign, some NaN, in lengths that leave vector remainders.
        let mut next = uniform_in_minus_one_one(0x9e37_79b9_7f4a_7c15);
        for n in [1, 2, 3, 5, 8, 118, 237] {
            let p: Vec<Vec<f64>> = (0..3)
                .map(|_| {
                    (0..n)
                        .map(|_| match next() {
                            v if v > 0.95 => f64::NAN,
                            v if v > 0.9 => 0.0,
                            v => v * 1e3,
                        })
                        .collect()
                })
                .collect();
            let (mut signed, mut abs) = (vec![0.0; n], vec![0.0; n]);
            super::gauss_3_pass([&p[0], &p[1], &p[2]], &mut signed, &mut abs);
            for b in 0..n {
                let (s, a) = super::gauss_3_fast(&[p[0][b], p[1][b], p[2][b]]);
                assert_eq!(s.to_bits(), signed[b].to_bits(), "n {n}, bond {b}");
                assert_eq!(a.to_bits(), abs[b].to_bits(), "n {n}, bond {b}");
            }
        }
    }

    #[test]
    fn the_activity_of_a_step_is_exact_across_sign_changes_of_a_quadratic() {
        // x^2 - 1/4: two sign changes; integral 1/6, integral of |.| 1/2 (the Gauss
        // sum of |p| at the nodes would give 0.611).
        let (signed, abs) = gauss_3_integrals(&at_nodes(|x| x * x - 0.25));
        assert!((signed - 1.0 / 6.0).abs() < 1e-15, "{signed}");
        assert!((abs - 0.5).abs() < 1e-15, "{abs}");
        // x - 0.3: one sign change; |.| integrates to (1.3^2 + 0.7^2) / 2.
        let (signed, abs) = gauss_3_integrals(&at_nodes(|x| x - 0.3));
        assert!((signed + 0.6).abs() < 1e-15, "{signed}");
        assert!((abs - 1.09).abs() < 1e-15, "{abs}");
        // Positive at the ends and the nodes, negative between the roots 0.4 and 0.6:
        // |.| adds twice the dip, 8 (0.2)^3 / 6.
        let (signed, abs) = gauss_3_integrals(&at_nodes(|x| 8.0 * (x - 0.4) * (x - 0.6)));
        assert!(
            (signed - 8.0 * (2.0 / 3.0 + 0.48)).abs() < 1e-14,
            "{signed}"
        );
        let dip = 8.0 * 0.2f64.powi(3) / 6.0;
        assert!((abs - (signed + 2.0 * dip)).abs() < 1e-14, "{abs}");
        // No sign change: the Gauss rule, exact to degree 5.
        let p = |x: f64| 2.0 + x.powi(5) - x.powi(4);
        let (signed, abs) = gauss_3_integrals(&at_nodes(p));
        assert!((signed - (4.0 - 0.4)).abs() < 1e-14, "{signed}");
        assert_eq!(signed, abs);
        // A negative power without roots: |.| is minus the integral.
        let (signed, abs) = gauss_3_integrals(&at_nodes(|x| -1.0 - x * x));
        assert!((signed + 2.0 + 2.0 / 3.0).abs() < 1e-15 && abs == -signed);
    }
}
