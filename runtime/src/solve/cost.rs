//! What one right-hand side and one Jacobian of a model cost, as the solver calls them.
//!
//! [`evaluation_cost`] builds the same equations [`super::simulate`] would for the
//! options (the right-hand side instrumented or not, the dense or compressed Jacobian
//! written into the dense or sparse matrix of the chosen linear algebra) and times
//! their calls at the run's initial state, each repeated until a time budget has
//! passed. It is a measurement made on request after a run (`--stats`), never inside
//! one: the solver's own loop carries no clock.
//!
//! The CPU time per call is the thread's own (Linux: `/proc/thread-self/schedstat`), the
//! figure that stays comparable on a machine shared with other work, where the wall
//! time per call also counts the time other processes held the core.

use std::time::{Duration, Instant};

use diffsol::{Matrix, NonLinearOp, NonLinearOpJacobian, OdeEquations, Op, Vector};

use super::eqn::{Backend, DenseBackend, ModelEqn, SparseBackend};
use super::{
    compressed_jacobian, initial_state, requested_linear_algebra, LinearAlgebra, Method,
    SolveError, SolveOptions,
};
use crate::model::Model;

/// The mean cost of one call, over `calls` calls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    pub calls: usize,
    /// Seconds of wall time per call.
    pub wall: f64,
    /// Seconds of this thread's CPU time per call, where the system tells it.
    pub cpu: Option<f64>,
}

/// How the solver's Jacobian is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianKind {
    /// [`Model::jacobian`]: the dense matrix (generated and interpreted models: one
    /// forward pass per state).
    Dense,
    /// The compressed Jacobian: one forward pass per group of structurally orthogonal
    /// columns (`crate::sparsity`).
    Compressed { passes: usize },
}

/// The cost of a model's evaluations as a run with given options makes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvaluationCost {
    /// The right-hand side ([`Model::derivatives`]; [`Model::instrumented`] for the
    /// explicit method, whose stages keep the bond power).
    pub rhs: Timing,
    /// The Jacobian written into the solver's matrix; `None` for the explicit method,
    /// which uses none.
    pub jacobian: Option<Timing>,
    pub jacobian_kind: JacobianKind,
    /// The linear algebra of the implicit methods (dense for the explicit one).
    pub algebra: LinearAlgebra,
}

/// Times the right-hand side and the Jacobian of `model` (parameters `k`) at the
/// initial state `options` gives, each for about `budget` of wall time (and at least
/// one call after a first, untimed one). The linear algebra and the Jacobian are those
/// [`super::simulate`] chooses for the same options and environment.
pub fn evaluation_cost(
    model: &dyn Model,
    k: &[f64],
    options: &SolveOptions,
    budget: Duration,
) -> Result<EvaluationCost, SolveError> {
    let requested = requested_linear_algebra()?;
    let x0 = initial_state(model, k, &options.initial)?;
    let compressed = compressed_jacobian(model, requested);
    let jacobian_kind = match &compressed {
        Some(c) => JacobianKind::Compressed {
            passes: c.groups.count,
        },
        None => JacobianKind::Dense,
    };
    let algebra = LinearAlgebra::choose(options.method, x0.len(), compressed.as_ref(), requested);
    let explicit = options.method == Method::Tsit45;
    let (rhs, jacobian) = match algebra {
        LinearAlgebra::Dense => time_equations(
            &ModelEqn::<DenseBackend>::new(model, k, x0.clone(), explicit, compressed),
            &x0,
            explicit,
            budget,
        ),
        LinearAlgebra::Sparse => time_equations(
            &ModelEqn::<SparseBackend>::new(model, k, x0.clone(), explicit, compressed),
            &x0,
            explicit,
            budget,
        ),
    };
    Ok(EvaluationCost {
        rhs,
        jacobian,
        jacobian_kind,
        algebra,
    })
}

/// The solver's calls of `eqn` at its initial state (`t = 0`), timed.
fn time_equations<B: Backend>(
    eqn: &ModelEqn<'_, B>,
    x0: &[f64],
    explicit: bool,
    budget: Duration,
) -> (Timing, Option<Timing>) {
    let n = eqn.nstates();
    let ctx = eqn.context().clone();
    let mut x = B::V::zeros(n, ctx.clone());
    B::slice_mut(&mut x).copy_from_slice(x0);
    let rhs = eqn.rhs();
    let mut dx = B::V::zeros(n, ctx.clone());
    let rhs_timing = time_calls(budget, || {
        // The state passes through `black_box` as well: otherwise the work that
        // depends only on it could be hoisted out of the timing loop.
        rhs.call_inplace(std::hint::black_box(&x), 0.0, &mut dx);
        std::hint::black_box(&mut dx);
    });
    if explicit {
        return (rhs_timing, None);
    }
    let mut jac = B::M::new_from_sparsity(n, n, rhs.jacobian_sparsity(), ctx);
    let jacobian_timing = time_calls(budget, || {
        rhs.jacobian_inplace(std::hint::black_box(&x), 0.0, &mut jac);
        std::hint::black_box(&mut jac);
    });
    (rhs_timing, Some(jacobian_timing))
}

/// Calls `call` in batches until `budget` has passed; the first call is not timed (it
/// finds the sparse matrix's positions, and warms the caches as a run's first steps
/// would). Each batch is sized from the mean so far so that the last one ends near
/// the budget, and the clocks are read only between batches.
fn time_calls(budget: Duration, mut call: impl FnMut()) -> Timing {
    call();
    let clock = Stopwatch::start();
    let (mut calls, mut batch) = (0usize, 1usize);
    loop {
        for _ in 0..batch {
            call();
        }
        calls += batch;
        let elapsed = clock.wall.elapsed();
        if elapsed >= budget {
            break;
        }
        let per_call = elapsed.as_secs_f64() / calls as f64;
        let left = (budget - elapsed).as_secs_f64();
        let fits = if per_call > 0.0 {
            (left / per_call).ceil() as usize
        } else {
            usize::MAX
        };
        batch = batch.saturating_mul(2).min(fits).max(1);
    }
    let (wall, cpu) = clock.seconds();
    Timing {
        calls,
        wall: wall / calls as f64,
        cpu: cpu.map(|c| c / calls as f64),
    }
}

/// Wall and CPU time since it was started: the CPU time of the thread that started
/// and reads it.
#[derive(Clone, Copy, Debug)]
pub struct Stopwatch {
    wall: Instant,
    cpu: Option<Duration>,
}

impl Stopwatch {
    pub fn start() -> Stopwatch {
        Stopwatch {
            cpu: thread_cpu_time(),
            wall: Instant::now(),
        }
    }

    /// Seconds of wall time and, where the system tells it, of the thread's CPU time.
    pub fn seconds(&self) -> (f64, Option<f64>) {
        let wall = self.wall.elapsed().as_secs_f64();
        let cpu = self
            .cpu
            .zip(thread_cpu_time())
            .map(|(a, b)| b.saturating_sub(a).as_secs_f64());
        (wall, cpu)
    }
}

/// The CPU time this thread has run, where the system tells it (Linux's scheduler
/// statistics: the first number of `/proc/thread-self/schedstat`, in nanoseconds).
fn thread_cpu_time() -> Option<Duration> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let nanos: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(nanos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timing_counts_every_call_and_ends_near_its_budget() {
        let mut made = 0usize;
        let budget = Duration::from_millis(20);
        let t = time_calls(budget, || {
            made += 1;
            std::thread::sleep(Duration::from_micros(200));
        });
        // The untimed first call is not counted.
        assert_eq!(t.calls + 1, made);
        assert!(t.wall >= 200e-6, "{t:?}");
        // A sleeping thread uses (almost) no CPU.
        if let Some(cpu) = t.cpu {
            assert!(cpu < t.wall, "{t:?}");
        }
    }
}
