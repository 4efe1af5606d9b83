//! bgc's runtime: what every generated simulator links against.
//!
//! - [`model`]: the [`Model`] trait that generated code, the interpreter and
//!   hand-written reference models implement, and the metadata that names things.
//! - [`scalar`]: `f64` and dual numbers, so one equation sequence gives values and
//!   exact Jacobians.
//! - [`math`]: the functions the `.bg` language offers (tables, saturation, beam mode
//!   shapes), generic over [`Scalar`].
//! - [`beam`]: free-free Euler-Bernoulli beam modes, analytic and finite-element.
//! - [`solve`]: integration with diffsol, bond activity integrated by the solver.
//! - [`equilibrium`]: static equilibrium as an initial state.
//! - [`activity`]: relative activity, conditioning, partitions, groups, power balance.
//! - [`sweep`]: parameter sweeps in one process, in parallel, resumable, sharded, with
//!   maps.
//! - [`cli`]: the standard simulator command line (`simulate`, `activity`, `sweep`).
//! - [`compare`]: residual sums of two models' outputs, integrated in one solve.
//! - [`linearize`]: linearisation about an operating point, modes, frequencies.
//! - [`doe`]: designs of experiments, response surfaces, validity-zone search.

pub mod activity;
pub mod beam;
pub mod cli;
pub mod compare;
pub mod doe;
pub mod equilibrium;
pub mod linearize;
pub mod math;
pub mod model;
pub mod scalar;
pub mod solve;
pub mod sweep;

pub use model::{
    BondInfo, ElementInfo, ElementKind, GroupInfo, InitialCondition, Model, ModelInfo,
    ParameterInfo, SignalSource, StateInfo, StateKind,
};
pub use scalar::{Dual, Scalar};
