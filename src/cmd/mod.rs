//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> ExitCode`.
//! Exit codes: 0 success, 1 the model or the run has errors, 2 usage error.

pub mod activity;
pub mod beam;
pub mod build;
pub mod check;
pub mod dot;
pub mod equations;
pub mod simulate;

use bgc_lang::interpret::Interpreter;
use std::path::Path;
use std::process::ExitCode;

/// Runs `subcommand` of a model's simulator: the compiled one (built and cached by
/// [`build::run_compiled`], the original arguments forwarded), or with `interpret` the
/// interpreter in-process through `run_interpreted`. `bgc simulate` and `bgc activity`
/// differ only in the subcommand and the runtime function.
pub fn run_model(
    file: &Path,
    interpret: bool,
    consts: &[String],
    subcommand: &str,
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
        return build::run_compiled(file, &consts, subcommand);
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
