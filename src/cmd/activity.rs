//! `bgc activity FILE [--interpret] [--const N=V] [activity options]`: runs a model and
//! reports bond activity, conditioning and partitions.
//!
//! Like `bgc simulate`: the compiled simulator by default (cached by a hash of its
//! generated code), the interpreter with `--interpret`; both take the runtime's
//! [`bgc_runtime::cli::ActivityArgs`] and print the same report.

use bgc_lang::interpret::Interpreter;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Evaluate the equations with the interpreter instead of compiling a simulator.
    #[arg(long)]
    pub interpret: bool,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    #[command(flatten)]
    pub activity: bgc_runtime::cli::ActivityArgs,
}

pub fn run(args: Args) -> ExitCode {
    let consts = match super::build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !args.interpret {
        return super::build::run_compiled(&args.file, &consts, "activity");
    }
    match bgc_codegen::compile_file_with_warnings(&args.file, &consts) {
        Ok((system, warnings)) => {
            eprint!("{warnings}");
            bgc_runtime::cli::run_activity(&Interpreter::new(system), &args.activity)
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}
