//! The front end as one call: read a `.bg` file (and its imports and tables),
//! elaborate, assign causality and derive the causal equations.
//!
//! The units check runs under [`UnitsPolicy::process_default`] (`bgc --unit-check`),
//! relaxed by a model's own `units warn;`; its dimensions fill the system's
//! `ModelInfo::units`.
//!
//! Every user of the language (the code generator, the build-script API, `bgc check`,
//! `bgc equations`, `bgc simulate --interpret`) runs the pipeline through here, so the
//! stages are chained, and their diagnostics gathered and rendered, in one place.
//!
//! Guarantees:
//! - [`front_end`] runs the stages in order (parse and elaborate, the units check,
//!   causality and equations) and stops after the first stage with an error; [`FrontEnd::diagnostics`] holds every diagnostic of the stages that ran,
//!   and a graph or system is there only when no stage found an error.
//! - [`FrontEnd::files`] lists every file read, whether or not the model compiled: what
//!   a build script must watch.
//! - The rendered forms ([`compile_file`] and its variants) are the compiler's:
//!   `file:line:column`, what is wrong, a source excerpt.

use crate::diagnostic::{has_errors, render_diagnostics, Diagnostic, Sources};
use crate::elaborate::{elaborate_file, Graph};
use crate::equations::{derive, System};
use crate::units::{Dimensions, UnitsPolicy};
use std::path::{Path, PathBuf};

/// How far to run the front end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Until {
    /// Parse and elaborate: the [`Graph`].
    Graph,
    /// Also causality and equations: the [`System`].
    System,
}

/// What the front end produced from one file.
#[derive(Debug)]
pub struct FrontEnd {
    /// The texts read, for rendering diagnostics.
    pub sources: Sources,
    /// The elaborated graph (no error up to elaboration).
    pub graph: Option<Graph>,
    /// The causal equations (asked for, and no error in any stage).
    pub system: Option<System>,
    /// The checked dimensions of the graph's quantities (when it elaborated).
    pub dimensions: Option<Dimensions>,
    /// Every diagnostic found, errors and warnings.
    pub diagnostics: Vec<Diagnostic>,
}

impl FrontEnd {
    pub fn has_errors(&self) -> bool {
        has_errors(&self.diagnostics)
    }

    /// Every diagnostic, rendered with file, line, column and a source excerpt.
    pub fn rendered(&self) -> String {
        render_diagnostics(&self.sources, &self.diagnostics)
    }

    /// Every file read (the model, its imports, its CSV tables).
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.sources.files.iter().map(|f| f.path.as_path())
    }
}

/// Runs the front end on `path` up to `until`, `consts` overriding the file's
/// `const`s.
pub fn front_end(path: &Path, consts: &[(String, f64)], until: Until) -> FrontEnd {
    let mut sources = Sources::default();
    let (graph, diagnostics) = elaborate_file(&mut sources, path, consts);
    later_stages(sources, graph, diagnostics, until)
}

/// [`front_end`] on `text` held in memory, as if it were the contents of `path` (which
/// names it in diagnostics and against which its imports and tables resolve; it need
/// not exist): how a program checks a model it generated before writing it.
pub fn front_end_text(
    path: &Path,
    text: String,
    consts: &[(String, f64)],
    until: Until,
) -> FrontEnd {
    let mut sources = Sources::default();
    let id = sources.add(path, text);
    let (graph, diagnostics) = crate::elaborate::elaborate_source(&mut sources, id, consts);
    later_stages(sources, graph, diagnostics, until)
}

/// Causality and equations after elaboration, when asked for and elaboration found no
/// error.
fn later_stages(
    sources: Sources,
    graph: Option<Graph>,
    mut diagnostics: Vec<Diagnostic>,
    until: Until,
) -> FrontEnd {
    let graph = graph.filter(|_| !has_errors(&diagnostics));
    let dimensions = graph.as_ref().map(|g| {
        let (dims, more) = crate::units::check(g, &sources, UnitsPolicy::process_default());
        diagnostics.extend(more);
        dims
    });
    let graph = graph.filter(|_| !has_errors(&diagnostics));
    let system = match (&graph, &dimensions, until) {
        (Some(g), Some(dims), Until::System) => {
            let (system, more) = derive(g);
            diagnostics.extend(more);
            system.filter(|_| !has_errors(&diagnostics)).map(|mut s| {
                crate::units::annotate(&mut s.info, g, dims);
                s
            })
        }
        _ => None,
    };
    FrontEnd {
        sources,
        graph,
        system,
        dimensions,
        diagnostics,
    }
}

/// The causal equations of a `.bg` file, with `consts` overriding its `const`s.
/// `Err` holds every error (and warning) found, rendered with file, line, column and
/// a source excerpt.
pub fn compile_file(path: &Path, consts: &[(String, f64)]) -> Result<System, String> {
    compile_file_with_warnings(path, consts).map(|(s, _)| s)
}

/// [`compile_file`], also returning the rendered warnings of a model that compiled
/// (empty when there are none).
pub fn compile_file_with_warnings(
    path: &Path,
    consts: &[(String, f64)],
) -> Result<(System, String), String> {
    compile_file_tracked(path, consts, &mut Vec::new())
}

/// [`compile_file_with_warnings`], also appending to `files` every file that was read
/// (the model, its imports, its CSV tables), whether or not it compiled: what a build
/// script must watch.
pub fn compile_file_tracked(
    path: &Path,
    consts: &[(String, f64)],
    files: &mut Vec<PathBuf>,
) -> Result<(System, String), String> {
    let out = front_end(path, consts, Until::System);
    files.extend(out.files().map(Path::to_path_buf));
    compiled(out, path).map(|c| (c.system, c.warnings))
}

/// A model through every stage: the equations, and what the declarations say beyond
/// them (the graph: its comments; the checked dimensions).
#[derive(Debug)]
pub struct Compiled {
    pub graph: Graph,
    pub system: System,
    pub dimensions: Dimensions,
    /// The rendered warnings (empty when there are none).
    pub warnings: String,
}

/// [`compile_file_with_warnings`], keeping the graph and the dimensions too.
pub fn compile_file_with_graph(path: &Path, consts: &[(String, f64)]) -> Result<Compiled, String> {
    compiled(front_end(path, consts, Until::System), path)
}

fn compiled(mut out: FrontEnd, path: &Path) -> Result<Compiled, String> {
    let rendered = out.rendered();
    match (out.graph.take(), out.system.take(), out.dimensions.take()) {
        (Some(graph), Some(system), Some(dimensions)) => Ok(Compiled {
            graph,
            system,
            dimensions,
            warnings: rendered,
        }),
        _ if rendered.trim().is_empty() => Err(format!("{}: no model produced", path.display())),
        _ => Err(rendered.trim_end().to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model that exists only in memory is checked, and its diagnostics show the
    /// text in memory under the path it was given.
    #[test]
    fn text_in_memory_is_checked_and_rendered_from_memory() {
        let path = Path::new("/nonexistent/folder/reduced.bg");
        let text = "model m {\n    I mass = undefined_name;\n}\n".to_string();
        let fe = front_end_text(path, text, &[], Until::System);
        assert!(fe.has_errors() && fe.system.is_none());
        let rendered = fe.rendered();
        assert!(rendered.contains("reduced.bg:2:"), "{rendered}");
        assert!(rendered.contains("I mass = undefined_name;"), "{rendered}");

        let good =
            "model m {\n    Se s = 1;\n    1 j;\n    R r = 2;\n    s -> j;\n    j -> r;\n}\n";
        let fe = front_end_text(path, good.to_string(), &[], Until::System);
        assert!(!fe.has_errors(), "{}", fe.rendered());
    }
}
