//! Parser: any bytes, as UTF-8 text where they are, must give a tree or diagnostics,
//! never a panic; rendering the diagnostics must not panic either.
#![no_main]

use bgc_lang::diagnostic::Sources;
use bgc_lang::parse::parse;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut sources = Sources::default();
    let id = sources.add("fuzz.bg", text.to_string());
    let (file, diags) = parse(id, text);
    assert!(file.is_some() || !diags.is_empty());
    let _ = bgc_lang::render_diagnostics(&sources, &diags);
});
