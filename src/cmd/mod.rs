//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> ExitCode`.
//! Exit codes: 0 success, 1 the model or the run has errors, 2 usage error.

pub mod activity;
pub mod beam;
pub mod build;
pub mod check;
pub mod compare;
pub mod design;
pub mod dot;
pub mod equations;
pub mod equilibrium;
pub mod fit;
pub mod fmu;
pub mod linearize;
pub mod plot;
pub mod reduce;
pub mod simulate;
pub mod sweep;
pub mod zone;

use bgc_lang::interpret::Interpreter;
use std::path::Path;
use std::process::ExitCode;

/// Runs `subcommand` of a model's simulator: the compiled one (built and cached by
/// [`build::run_compiled`], after the `--set` names in `set` are checked against the
/// model; `options` are the parsed options printed back as words), or with `interpret` the
/// interpreter in-process through `run_interpreted`. `bgc simulate` and `bgc activity`
/// differ only in the subcommand and the runtime function.
pub fn run_model(
    file: &Path,
    interpret: bool,
    consts: &[String],
    subcommand: &str,
    set: &[String],
    options: Vec<std::ffi::OsString>,
    run_interpreted: impl FnOnce(&Interpreter) -> ExitCode,
) -> ExitCode {
    let consts = match build::parse_consts(consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !interpret {
        return build::run_compiled(file, &consts, subcommand, set, options);
    }
    match bgc_lang::driver::compile_file_with_warnings(file, &consts) {
        Ok((system, warnings)) => {
            eprint!("{warnings}");
            run_interpreted(&Interpreter::new(system))
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}

/// Writes `text` to standard output and returns `done`: a closed pipe ends the output
/// quietly (the reader has seen enough), any other write error (a full disk) is a
/// message and exit 1, never a panic.
pub use bgc_runtime::cli::print_stdout;

/// The closing line of a model that did not compile: `FILE: N errors`, exit 1.
pub fn failed(file: &Path, diagnostics: &[bgc_lang::diagnostic::Diagnostic]) -> ExitCode {
    let errors = diagnostics.iter().filter(|d| d.is_error()).count();
    eprintln!(
        "{}: {} error{}",
        file.display(),
        errors,
        if errors == 1 { "" } else { "s" }
    );
    ExitCode::from(1)
}

/// Writes `text` to `path`, or to standard output without one; exit 0, or 1 with
/// the path and the reason when it cannot be written.
pub fn write_text(path: Option<&std::path::PathBuf>, text: &str) -> ExitCode {
    use std::io::Write;
    let written = match path {
        Some(p) => std::fs::write(p, text).map_err(|e| format!("{}: {e}", p.display())),
        None => std::io::stdout()
            .lock()
            .write_all(text.as_bytes())
            .map_err(|e| e.to_string()),
    };
    match written {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write {e}");
            ExitCode::from(1)
        }
    }
}
