//! Prints the elaborated graph of a `.bg` file (a development aid).
fn main() {
    let path = std::env::args().nth(1).expect("usage: bgdump FILE");
    let mut sources = bgc_lang::diagnostic::Sources::default();
    let (g, d) = bgc_lang::elaborate::elaborate_file(&mut sources, path.as_ref(), &[]);
    eprint!("{}", bgc_lang::render_diagnostics(&sources, &d));
    if let Some(g) = g {
        print!("{}", bgc_lang::elaborate::dump(&g));
    }
}
