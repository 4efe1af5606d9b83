//! `--stats` of `simulate` and `activity`: what the solver did in the run, and what one
//! right-hand side and one Jacobian cost, printed to standard error after the run.
//!
//! ```text
//! stats: bdf, dense LU, dense Jacobian, 2 states
//!   run                     cpu 0.001 s, wall 0.013 s
//!   accepted steps          1266
//!   rejected steps          0
//!   right-hand sides        1456
//!   Jacobians               26
//!   LU factorisations       107
//!   Newton iterations       1454
//!   bond-power evaluations  3798
//!   per right-hand side     cpu 1.467e-7 s, wall 4.153e-7 s, 523889 calls
//!   per Jacobian            cpu 3.148e-7 s, wall 9.156e-7 s, 218442 calls (2.1 right-hand sides)
//! ```
//!
//! (`bgc simulate models/msd.bg --interpret --stats`, on a loaded machine.) `run` is
//! the time of the integration itself (from the initial state to the samples and the
//! bond measurement), read before and after it. The `per` times are means over a loop
//! of about [`BUDGET`] each at the run's initial state (`crate::solve::evaluation_cost`),
//! made after the run, so the solver's loop is timed by nothing; the Jacobian is the
//! one the run used (dense, or compressed and written into the sparse matrix), and its
//! cost is also given in right-hand sides. `cpu` is the thread's CPU time (absent
//! where the system does not tell it), the figure to compare on a loaded machine.
//! Jacobians can be fewer than LU factorisations: the implicit methods refactorise
//! with a new step size without a new Jacobian.

use std::time::Duration;

use crate::model::Model;
use crate::solve::{
    evaluation_cost, EvaluationCost, JacobianKind, LinearAlgebra, Simulation, SolveOptions, Timing,
};

/// How long each evaluation is repeated.
const BUDGET: Duration = Duration::from_millis(200);

/// Prints the run's counts and the evaluation cost of `model` for `options`.
/// `run_time`: the seconds of wall and CPU time the run took (`simulate` itself).
pub(crate) fn print_stats(
    model: &dyn Model,
    k: &[f64],
    options: &SolveOptions,
    sim: &Simulation,
    run_time: (f64, Option<f64>),
) {
    let cost = evaluation_cost(model, k, options, BUDGET);
    eprint!(
        "{}",
        render(model, options, sim, run_time, cost.as_ref().ok())
    );
    if let Err(e) = cost {
        eprintln!("  (the evaluations could not be timed: {e})");
    }
}

fn render(
    model: &dyn Model,
    options: &SolveOptions,
    sim: &Simulation,
    run_time: (f64, Option<f64>),
    cost: Option<&EvaluationCost>,
) -> String {
    let s = &sim.stats;
    let mut out = format!("stats: {}", options.method.name());
    if let Some(c) = cost {
        let algebra = match c.algebra {
            LinearAlgebra::Dense => "dense LU",
            LinearAlgebra::Sparse => "sparse LU",
        };
        let jacobian = match c.jacobian_kind {
            JacobianKind::Dense => "dense Jacobian".to_string(),
            JacobianKind::Compressed { passes } => {
                format!("compressed Jacobian ({passes} passes)")
            }
        };
        if c.jacobian.is_some() {
            out += &format!(", {algebra}, {jacobian}");
        }
    }
    out += &format!(", {} states\n", model.info().states.len());
    let (wall, cpu) = run_time;
    let cpu = cpu.map_or(String::new(), |c| format!("cpu {c:.3} s, "));
    out += &format!("  {:<22}  {cpu}wall {wall:.3} s\n", "run");
    for (what, count) in [
        ("accepted steps", s.steps),
        ("rejected steps", s.rejected_steps),
        ("right-hand sides", s.rhs_evals),
        ("Jacobians", s.jacobian_evals),
        ("LU factorisations", s.lu_factorisations),
        ("Newton iterations", s.newton_iterations),
        ("bond-power evaluations", s.power_evals),
    ] {
        out += &format!("  {what:<22}  {count}\n");
    }
    if let Some(c) = cost {
        out += &format!("  {:<22}  {}\n", "per right-hand side", timing(&c.rhs));
        match &c.jacobian {
            Some(j) => {
                let ratio = j.cpu.zip(c.rhs.cpu).unwrap_or((j.wall, c.rhs.wall));
                out += &format!(
                    "  {:<22}  {} ({:.1} right-hand sides)\n",
                    "per Jacobian",
                    timing(j),
                    ratio.0 / ratio.1
                );
            }
            None => {
                out += &format!(
                    "  {:<22}  - ({} uses none)\n",
                    "per Jacobian",
                    options.method.name()
                )
            }
        }
    }
    out
}

fn timing(t: &Timing) -> String {
    let cpu = t.cpu.map_or(String::new(), |c| format!("cpu {c:.3e} s, "));
    format!("{cpu}wall {:.3e} s, {} calls", t.wall, t.calls)
}
