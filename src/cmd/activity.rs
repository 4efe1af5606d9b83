//! `bgc activity FILE [--interpret] [--const N=V] [activity options]`: runs a model and
//! reports bond activity, conditioning and partitions.
//!
//! Like `bgc simulate`: the compiled simulator by default (cached by a hash of its
//! generated code), the interpreter with `--interpret`; both take the runtime's
//! [`bgc_runtime::cli::ActivityArgs`] and print the same report.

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
    #[command(flatten)]
    pub plot: bgc_runtime::plot::PlotArg,
}

pub fn run(args: Args) -> ExitCode {
    super::run_model(
        &args.file,
        args.interpret,
        &args.consts,
        "activity",
        &args.activity.sim.set,
        args.activity
            .to_args()
            .into_iter()
            .chain(args.plot.to_args())
            .collect(),
        |model| bgc_runtime::cli::run_activity_plotted(model, &args.activity, &args.plot),
    )
}
