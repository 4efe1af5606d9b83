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
//! - [`cli`]: the standard simulator command line (`simulate`, `activity`).
//!
//! Features: `solver` (default) brings [`solve`], [`equilibrium`] and the
//! finite-element beam (`beam::fe`); `cli` (default, implies `solver`) brings [`cli`].
//! Without them the crate is the metadata, scalars, math and activity analysis that
//! the language crate needs, and builds neither diffsol nor clap.

pub mod activity;
pub mod beam;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "solver")]
pub mod equilibrium;
pub mod math;
pub mod model;
pub mod scalar;
#[cfg(feature = "solver")]
pub mod solve;

pub use model::{
    BondInfo, ElementInfo, ElementKind, GroupInfo, InitialCondition, Model, ModelInfo,
    ParameterInfo, SignalSource, StateInfo, StateKind,
};
pub use scalar::{Dual, Scalar};
