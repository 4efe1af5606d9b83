//! Causal equations: from a graph with assigned causality to the ordered assignments
//! of the [`ir`].

pub mod ir;
pub use ir::*;
