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
mod read;
mod table;
mod valid;

pub use dump::{dump, expr_string};
pub use graph::*;
pub use read::{ReadPolicy, MAX_MODEL_BYTES, MAX_TABLE_BYTES};

use crate::diagnostic::{Diagnostic, FileId, Sources, Span};
use std::path::Path;

/// Reads `path` (and every file it imports, and every CSV table) into `sources` and
/// elaborates its `model`. `consts` override `const`s declared at file or model level.
/// Reads follow [`ReadPolicy::process_default`], regular files only, within
/// [`MAX_MODEL_BYTES`] and [`MAX_TABLE_BYTES`].
pub fn elaborate_file(
    sources: &mut Sources,
    path: &Path,
    consts: &[(String, f64)],
) -> (Option<Graph>, Vec<Diagnostic>) {
    elaborate_file_with(sources, path, consts, ReadPolicy::process_default())
}

/// [`elaborate_file`] with an explicit [`ReadPolicy`].
pub fn elaborate_file_with(
    sources: &mut Sources,
    path: &Path,
    consts: &[(String, f64)],
    policy: ReadPolicy,
) -> (Option<Graph>, Vec<Diagnostic>) {
    match read::read_text(path, read::FileKind::Model { used: 0 }) {
        Ok(text) => {
            let id = sources.add(path, text);
            elaborate_source_with(sources, id, consts, policy)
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
/// path, under [`ReadPolicy::process_default`]).
pub fn elaborate_source(
    sources: &mut Sources,
    file: FileId,
    consts: &[(String, f64)],
) -> (Option<Graph>, Vec<Diagnostic>) {
    elaborate_source_with(sources, file, consts, ReadPolicy::process_default())
}

/// [`elaborate_source`] with an explicit [`ReadPolicy`].
pub fn elaborate_source_with(
    sources: &mut Sources,
    file: FileId,
    consts: &[(String, f64)],
    policy: ReadPolicy,
) -> (Option<Graph>, Vec<Diagnostic>) {
    let (graph, diags) =
        crate::diagnostic::with_big_stack(file, move || elab::run(sources, file, consts, policy));
    if let Some(g) = &graph {
        debug_assert_eq!(
            g.validate(),
            Ok(()),
            "the elaborator broke a graph guarantee"
        );
    }
    (graph, diags)
}
