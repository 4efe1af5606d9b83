//! Elaboration: from the syntax tree of a model file (and the files it imports) to one
//! flat [`Graph`]. See [`graph`] for what the result guarantees.
//!
//! Elaboration runs in phases over a tree of scopes (the model, every submodel
//! instance, every beam, every loop iteration):
//! 1. *declare*: walk the statements, evaluate `const`s and loop bounds, unroll loops,
//!    instantiate submodels and beams, load tables, and give every declared thing its
//!    hierarchical name (duplicates are reported here);
//! 2. *connect*: resolve bond ends to elements (ports of instances only), attach bonds
//!    and put 2-port bonds in port order;
//! 3. *resolve*: resolve every expression to [`Quantity`] leaves and check what each
//!    kind of expression may read;
//! 4. *order*: sort parameters and signals by dependency (cycles are errors), flatten
//!    groups, and assemble the [`Graph`].
//!
//! Every problem found is reported; the graph is returned only when there is no error.

mod beam;
pub mod dump;
mod elab;
pub mod graph;
mod table;
mod valid;

pub use dump::{dump, expr_string};
pub use graph::*;

use crate::diagnostic::{Diagnostic, FileId, Sources, Span};
use std::path::Path;

/// Reads `path` (and every file it imports, and every CSV table) into `sources` and
/// elaborates its `model`. `consts` override `const`s declared at file or model level.
pub fn elaborate_file(
    sources: &mut Sources,
    path: &Path,
    consts: &[(String, f64)],
) -> (Option<Graph>, Vec<Diagnostic>) {
    match read_source(path) {
        Ok(text) => {
            let id = sources.add(path, text);
            elaborate_source(sources, id, consts)
        }
        Err(msg) => {
            let id = sources.add(path, String::new());
            (
                None,
                vec![Diagnostic::error(
                    format!("cannot read `{}`: {msg}", path.display()),
                    Span::new(id, 0, 0),
                    "this file",
                )],
            )
        }
    }
}

/// Elaborates a file already in `sources` (imports and tables are read relative to its
/// path).
pub fn elaborate_source(
    sources: &mut Sources,
    file: FileId,
    consts: &[(String, f64)],
) -> (Option<Graph>, Vec<Diagnostic>) {
    let (graph, diags) =
        crate::diagnostic::with_big_stack(file, move || elab::run(sources, file, consts));
    if let Some(g) = &graph {
        debug_assert_eq!(
            g.validate(),
            Ok(()),
            "the elaborator broke a graph guarantee"
        );
    }
    (graph, diags)
}

/// Reads a text file; a file that is not UTF-8 is an error, not a panic.
pub(crate) fn read_source(path: &Path) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}
