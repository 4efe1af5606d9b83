//! `bgc simulate FILE [--interpret] [--const N=V] [simulate options]`: runs a model and
//! writes CSV.
//!
//! By default the model's compiled simulator runs (built on first use and cached by a
//! hash of its generated code, see [`super::build`]) with the options as bgc parsed
//! them (the `--set` names checked against the model before anything is built);
//! `--interpret` evaluates the equations in-process with the interpreter.
//! Both take the runtime's [`bgc_runtime::cli::SimulateArgs`], so they accept the same
//! options and write the same CSV.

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
    pub sim: bgc_runtime::cli::SimulateArgs,
    #[command(flatten)]
    pub plot: bgc_runtime::plot::PlotArg,
}

pub fn run(args: Args) -> ExitCode {
    super::run_model(
        &args.file,
        args.interpret,
        &args.consts,
        "simulate",
        &args.sim.set,
        args.sim
            .to_args()
            .into_iter()
            .chain(args.plot.to_args())
            .collect(),
        |model| bgc_runtime::cli::run_simulate_plotted(model, &args.sim, &args.plot),
    )
}
