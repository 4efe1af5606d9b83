//! `bgc linearize FILE [--interpret] [--const N=V] [--at equilibrium | --at-time T]
//! [--set N=V ...] [--json] [--vs-const N=V ...] [--matrices DIR] [solver options]`:
//! the model's modes about an operating point, from its exact Jacobian
//! ([`bgc_runtime::linearize`]): natural frequencies, damping ratios, dominant states;
//! zero and rigid-body modes labelled.
//!
//! The command is the runtime's ([`bgc_runtime::cli::linearize`], documented there
//! with its output and exit codes), so it is the same for both backends: by default the
//! model's compiled simulator runs it (built and cached as for `bgc simulate`; with
//! `--vs-const` a simulator that holds both variants,
//! [`super::build::pair_simulator`]), `--interpret` evaluates the models in this
//! process. A model that does not compile is exit 1, an unknown `--set` name exit 2,
//! before anything is built.

use std::path::PathBuf;
use std::process::ExitCode;

use bgc_runtime::cli::linearize::{run_linearize, LinearizeArgs};
use bgc_runtime::cli::parse_overrides;

use super::compare::load;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Evaluate the equations with the interpreter instead of compiling a simulator.
    #[arg(long)]
    pub interpret: bool,
    /// Override a compile-time `const` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// Put a variant beside the model: the same file with this `const` (repeatable),
    /// modes matched by frequency and shape.
    #[arg(long = "vs-const", value_name = "NAME=VALUE")]
    pub vs_const: Vec<String>,
    #[command(flatten)]
    pub linearize: LinearizeArgs,
}

pub fn run(args: Args) -> ExitCode {
    let mut lin = args.linearize.clone();
    lin.label
        .get_or_insert_with(|| args.file.display().to_string());
    if args.vs_const.is_empty() {
        let set = lin.set.clone();
        return super::run_model(
            &args.file,
            super::Backend::from_flags(args.interpret, true),
            &args.consts,
            "linearize",
            &set,
            lin.to_args(),
            |model| run_linearize(model, None, &lin),
        );
    }
    let model = match load(&args.file, &args.consts, "--const") {
        Ok(m) => m,
        Err(code) => return code,
    };
    let mut consts = args.consts.clone();
    consts.extend(args.vs_const.iter().cloned());
    let variant = match load(&args.file, &consts, "--vs-const") {
        Ok(m) => m,
        Err(code) => return code,
    };
    for info in [&model.info, &variant.info] {
        if let Err(e) = parse_overrides(info, &lin.set) {
            for line in e.lines() {
                eprintln!("error: {line}");
            }
            return ExitCode::from(2);
        }
    }
    lin.label_a.get_or_insert_with(|| {
        if args.consts.is_empty() {
            "as written".to_string()
        } else {
            args.consts.join(", ")
        }
    });
    lin.label_b.get_or_insert_with(|| args.vs_const.join(", "));
    super::compare::run_pair(
        (model, &args.file),
        (variant, &args.file),
        args.interpret,
        "linearize",
        lin.to_args(),
        |a, b| run_linearize(a, Some(b), &lin),
    )
}
