//! Elaboration: text standing in for a file in the seed corpus' folder (so that its
//! imports and tables resolve) elaborates to a graph or to errors, never a panic.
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
    let (graph, diags) = elaborate_source(&mut sources, id, &[]);
    assert!(graph.is_some() || has_errors(&diags));
    let _ = bgc_lang::render_diagnostics(&sources, &diags);
});
