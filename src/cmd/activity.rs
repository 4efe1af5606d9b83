//! `bgc activity FILE [--interpret | --compile] [--const N=V] [activity options]`: runs a model and
//! reports bond activity, conditioning and partitions.
//!
//! Like `bgc simulate`: the compiled simulator by default (cached by a hash of its
//! generated code), the interpreter with `--interpret` or above
//! [`super::COMPILE_UP_TO`] equations unless `--compile` is given; both take the runtime's
//! [`bgc_runtime::cli::ActivityArgs`] and print the same report.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Evaluate the equations with the interpreter instead of compiling a simulator
    /// (the default for a model of more than 20,000 equations).
    #[arg(long)]
    pub interpret: bool,
    /// Compile the model's simulator even when it is large enough that bgc would
    /// interpret it (more than 20,000 equations: rustc takes minutes).
    #[arg(long, conflicts_with = "interpret")]
    pub compile: bool,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    #[command(flatten)]
    pub activity: bgc_runtime::cli::ActivityArgs,
    #[command(flatten)]
    pub plot: bgc_runtime::plot::PlotArg,
}

pub fn run(args: Args) -> ExitCode {
    super::run_model(
        &args.file,
        super::Backend::from_flags(args.interpret, args.compile),
        &args.consts,
        "activity",
        &args.activity.run.set,
        args.activity
            .to_args()
            .into_iter()
            .chain(args.plot.to_args())
            .collect(),
        |model| bgc_runtime::cli::run_activity_plotted(model, &args.activity, &args.plot),
    )
}
