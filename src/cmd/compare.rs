//! `bgc compare A.bg B.bg [--interpret] [--const-a N=V] [--const-b N=V] [--set N=V ...]
//! [--outputs y1,y2,...] [--json] [--csv FILE] [solver options]`: residual sums of the
//! outputs of two models run on the same inputs and parameters (a full model against
//! its reduction; often one file twice, e.g. `--const-b n_flex=0`).
//!
//! The command is the runtime's ([`bgc_runtime::cli::compare`], documented there with
//! its output and exit codes), so it is the same for both backends: by default bgc
//! builds (or reuses, cached by a hash of both generated codes and the runtime's
//! sources) a simulator that holds both models ([`super::build::pair_simulator`]) and
//! runs its `compare`; `--interpret` runs both interpreted in this process. Either way
//! both models are integrated in one solve ([`bgc_runtime::compare::compare`]), so the
//! residual sums are integrated under the solver's error control.
//!
//! Bad input is refused before anything is built: a model that does not compile (its
//! diagnostics, exit 1), bad `--const` syntax, a `--set` name one or both models lack,
//! an output missing from either model (exit 2).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_lang::equations::ir::System;
use bgc_lang::interpret::Interpreter;
use bgc_runtime::cli::compare::{check, run_compare, variant_label, CompareArgs};

#[derive(clap::Args)]
pub struct Args {
    /// The full model (`.bg`).
    pub file_a: PathBuf,
    /// The model compared with it (may be the same file with other `--const-b`).
    pub file_b: PathBuf,
    /// Evaluate the equations with the interpreter instead of compiling a simulator.
    #[arg(long)]
    pub interpret: bool,
    /// Override a compile-time `const` of model A (repeatable).
    #[arg(long = "const-a", value_name = "NAME=VALUE")]
    pub const_a: Vec<String>,
    /// Override a compile-time `const` of model B, e.g. `--const-b n_flex=0`.
    #[arg(long = "const-b", value_name = "NAME=VALUE")]
    pub const_b: Vec<String>,
    #[command(flatten)]
    pub compare: CompareArgs,
}

/// A model through the front end: `Err` is the exit code after the diagnostics were
/// printed (2 for bad `--const` syntax, named by `flag`; 1 for a model that does not
/// compile).
pub fn load(file: &Path, consts: &[String], flag: &str) -> Result<System, ExitCode> {
    let consts = super::build::parse_consts(consts).map_err(|e| {
        eprintln!("error: {flag}: {e}");
        ExitCode::from(2)
    })?;
    super::build::front_end(file, &consts).map_err(|e| {
        eprintln!("{e}");
        ExitCode::from(1)
    })
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

/// Runs `subcommand` of the pair simulator of `a` and `b` (built or reused) with
/// `options`, or with `interpret` runs `interpreted` on the two interpreted models.
pub fn run_pair(
    a: (System, &Path),
    b: (System, &Path),
    interpret: bool,
    subcommand: &str,
    options: Vec<std::ffi::OsString>,
    interpreted: impl FnOnce(&Interpreter, &Interpreter) -> ExitCode,
) -> ExitCode {
    if interpret {
        return interpreted(&Interpreter::new(a.0), &Interpreter::new(b.0));
    }
    match super::build::pair_simulator((&a.0, a.1), (&b.0, b.1)) {
        Ok(bin) => super::build::run_binary(&bin, subcommand, options),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}

pub fn run(args: Args) -> ExitCode {
    let a = match load(&args.file_a, &args.const_a, "--const-a") {
        Ok(m) => m,
        Err(code) => return code,
    };
    let b = match load(&args.file_b, &args.const_b, "--const-b") {
        Ok(m) => m,
        Err(code) => return code,
    };
    if let Err(e) = check(&a.info, &b.info, &args.compare.set, &args.compare.outputs) {
        return usage(&e);
    }
    let mut compare = args.compare.clone();
    compare
        .label_a
        .get_or_insert_with(|| variant_label(&args.file_a, &args.const_a));
    compare
        .label_b
        .get_or_insert_with(|| variant_label(&args.file_b, &args.const_b));
    run_pair(
        (a, &args.file_a),
        (b, &args.file_b),
        args.interpret,
        "compare",
        compare.to_args(),
        |a, b| run_compare(a, b, &compare),
    )
}
