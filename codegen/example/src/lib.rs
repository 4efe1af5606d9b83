//! An example of bgc's build-script API, and the crate of every compiled model.
//!
//! `build.rs` compiles `models/msd.bg` with [`bgc_codegen::compile_models`]; [`msd`]
//! includes it with [`bgc_codegen::include_model!`]. The same build script also
//! generates code for every test model into one crate, listed in [`registry`], so that
//! the differential tests build all of them with one cargo invocation.

/// The example: the mass-spring-damper of `models/msd.bg`, compiled by `build.rs`.
pub mod msd {
    bgc_codegen::include_model!("msd");
}

/// What a compiled model was generated from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// `bgc_codegen::samples::<name>()`, a system built by hand.
    Sample(&'static str),
    /// A `.bg` file (absolute path).
    File(&'static str),
    /// A random bond graph from [`random_graph::graph`] with this seed, written to
    /// the `.bg` file at `path`.
    Random { seed: u64, path: &'static str },
}

/// One model of the registry: its generated code, or why the front end rejected it
/// (reported by the tests, so that a broken model fails a test, not every build).
#[derive(Clone, Copy)]
pub struct Entry {
    pub module: &'static str,
    pub source: Source,
    pub model: Result<&'static dyn bgc_runtime::Model, &'static str>,
}

pub mod random_graph;

/// Every model `build.rs` compiled: samples, the files in `models/` (of the repository
/// and of this crate) and random bond graphs.
pub mod registry {
    include!(concat!(env!("OUT_DIR"), "/registry.rs"));
}
