//! Elaboration: from the syntax tree of a model file (and the files it imports) to one
//! flat [`Graph`]. See [`graph`] for what the result guarantees.

pub mod graph;
pub use graph::*;
