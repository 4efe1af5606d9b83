//! bgc's runtime: what every generated simulator links against.
//!
//! - [`model`]: the [`Model`] trait that generated code, the interpreter and
//!   hand-written reference models implement, and the metadata that names things.
//! - [`scalar`]: `f64` and dual numbers, so one equation sequence gives values and
//!   exact Jacobians.
//! - [`sparsity`]: Jacobian sparsity patterns, column groups, compressed evaluation.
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
//! - [`suggest`]: "did you mean", for the compiler's and the simulator's messages.
//! - [`fmi`]: the FMI 2.0 C API over any model, for `bgc fmu`'s shared libraries.
//! - [`plot`]: SVG or PNG plots of outputs against time and of the activity report.
//!
//! Features: `solver` (default) brings [`solve`], [`equilibrium`] and the
//! finite-element beam (`beam::fe`); `cli` (default, implies `solver`) brings [`cli`]
//! and the studies it runs: [`sweep`], [`compare`], [`linearize`], [`doe`], [`plot`].
//! `fmi` (default, implies `solver`, no dependencies of its own) brings [`fmi`].
//! Without them the crate is the metadata, scalars, math and activity analysis that
//! the language crate needs, and builds neither diffsol nor clap.

pub mod activity;
pub mod beam;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "cli")]
pub mod compare;
#[cfg(feature = "cli")]
pub mod doe;
#[cfg(feature = "solver")]
pub mod equilibrium;
#[cfg(feature = "fmi")]
pub mod fmi;
#[cfg(feature = "cli")]
pub mod linearize;
pub mod math;
pub mod model;
#[cfg(feature = "cli")]
pub mod plot;
pub mod scalar;
#[cfg(feature = "solver")]
pub mod solve;
pub mod sparsity;
pub mod suggest;
#[cfg(feature = "cli")]
pub mod sweep;
pub mod text;

pub use model::{
    BondInfo, BondUnits, ElementInfo, ElementKind, GroupInfo, InitialCondition, Model, ModelInfo,
    ParameterInfo, QuantityUnits, SignalSource, StateInfo, StateKind,
};
pub use scalar::{Dual, Scalar};
