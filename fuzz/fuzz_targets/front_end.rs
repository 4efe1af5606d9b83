//! The whole front end: parse, elaborate, causality, equations. Whatever the text, the
//! result is a system of equations or diagnostics, never a panic.
#![no_main]

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::elaborate_source;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut sources = Sources::default();
    let id = sources.add("../grammar/tests/valid/fuzz_input.bg", text.to_string());
    let (graph, mut diags) = elaborate_source(&mut sources, id, &[]);
    if let Some(graph) = graph {
        let (system, more) = bgc_lang::equations::derive(&graph);
        assert!(system.is_some() || has_errors(&more));
        diags.extend(more);
    }
    let _ = bgc_lang::render_diagnostics(&sources, &diags);
});
