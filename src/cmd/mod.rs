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

/// Which evaluator runs a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The compiled simulator (built by rustc and cached).
    Compiled,
    /// The interpreter, in this process.
    Interpreted,
    /// The compiled simulator, unless the model is too large for rustc to build it
    /// quickly ([`COMPILE_UP_TO`], or `$BGC_COMPILE_UP_TO`): then the interpreter, with a
    /// note on stderr.
    BySize,
}

impl Backend {
    /// The backend of the run commands' flags: `--interpret`, `--compile`, or neither.
    pub fn from_flags(interpret: bool, compile: bool) -> Backend {
        match (interpret, compile) {
            (true, _) => Backend::Interpreted,
            (false, true) => Backend::Compiled,
            (false, false) => Backend::BySize,
        }
    }
}

/// The largest model, in generated statements ([`generated_statements`]), whose
/// simulator `bgc simulate` and `bgc activity` compile without being asked to. rustc's
/// time grows with the statements, not with the elements (an element may give one
/// statement or twenty): about 1.5 ms of CPU per statement once the runtime is built
/// (BENCHMARKS.md, "Large models"), so a model at this size compiles in about 30 s,
/// while the interpreter starts at once and runs a banded model of 20,000 states in
/// 15 s.
pub const COMPILE_UP_TO: usize = 20_000;

/// [`COMPILE_UP_TO`], or the number in `$BGC_COMPILE_UP_TO`.
fn compile_up_to() -> Result<usize, String> {
    match std::env::var("BGC_COMPILE_UP_TO") {
        Ok(v) if !v.trim().is_empty() => v.trim().parse().map_err(|_| {
            format!(
                "BGC_COMPILE_UP_TO is `{}`: set it to a number of equations (the default is \
                 {COMPILE_UP_TO}), or unset it",
                bgc_runtime::text::escape_controls(&v)
            )
        }),
        _ => Ok(COMPILE_UP_TO),
    }
}

/// The statements of a model's generated `eval`: one per causal assignment (state and
/// output steps), and one per matrix entry and right-hand side of each algebraic loop.
pub fn generated_statements(system: &bgc_lang::equations::ir::System) -> usize {
    use bgc_lang::equations::ir::Step;
    system
        .steps
        .iter()
        .chain(&system.output_steps)
        .map(|step| match step {
            Step::Assign { .. } => 1,
            Step::Linear { unknowns, .. } => unknowns.len() * (unknowns.len() + 1),
        })
        .sum()
}

/// Runs `subcommand` of a model's simulator: the compiled one (built and cached by
/// [`build::run_compiled`], after the `--set` names in `set` are checked against the
/// model; `options` are the parsed options printed back as words), or the interpreter
/// in-process through `run_interpreted`, as `backend` says. `bgc simulate` and `bgc
/// activity` differ only in the subcommand and the runtime function.
pub fn run_model(
    file: &Path,
    backend: Backend,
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
    let system = match build::front_end(file, &consts) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    let interpret = match backend {
        Backend::Compiled => false,
        Backend::Interpreted => true,
        Backend::BySize => {
            let limit = match compile_up_to() {
                Ok(limit) => limit,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let statements = generated_statements(&system);
            let large = statements > limit;
            if large {
                eprintln!(
                    "note: `{}` has {statements} equations, more than the {limit} up to which \
                     bgc compiles a simulator unasked (BGC_COMPILE_UP_TO): running it with the \
                     interpreter; pass --compile to build its simulator",
                    system.info.name
                );
            }
            large
        }
    };
    if interpret {
        run_interpreted(&Interpreter::new(system))
    } else {
        build::run_compiled(&system, file, subcommand, set, options)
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
