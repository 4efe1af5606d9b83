//! The test corpora: every `tests/valid/*.bg` elaborates without errors (snapshot of
//! the graph dump and any warnings); every `tests/invalid/*.bg` has errors (snapshot
//! of the rendered diagnostics).
//!
//! Each invalid file says in its header what it tests and which diagnostics it
//! expects, one `// expect: error: ...` line each; the test checks every one of them
//! appears in the rendered diagnostics (the snapshot pins the rest: spans, notes).

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::{dump, elaborate_file, Graph};
use bgc_lang::render_diagnostics;
use std::path::{Path, PathBuf};

mod common;
use common::{bg_files, check_expectations};

/// Consts given on the command line, from a `// consts: a=1 b=2` first line.
fn consts_of(path: &Path) -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let Some(rest) = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("// consts:"))
    else {
        return Vec::new();
    };
    rest.split_whitespace()
        .filter_map(|kv| {
            let (k, v) = kv.split_once('=')?;
            Some((k.to_string(), v.parse().ok()?))
        })
        .collect()
}

/// The guarantees documented in `elaborate/graph.rs` (`Graph::validate`), checked on
/// every valid graph: release test builds skip the debug-build check in elaboration.
fn check_graph_guarantees(g: &Graph, path: &Path) {
    if let Err(broken) = g.validate() {
        panic!("{}: {}", path.display(), broken.join("; "));
    }
}

#[test]
fn valid_models_elaborate() {
    let files = bg_files("tests/valid");
    assert!(files.len() >= 5, "valid corpus missing");
    for path in files {
        let mut sources = Sources::default();
        let (graph, diags) = elaborate_file(&mut sources, &path, &consts_of(&path));
        let rendered = render_diagnostics(&sources, &diags);
        assert!(!has_errors(&diags), "{}:\n{rendered}", path.display());
        let graph = graph.expect("no errors, so a graph");
        check_graph_guarantees(&graph, &path);
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let mut text = dump(&graph);
        if !diags.is_empty() {
            text.push_str("\nwarnings:\n");
            text.push_str(&rendered);
        }
        insta::assert_snapshot!(format!("valid_{name}"), text);
    }
}

#[test]
fn invalid_models_report_errors() {
    let files = bg_files("tests/invalid");
    assert!(files.len() >= 15, "invalid corpus missing");
    for path in files {
        let mut sources = Sources::default();
        let (graph, diags) = elaborate_file(&mut sources, &path, &consts_of(&path));
        let rendered = render_diagnostics(&sources, &diags);
        assert!(has_errors(&diags), "{} has no errors", path.display());
        assert!(
            graph.is_none(),
            "{}: a graph despite errors",
            path.display()
        );
        check_expectations(&path, &rendered);
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(format!("invalid_{name}"), rendered);
    }
}

#[test]
fn the_three_models_elaborate() {
    for m in ["msd", "rlc", "quarter_car"] {
        let path = PathBuf::from(format!("../models/{m}.bg"));
        let mut sources = Sources::default();
        let (graph, diags) = elaborate_file(&mut sources, &path, &[]);
        let rendered = render_diagnostics(&sources, &diags);
        assert!(diags.is_empty(), "{m}: {rendered}");
        let graph = graph.expect("valid");
        check_graph_guarantees(&graph, &path);
        insta::assert_snapshot!(format!("model_{m}"), dump(&graph));
    }
}
