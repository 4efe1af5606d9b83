//! The whole `.bg` language, from text to causal equations (this crate lives in
//! `grammar/`, but holds every stage, not only the pest grammar: see `grammar/README.md`).
//!
//! The pipeline, one module a stage, each owning its data types and returning every
//! diagnostic it found:
//!
//! 1. [`parse`]: text -> syntax tree with spans (pest).
//! 2. [`elaborate`]: syntax trees -> one flat [`elaborate::Graph`] (submodels,
//!    imports, loops, beams, parameters, groups, tables).
//! 3. [`causality`]: graph -> causal strokes on every bond (SCAP).
//! 4. [`equations`]: graph + causality -> [`equations::System`], ordered assignments.
//! 5. [`interpret`]: evaluates a `System` directly; implements `bgc_runtime::Model`.
//!
//! Between 2 and 3, [`units`] checks the graph's dimensions (unit errors).
//!
//! [`diagnostic`], [`expr`] (with the meaning of every operator,
//! [`expr::semantics`]) and [`ident`] (the one identifier sanitiser) are shared by all
//! stages; [`driver`] runs stages 1-4 on a file
//! for every caller (the code generator, the `bgc` command).

pub mod causality;
pub mod diagnostic;
pub mod driver;
pub mod elaborate;
pub mod equations;
pub mod expr;
pub mod ident;
mod index;
pub mod interpret;
pub mod parse;
pub mod reduce;
pub mod units;

pub use diagnostic::render_diagnostics;
